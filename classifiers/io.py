"""Save and load fitted classifiers without pickle: one safetensors file with JSON metadata.

The header's metadata holds ``terrain_gym`` = JSON {format, format_version, software_version,
registry_name, params (constructor arguments), state (plain fitted attributes)}; the tensors are
the numeric fitted arrays. Writes go to a temporary file renamed over the target, so an
interrupted save never leaves a half-written model. Anything else is rejected with a ValueError.
"""

from __future__ import annotations

import json
import os
from importlib import metadata as _md

import numpy as np
from safetensors import SafetensorError, safe_open
from safetensors.numpy import save_file

from classifiers.base import WindowClassifier, _from_json, _to_json, get_class
from terrain_env.utils.files import atomic_path

FORMAT = "terrain-gym-classifier"
FORMAT_VERSION = 1
_KEY = "terrain_gym"


def _software_version() -> str:
    try:
        return _md.version("terrain-gym")
    except _md.PackageNotFoundError:
        return "unknown"


def save(clf: WindowClassifier, path: str | os.PathLike) -> None:
    """Write fitted ``clf`` to ``path`` (conventionally ``*.safetensors``)."""
    if not hasattr(clf, "window_samples_"):
        raise ValueError(f"{type(clf).__name__} is not fitted: nothing to save")
    name = getattr(clf, "registry_name", None)
    if name is None:
        raise ValueError(f"{type(clf).__name__} is not a registered method (classifiers.register)")
    state, arrays = clf._get_state()
    header = {"format": FORMAT, "format_version": FORMAT_VERSION,
              "software_version": _software_version(), "registry_name": name,
              "params": _to_json(clf.get_params(deep=False), f"{name} params"), "state": state}
    with atomic_path(path) as tmp:
        save_file({k: np.ascontiguousarray(v) for k, v in arrays.items()}, tmp,
                  metadata={_KEY: json.dumps(header)})


def load(path: str | os.PathLike) -> WindowClassifier:
    """Read a classifier written by :func:`save`; ValueError for a corrupt or foreign file."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"no model file at {path}")
    try:
        with safe_open(path, framework="numpy") as f:
            meta = f.metadata() or {}
            arrays = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 (safe_open API)
    except (SafetensorError, OSError, ValueError, RuntimeError) as err:
        raise ValueError(f"{path} is not a terrain-gym model file (unreadable safetensors: "
                         f"{err})") from err
    try:
        header = json.loads(meta[_KEY])
        ok = header.get("format") == FORMAT
    except (KeyError, json.JSONDecodeError, AttributeError) as err:
        raise ValueError(f"{path} is a safetensors file but not a terrain-gym model") from err
    if not ok:
        raise ValueError(f"{path} has format {header.get('format')!r}, expected {FORMAT!r}")
    if header.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path} has format version {header.get('format_version')!r}; this "
                         f"software reads version {FORMAT_VERSION}")
    cls = get_class(header["registry_name"])
    clf = cls(**_from_json(header["params"]))
    clf._set_state(header["state"], arrays)
    return clf
