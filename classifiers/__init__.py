"""Proprioceptive terrain classifiers: signal processing and learning, no MuJoCo.

``classifiers.make(name, sample_rate_hz=..., channels=names).fit(X, y)`` builds a registered
method (``available()`` lists them); :class:`classifiers.online.OnlineClassifier` runs one on a
sample stream; :mod:`classifiers.io` saves and loads fitted models.
"""

from classifiers import models  # noqa: F401  (registers every method)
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

__all__ = [
    "LABEL_NAMES", "OnlineClassifier", "OnlineTerrainClassifier", "WindowClassifier",
    "available", "get_class", "make", "register", "require", "run_offline",
]
