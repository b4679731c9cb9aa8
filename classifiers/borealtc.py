"""Loader and protocols for the BorealTC dataset (LaRocque et al., IROS 2024; Husky A200, CC0).

``<root>/<CLASS>/imu_XX.csv.gz``: ``time,wx,wy,wz,ax,ay,az`` at 100 Hz, mapped to the channel
names ``gyro_x.. gyro_z, acc_x.. acc_z``. Five classes have IMU files (ASPHALT, FLOORING, ICE,
SANDY_LOAM, SNOW); MIXED has none in the shared snapshot and is skipped.

Two protocols:
* ``"run"``: folds over runs (a run never lies in train and test) - the honest figure;
* ``"block"``: the dataset paper's - runs cut into 5 s blocks, stratified 5-fold over blocks
  (shuffle, seed 21), windows of 1.7 s every 0.1 s inside each block. Neighbouring blocks of a run
  fall in train and test, which inflates accuracy.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from sklearn.model_selection import StratifiedKFold

from classifiers.data import Dataset, group_kfold

CHANNELS: tuple[str, ...] = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")
CLASSES: tuple[str, ...] = ("ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW")
RATE_HZ = 100.0
PROTOCOLS = ("run", "block")
BLOCK_S = 5.0
PAPER_WINDOW_S, PAPER_HOP_S = 1.7, 0.1
PAPER_RESULTS = {"CNN (LaRocque 2024, block protocol)": 93.96,
                 "SVM (LaRocque 2024, block protocol)": 78.04}


def default_root() -> Path:
    """``../shared/data/borealtc`` next to the repository."""
    return Path(__file__).resolve().parents[1].parent / "shared" / "data" / "borealtc"


def load_borealtc(root: str | os.PathLike, max_runs_per_class: int | None = None) -> Dataset:
    """All IMU runs under ``root`` as a :class:`Dataset` (run ids ``CLASS/imu_XX``)."""
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"BorealTC root {root} is not a directory")
    runs = []
    for k, cls in enumerate(CLASSES):
        files = sorted((root / cls).glob("imu_*.csv.gz"))
        if not files:
            raise ValueError(f"no {cls}/imu_*.csv.gz under {root}")
        for path in files[:max_runs_per_class]:
            data = np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64)
            if data.ndim != 2 or data.shape[1] != 7:
                raise ValueError(f"{path}: expected 7 columns time,wx,wy,wz,ax,ay,az")
            runs.append({"sensors": data[:, 1:7].astype(np.float32),
                         "terrain": np.full(len(data), k, dtype=np.int32),
                         "attrs": {"run_id": f"{cls}/{path.name.split('.')[0]}", "robot": "husky"}})
    meta = {"sample_rate_hz": RATE_HZ, "channels": list(CHANNELS), "classes": list(CLASSES),
            "robot": "husky_a200", "note": "MIXED skipped: it has no IMU file in this snapshot"}
    return Dataset(runs, CHANNELS, RATE_HZ, CLASSES, meta)


def _run_windows(x: np.ndarray, W: int, H: int) -> np.ndarray:
    starts = np.arange(0, len(x) - W + 1, H)
    return x[starts[:, None] + np.arange(W)[None]]


def folds(dataset: Dataset, protocol: str, window_s: float = PAPER_WINDOW_S,
          hop_s: float = PAPER_HOP_S, n_splits: int = 5, random_state: int = 21,
          return_groups: bool = False):
    """Yield ``(X_train, y_train, X_test, y_test)`` for each fold of ``protocol``.

    ``return_groups`` appends the run id of every train and test window.
    """
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    rate = dataset.sample_rate_hz
    W, H, B = int(round(window_s * rate)), int(round(hop_s * rate)), int(round(BLOCK_S * rate))
    if W > B and protocol == "block":
        raise ValueError(f"window_s={window_s} is longer than the {BLOCK_S} s blocks")
    classes = np.array(dataset.classes)
    units_X, units_y, units_group = [], [], []  # a unit = a block (block) or a run (run)
    for run in dataset.runs:
        x = np.asarray(run["sensors"], np.float64)
        label = classes[int(run["terrain"][0])]
        pieces = [x[i : i + B] for i in range(0, len(x) - B + 1, B)] if protocol == "block" else [x]
        for p in pieces:
            if len(p) >= W:
                units_X.append(_run_windows(p, W, H))
                units_y.append(label)
                units_group.append(run["attrs"]["run_id"])
    units_y = np.array(units_y)
    if protocol == "block":
        splitter = StratifiedKFold(n_splits, shuffle=True, random_state=random_state)
        splits = splitter.split(np.zeros(len(units_y)), units_y)
    else:
        splits = _stratified_run_folds(units_y, n_splits, random_state)
    for tr, te in splits:
        def gather(idx):
            X = np.concatenate([units_X[i] for i in idx])
            y = np.concatenate([[units_y[i]] * len(units_X[i]) for i in idx])
            g = np.concatenate([[units_group[i]] * len(units_X[i]) for i in idx])
            return X, y, g
        (Xa, ya, ga), (Xb, yb, gb) = gather(tr), gather(te)
        yield (Xa, ya, Xb, yb, ga, gb) if return_groups else (Xa, ya, Xb, yb)


def _stratified_run_folds(run_labels: np.ndarray, n_splits: int, random_state: int):
    """Run-level folds with every class's runs spread over the folds (each class in each test)."""
    rng = np.random.default_rng(random_state)
    fold_of = np.empty(len(run_labels), dtype=int)
    for c in np.unique(run_labels):
        idx = rng.permutation(np.flatnonzero(run_labels == c))
        fold_of[idx] = np.arange(len(idx)) % n_splits
    for f in range(n_splits):
        yield np.flatnonzero(fold_of != f), np.flatnonzero(fold_of == f)


__all__ = ["CHANNELS", "CLASSES", "PAPER_RESULTS", "PROTOCOLS", "default_root", "folds",
           "group_kfold", "load_borealtc"]
