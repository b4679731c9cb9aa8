"""``terrain-env sim2real``: classifiers trained on simulated drives and tested on real
recordings, and trained on real recordings and tested on simulated drives.

A simulator is only worth training on if what it teaches holds on the ground, so both transfers
are measured on data the other side never saw:

* **Real runs** (BorealTC layout) are split per class by
  :func:`terrain_env.experiments.calibrate.calibration_split`, the split ``calibrate-sim`` fits
  on. The calibration half trains the real-trained models; only the evaluation half is ever a
  real test set. A ``materials.json`` given with ``materials`` must hold the same split (another
  data set's fit would leak its calibration runs into the test).
* **Simulated drives**: per class, its mapped material (the fitted one inside
  :func:`~terrain_env.experiments.calibrate.calibrated` when ``materials`` is given).
  ``drives="lane"`` (the default) drives along the lane at ``speeds`` quantiles of the wheel
  speeds of the calibration half's moving runs, ``runs`` drives per speed of ``seconds``
  after the settle: every class is driven alike, so a classifier can learn only the ground.
  ``drives="replay"`` replays each real run's motion (mean wheel speed, yaw rate of its gyro
  after a :data:`MOTION_SMOOTH_S` moving average) in pieces of up to ``seconds``, ``runs``
  drives a piece: training drives replay the calibration half, test drives the evaluation
  half. The real runs turn, stop and turn on the spot, and each class was driven its own way;
  replayed, that way of driving becomes a cue in the simulated training set too, one that
  does not carry from BorealTC's calibration half to its evaluation half
  (``examples/motion_only.py``), and ``sim2cal`` is no fair judge between the two (it
  scores the very runs whose motions were replayed). Training drives use train-block seeds
  (:data:`TRAIN_SEED0` on), the real-to-sim test drives report-block seeds
  (:data:`TEST_SEED0` on). Each stream is taken in the real data's channel order and resampled
  to its rate (100 Hz) with the online classifier's causal resampler; with motor channels the
  motor readings are held at the real motor rate (BorealTC: 6.5 Hz), as the real logs hold
  them on the IMU clock.
* **Windows** of 1.7 s every 0.1 s (``evaluate_borealtc``'s), each method with
  ``classifiers.evaluate.BOREALTC_METHODS``' parameters and ``random_state=seed``.
* **Scores**: accuracy, balanced accuracy (mean recall over classes; chance is 1 / classes),
  macro F1 and the confusion matrix, for ``sim2real`` and ``real2sim``; ``real2real``
  (calibration half to evaluation half) and ``sim2sim`` (training drives to test drives) are
  the references each transfer is read against. ``sim2cal`` scores the sim-trained model on
  the real calibration half: a score to choose simulation settings by (drives, variation,
  fitted materials) that leaves the evaluation half unseen until the choice is made.

Every real-trained model is saved with its class map (``real_<method>.safetensors``), so a
``TerrainBelief`` (or ``compare``'s ``classifier:NAME=PATH``) runs it over the materials.
"""

from __future__ import annotations

import csv
import dataclasses
import io as _io
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from terrain_env.experiments import calibrate as cal
from terrain_env.robots.rover.vibration import ChassisVibration
from terrain_env.terrain.materials import TerrainMaterial, get_material
from terrain_env.utils.files import save_figure, write_atomic, write_json
from terrain_env.utils.outputs import Output, check_outputs

FORMAT = "terrain-env sim2real"
ROBOTS = cal.ROBOTS
DATASETS = cal.DATASETS
DEFAULT_METHODS = ("svm-fft", "rf-tdf", "sarcevic2023", "bai2019", "cnn1d")
CHANNEL_SETS = ("imu", "imu+motor")
IMU = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")  # the real data's order
MOTOR = ("curL", "curR", "velL", "velR")
DIRECTIONS = ("sim2real", "real2sim", "real2real", "sim2sim", "sim2cal")
#: how the simulated drives move: "lane": along the lane at quantiles of the real wheel
#: speeds, or "replay" the real runs' motion (forward speed and yaw rate)
DRIVES = ("lane", "replay")
MOTION_SMOOTH_S = 0.5  # moving average of the real gyro's yaw rate: turning, not vibration
PLOTTED = ("sim2real", "real2sim")  # the transfers: a confusion-matrix PNG each
#: m/s: the default ``min_speed``, calibrate-sim's threshold for a moving run
MIN_WINDOW_SPEED = cal.MIN_SPEED
MAX_WINDOW_SPEED = 5.0  # m/s: above any rover's top speed
TRAIN_SEED0 = 0  # train block: the drives classifiers learn from
TEST_SEED0 = 20_000  # report block: the drives real-trained classifiers are scored on
MAX_SPEEDS = 64


@dataclasses.dataclass
class Plan:
    """Checked inputs, known before any data is read or any drive simulated."""

    robot: str
    root: Path
    classes: list[str]
    mapping: dict[str, str]
    methods: dict[str, dict]
    channels: tuple[str, ...]
    materials: Path | None
    fitted: dict[str, TerrainMaterial]  # material name -> fitted record (from materials)
    #: the robot's fitted chassis vibration (a ``calibrate-sim --vibration`` materials.json);
    #: None: the robot's own
    vibration: ChassisVibration | None = None
    #: the drives' ``material_variation`` (run-to-run variability; 0: none)
    variation: float = 1.0
    #: how the drives move (:data:`DRIVES`)
    drives: str = "lane"
    #: drives per speed (lane) or per replayed piece of a real run
    runs: int = 2
    #: m/s: windows (real and simulated) whose mean wheel speed is below it are left out
    min_speed: float = 0.0
    #: the first training drive's seed (train block); the test drives start at TEST_SEED0
    train_seed0: int = TRAIN_SEED0


def parse_methods(methods: str | Sequence[str] | Mapping[str, dict], channel_set: str
                  ) -> dict[str, dict]:
    """``"svm-fft,rf-tdf"`` (or a list, or ``{name: params}``) -> ``{name: params}`` with
    BorealTC's parameters; unknown or repeated names are a ValueError naming them."""
    import classifiers
    from classifiers.evaluate import BOREALTC_METHODS, _method_params

    if isinstance(methods, Mapping):
        table = {str(k): dict(v) for k, v in methods.items()}
        names = list(table)
    else:
        names = [m.strip() for m in (methods.split(",") if isinstance(methods, str)
                                     else methods) if m.strip()]
        table = {}
    if not names:
        raise ValueError(f"no method named; allowed: {classifiers.available()}")
    twice = sorted({m for m in names if names.count(m) > 1})
    if twice:
        raise ValueError(f"methods {twice} are named more than once")
    unknown = [m for m in names if m not in classifiers.available()]
    if unknown:
        raise ValueError(f"unknown method(s) {unknown}; allowed: {classifiers.available()}")
    multi = [m for m in names if classifiers.get_class(m).multilabel]
    if multi:
        raise ValueError(f"methods {multi} are multi-label; sim2real scores terrain classes")
    return {m: _method_params(m, table.get(m, BOREALTC_METHODS.get(m, {})), channel_set)
            for m in names}


def _whole(name: str, value: Any, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"{name} must be a whole number in [{low}, {high}], got {value!r}")


def check_sim2real(robot: str, dataset: str, root: str | os.PathLike,
                   methods: str | Sequence[str] | Mapping[str, dict] = DEFAULT_METHODS,
                   classes: Sequence[str] | None = None,
                   mapping: str | Mapping[str, str] | None = None,
                   materials: str | os.PathLike | None = None, channels: str = "imu",
                   seconds: float = 20.0, speeds: int = 4, runs: int | None = None,
                   workers: int = 1, seed: int = 0, variation: float | None = None,
                   drives: str = "lane", min_speed: float = MIN_WINDOW_SPEED,
                   train_seed0: int = TRAIN_SEED0) -> Plan:
    """Every input checked, each bad one a ValueError naming it (no data read, nothing run).
    ``variation``: the drives' ``material_variation`` (None: the env's default); ``drives``:
    one of :data:`DRIVES`; ``runs``: drives per speed or replayed piece (None: 2 lane, 1
    replay); ``min_speed``: m/s, the windows kept (real and simulated) move at least this
    fast on average (0: every window); ``train_seed0``: the first training drive's seed, in
    the train block (another set of simulated training drives, e.g. to judge a simulator
    setting on more than one)."""
    from classifiers.borealtc import PAPER_WINDOW_S
    from terrain_env.envs.variation import DEFAULT_VARIATION, MAX_VARIATION
    from terrain_env.utils.checks import check_real
    from terrain_env.utils.limits import MAX_PARALLEL, MAX_RUN_S, MAX_RUNS, MAX_SEED

    if channels not in CHANNEL_SETS:
        raise ValueError(f"channels must be one of {list(CHANNEL_SETS)}, got {channels!r}")
    if drives not in DRIVES:
        raise ValueError(f"drives must be one of {list(DRIVES)}, got {drives!r}")
    root, table = cal.check_real_classes(robot, dataset, root, classes, mapping, "sim2real",
                                         "compare", min_classes=2, need_files=True)
    names = list(table)
    plan_methods = parse_methods(methods, channels)
    if not (isinstance(seconds, int | float) and not isinstance(seconds, bool)
            and PAPER_WINDOW_S + 0.3 <= seconds <= MAX_RUN_S):
        raise ValueError(f"seconds must be in [{PAPER_WINDOW_S + 0.3:g}, {MAX_RUN_S:g}] (a "
                         f"{PAPER_WINDOW_S:g} s window after the settle), got {seconds!r}")
    _whole("speeds", speeds, 1, MAX_SPEEDS)
    runs = default_runs(drives) if runs is None else runs
    _whole("runs per speed", runs, 1, MAX_RUNS)
    _whole("workers", workers, 1, MAX_PARALLEL)
    _whole("seed", seed, 0, MAX_SEED)
    variation = check_real("variation", DEFAULT_VARIATION if variation is None else variation,
                           0.0, hi=MAX_VARIATION)
    min_speed = check_real("min_speed", min_speed, 0.0, hi=MAX_WINDOW_SPEED)
    _whole("train_seed0", train_seed0, 0, MAX_SEED)
    if drives == "lane":  # a replay's count is known once the runs are read (_check_seeds)
        _check_seeds(len(names) * speeds * runs, train_seed0)
    fitted: dict[str, TerrainMaterial] = {}
    path, vibration = None, None
    if materials is not None:
        path = Path(materials)
        if not path.is_file():
            raise ValueError(f"--materials {str(path)!r}: no such file (a materials.json "
                             f"written by calibrate-sim)")
        fitted = cal.load_calibrated(path)
        doc = json.loads(path.read_text())
        if doc.get("robot", robot) != robot:
            raise ValueError(f"{path} was fitted for the {doc['robot']!r}, not the {robot!r}; "
                             f"fitted materials belong to the robot they were fitted with")
        from terrain_env.experiments.calibrate_vibration import load_vibration

        vibration = load_vibration(path)
    return Plan(robot, root, names, table, plan_methods,
                IMU + (MOTOR if channels == "imu+motor" else ()), path, fitted, vibration,
                float(variation), drives, runs, float(min_speed), int(train_seed0))


def default_runs(drives: str) -> int:
    """Drives per speed (lane) or per replayed piece when none is given."""
    return 1 if drives == "replay" else 2


def _check_seeds(n: int, train_seed0: int = TRAIN_SEED0) -> None:
    from terrain_env.utils.seeds import check_block

    check_block(train_seed0, n, "train", "training drive seeds")
    check_block(TEST_SEED0, n, "report", "test drive seeds")


def sim2real_paths(out: str | os.PathLike, methods: Sequence[str]) -> list[Output]:
    """What :func:`sim2real` writes: the folder, then the files with fixed names in it."""
    out = Path(out)
    role = "written by sim2real in --out"
    files = [Output(out / "sim2real.md", "text", role, named=False),
             Output(out / "sim2real.csv", "text", role, named=False),
             Output(out / "sim2real.json", "json", role, named=False, keys=("format", "rows"))]
    for m in methods:
        files += [Output(out / f"confusion_{m}_{d}.png", "png", role, named=False)
                  for d in PLOTTED]
        files.append(Output(out / f"real_{m}.safetensors", "safetensors", role, named=False))
    return [Output(out, "folder", "--out"), *files]


# -- real data ----------------------------------------------------------------------------------
def _wheel_speed(x: np.ndarray, channels: Sequence[str]) -> float:
    """Mean ``|velL + velR| / 2``: the speed a straight drive would be commanded."""
    return float(cal.wheel_speed(x, channels).mean())


def load_real(plan: Plan) -> tuple:
    """``(data, split, speeds, top, motor_rate)``: the real runs (with motor: the run set
    ``calibrate-sim`` splits), the split into halves, each class's real drive speeds, the
    robot's top speed and the motor rate. With :func:`real_set`, :func:`replay_jobs` and
    :func:`drive`, the pieces a custom sim-to-real study reuses (``examples/motion_only.py``)."""
    from terrain_env.robots.rover.model import get_rover

    data, split = cal.load_split(plan.root, plan.classes)  # no-motor runs: listed
    if plan.materials is not None:
        stored = json.loads(plan.materials.read_text()).get("split", {}).get("classes", {})
        for c in plan.classes:
            if c in stored and stored[c] != split[c]:
                raise ValueError(f"{plan.materials}: its calibration split of {c} differs from "
                                 f"this root's ({stored[c]['calibration']} vs "
                                 f"{split[c]['calibration']}); it was fitted on other "
                                 f"recordings, whose calibration runs may be in this test")
    by_id = {r["attrs"]["run_id"]: r for r in data.runs}
    top = float(get_rover(plan.robot).max_speed)
    speeds: dict[str, list[float]] = {}
    for c in plan.classes:
        real = [_wheel_speed(by_id[rid]["sensors"], data.channels)
                for rid in split[c]["calibration"]]
        moving = [v for v in real if v >= cal.MIN_SPEED]
        if not moving:
            raise ValueError(f"class {c!r}: no run of the calibration half moves (mean wheel "
                             f"speed >= {cal.MIN_SPEED} m/s); no speed to drive")
        speeds[c] = moving
    rates = [r["attrs"].get("motor_rate_hz") for r in data.runs]
    motor_rate = float(np.median([r for r in rates if r is not None]))
    return data, split, speeds, top, motor_rate


def cut_windows(x: np.ndarray, W: int, H: int) -> np.ndarray:
    """Windows ``[n, W, C]`` of ``W`` samples every ``H`` of a stream ``x [T, C]``."""
    starts = np.arange(0, len(x) - W + 1, H)
    return x[starts[:, None] + np.arange(W)[None]]


def window_speeds(speed: np.ndarray, W: int, H: int) -> np.ndarray:
    """The mean of a per-sample wheel speed ``[T]`` over each window of :func:`cut_windows`."""
    c = np.concatenate([[0.0], np.cumsum(np.asarray(speed, np.float64))])
    starts = np.arange(0, len(speed) - W + 1, H)
    return (c[starts + W] - c[starts]) / W


def real_set(data, split: Mapping[str, Mapping[str, list]], half: str,
             cols: list[int], W: int, H: int, min_speed: float = 0.0
             ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Windows and labels of one half's runs (runs shorter than a window give none).
    ``min_speed > 0``: only the windows whose mean wheel speed ``|velL + velR| / 2`` reaches
    it (the robot moving); a ValueError when the runs have no wheel speeds."""
    want = {rid: c for c, h in split.items() for rid in h[half]}
    ch = list(data.channels)
    if min_speed > 0 and not {"velL", "velR"} <= set(ch):
        raise ValueError(f"min_speed={min_speed:g} needs the wheel speeds velL, velR; the runs "
                         f"have {ch} (use min_speed=0 to keep every window)")
    X, y, used = [], [], []
    for r in data.runs:
        rid = r["attrs"]["run_id"]
        if rid in want and len(r["sensors"]) >= W:
            x = np.asarray(r["sensors"], np.float32)
            w = cut_windows(x[:, cols], W, H)
            if min_speed > 0:
                w = w[window_speeds(cal.wheel_speed(x, ch), W, H) >= min_speed]
            if len(w):
                X.append(w)
                y += [want[rid]] * len(w)
                used.append(rid)
    if not X:
        raise ValueError(f"no window of the {half} half's runs moves at {min_speed:g} m/s or "
                         f"more; lower min_speed")
    return np.concatenate(X), np.array(y), used


def _standing_share(data, split: Mapping[str, Mapping[str, list]], half: str, W: int, H: int,
                    min_speed: float, kept: np.ndarray) -> dict[str, float]:
    """Per class, the share of one half's windows left out by ``min_speed``: one minus the
    windows :func:`real_set` kept (their labels ``kept``) over all its runs' windows."""
    if min_speed <= 0:
        return {c: 0.0 for c in split}
    lengths = {r["attrs"]["run_id"]: len(r["sensors"]) for r in data.runs}
    out = {}
    for c, h in split.items():
        total = sum((lengths[rid] - W) // H + 1 for rid in h[half] if lengths[rid] >= W)
        out[c] = round(1.0 - float(np.sum(kept == c)) / total, 4) if total else 0.0
    return out


# -- simulated drives ---------------------------------------------------------------------------
def _hold(x: np.ndarray, rate_hz: float, hold_hz: float) -> np.ndarray:
    """``x`` sampled at ``hold_hz`` and held on its own clock (zero-order hold), as a logger
    holds a slower stream on the IMU's."""
    t = np.arange(len(x)) / rate_hz
    tm = np.arange(0.0, t[-1] + 1e-9, 1.0 / hold_hz)
    idx = np.minimum(np.round(tm * rate_hz).astype(int), len(x) - 1)
    j = np.searchsorted(tm, t + 1e-9, side="right") - 1
    return x[idx][j]


def drive(job: tuple) -> dict:
    """One simulated drive as the real logs would hold it: ``{"x": [n, C] at RATE_HZ or None,
    "speed": its wheel speed [n] (unheld), "termination": ...}``. Module-level for the
    executors; the material travels with the job and is put in place here (so fitted
    materials reach worker processes)."""
    # how: a speed (m/s, a lane drive) or a real run's motion [n, 2] at cal.RATE_HZ (a replay)
    robot, material, how, seconds, seed, channels, motor_rate, vibration, variation = job
    from terrain_env.experiments.collect import record_replay
    from terrain_env.experiments.reproduce.common import record_session
    from terrain_env.robots.rover.model import get_rover, robot_vibration

    if vibration is None:
        vibration = get_rover(robot).vibration
    with cal.calibrated({material.name: material}), robot_vibration(robot, vibration):
        try:
            if isinstance(how, np.ndarray):
                rec = record_replay(material.name, how, cal.RATE_HZ, seed, variant=robot,
                                    material_variation=variation)
            else:
                rec = record_session("rover", material.name, how, seconds, seed,
                                     variant=robot, material_variation=variation)
        except ValueError as e:
            return {"x": None, "termination": f"failed: {e}"}
    names = list(rec["_channels"])
    picked = [names.index(c) for c in (*channels, "velL", "velR")]
    y = cal.resample(rec["sensors"][:, picked], rec["_rate"], cal.RATE_HZ)
    x, speed = y[:, :len(channels)], cal.wheel_speed(y[:, -2:], ("velL", "velR"))
    motor = [i for i, c in enumerate(channels) if c in MOTOR]
    if motor and len(x):
        x[:, motor] = _hold(x[:, motor], cal.RATE_HZ, motor_rate)
    return {"x": x.astype(np.float32), "speed": speed.astype(np.float32),
            "termination": rec["attrs"]["termination"]}


def _jobs(plan: Plan, mats: Mapping[str, TerrainMaterial], speeds: Mapping[str, list[float]],
          seconds: float, runs: int, seed0: int, motor_rate: float) -> list[tuple]:
    jobs, k = [], 0
    for c in plan.classes:
        for v in speeds[c]:
            for _ in range(runs):
                jobs.append((plan.robot, mats[c], float(v), float(seconds), seed0 + k,
                             plan.channels, motor_rate, plan.vibration, plan.variation))
                k += 1
    return jobs


def replay_jobs(plan: Plan, mats: Mapping[str, TerrainMaterial], data, split, half: str,
                seconds: float, runs: int, seed0: int, motor_rate: float,
                min_s: float) -> list[tuple]:
    """``runs`` drives per piece of every ``half`` run, cut into pieces of at most
    ``seconds`` (pieces under ``min_s`` dropped): each replays the piece's motion, the mean
    wheel speed and the yaw rate of the gyro after a :data:`MOTION_SMOOTH_S` moving average."""
    from scipy.ndimage import uniform_filter1d

    ch, rate = list(data.channels), float(data.sample_rate_hz)
    by_id = {r["attrs"]["run_id"]: r for r in data.runs}
    n, short = max(2, int(round(seconds * rate))), int(round(min_s * rate))
    jobs, k = [], 0
    for c in plan.classes:
        for rid in split[c][half]:
            x = np.asarray(by_id[rid]["sensors"], np.float64)
            v = 0.5 * (x[:, ch.index("velL")] + x[:, ch.index("velR")])
            wz = uniform_filter1d(x[:, ch.index("gyro_z")],
                                  max(1, int(round(MOTION_SMOOTH_S * rate))), mode="nearest")
            motion = np.stack([v, wz], axis=1)
            for start in range(0, len(x), n):
                piece = motion[start:start + n]
                if len(piece) < max(short, 2):
                    continue
                for _ in range(runs):
                    jobs.append((plan.robot, mats[c], piece, len(piece) / rate, seed0 + k,
                                 plan.channels, motor_rate, plan.vibration, plan.variation))
                    k += 1
    return jobs


def _sim_set(jobs: list[tuple], results: list[dict], plan: Plan, W: int, H: int
             ) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Windows and labels of the drives (those moving at ``plan.min_speed`` or more), and one
    line per drive for the report."""
    class_of = {m: c for c, m in plan.mapping.items()}
    X, y, log = [], [], []
    for job, res in zip(jobs, results, strict=True):
        cls = class_of[job[1].name]
        x = res["x"]
        n = 0 if x is None or len(x) < W else len(x) - W + 1
        if n:
            w = cut_windows(x, W, H)
            if plan.min_speed > 0:
                w = w[window_speeds(res["speed"], W, H) >= plan.min_speed]
            n = len(w)
        if n:
            X.append(w)
            y += [cls] * len(w)
        speed = float(np.abs(job[2][:, 0]).mean()) if isinstance(job[2], np.ndarray) else job[2]
        log.append({"class": cls, "material": job[1].name, "speed": speed, "seed": job[4],
                    "windows": int(0 if not n else len(X[-1])),
                    "termination": res["termination"]})
    short = [c for c in plan.classes if c not in set(y)]
    if short:
        raise ValueError(f"no simulated drive of {short} gave a full window moving at "
                         f"{plan.min_speed:g} m/s or more; the drives ended: "
                         f"{[d['termination'] for d in log if d['class'] in short]}")
    return np.concatenate(X), np.array(y), log


# -- scores -------------------------------------------------------------------------------------
def score(y_true: np.ndarray, proba: np.ndarray, model_classes: Sequence[str],
          classes: Sequence[str]) -> dict:
    """``classifiers.evaluate.metrics`` over ``classes`` (a model's probabilities put in that
    order) plus the balanced accuracy: the mean recall over the classes present."""
    from classifiers.evaluate import metrics

    order = [list(model_classes).index(c) for c in classes]
    m = metrics(y_true, np.asarray(proba)[:, order], classes)
    recall = [v for v in m["per_class_accuracy"].values() if v == v]
    m["balanced_accuracy"] = float(np.mean(recall))
    return m


def plot_confusion(conf: Sequence[Sequence[int]], classes: Sequence[str], title: str,
                   path: str | os.PathLike) -> None:
    """Row-normalised confusion (each true class's share of predictions), counts written."""
    from terrain_env.experiments.plots import _pyplot

    plt = _pyplot()
    c = np.asarray(conf, float)
    share = c / np.maximum(c.sum(axis=1, keepdims=True), 1)
    k = len(classes)
    fig, ax = plt.subplots(figsize=(1.2 * k + 2.4, 1.0 * k + 1.6))
    im = ax.imshow(share, vmin=0, vmax=1, cmap="Blues")
    for i in range(k):
        for j in range(k):
            ax.text(j, i, f"{100 * share[i, j]:.0f}%\n{int(c[i, j])}", ha="center",
                    va="center", fontsize=7, color="white" if share[i, j] > 0.6 else "black")
    ax.set_xticks(range(k), classes, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(k), classes, fontsize=8)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.046, label="share of the true class")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


# -- the command --------------------------------------------------------------------------------
def sim2real(robot: str, root: str | os.PathLike, out: str | os.PathLike, *,
             dataset: str = "borealtc",
             methods: str | Sequence[str] | Mapping[str, dict] = DEFAULT_METHODS,
             classes: Sequence[str] | None = None, mapping: str | Mapping[str, str] | None = None,
             materials: str | os.PathLike | None = None, channels: str = "imu",
             seconds: float = 20.0, speeds: int = 4, runs: int | None = None,
             workers: int = 1, seed: int = 0, variation: float | None = None,
             drives: str = "lane", min_speed: float = MIN_WINDOW_SPEED,
             train_seed0: int = TRAIN_SEED0,
             force: bool = False, log: Callable[[str], None] = print) -> dict:
    """Run both transfers; write ``out/sim2real.{md,csv,json}``, a confusion PNG per method and
    transfer and ``out/real_<method>.safetensors``. Returns the ``sim2real.json`` document.
    ``variation``: the simulated drives' ``material_variation`` (None: the env's default, the
    realistic setting; 0: every drive on the catalogue's or the fitted materials as they are).
    ``min_speed``: only windows whose mean wheel speed reaches it, real and simulated: a robot
    standing still feels no ground, and BorealTC's ICE, SANDY_LOAM and SNOW runs stand for
    about half their windows while its ASPHALT and FLOORING runs barely stop, so with every
    window standing still becomes a cue for the class."""
    import classifiers
    from classifiers import io as model_io
    from classifiers.borealtc import PAPER_HOP_S, PAPER_WINDOW_S
    from terrain_env.experiments.executor import make_executor
    from terrain_env.wrappers.belief import attach_class_map

    plan = check_sim2real(robot, dataset, root, methods, classes, mapping, materials, channels,
                          seconds, speeds, runs, workers, seed, variation, drives, min_speed,
                          train_seed0)
    check_outputs(sim2real_paths(out, list(plan.methods)),
                  {"--root": plan.root, "--materials": plan.materials}, force, "force=True")
    began = time.perf_counter()
    data, split, real_speeds, top, motor_rate = load_real(plan)
    class_speeds = {c: cal.drive_speeds(real_speeds[c], speeds, top) for c in plan.classes}
    rate = float(data.sample_rate_hz)
    W, H = int(round(PAPER_WINDOW_S * rate)), int(round(PAPER_HOP_S * rate))
    cols = [list(data.channels).index(c) for c in plan.channels]
    X_cal, y_cal, cal_runs = real_set(data, split, "calibration", cols, W, H, plan.min_speed)
    X_eval, y_eval, eval_runs = real_set(data, split, "evaluation", cols, W, H, plan.min_speed)
    standing = {half: _standing_share(data, split, half, W, H, plan.min_speed, y)
                for half, y in (("calibration", y_cal), ("evaluation", y_eval))}
    # fitted materials by name inside the block, the catalogue's outside it
    mats = {c: plan.fitted.get(plan.mapping[c], get_material(plan.mapping[c]))
            for c in plan.classes}
    if plan.drives == "replay":  # training: the calibration half's motions; test: the other's
        min_s = PAPER_WINDOW_S + 0.1
        train_jobs = replay_jobs(plan, mats, data, split, "calibration", seconds, plan.runs,
                                  plan.train_seed0, motor_rate, min_s)
        test_jobs = replay_jobs(plan, mats, data, split, "evaluation", seconds, plan.runs,
                                 TEST_SEED0, motor_rate, min_s)
        _check_seeds(max(len(train_jobs), len(test_jobs)), plan.train_seed0)
        what = f"replays of the real runs' motion in pieces of up to {seconds:g} s"
    else:
        train_jobs = _jobs(plan, mats, class_speeds, seconds, plan.runs, plan.train_seed0,
                           motor_rate)
        test_jobs = _jobs(plan, mats, class_speeds, seconds, plan.runs, TEST_SEED0, motor_rate)
        what = f"lane drives of {seconds:g} s"
    log(f"real: {len(cal_runs)} calibration runs ({len(y_cal)} windows), {len(eval_runs)} "
        f"evaluation runs ({len(y_eval)} windows); simulating {len(train_jobs)} + "
        f"{len(test_jobs)} {what}")
    t0 = time.perf_counter()
    with make_executor("local", workers) as ex:
        train_res = ex.map(drive, train_jobs)
        test_res = ex.map(drive, test_jobs)
    sim_s = time.perf_counter() - t0
    X_sim, y_sim, train_log = _sim_set(train_jobs, train_res, plan, W, H)
    X_simt, y_simt, test_log = _sim_set(test_jobs, test_res, plan, W, H)
    log(f"sim: {len(y_sim)} training and {len(y_simt)} test windows in {sim_s:.0f} s")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(plan.classes)
    rows: list[dict] = []
    for method, params in plan.methods.items():
        fitted = {}
        for side, (X, y) in (("sim", (X_sim, y_sim)), ("real", (X_cal, y_cal))):
            t1 = time.perf_counter()
            clf = classifiers.make(method, sample_rate_hz=rate, channels=plan.channels,
                                   random_state=seed, **params)
            clf.fit(X, y)
            fitted[side] = (clf, time.perf_counter() - t1)
        tests = {"sim2real": ("sim", X_eval, y_eval), "real2sim": ("real", X_simt, y_simt),
                 "real2real": ("real", X_eval, y_eval), "sim2sim": ("sim", X_simt, y_simt),
                 "sim2cal": ("sim", X_cal, y_cal)}
        for direction in DIRECTIONS:
            side, X, y = tests[direction]
            clf, fit_s = fitted[side]
            m = score(y, clf.predict_proba(X), [str(c) for c in clf.classes_], names)
            rows.append({"method": method, "direction": direction,
                         "train": "simulated drives" if side == "sim" else
                         "real calibration half",
                         "test": {"sim2cal": "real calibration half"}.get(
                             direction, "real evaluation half" if direction.endswith("real")
                             else "simulated test drives"),
                         "accuracy": m["accuracy"], "balanced_accuracy": m["balanced_accuracy"],
                         "macro_f1": m["macro_f1"], "recall": m["per_class_accuracy"],
                         "confusion": m["confusion"],
                         "n_train": int(len(X_sim) if side == "sim" else len(X_cal)),
                         "n_test": m["n"], "fit_s": round(fit_s, 2)})
            if direction in PLOTTED:
                plot_confusion(m["confusion"], names,
                               f"{method}, {direction}: accuracy {100 * m['accuracy']:.1f} %, "
                               f"balanced {100 * m['balanced_accuracy']:.1f} %",
                               out / f"confusion_{method}_{direction}.png")
        model_io.save(attach_class_map(fitted["real"][0], plan.mapping),
                      out / f"real_{method}.safetensors")
        by = {r["direction"]: r for r in rows if r["method"] == method}
        log(f"{method}: sim2real balanced {100 * by['sim2real']['balanced_accuracy']:.1f} %, "
            f"real2sim {100 * by['real2sim']['balanced_accuracy']:.1f} % (real2real "
            f"{100 * by['real2real']['balanced_accuracy']:.1f} %, sim2sim "
            f"{100 * by['sim2sim']['balanced_accuracy']:.1f} %)")
    from terrain_env.experiments.tune import _versions

    doc = {"format": FORMAT, "robot": plan.robot, "dataset": dataset, "root": str(plan.root),
           "classes": names, "mapping": plan.mapping,
           "materials": str(plan.materials) if plan.materials else None,
           "fitted_materials": sorted(m for m in plan.mapping.values() if m in plan.fitted),
           "vibration": plan.vibration.to_dict() if plan.vibration is not None else None,
           "channels": list(plan.channels), "rate_hz": rate, "motor_hold_hz":
           motor_rate if any(c in MOTOR for c in plan.channels) else None,
           "window_s": PAPER_WINDOW_S, "hop_s": PAPER_HOP_S,
           "settings": {"drives": plan.drives, "seconds": float(seconds), "speeds": speeds,
                        "runs_per_speed": plan.runs,
                        "seed": seed, "material_variation": plan.variation,
                        "min_speed": plan.min_speed,
                        "train_seeds": [plan.train_seed0,
                                        plan.train_seed0 + len(train_jobs) - 1],
                        "test_seeds": [TEST_SEED0, TEST_SEED0 + len(test_jobs) - 1]},
           "methods": plan.methods,
           "split": {c: split[c] for c in names},
           "real_windows": {"calibration": int(len(y_cal)), "evaluation": int(len(y_eval))},
           "real_windows_left_out": standing,
           "drive_speeds": class_speeds, "drives": {"train": train_log, "test": test_log},
           "skipped_runs": data.meta.get("skipped", []),
           "rows": rows, "seconds_taken": round(time.perf_counter() - began, 1),
           "versions": _versions()}
    write_json(out / "sim2real.json", doc)
    write_atomic(out / "sim2real.csv", csv_text(rows, names))
    write_atomic(out / "sim2real.md", report(doc))
    return doc


def csv_text(rows: Sequence[dict], classes: Sequence[str]) -> str:
    """One line per method and direction; per-class recall in ``recall_<CLASS>`` columns."""
    fields = ["method", "direction", "train", "test", "accuracy", "balanced_accuracy",
              "macro_f1", *(f"recall_{c}" for c in classes), "n_train", "n_test", "fit_s"]
    buf = _io.StringIO()
    w = csv.DictWriter(buf, fields, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({**{k: r[k] for k in fields if k in r},
                    **{f"recall_{c}": r["recall"].get(c) for c in classes}})
    return buf.getvalue()


def _pct(x: float | None) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) \
        else f"{100 * x:.1f}"


def _drives_text(s: Mapping[str, Any]) -> str:
    if s.get("drives", "lane") == "replay":
        return (f"the motion of every real run (mean wheel speed, yaw rate of the gyro after a "
                f"{MOTION_SMOOTH_S:g} s moving average) replayed in pieces of up to "
                f"{s['seconds']:g} s, {s['runs_per_speed']} drive(s) a piece: training drives "
                f"the calibration half's, test drives the evaluation half's")
    return (f"{s['seconds']:g} s each along the lane, {s['runs_per_speed']} per speed, at up "
            f"to {s['speeds']} quantiles of the calibration half's wheel speeds")


def _moving_text(doc: Mapping[str, Any]) -> str:
    v = doc["settings"].get("min_speed", 0.0)
    if not v:
        return "Every window, the robot moving or not. "
    left = doc.get("real_windows_left_out", {})
    shares = ", ".join(f"{c} {100 * left['calibration'][c]:.0f} / "
                       f"{100 * left['evaluation'][c]:.0f} %" for c in doc["classes"]
                       if c in left.get("calibration", {}) and c in left.get("evaluation", {}))
    return (f"Only windows of a moving robot (mean wheel speed >= {v:g} m/s), real and "
            f"simulated" + (f"; real windows left out as standing, calibration / evaluation "
                            f"half: {shares}" if shares else "") + ". ")


def report(doc: Mapping[str, Any]) -> str:
    """``sim2real.md``: both transfers per method beside their references, then per class."""
    s = doc["settings"]
    k = len(doc["classes"])
    mats = ", ".join(f"{c} -> {m}{' (fitted)' if m in doc['fitted_materials'] else ''}"
                     for c, m in doc["mapping"].items())
    lines = [f"# Sim to real and back: {doc['robot']} on {doc['dataset']}", "",
             f"Classes and materials: {mats}. Channels: {', '.join(doc['channels'])} at "
             f"{doc['rate_hz']:g} Hz; windows of {doc['window_s']:g} s every "
             f"{doc['hop_s']:g} s. Simulated drives: {_drives_text(s)}, "
             f"material_variation {s.get('material_variation', 0.0):g}; training seeds "
             f"{s['train_seeds'][0]}-"
             f"{s['train_seeds'][1]}, test seeds {s['test_seeds'][0]}-{s['test_seeds'][1]}. "
             f"Real windows: {doc['real_windows']['calibration']} of the calibration half "
             f"(training), {doc['real_windows']['evaluation']} of the evaluation half (the only "
             f"real test). {_moving_text(doc)}Chance: {100 / k:.1f} % balanced.", "",
             "Balanced accuracy % (accuracy %):", "",
             "| method | sim -> real | real -> sim | real -> real | sim -> sim | "
             "sim -> real calibration half |",
             "| --- | --- | --- | --- | --- | --- |"]
    by = {(r["method"], r["direction"]): r for r in doc["rows"]}
    for m in doc["methods"]:
        cells = [f"{_pct(by[m, d]['balanced_accuracy'])} ({_pct(by[m, d]['accuracy'])})"
                 if (m, d) in by else "—" for d in DIRECTIONS]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines += ["", "sim -> real: trained on simulated drives only, tested on the real "
              "evaluation half. real -> sim: trained on the real calibration half, tested on "
              "simulated test drives. real -> real and sim -> sim are the references: each "
              "training set tested on held-out data of its own kind. The last column scores "
              "the sim-trained model on the real calibration half, to choose simulation "
              "settings by without looking at the evaluation half.", ""]
    for d in PLOTTED:
        lines += [f"## Recall per class, {d.replace('2', ' -> ')}", "",
                  "| method | " + " | ".join(doc["classes"]) + " |",
                  "| --- |" + " --- |" * k]
        for m in doc["methods"]:
            rec = by[m, d]["recall"]
            lines.append(f"| {m} | " + " | ".join(_pct(rec.get(c)) for c in doc["classes"])
                         + " |")
        lines += ["", *(f"![{m} {d}](confusion_{m}_{d}.png)" for m in doc["methods"]), ""]
    if s.get("drives", "lane") == "lane":
        lines += ["## Drive speeds (m/s)", "", "| class | material | speeds |",
                  "| --- | --- | --- |"]
        for c, v in doc["drive_speeds"].items():
            lines.append(f"| {c} | {doc['mapping'][c]} | {', '.join(f'{x:.2f}' for x in v)} |")
    ended = [d for side in ("train", "test") for d in doc["drives"][side] if d["termination"]]
    lines += ["", f"{len(ended)} drive(s) ended before their time"
              + (": " + "; ".join(f"{d['class']} seed {d['seed']} {d['termination']}"
                                  for d in ended[:10]) if ended else "") + ".",
              "", "The real-trained models are saved as `real_<method>.safetensors` with "
              "their class map: `TerrainBelief` (or compare's `classifier:NAME=PATH`) runs "
              "them over the materials.", ""]
    return "\n".join(lines)


__all__ = ["CHANNEL_SETS", "DEFAULT_METHODS", "DIRECTIONS", "DRIVES", "FORMAT", "ROBOTS",
           "check_sim2real", "csv_text", "parse_methods", "plot_confusion", "report", "score",
           "sim2real", "sim2real_paths"]
