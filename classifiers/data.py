"""Dataset files (HDF5), windowing and run-grouped splits.

File layout (written by :func:`write_dataset`, e.g. from the simulator's ``collect``)::

    /                      attrs: format="terrain-gym-dataset", format_version, meta (JSON)
    /runs/<i>/sensors      float32 [T, C]   columns named by meta["channels"]
    /runs/<i>/terrain      int32   [T]      index into meta["classes"]
    /runs/<i>/labels       float32 [T, 4]   roughness, slippage, softness, slope (NaN = masked)
    /runs/<i>/command      float32 [T, 6]   optional
    /runs/<i>              attrs: run_id, speed, seed, layout, motion, robot

Splits are by run, never by window: overlapping windows of one run are near copies.
"""

from __future__ import annotations

import json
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


def _check_run(i: int, run: dict, n_channels: int, n_classes: int) -> None:
    s = np.asarray(run.get("sensors"))
    if s.ndim != 2 or s.shape[1] != n_channels:
        raise ValueError(f"run {i}: sensors must be [T, {n_channels}], got {s.shape}")
    t = np.asarray(run.get("terrain"))
    if t.shape != (len(s),) or (len(t) and (t.min() < 0 or t.max() >= n_classes)):
        raise ValueError(f"run {i}: terrain must be [T={len(s)}] indices in [0, {n_classes}), "
                         f"got shape {t.shape}")
    for key, width in (("labels", len(LABEL_NAMES)), ("command", 6)):
        if key in run and run[key] is not None and np.shape(run[key]) != (len(s), width):
            raise ValueError(f"run {i}: {key} must be [T={len(s)}, {width}], "
                             f"got {np.shape(run[key])}")


def write_dataset(path: str | os.PathLike, runs: Sequence[dict], meta: dict) -> None:
    """Write runs atomically (temporary file, then rename): a crash never leaves half a file."""
    for key in ("sample_rate_hz", "channels", "classes"):
        if key not in meta:
            raise ValueError(f"meta needs {key!r}; got keys {sorted(meta)}")
    C, K = len(meta["channels"]), len(meta["classes"])
    for i, run in enumerate(runs):
        _check_run(i, run, C, K)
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


def load_dataset(path: str | os.PathLike) -> Dataset:
    """Read a file written by :func:`write_dataset` (ValueError if it is not one)."""
    try:
        f = h5py.File(os.fspath(path), "r")
    except OSError as err:
        raise ValueError(f"{path} is not a readable HDF5 dataset file: {err}") from err
    with f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path} is not a terrain-gym dataset (format attribute "
                             f"{f.attrs.get('format')!r})")
        meta = json.loads(f.attrs["meta"])
        runs = []
        for key in sorted(f["runs"], key=int):
            r = f["runs"][key]
            run = {k: r[k][()] for k in ("sensors", "terrain", "labels", "command") if k in r}
            run["attrs"] = json.loads(r.attrs["attrs"])
            runs.append(run)
    return Dataset(runs, tuple(meta["channels"]), float(meta["sample_rate_hz"]),
                   tuple(meta["classes"]), meta)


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
    for run in dataset.runs:
        x = np.asarray(run["sensors"], np.float64)[:, cols]
        terrain = np.asarray(run["terrain"])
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
