"""Loader and protocols for BorealTC (LaRocque et al., IROS 2024; Husky A200, CC0), and for any
dataset in its layout.

Layout: ``<root>/<CLASS>/imu_<N>.csv[.gz]`` with ``pro_<N>.csv[.gz]`` beside it; the class is the
folder name. Columns are found by their header names, in any order: the IMU file needs ``time``
and ``wx, wy, wz, ax, ay, az`` (or ``gyro_x.. acc_z``), mapped to the channels
``gyro_x.. gyro_z, acc_x.. acc_z``; the ``pro`` (motor) file needs ``time, curL, curR, velL,
velR`` (currents in A, wheel speeds in m/s). Each stream's rate comes from its timestamps
(BorealTC: IMU 100 Hz, motor 6.5 Hz). With ``with_motor=True`` the motor readings are put on the
IMU clock by a zero-order hold - each IMU sample carries the latest motor reading at or before
its time, as a robot would have it - so windows hold both streams over the same seconds.

Two protocols:
* ``"run"``: folds over runs (a run never lies in train and test) - the honest figure;
* ``"block"``: the dataset paper's - runs cut into 5 s blocks, stratified 5-fold over blocks
  (shuffle, seed 21), windows of 1.7 s every 0.1 s inside each block. Neighbouring blocks of a run
  fall in train and test, which inflates accuracy.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
from sklearn.model_selection import StratifiedKFold

from classifiers.data import Dataset, group_kfold
from classifiers.features.motor import MOTOR_BASE

CHANNELS: tuple[str, ...] = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")
#: BorealTC's classes with IMU files (MIXED, in the dataset, has no IMU file in the snapshot)
CLASSES: tuple[str, ...] = ("ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW")
RATE_HZ = 100.0
PROTOCOLS = ("run", "block")
MISSING = ("error", "skip")
BLOCK_S = 5.0
PAPER_WINDOW_S, PAPER_HOP_S = 1.7, 0.1
PAPER_RESULTS = {"CNN (LaRocque 2024, block protocol)": 93.96,
                 "SVM (LaRocque 2024, block protocol)": 78.04}
#: channel -> header names accepted for it (BorealTC's first)
IMU_COLUMNS: dict[str, tuple[str, ...]] = {
    **{f"gyro_{a}": (f"w{a}", f"gyro_{a}") for a in "xyz"},
    **{f"acc_{a}": (f"a{a}", f"acc_{a}") for a in "xyz"},
}
MOTOR_COLUMNS: dict[str, tuple[str, ...]] = {c: (c,) for c in MOTOR_BASE}
TIME_COLUMNS = ("time", "t", "timestamp")
_SUFFIXES = (".csv.gz", ".csv")


def default_root() -> Path:
    """``../shared/data/borealtc`` next to the repository."""
    return Path(__file__).resolve().parents[1].parent / "shared" / "data" / "borealtc"


# -- one file -----------------------------------------------------------------------------------
def _header(path: Path) -> list[str]:
    import gzip

    opener = gzip.open if path.name.endswith(".gz") else open
    with opener(path, "rt") as f:
        line = f.readline()
    return [c.strip().strip('"').strip() for c in line.strip().split(",")]


def read_stream(path: Path, columns: dict[str, tuple[str, ...]]) -> tuple[np.ndarray, np.ndarray]:
    """``(time [n], values [n, len(columns)])`` of a CSV, columns found by header name."""
    header = _header(path)

    def find(aliases: tuple[str, ...]) -> int | None:
        return next((header.index(a) for a in aliases if a in header), None)

    wanted = {"time": TIME_COLUMNS, **columns}
    idx = {c: find(a) for c, a in wanted.items()}
    missing = [c for c, i in idx.items() if i is None]
    if missing:
        need = ", ".join("/".join(wanted[c]) for c in missing)
        raise ValueError(f"{path}: the header {header} has no column for {missing} (looked for "
                         f"{need}); a {path.name.split('_')[0]} file needs "
                         f"{[wanted[c][0] for c in wanted]} in any order")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=list(idx.values()),
                          ndmin=2, dtype=np.float64)
    except ValueError as err:
        raise ValueError(f"{path}: not a numeric CSV below its header ({err})") from err
    return data[:, 0], data[:, 1:]


def infer_rate(t: np.ndarray, path: Path) -> float:
    """Sample rate (Hz) from timestamps: strictly increasing, every interval within 50 % of the
    median (a dropped sample or a clock jump would shift the windows), else a ValueError."""
    if len(t) < 3 or not np.all(np.isfinite(t)):
        raise ValueError(f"{path}: cannot infer a rate from {len(t)} timestamps (need >= 3, "
                         f"all finite)")
    dt = np.diff(t)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        i = int(back[0])
        raise ValueError(f"{path}: time does not increase at data row {i + 2} ({t[i]!r} -> "
                         f"{t[i + 1]!r}); cannot infer a rate")
    med = float(np.median(dt))
    off = np.flatnonzero(np.abs(dt - med) > 0.5 * med)
    if off.size:
        raise ValueError(f"{path}: irregular sampling, {off.size} of {dt.size} intervals differ "
                         f"from the median {med:.6g} s by over 50 % (first at data row "
                         f"{int(off[0]) + 2}); cannot infer one rate")
    return float(f"{(len(t) - 1) / (t[-1] - t[0]):.6g}")


def hold(t_to: np.ndarray, t_from: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Zero-order hold: at each ``t_to`` the latest row of ``values`` at or before it
    (``t_to`` must not start before ``t_from[0]``)."""
    j = np.searchsorted(t_from, t_to, side="right") - 1
    if len(j) and j[0] < 0:
        raise ValueError(f"hold: target time {t_to[0]} is before the first reading {t_from[0]}")
    return values[j]


# -- a class folder -----------------------------------------------------------------------------
def _runs_in(folder: Path, kind: str) -> dict[str, Path]:
    """``{run number: path}`` of ``kind_<N>.csv[.gz]`` files (both spellings of one run: error)."""
    out: dict[str, Path] = {}
    for p in sorted(folder.iterdir()):
        suffix = next((s for s in _SUFFIXES if p.name.endswith(s)), None)
        if suffix is None or not p.name.startswith(kind + "_") or not p.is_file():
            continue
        key = p.name[len(kind) + 1 : -len(suffix)]
        if key in out:
            raise ValueError(f"{folder}: run {kind}_{key} is there twice ({out[key].name} and "
                             f"{p.name}); keep one")
        out[key] = p
    return out


def _problem(message: str, missing: str, skipped: list[str]) -> None:
    if missing == "error":
        raise ValueError(message + "; pass missing='skip' to skip such runs with a warning")
    warnings.warn("skipping: " + message, stacklevel=3)
    skipped.append(message)


class _Misaligned(ValueError):
    """The two streams of a run do not cover the same seconds."""


def _load_run(imu: Path, pro: Path | None, align_tol_s: float) -> tuple[np.ndarray, float, float]:
    """Sensors ``[T, 6 (+4)]`` float32 on the IMU clock, the IMU rate and the motor rate."""
    t, x = read_stream(imu, IMU_COLUMNS)
    rate = infer_rate(t, imu)
    if pro is None:
        return x.astype(np.float32), rate, float("nan")
    tp, m = read_stream(pro, MOTOR_COLUMNS)
    motor_rate = infer_rate(tp, pro)
    start, end = tp[0] - t[0], t[-1] - tp[-1]
    if abs(start) > align_tol_s or abs(end) > align_tol_s:
        raise _Misaligned(f"{imu.name} spans {t[0]:.3f}-{t[-1]:.3f} s but {pro.name} "
                          f"{tp[0]:.3f}-{tp[-1]:.3f} s: the ends differ by more than "
                          f"align_tol_s={align_tol_s} s")
    keep = t >= tp[0]  # no motor reading yet: drop those IMU samples, never invent one
    motor = hold(t[keep], tp, m)
    return np.concatenate([x[keep], motor], axis=1).astype(np.float32), rate, motor_rate


def load_borealtc(root: str | os.PathLike, classes: list[str] | tuple[str, ...] | None = None,
                  with_motor: bool = False, missing: str = "error",
                  max_runs_per_class: int | None = None, align_tol_s: float = 2.0) -> Dataset:
    """Every run under ``root`` as a :class:`Dataset` (run ids ``CLASS/imu_N``).

    ``classes``: the folders to read (default: every folder, sorted). ``with_motor``: pair each
    ``imu_N`` with ``pro_N`` and append ``curL, curR, velL, velR`` on the IMU clock. A run whose
    stream is missing (``pro_N`` without ``imu_N`` or, with motor, the reverse) or whose streams
    end more than ``align_tol_s`` apart is a ValueError naming the file, or, with
    ``missing="skip"``, skipped with a warning (listed in ``meta["skipped"]``; a folder left
    without runs is dropped). A folder with no run files at all is always an error.
    """
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"BorealTC root {root} is not a directory")
    if missing not in MISSING:
        raise ValueError(f"missing must be one of {MISSING}, got {missing!r}")
    folders = sorted(p.name for p in root.iterdir() if p.is_dir() and p.name[0] not in "._")
    if classes is None:
        names, explicit = folders, False
    else:
        names, explicit = list(classes), True
        absent = [c for c in names if c not in folders]
        if absent:
            raise ValueError(f"classes {absent} have no folder under {root}; folders: {folders}")
    if not names:
        raise ValueError(f"{root} has no class folders (expected <root>/<CLASS>/imu_N.csv[.gz])")
    skipped: list[str] = []
    per_class: dict[str, list[tuple[str, np.ndarray, float]]] = {}
    first: tuple[Path, float] | None = None  # the first run's IMU file and rate
    for cls in names:
        folder = root / cls
        imus, pros = _runs_in(folder, "imu"), _runs_in(folder, "pro")
        if not imus and not pros:
            raise ValueError(f"class folder {folder} has no runs: no imu_N.csv[.gz] or "
                             f"pro_N.csv[.gz] files")
        for key in sorted(set(pros) - set(imus)):
            _problem(f"{pros[key]} has no imu_{key}.csv[.gz] beside it", missing, skipped)
        found = []
        for key in sorted(imus):
            if max_runs_per_class is not None and len(found) >= max_runs_per_class:
                break
            if with_motor and key not in pros:
                _problem(f"{imus[key]} has no pro_{key}.csv[.gz] beside it", missing, skipped)
                continue
            try:
                x, rate, motor_rate = _load_run(imus[key], pros.get(key) if with_motor else None,
                                                align_tol_s)
            except _Misaligned as err:
                _problem(f"{folder}: {err}", missing, skipped)
                continue
            if first is None:
                first = (imus[key], rate)
            elif abs(rate - first[1]) > 1e-6 * first[1]:
                raise ValueError(f"{imus[key]}: IMU at {rate} Hz but {first[0]} at {first[1]} "
                                 f"Hz; one dataset needs one IMU rate")
            found.append((f"{cls}/imu_{key}", x, motor_rate))
        if found:
            per_class[cls] = found
        elif explicit:
            raise ValueError(f"class folder {folder} has no complete run ({skipped[-1]})")
        else:
            warnings.warn(f"class folder {folder} dropped: no complete run", stacklevel=2)
    if not per_class or first is None:
        raise ValueError(f"no complete run under {root}")
    class_names = tuple(per_class)
    channels = CHANNELS + (MOTOR_BASE if with_motor else ())
    runs = []
    for k, cls in enumerate(class_names):
        for run_id, x, motor_rate in per_class[cls]:
            attrs = {"run_id": run_id, "robot": "husky"}
            if with_motor:
                attrs["motor_rate_hz"] = motor_rate
            runs.append({"sensors": x, "terrain": np.full(len(x), k, dtype=np.int32),
                         "attrs": attrs})
    rate = first[1]
    meta = {"sample_rate_hz": rate, "channels": list(channels), "classes": list(class_names),
            "robot": "husky_a200", "root": str(root), "with_motor": bool(with_motor),
            "motor_hold": "zero-order hold onto the IMU clock" if with_motor else None,
            "motor_rate_hz": sorted({r["attrs"].get("motor_rate_hz") for r in runs}
                                    if with_motor else set()),
            "skipped": skipped}
    return Dataset(runs, channels, rate, class_names, meta)


# -- protocols ----------------------------------------------------------------------------------
def _run_windows(x: np.ndarray, W: int, H: int) -> np.ndarray:
    starts = np.arange(0, len(x) - W + 1, H)
    return x[starts[:, None] + np.arange(W)[None]]


def folds(dataset: Dataset, protocol: str, window_s: float = PAPER_WINDOW_S,
          hop_s: float = PAPER_HOP_S, n_splits: int = 5, random_state: int = 21,
          return_groups: bool | str = False):
    """Yield ``(X_train, y_train, X_test, y_test)`` for each fold of ``protocol``.

    ``return_groups`` appends the group of every train and test window: True or ``"run"``, its
    run id; ``"block"``, its 5 s block (``run_id#k``; the run in the run protocol).
    """
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    if return_groups not in (False, True, "run", "block"):
        raise ValueError(f"return_groups must be a bool, 'run' or 'block', got {return_groups!r}")
    if isinstance(n_splits, bool) or not isinstance(n_splits, int | np.integer) or n_splits < 2:
        raise ValueError(f"n_splits must be an integer >= 2 (a fold needs other folds to train "
                         f"on), got {n_splits!r}")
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
        for k, p in enumerate(pieces):
            if len(p) >= W:
                units_X.append(_run_windows(p, W, H))
                units_y.append(label)
                run_id = run["attrs"]["run_id"]
                by_block = return_groups == "block" and protocol == "block"
                units_group.append(f"{run_id}#{k}" if by_block else run_id)
    units_y = np.array(units_y)
    names, counts = np.unique(units_y, return_counts=True)
    if len(counts) == 0 or counts.min() < n_splits:
        few = {str(c): int(k) for c, k in zip(names, counts, strict=True) if k < n_splits}
        unit = "runs" if protocol == "run" else "5 s blocks"
        raise ValueError(f"{n_splits} folds need at least {n_splits} {unit} of every class "
                         f"(windows of {window_s} s fit); too few: {few or 'no data'}")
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


__all__ = ["CHANNELS", "CLASSES", "IMU_COLUMNS", "MOTOR_COLUMNS", "PAPER_RESULTS", "PROTOCOLS",
           "default_root", "folds", "group_kfold", "hold", "infer_rate", "load_borealtc",
           "read_stream"]
