"""Proprioceptive terrain classifiers: signal processing and learning, no MuJoCo.

``classifiers.make(name, sample_rate_hz=..., channels=names).fit(X, y)`` builds a registered
method (``available()`` lists them); :class:`classifiers.online.OnlineClassifier` runs one on a
sample stream; :mod:`classifiers.io` saves and loads fitted models.
"""

import importlib.util

from classifiers import models  # noqa: F401  (registers bai2019, sarcevic2023, baselines)
from classifiers.base import (
    LABEL_NAMES,
    OnlineTerrainClassifier,
    WindowClassifier,
    available,
    get_class,
    make,
    register,
    require,
)
from classifiers.online import OnlineClassifier, run_offline

# written by another engineer; imported when present so their methods register too
for _name in ("classifiers.models.fusion", "classifiers.models.deep"):
    if importlib.util.find_spec(_name) is not None:
        try:
            importlib.import_module(_name)
        except ImportError:  # e.g. an optional dependency they need is missing
            pass

__all__ = [
    "LABEL_NAMES", "OnlineClassifier", "OnlineTerrainClassifier", "WindowClassifier",
    "available", "get_class", "make", "register", "require", "run_offline",
]
