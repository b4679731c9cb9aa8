"""Save and load fitted classifiers without pickle: one safetensors file with JSON metadata.

The header's metadata holds ``terrain_gym`` = JSON {format, format_version, software_version,
registry_name, params (constructor arguments), state (plain fitted attributes), tensors (name
-> [dtype, shape]), sha256}; the tensors are the numeric fitted arrays. Writes go to a temporary
file renamed over the target, so an interrupted save never leaves a half-written model.

A file is only believed after checks, so a corrupt or edited model fails at load with the file
named instead of crashing mid-episode or feeding NaN beliefs into an observation:

* ``sha256`` (of the header without it and of every tensor's name, dtype, shape and bytes) must
  match: a flipped byte in a weight or an edited ``window_samples_`` is refused. Files saved
  before checksums existed load with a warning: every check below still runs on them, and a
  checksum only proves the file is as it was saved, not that its author meant well (anyone can
  recompute one), so refusing them would break old models for no safety gained. Re-saving one
  (``save(load(path), path)``) adds a checksum.
* every tensor of the manifest is present with its dtype and shape, and every float tensor is
  finite;
* the metadata is consistent: non-empty distinct ``classes_`` and ``channels``, a
  ``window_samples_`` of at most ``MAX_WINDOW_S`` at a sane ``sample_rate_hz``, channel indices
  in range;
* the rebuilt model runs: the state is first restored with torch's ``meta`` device where the
  model holds a torch module (sizes and shapes checked, nothing allocated, so a header asking
  for a 1e12-unit layer is refused rather than run out of memory), then for real, and one
  prediction on a noise window must give finite probabilities of the right shape.
  A class may add its own checks in ``_validate_loaded(self)`` (called after the restore).

Anything else is rejected with a ValueError naming the file.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import warnings
from importlib import metadata as _md

import numpy as np
from safetensors import SafetensorError, safe_open
from safetensors.numpy import save_file

from classifiers.base import WindowClassifier, _from_json, _to_json, get_class
from terrain_env.utils.files import atomic_path
from terrain_env.utils.limits import MAX_RATE_HZ, MAX_WINDOW_S

FORMAT = "terrain-gym-classifier"
FORMAT_VERSION = 1
_KEY = "terrain_gym"
_RESTORE_ERRORS = (ValueError, TypeError, KeyError, IndexError, AttributeError, RuntimeError,
                   AssertionError, ZeroDivisionError, OverflowError, MemoryError)


def _software_version() -> str:
    try:
        return _md.version("terrain-gym")
    except _md.PackageNotFoundError:
        return "unknown"


def _digest(header: dict, arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 of the header (canonical JSON, without ``sha256``) and of every tensor."""
    h = hashlib.sha256()
    body = {k: v for k, v in header.items() if k != "sha256"}
    h.update(json.dumps(body, sort_keys=True, separators=(",", ":")).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        a = a.astype(a.dtype.newbyteorder("<"), copy=False)
        h.update(json.dumps([name, a.dtype.str, list(a.shape)]).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save(clf: WindowClassifier, path: str | os.PathLike) -> None:
    """Write fitted ``clf`` to ``path`` (conventionally ``*.safetensors``)."""
    if not hasattr(clf, "window_samples_"):
        raise ValueError(f"{type(clf).__name__} is not fitted: nothing to save")
    name = getattr(clf, "registry_name", None)
    if name is None:
        raise ValueError(f"{type(clf).__name__} is not a registered method (classifiers.register)")
    state, arrays = clf._get_state()
    arrays = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    header = {"format": FORMAT, "format_version": FORMAT_VERSION,
              "software_version": _software_version(), "registry_name": name,
              "params": _to_json(clf.get_params(deep=False), f"{name} params"), "state": state,
              "tensors": {k: [v.dtype.str, list(v.shape)] for k, v in arrays.items()}}
    header = json.loads(json.dumps(header))  # exactly what load() will read
    header["sha256"] = _digest(header, arrays)
    with atomic_path(path) as tmp:
        save_file(arrays, tmp, metadata={_KEY: json.dumps(header)})


def _read(path: str) -> tuple[dict, dict[str, np.ndarray]]:
    """The header and the tensors of a terrain-gym model file (format checked)."""
    try:
        with safe_open(path, framework="numpy") as f:
            meta = f.metadata() or {}
            arrays = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 (safe_open API)
    except (SafetensorError, OSError, ValueError, RuntimeError) as err:
        raise ValueError(f"{path} is not a terrain-gym model file (unreadable safetensors: "
                         f"{err})") from err
    try:
        header = json.loads(meta[_KEY])
    except (KeyError, json.JSONDecodeError, TypeError) as err:
        raise ValueError(f"{path} is a safetensors file but not a terrain-gym model") from err
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        fmt = header.get("format") if isinstance(header, dict) else header
        raise ValueError(f"{path} has format {fmt!r}, expected {FORMAT!r}")
    if header.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path} has format version {header.get('format_version')!r}; this "
                         f"software reads version {FORMAT_VERSION}")
    for key, kind in (("registry_name", str), ("params", dict), ("state", dict)):
        if not isinstance(header.get(key), kind):
            raise ValueError(f"{path}: header {key!r} must be a {kind.__name__}, got "
                             f"{header.get(key)!r:.80}")
    return header, arrays


def _check_tensors(path: str, header: dict, arrays: dict[str, np.ndarray]) -> None:
    manifest = header.get("tensors")
    if manifest is not None:
        if not isinstance(manifest, dict):
            raise ValueError(f"{path}: header 'tensors' must map names to [dtype, shape]")
        missing = sorted(set(manifest) - set(arrays))
        extra = sorted(set(arrays) - set(manifest))
        if missing or extra:
            raise ValueError(f"{path}: tensors {missing} are missing and {extra} unexpected "
                             f"(the header lists {sorted(manifest)})")
        for name, a in arrays.items():
            if manifest[name] != [a.dtype.str, list(a.shape)]:
                raise ValueError(f"{path}: tensor {name!r} is {a.dtype.str} {list(a.shape)}; "
                                 f"the header says {manifest[name]}")
    expected = header.get("sha256")
    if expected is None:
        warnings.warn(f"{path} has no checksum (saved before checksums were added): loading it "
                      f"with every other check; classifiers.io.save(classifiers.io.load(path), "
                      f"path) adds one", UserWarning, stacklevel=3)
    elif expected != _digest(header, arrays):
        raise ValueError(f"{path}: checksum mismatch: its weights or metadata changed after "
                         f"it was saved (a corrupt or edited file); refusing it")
    for name, a in arrays.items():
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            raise ValueError(f"{path}: tensor {name!r} holds NaN or inf "
                             f"({int((~np.isfinite(a)).sum())} of {a.size} values)")


def _names(value, what: str, path: str, strings: bool = True) -> list:
    items = value.tolist() if isinstance(value, np.ndarray) and value.ndim == 1 else value
    if not isinstance(items, (list, tuple)) or not items or \
            len(set(map(str, items))) != len(items) or \
            (strings and not all(isinstance(c, str) and c for c in items)):
        raise ValueError(f"{path}: {what} must be a non-empty list of distinct names, got "
                         f"{items!r:.120}")
    return list(items)


def _check_state(path: str, params: dict, state: dict, arrays: dict[str, np.ndarray]) -> None:
    """The metadata the rest of the package trusts: classes, channels, rate, window."""
    rate = params.get("sample_rate_hz")
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or \
            not (math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise ValueError(f"{path}: sample_rate_hz must be in (0, {MAX_RATE_HZ:g}], got {rate!r}")
    channels = _names(params.get("channels"), "channels", path)
    _names(state.get("classes_", arrays.get("classes_")), "classes_", path, strings=False)
    _names(state.get("used_channels_"), "used_channels_", path)
    w = state.get("window_samples_")
    if isinstance(w, bool) or not isinstance(w, int) or not 1 <= w <= MAX_WINDOW_S * rate:
        raise ValueError(f"{path}: window_samples_ must be a whole number in [1, "
                         f"{int(MAX_WINDOW_S * rate)}] ({MAX_WINDOW_S:g} s at {rate:g} Hz), "
                         f"got {w!r}")
    index = arrays.get("channel_index_", state.get("channel_index_"))
    index = np.asarray(index if index is not None else [], dtype=float)
    if index.ndim != 1 or not index.size or index.min() < 0 or index.max() >= len(channels) \
            or not np.array_equal(index, np.round(index)):
        raise ValueError(f"{path}: channel_index_ must be indices into the {len(channels)} "
                         f"channels, got {index.tolist()!r:.120}")


def _restore(path: str, cls, params: dict, state: dict, arrays: dict) -> WindowClassifier:
    torch = sys.modules.get("torch")
    try:
        if torch is not None and hasattr(cls, "_build_module"):  # sizes first, no allocation
            with torch.device("meta"):
                cls(**params)._set_state(state, arrays)
        clf = cls(**params)
        clf._set_state(state, arrays)
        check = getattr(clf, "_validate_loaded", None)
        if check is not None:
            check()
    except _RESTORE_ERRORS as err:
        raise ValueError(f"{path}: the saved state does not fit a {cls.__name__} "
                         f"({type(err).__name__}: {err})") from None
    return clf


def _smoke_test(path: str, clf: WindowClassifier) -> None:
    """One prediction on noise: the weights fit the window, the classes and the channels."""
    n, k = len(clf.channels), len(clf.classes_)
    X = np.random.default_rng(0).standard_normal((2, int(clf.window_samples_), n))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p = np.asarray(clf.predict_proba(X), dtype=float)
            # the novelty detector and calibration, where fitted, must run on it too
            s = np.asarray(clf.novelty_score(X), dtype=float) if hasattr(
                clf, "novelty_threshold_") else np.zeros(2)
    except _RESTORE_ERRORS as err:
        raise ValueError(f"{path}: the model does not run on a {clf.window_samples_}-sample "
                         f"window of its {n} channels ({type(err).__name__}: {err})") from None
    if s.shape != (2,) or not np.isfinite(s).all():
        raise ValueError(f"{path}: the novelty detector gives {s.ravel()[:4]} for 2 windows; "
                         "expected 2 finite scores")
    ok = p.shape == (2, k) and np.isfinite(p).all() and (p >= -1e-6).all() and \
        (p <= 1 + 1e-6).all() and (clf.multilabel or np.allclose(p.sum(axis=1), 1, atol=1e-3))
    if not ok:
        raise ValueError(f"{path}: the model gives {p.shape} outputs {p.ravel()[:6]} for 2 "
                         f"windows; expected probabilities [2, {k}] (its classes_)")


def load(path: str | os.PathLike) -> WindowClassifier:
    """Read and check a classifier written by :func:`save`; ValueError for a corrupt or
    foreign file (see the module docstring for what is checked)."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"no model file at {path}")
    header, arrays = _read(path)
    _check_tensors(path, header, arrays)
    params, state = _from_json(header["params"]), _from_json(header["state"])
    _check_state(path, params, state, arrays)
    try:
        cls = get_class(header["registry_name"])
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    clf = _restore(path, cls, params, state, arrays)
    _smoke_test(path, clf)
    return clf
