"""Dataset files (HDF5), windowing and run-grouped splits.

File layout (written by :func:`write_dataset`, e.g. from the simulator's ``collect``)::

    /                      attrs: format="terrain-gym-dataset", format_version, meta (JSON)
    /runs/<i>/sensors      float32 [T, C]   columns named by meta["channels"]
    /runs/<i>/terrain      int32   [T]      index into meta["classes"]
    /runs/<i>/labels       float32 [T, 4]   roughness, slippage, softness, slope (NaN = masked)
    /runs/<i>/command      float32 [T, 6]   optional
    /runs/<i>              attrs: run_id, speed, seed, layout, motion, robot

Splits are by run, never by window: overlapping windows of one run are near copies.

:func:`load_dataset` checks a file as :func:`write_dataset` checks what it writes (the same
functions: meta, then each run), so a damaged or hand-made file fails at load with the file and
the run named instead of training on mislabelled data: terrain indices outside the classes (a
``-1`` would index the last class), a ``channels`` list that does not name every sensor column,
missing groups or attributes, JSON that does not parse, unreadable chunks, non-finite sensors.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import h5py
import numpy as np

from classifiers.online import StreamResampler
from terrain_env.terrain.labels import LABEL_NAMES
from terrain_env.utils.files import atomic_path, json_default

FORMAT = "terrain-gym-dataset"
FORMAT_VERSION = 1
RUN_ATTRS = ("run_id", "speed", "seed", "layout", "motion", "robot")
MAX_SAMPLES = 10**8  # per run (about 70 h at 400 Hz): a larger declared shape is refused unread


@dataclass
class Dataset:
    """Runs (dicts with sensors, terrain, labels, optional command, attrs) and what names them."""

    runs: list[dict]
    channels: tuple[str, ...]
    sample_rate_hz: float
    classes: tuple[str, ...]
    meta: dict = field(default_factory=dict)

    @property
    def rate(self) -> float:
        return self.sample_rate_hz


class Windows(NamedTuple):
    """Windows cut from a dataset; unpacks as ``X, y, labels, groups, speeds``."""

    X: np.ndarray  # [n, T, C] float32
    y: np.ndarray  # [n] class names
    labels: np.ndarray  # [n, 4] characteristics at the window centre (NaN = masked)
    groups: np.ndarray  # [n] run ids
    speeds: np.ndarray  # [n]


def _names(meta: dict, key: str, where: str) -> tuple[str, ...]:
    value = meta[key]
    if not isinstance(value, (list, tuple)) or not value or \
            not all(isinstance(v, str) and v for v in value) or len(set(value)) != len(value):
        raise ValueError(f"{where}: meta {key!r} must be a non-empty list of distinct names, got "
                         f"{value!r:.200}")
    return tuple(value)


def _check_meta(meta, where: str) -> tuple[tuple[str, ...], float, tuple[str, ...]]:
    """``(channels, sample_rate_hz, classes)`` of valid meta, else a ValueError naming ``where``."""
    if not isinstance(meta, dict):
        raise ValueError(f"{where}: meta must be a JSON object, got {type(meta).__name__}")
    for key in ("sample_rate_hz", "channels", "classes"):
        if key not in meta:
            raise ValueError(f"{where}: meta needs {key!r}; got keys {sorted(meta)}")
    rate = meta["sample_rate_hz"]
    if isinstance(rate, bool) or not isinstance(rate, numbers.Real) or \
            not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"{where}: meta 'sample_rate_hz' must be a number > 0, got {rate!r}")
    return _names(meta, "channels", where), float(rate), _names(meta, "classes", where)


def _check_run(i, run: dict, n_channels: int, n_classes: int, where: str = "dataset") -> None:
    """One run against the meta: shapes, dtypes, terrain indices in range, finite sensors."""
    at = f"{where}: run {i}"
    s = np.asarray(run.get("sensors"))
    if s.ndim != 2 or s.shape[1] != n_channels or s.dtype.kind not in "biuf":
        raise ValueError(f"{at}: sensors must be numbers [T, {n_channels}] (one column per "
                         f"name in meta 'channels'), got {s.dtype} {s.shape}")
    if not np.isfinite(s).all():
        bad = np.argwhere(~np.isfinite(s))[0]
        raise ValueError(f"{at}: sensors hold NaN or inf (first at sample {bad[0]}, column "
                         f"{bad[1]})")
    t = np.asarray(run.get("terrain"))
    if t.shape != (len(s),) or (len(t) and t.dtype.kind not in "iu"):
        raise ValueError(f"{at}: terrain must be [T={len(s)}] integer indices into meta "
                         f"'classes', got {t.dtype} {t.shape}")
    if len(t) and (t.min() < 0 or t.max() >= n_classes):
        wrong = t[(t < 0) | (t >= n_classes)]
        raise ValueError(f"{at}: terrain indices must be in [0, {n_classes}) (meta 'classes'), "
                         f"got {sorted(set(wrong.tolist()))[:5]} at {len(wrong)} samples")
    for key, width in (("labels", len(LABEL_NAMES)), ("command", 6)):
        value = run.get(key)
        if value is None:
            continue
        value = np.asarray(value)
        if value.shape != (len(s), width) or value.dtype.kind not in "biuf":
            raise ValueError(f"{at}: {key} must be numbers [T={len(s)}, {width}], got "
                             f"{value.dtype} {value.shape}")
        if key == "command" and not np.isfinite(value).all():
            raise ValueError(f"{at}: command holds NaN or inf")
    attrs = run.get("attrs", {})
    if not isinstance(attrs, dict):
        raise ValueError(f"{at}: attrs must be a dict (JSON object), got {type(attrs).__name__}")
    speed = attrs.get("speed")
    if speed is not None and (isinstance(speed, bool) or not isinstance(speed, numbers.Real)
                              or not math.isfinite(speed)):
        raise ValueError(f"{at}: attrs 'speed' must be a finite number, got {speed!r}")
    rid = attrs.get("run_id")
    if rid is not None and (isinstance(rid, bool) or not isinstance(rid, (str, numbers.Integral))):
        raise ValueError(f"{at}: attrs 'run_id' must be a whole number or a name, got {rid!r}")


def _check_runs(runs: Sequence[dict], meta, where: str,
                names: Sequence[str] | None = None) -> None:
    channels, _, classes = _check_meta(meta, where)
    if not runs:
        raise ValueError(f"{where}: a dataset needs at least one run")
    ids: dict = {}
    for i, run in enumerate(runs):
        i = names[i] if names is not None else i
        _check_run(i, run, len(channels), len(classes), where)
        rid = run.get("attrs", {}).get("run_id", i)
        if rid in ids:
            raise ValueError(f"{where}: runs {ids[rid]} and {i} share run_id {rid!r} (splits by "
                             f"run would mix them)")
        ids[rid] = i


def write_dataset(path: str | os.PathLike, runs: Sequence[dict], meta: dict) -> None:
    """Write runs atomically (temporary file, then rename): a crash never leaves half a file.
    Checks first what :func:`load_dataset` checks."""
    _check_runs(runs, meta, os.fspath(path))
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["meta"] = json.dumps(meta, default=json_default)
        g = f.create_group("runs")
        for i, run in enumerate(runs):
            r = g.create_group(str(i))
            r.create_dataset("sensors", data=np.asarray(run["sensors"], np.float32),
                             compression="gzip", compression_opts=4)
            r.create_dataset("terrain", data=np.asarray(run["terrain"], np.int32))
            labels = run.get("labels")
            if labels is None:
                labels = np.full((len(run["sensors"]), len(LABEL_NAMES)), np.nan)
            r.create_dataset("labels", data=np.asarray(labels, np.float32))
            if run.get("command") is not None:
                r.create_dataset("command", data=np.asarray(run["command"], np.float32))
            attrs = dict(run.get("attrs", {}))
            attrs.setdefault("run_id", i)
            r.attrs["attrs"] = json.dumps(attrs, default=json_default)


def _json_attr(obj, name: str, where: str):
    if name not in obj.attrs:
        raise ValueError(f"{where}: the {name!r} attribute is missing")
    try:
        return json.loads(obj.attrs[name])
    except (TypeError, ValueError) as err:  # JSONDecodeError, bytes that are not UTF-8
        raise ValueError(f"{where}: the {name!r} attribute is not valid JSON ({err})") from None


def _read_run(r, key: str, n_channels: int, where: str) -> dict:
    at = f"{where}: run {key}"
    if not isinstance(r, h5py.Group):
        raise ValueError(f"{at} is not an HDF5 group")
    for name in ("sensors", "terrain"):
        if not isinstance(r.get(name), h5py.Dataset):
            raise ValueError(f"{at}: the {name!r} dataset is missing")
    shape = r["sensors"].shape
    if len(shape) != 2 or shape[1] != n_channels or shape[0] > MAX_SAMPLES:
        raise ValueError(f"{at}: sensors must be [T <= {MAX_SAMPLES}, {n_channels}] (one column "
                         f"per name in meta 'channels'), got {shape}")
    run: dict = {}
    for name in ("sensors", "terrain", "labels", "command"):
        if name not in r:
            continue
        if not isinstance(r[name], h5py.Dataset) or r[name].shape[:1] != shape[:1]:
            raise ValueError(f"{at}: {name!r} must be a dataset of T={shape[0]} rows")
        try:
            run[name] = r[name][()]
        except (OSError, ValueError, TypeError, RuntimeError) as err:  # corrupt chunks
            raise ValueError(f"{at}: cannot read {name!r} ({err})") from None
    run["attrs"] = _json_attr(r, "attrs", at)
    return run


def load_dataset(path: str | os.PathLike) -> Dataset:
    """Read and check a file written by :func:`write_dataset`; ValueError naming the file and
    the run for anything else."""
    where = os.fspath(path)
    try:
        f = h5py.File(where, "r")
    except OSError as err:
        raise ValueError(f"{where} is not a readable HDF5 dataset file: {err}") from err
    with f:
        fmt = f.attrs.get("format")
        if fmt != FORMAT:
            raise ValueError(f"{where} is not a terrain-gym dataset (format attribute {fmt!r})")
        version = f.attrs.get("format_version")
        version = version.item() if isinstance(version, np.generic) else version
        if version != FORMAT_VERSION:
            raise ValueError(f"{where} has format version {version!r}; this software reads "
                             f"version {FORMAT_VERSION}")
        meta = _json_attr(f, "meta", where)
        channels, rate, classes = _check_meta(meta, where)
        if not isinstance(f.get("runs"), h5py.Group):
            raise ValueError(f"{where}: the 'runs' group is missing")
        keys = list(f["runs"])
        bad = [k for k in keys if not k.isdigit()]
        if bad:
            raise ValueError(f"{where}: run names must be 0, 1, ..., got {bad[:5]}")
        keys.sort(key=int)
        runs = [_read_run(f["runs"][k], k, len(channels), where) for k in keys]
    _check_runs(runs, meta, where, keys)
    return Dataset(runs, channels, rate, classes, meta)


def make_windows(dataset: Dataset, window_s: float, hop_s: float, rate_hz: float | None = None,
                 channels: Sequence[str] | None = None, pure: bool = True) -> Windows:
    """Cut every run into windows of ``window_s`` every ``hop_s`` seconds.

    ``rate_hz`` resamples first with the causal anti-aliasing resampler the online classifier
    uses, so offline windows equal those seen in the loop. ``pure`` keeps only windows lying on a
    single terrain; otherwise a window takes the terrain at its centre.
    """
    rate = dataset.sample_rate_hz if rate_hz is None else float(rate_hz)
    names = list(dataset.channels if channels is None else channels)
    missing = [c for c in names if c not in dataset.channels]
    if missing:
        raise ValueError(f"channels {missing} are not in the dataset; "
                         f"it has {list(dataset.channels)}")
    W, H = int(round(window_s * rate)), int(round(hop_s * rate))
    if W < 1 or H < 1:
        raise ValueError(f"window_s={window_s!r} and hop_s={hop_s!r} must be >= one sample "
                         f"at {rate} Hz")
    cols = [dataset.channels.index(c) for c in names]
    classes = np.array(dataset.classes)
    out: dict[str, list] = {k: [] for k in Windows._fields}
    for i, run in enumerate(dataset.runs):
        sensors, terrain = np.asarray(run["sensors"], np.float64), np.asarray(run["terrain"])
        if sensors.ndim != 2 or sensors.shape[1] != len(dataset.channels) or \
                (len(terrain) and not 0 <= terrain.min() <= terrain.max() < len(classes)):
            raise ValueError(f"run {i}: sensors {sensors.shape} must have one column per "
                             f"channel ({len(dataset.channels)}) and terrain indices must be in "
                             f"[0, {len(classes)})")
        x = sensors[:, cols]
        labels = np.asarray(run.get("labels", np.full((len(x), 4), np.nan)), np.float32)
        if rate != dataset.sample_rate_hz:
            rs = StreamResampler(dataset.sample_rate_hz, rate, len(cols))
            x = rs.update(x)
            src = np.minimum(rs.input_index(np.arange(len(x))), len(terrain) - 1)
            terrain, labels = terrain[src], labels[src]
        if len(x) < W:
            continue
        starts = np.arange(0, len(x) - W + 1, H)
        idx = starts[:, None] + np.arange(W)[None]
        t = terrain[idx]
        keep = (t == t[:, :1]).all(axis=1) if pure else np.ones(len(starts), bool)
        centre = starts[keep] + W // 2
        out["X"].append(x[idx[keep]].astype(np.float32))
        out["y"].append(classes[terrain[centre]])
        out["labels"].append(labels[centre])
        attrs = run.get("attrs", {})
        out["groups"].append(np.full(keep.sum(), attrs.get("run_id", len(out["groups"]))))
        out["speeds"].append(np.full(keep.sum(), float(attrs.get("speed", np.nan))))
    if not out["X"]:
        raise ValueError(f"no run is long enough for {W}-sample windows")
    return Windows(*(np.concatenate(out[k]) for k in Windows._fields))


def group_kfold(groups: np.ndarray, n_splits: int, random_state: int | None = 0):
    """Yield ``(train_idx, test_idx)`` with each group (run) in exactly one test fold."""
    groups = np.asarray(groups)
    uniq = np.unique(groups)
    if not 2 <= n_splits <= len(uniq):
        raise ValueError(f"n_splits must be in [2, {len(uniq)}] (number of runs), got {n_splits!r}")
    order = np.random.default_rng(random_state).permutation(uniq)
    for fold in np.array_split(order, n_splits):
        test = np.isin(groups, fold)
        yield np.flatnonzero(~test), np.flatnonzero(test)


def group_split(groups: np.ndarray, test_size: float = 0.25,
                random_state: int | None = 0) -> tuple[np.ndarray, np.ndarray]:
    """One train/test split by run: about ``test_size`` of the runs go to test."""
    groups = np.asarray(groups)
    uniq = np.unique(groups)
    if not 0 < test_size < 1 or len(uniq) < 2:
        raise ValueError(f"need 0 < test_size < 1 and >= 2 runs, got {test_size!r}, "
                         f"{len(uniq)} runs")
    order = np.random.default_rng(random_state).permutation(uniq)
    n_test = min(max(1, int(round(test_size * len(uniq)))), len(uniq) - 1)
    test = np.isin(groups, order[:n_test])
    return np.flatnonzero(~test), np.flatnonzero(test)
