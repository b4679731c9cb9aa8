"""``terrain-env calibrate-sim``: fit the data-set materials to real recordings' statistics.

For each real class (BorealTC: ASPHALT, FLOORING, ICE, SANDY_LOAM, SNOW) the mapped material's
texture, softness, friction and rolling resistance are searched by Optuna so that the simulated
robot, driving one material at the real runs' speeds, shows the real runs' statistics.

* **Statistics** (:func:`statistics`, one function for real and simulated streams): the stream
  is resampled to the real IMU rate (100 Hz) with the causal anti-aliasing resampler of the
  online classifier; then per IMU axis the variance after a 1 s moving average is removed and
  the axis's Welch PSD band powers in :data:`BANDS_HZ` (eight bands a few Hz wide: the shape
  of each axis's spectrum, which is what spectral classifiers read; bands summed over axes
  would let a resonance on one axis stand in for broadband shaking on another), and with motor
  channels the mean wheel speed ``|velL + velR| / 2`` and the mean motor current
  ``(curL + curR) / 2``.
* **Distance** (:func:`distance`): the mean over statistics of ``ln(sim / real)^2``. It is
  scale-free, so a gyro variance of 1e-4 counts as much as an acc variance of 1; 0 for equal
  vectors, 0.48 when every statistic is off by a factor 2 (``ln 2 ^ 2``).
* **Split** (:func:`calibration_split`): per class, the sorted run ids are permuted by a
  generator seeded with :data:`SPLIT_SEED` and the class name; the first ``n // 2`` form the
  calibration half, the rest are kept out for evaluation. It depends only on the run ids.
* **Target**: the median of each statistic over the calibration runs that move (mean wheel
  speed at least :data:`MIN_SPEED`); the sim drives at ``drives`` quantiles of those runs'
  wheel speeds, seeds 0.. of the train block, one drive per speed, and its statistic is the
  median over the drives.
* **Search**: :func:`parameter_space` declares each parameter's bounds around the catalogue
  value. The first trial is the catalogue material (a smooth box material starts from a faint
  texture, :data:`BOX_PRIOR`); CMA-ES (or TPE, random) is seeded per trial by ``(seed,
  trial)`` and reads the history from ``DIR/study-<CLASS>.db``, so an interrupted study resumes
  and draws what a straight run would. The fitted material is the best trial, or the catalogue
  one when no trial beats it. Both are scored again on other train-block seeds
  (:data:`CHECK_SEED0`), which the search never saw.

Use the fitted materials with :func:`calibrated`: inside the ``with`` block the catalogue names
resolve to the fitted records, in every layout; outside it nothing changes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import time
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from terrain_env.terrain import materials as _materials
from terrain_env.terrain.materials import TerrainMaterial, get_material
from terrain_env.utils.files import write_atomic, write_json
from terrain_env.utils.outputs import Output, check_outputs

FORMAT = "terrain-env calibrate-sim"
ROBOTS = ("husky", "jackal")
DATASETS = ("borealtc",)
SAMPLERS = ("cmaes", "tpe", "random")
#: real class -> catalogue material
DEFAULT_MAPPING: dict[str, str] = {"ASPHALT": "asphalt", "FLOORING": "flooring", "ICE": "ice",
                                   "SANDY_LOAM": "sandy_loam", "SNOW": "deep_snow"}
IMU_AXES = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")
MOTOR = ("curL", "curR", "velL", "velR")
BANDS_HZ: tuple[tuple[float, float], ...] = ((0.0, 3.0), (3.0, 6.0), (6.0, 10.0), (10.0, 15.0),
                                             (15.0, 20.0), (20.0, 30.0), (30.0, 40.0),
                                             (40.0, 50.0))
RATE_HZ = 100.0  # BorealTC's IMU rate: both streams are compared there
MOVING_AVERAGE_S = 1.0
WELCH_SEGMENT_S = 2.56
SPLIT_SEED = 13
MIN_SPEED = 0.05  # m/s: a slower run says little about a rolling wheel; the slowest sim drive
DRIVE_SEED0 = 0  # train block: the search's drives
CHECK_SEED0 = 5000  # train block too, never used by the search
FLOOR = 1e-12  # statistics below it count as it in the log-ratio
PENALTY = 25.0  # the distance of a trial whose drive failed (5 e-folds on every statistic)
MAX_TRIALS = 10_000
MAX_DRIVES = 64
#: texture a smooth box material starts from when fitted (it becomes a noise heightfield)
BOX_PRIOR = {"roughness_rms_m": 0.0003, "roughness_wavelength_m": 0.2, "hfield_cell_m": 0.05}


# -- statistics ---------------------------------------------------------------------------------
def statistic_names(with_motor: bool = True) -> tuple[str, ...]:
    """The statistics' names, in the order :func:`statistics` returns them."""
    bands = [f"band_{a}_{lo:g}_{hi:g}" for a in IMU_AXES for lo, hi in BANDS_HZ]
    return (*(f"var_{a}" for a in IMU_AXES), *bands,
            *(("wheel_speed", "motor_current") if with_motor else ()))


def resample(x: np.ndarray, rate_hz: float, target_hz: float = RATE_HZ) -> np.ndarray:
    """``x [n, C]`` at ``target_hz`` (the online classifier's causal resampler; as is if equal)."""
    x = np.asarray(x, np.float64)
    if abs(rate_hz - target_hz) <= 1e-9 * target_hz:
        return x
    from classifiers.online import StreamResampler

    return StreamResampler(rate_hz, target_hz, x.shape[1]).update(x)


def statistics(x: np.ndarray, channels: Sequence[str], rate_hz: float,
               target_hz: float = RATE_HZ) -> dict[str, float]:
    """The statistic vector of one stream ``x [n, channels]`` sampled at ``rate_hz``.

    Needs the six IMU channels; the motor statistics come when all of :data:`MOTOR` are there.
    At least 2 s at ``target_hz`` are needed (a moving average of 1 s and a PSD)."""
    from scipy.ndimage import uniform_filter1d

    channels = list(channels)
    missing = [c for c in IMU_AXES if c not in channels]
    if missing:
        raise ValueError(f"statistics need the channels {list(IMU_AXES)}; missing {missing}")
    motor = all(c in channels for c in MOTOR)
    cols = [channels.index(c) for c in IMU_AXES + (MOTOR if motor else ())]
    y = resample(np.asarray(x, np.float64)[:, cols], rate_hz, target_hz)
    if len(y) < 2 * target_hz:
        raise ValueError(f"statistics need at least 2 s of data, got {len(y) / target_hz:.2f} s")
    imu = y[:, :6]
    w = max(1, int(round(MOVING_AVERAGE_S * target_hz)))
    hp = imu - uniform_filter1d(imu, size=w, axis=0, mode="nearest")
    out = {f"var_{a}": float(v) for a, v in zip(IMU_AXES, hp.var(axis=0), strict=True)}
    bands = band_powers(imu, target_hz)
    for j, a in enumerate(IMU_AXES):
        for k, (lo, hi) in enumerate(BANDS_HZ):
            out[f"band_{a}_{lo:g}_{hi:g}"] = float(bands[k, j])
    if motor:
        cur, vel = y[:, 6:8], y[:, 8:10]
        out["wheel_speed"] = float(np.abs(vel.mean(axis=1)).mean())
        out["motor_current"] = float(np.abs(cur).mean())
    return out


def band_powers(x: np.ndarray, rate_hz: float) -> np.ndarray:
    """Welch PSD power of each column of ``x [n, C]`` in each band of :data:`BANDS_HZ`:
    ``[bands, C]`` (no DC: gravity and the mean tilt; the last band ends at Nyquist)."""
    from scipy.signal import welch

    f, psd = welch(x, fs=rate_hz, nperseg=min(len(x), int(WELCH_SEGMENT_S * rate_hz)),
                   detrend="constant", axis=0)
    df = float(f[1] - f[0])
    rows = []
    for k, (lo, hi) in enumerate(BANDS_HZ):
        above = f > lo if lo == 0 else f >= lo
        below = f <= hi if k == len(BANDS_HZ) - 1 else f < hi
        rows.append(psd[above & below].sum(axis=0) * df)
    return np.array(rows)


def distance(sim: Mapping[str, float], real: Mapping[str, float],
             names: Sequence[str] | None = None) -> float:
    """Mean over ``names`` (default: the statistics both have) of ``ln(sim / real)^2``, each
    side floored at :data:`FLOOR`."""
    keys = [k for k in real if k in sim] if names is None else list(names)
    if not keys:
        raise ValueError("no statistic in common to compare")
    logs = [math.log(max(float(sim[k]), FLOOR) / max(float(real[k]), FLOOR)) for k in keys]
    return float(np.mean(np.square(logs)))


# -- the split ----------------------------------------------------------------------------------
def load_split(root: str | os.PathLike, classes: Sequence[str]):
    """BorealTC's runs of ``classes`` with their motor streams (runs without one are skipped;
    ``data.meta["skipped"]`` lists them) and :func:`calibration_split` of their run ids:
    ``(data, split)``."""
    import warnings

    from classifiers.borealtc import load_borealtc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # runs without a motor file: listed
        data = load_borealtc(root, list(classes), with_motor=True, missing="skip")
    ids: dict[str, list[str]] = {c: [] for c in data.classes}
    for r in data.runs:
        ids[data.classes[int(r["terrain"][0])]].append(r["attrs"]["run_id"])
    return data, calibration_split(ids)


def calibration_split(runs_by_class: Mapping[str, Sequence[str]]) -> dict[str, dict[str, list]]:
    """``{class: {"calibration": [...], "evaluation": [...]}}``: per class, the sorted run ids
    permuted by a generator seeded by ``SPLIT_SEED`` and the class name; the first ``n // 2``
    calibrate, the rest evaluate (each list sorted). A class needs 2 runs."""
    out = {}
    for cls, ids in runs_by_class.items():
        ids = sorted(set(ids))
        if len(ids) < 2:
            raise ValueError(f"class {cls!r} has {len(ids)} run(s); a split needs at least 2")
        rng = np.random.default_rng([SPLIT_SEED, zlib.crc32(cls.encode())])
        perm = [ids[i] for i in rng.permutation(len(ids))]
        half = len(ids) // 2
        out[cls] = {"calibration": sorted(perm[:half]), "evaluation": sorted(perm[half:])}
    return out


# -- parameters ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Param:
    """One fitted parameter: its bounds, whether it is searched in log scale, its start."""

    name: str
    low: float
    high: float
    log: bool
    start: float


def parameter_space(material: TerrainMaterial, impact: bool = False) -> tuple[Param, ...]:
    """The fitted parameters of ``material``, bounds around its catalogue values: texture rms
    /4..x4 and wavelength /2.5..x2.5 (at least two cells), slide friction /2..x2 (0.02-1.5),
    rolling lever /4..x4, ``solref`` time constant /2..x3 (not below 0.0125 s, five physics
    steps, unless the catalogue is) and damping ratio /2..x2, ``solimp`` dmin +-0.3 (below
    dmax) and width /3..x3. A smooth box starts from :data:`BOX_PRIOR`'s texture. With
    ``impact`` (a robot with a chassis vibration model) also ``impact_excitation`` /3..x3
    (0.01-100)."""
    m = material
    box = m.surface == "box"
    rms = BOX_PRIOR["roughness_rms_m"] if box else m.roughness_rms_m
    lam = BOX_PRIOR["roughness_wavelength_m"] if box else m.roughness_wavelength_m
    cell = BOX_PRIOR["hfield_cell_m"] if box else m.hfield_cell_m
    rms = max(rms, 1e-5)
    slide, _, roll = m.friction
    roll = max(roll, 1e-4)
    tc, damp = m.solref
    dmin, dmax, width = m.solimp
    return (
        _param("roughness_rms_m", rms, rms / 4, rms * 4, True),
        _param("roughness_wavelength_m", lam, max(lam / 2.5, 2 * cell), lam * 2.5, True),
        _param("slide_friction", slide, max(0.02, slide / 2), min(1.5, slide * 2), True),
        _param("rolling_m", roll, roll / 4, roll * 4, True),
        _param("solref_timeconst_s", tc, max(0.0125, tc / 2), tc * 3, True),
        _param("solref_damping", damp, max(0.3, damp / 2), min(3.0, damp * 2), False),
        _param("solimp_dmin", dmin, max(0.01, dmin - 0.3), min(dmax - 0.01, dmin + 0.3), False),
        _param("solimp_width_m", width, width / 3, width * 3, True),
        *((_param("impact_excitation", max(m.impact_excitation, 0.01),
                  max(0.01, max(m.impact_excitation, 0.01) / 3),
                  min(100.0, max(m.impact_excitation, 0.01) * 3), True),) if impact else ()),
    )


def _param(name: str, start: float, low: float, high: float, log: bool) -> Param:
    """Bounds widened to hold ``start``: a catalogue value outside the rule stays reachable."""
    return Param(name, float(min(low, start)), float(max(high, start)), log, float(start))


def apply_params(material: TerrainMaterial, values: Mapping[str, float]) -> TerrainMaterial:
    """``material`` with fitted ``values`` (names of :func:`parameter_space`); a box material
    becomes a noise heightfield of :data:`BOX_PRIOR`'s cell size."""
    m, v = material, dict(values)
    unknown = sorted(set(v) - {p.name for p in parameter_space(m, impact=True)})
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for material {m.name!r}")
    changes: dict[str, Any] = {}
    if m.surface == "box" and ("roughness_rms_m" in v or "roughness_wavelength_m" in v):
        changes = {"surface": "hfield", "pattern": "noise", **BOX_PRIOR}
    changes.update({k: float(v[k]) for k in ("roughness_rms_m", "roughness_wavelength_m")
                    if k in v})
    slide, spin, roll = m.friction
    tc, damp = m.solref
    dmin, dmax, width = m.solimp
    if "impact_excitation" in v:
        changes["impact_excitation"] = float(v["impact_excitation"])
    return dataclasses.replace(
        m, **changes,
        friction=(float(v.get("slide_friction", slide)), spin, float(v.get("rolling_m", roll))),
        solref=(float(v.get("solref_timeconst_s", tc)), float(v.get("solref_damping", damp))),
        solimp=(float(v.get("solimp_dmin", dmin)), dmax, float(v.get("solimp_width_m", width))),
        description=m.description if m.description.endswith(_MARK) else
        (m.description + _MARK).strip())


_MARK = " (calibrated)"


def catalog_params(material: TerrainMaterial, impact: bool = False) -> dict[str, float]:
    """The start of each parameter (the catalogue value, or the box prior)."""
    return {p.name: p.start for p in parameter_space(material, impact)}


# -- using fitted materials ---------------------------------------------------------------------
def material_to_json(m: TerrainMaterial) -> dict:
    """Every field but ``extra``; masked (NaN) labels as null, so the file is strict JSON."""
    d = {f.name: getattr(m, f.name) for f in dataclasses.fields(m) if f.name != "extra"}
    d["labels"] = [None if isinstance(x, float) and math.isnan(x) else x for x in m.labels]
    return d


def material_from_json(d: Mapping[str, Any]) -> TerrainMaterial:
    """The inverse of :func:`material_to_json` (validated by ``TerrainMaterial``)."""
    d = dict(d)
    for k in ("friction", "solref", "solimp", "rgba"):
        d[k] = tuple(float(x) for x in d[k])
    d["labels"] = tuple(float("nan") if x is None else float(x) for x in d["labels"])
    return TerrainMaterial(**d)


def load_calibrated(path: str | os.PathLike) -> dict[str, TerrainMaterial]:
    """The fitted materials of a ``materials.json`` written by :func:`calibrate`, by name."""
    path = Path(path)
    doc = json.loads(path.read_text())
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or "materials" not in doc:
        raise ValueError(f"{path} is not a materials.json of {FORMAT!r}")
    try:
        return {name: material_from_json(d) for name, d in doc["materials"].items()}
    except (TypeError, KeyError, ValueError) as e:
        raise ValueError(f"{path}: a material does not load ({e})") from e


@contextlib.contextmanager
def calibrated(materials: Mapping[str, TerrainMaterial] | str | os.PathLike
               ) -> Iterator[dict[str, TerrainMaterial]]:
    """Inside the block, catalogue names resolve to the given materials (a dict or a
    ``materials.json``) in this process: layouts name materials, and the envs built and reset
    there read them by name. The catalogue is restored on leaving. Worker processes (vector
    envs, executors) need the block in each worker."""
    mats = dict(load_calibrated(materials) if isinstance(materials, str | os.PathLike)
                else materials)
    for name, m in mats.items():
        if name not in _materials.MATERIALS:
            raise ValueError(f"calibrated material {name!r} is not in the catalogue; fitted "
                             f"materials replace catalogue ones by name")
        if m.name != name:
            raise ValueError(f"material under {name!r} is named {m.name!r}")
    saved = {name: _materials.MATERIALS[name] for name in mats}
    _materials.MATERIALS.update(mats)
    try:
        yield mats
    finally:
        _materials.MATERIALS.update(saved)


# -- real data ----------------------------------------------------------------------------------
def parse_mapping(text: str | Mapping[str, str] | None) -> dict[str, str]:
    """``"CLASS=material,..."`` (or a dict) over :data:`DEFAULT_MAPPING`; unknown materials are
    a ValueError naming them."""
    out = dict(DEFAULT_MAPPING)
    if text is None or text == "":
        pairs: dict[str, str] = {}
    elif isinstance(text, Mapping):
        pairs = dict(text)
    else:
        pairs = {}
        for item in str(text).split(","):
            if item.count("=") != 1 or not all(s.strip() for s in item.split("=")):
                raise ValueError(f"mapping item {item!r} is not CLASS=material")
            k, v = (s.strip() for s in item.split("="))
            pairs[k] = v
    for cls, name in pairs.items():
        get_material(name)  # raises with the allowed names
        out[cls] = name
    return out


def wheel_speed(x: np.ndarray, channels: Sequence[str]) -> np.ndarray:
    """Per sample, ``|velL + velR| / 2`` of a stream ``x [n, channels]`` (m/s): the forward
    speed its wheels drive at."""
    ch = list(channels)
    x = np.asarray(x, np.float64)
    return np.abs(x[:, ch.index("velL")] + x[:, ch.index("velR")]) / 2


def moving_stretches(x: np.ndarray, channels: Sequence[str], rate_hz: float,
                     min_speed: float = MIN_SPEED, min_s: float = 2.0) -> list[slice]:
    """The stretches of a run ``x [n, channels]`` of at least ``min_s`` seconds where its
    wheel speed ``|velL + velR| / 2``, averaged over :data:`MOVING_AVERAGE_S`, reaches
    ``min_speed``: where the robot drives. A standing robot feels no ground, and BorealTC's
    runs stand for a fifth to a half of their time."""
    from scipy.ndimage import uniform_filter1d

    v = uniform_filter1d(wheel_speed(x, channels), max(1, int(round(MOVING_AVERAGE_S * rate_hz))),
                         mode="nearest")
    edges = np.flatnonzero(np.diff(np.r_[0, (v >= min_speed).astype(np.int8), 0]))
    n = int(round(min_s * rate_hz))
    return [slice(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)
            if b - a >= n]


def moving_statistics(x: np.ndarray, channels: Sequence[str], rate_hz: float,
                      min_speed: float = MIN_SPEED) -> dict[str, float] | None:
    """:func:`statistics` over a run's :func:`moving_stretches`, each weighted by its length
    (powers, speeds and currents average so); None when the run never drives 2 s."""
    parts = [(p.stop - p.start, statistics(np.asarray(x)[p], channels, rate_hz))
             for p in moving_stretches(x, channels, rate_hz, min_speed)]
    if not parts:
        return None
    total = sum(n for n, _ in parts)
    return {k: float(sum(n * s[k] for n, s in parts) / total) for k in parts[0][1]}


def real_targets(dataset, split: Mapping[str, Mapping[str, list]]) -> dict[str, dict]:
    """Per class: each calibration run's statistics (None: under 2 s; with wheel speeds, over
    its :func:`moving_stretches` only, None when it never drives 2 s), the ids of those that
    move, and the median of each statistic over them."""
    by_id = {r["attrs"]["run_id"]: r for r in dataset.runs}
    with_speed = {"velL", "velR"} <= set(dataset.channels)
    out = {}
    for cls, halves in split.items():
        runs: dict[str, dict | None] = {}
        for rid in halves["calibration"]:
            x = by_id[rid]["sensors"]
            try:
                runs[rid] = moving_statistics(x, dataset.channels, dataset.sample_rate_hz) \
                    if with_speed else statistics(x, dataset.channels, dataset.sample_rate_hz)
            except ValueError:  # shorter than the statistics need: not used
                runs[rid] = None
        moving = [rid for rid, s in runs.items()
                  if s is not None and s.get("wheel_speed", MIN_SPEED) >= MIN_SPEED]
        if not moving:
            raise ValueError(f"class {cls!r}: no calibration run of 2 s or more moves (mean "
                             f"wheel speed >= {MIN_SPEED} m/s)")
        names = list(runs[moving[0]])
        median = {k: float(np.median([runs[r][k] for r in moving])) for k in names}
        out[cls] = {"runs": runs, "moving": moving, "median": median,
                    "speeds": [runs[r].get("wheel_speed", math.nan) for r in moving]}
    return out


def drive_speeds(speeds: Sequence[float], drives: int, top: float) -> list[float]:
    """``drives`` quantiles (mid-points) of the real speeds, within ``[MIN_SPEED, top]``; the
    real speeds themselves when there are fewer."""
    s = np.sort(np.asarray(speeds, float))
    if not np.all(np.isfinite(s)):
        s = np.full(max(1, len(s)), 0.2)  # no motor data: BorealTC's typical speed
    q = s if len(s) <= drives else np.quantile(s, (np.arange(drives) + 0.5) / drives)
    return [round(float(np.clip(v, MIN_SPEED, top)), 4) for v in q]


# -- simulated drives ---------------------------------------------------------------------------
def _drive(job: tuple) -> dict[str, float] | None:
    """One simulated drive's statistics (None when the drive failed): a module-level job for
    the executors; the material travels with the job and is put in place here."""
    robot, material, speed, seconds, seed = job
    from terrain_env.experiments.reproduce.common import record_session

    with calibrated({material.name: material}):
        try:
            rec = record_session("rover", material.name, speed, seconds, seed, variant=robot,
                                 material_variation=0.0)
            return statistics(rec["sensors"], rec["_channels"], rec["_rate"])
        except ValueError:
            return None


def simulate(executor, robot: str, material: TerrainMaterial, speeds: Sequence[float],
             seconds: float, seed0: int) -> dict[str, float] | None:
    """Median statistics over one drive per speed (seeds ``seed0 + k``); None if one failed."""
    jobs = [(robot, material, float(v), float(seconds), seed0 + k) for k, v in enumerate(speeds)]
    rows = executor.map(_drive, jobs)
    if any(r is None for r in rows):
        return None
    return {k: float(np.median([r[k] for r in rows])) for k in rows[0]}


def _score(sim: Mapping[str, float] | None, real: Mapping[str, float]) -> float:
    return PENALTY if sim is None else distance(sim, real)


# -- the command --------------------------------------------------------------------------------
def calibrate_paths(out: str | os.PathLike, report: str = "calibration.md") -> list[Output]:
    """What ``calibrate-sim`` writes: the folder, ``materials.json`` and the ``report``."""
    out = Path(out)
    return [Output(out, "folder", "--out"),
            Output(out / "materials.json", "json", "written by calibrate-sim in --out",
                   named=False, keys=("format", "materials")),
            Output(out / report, "text", "written by calibrate-sim in --out", named=False)]


@dataclasses.dataclass
class Plan:
    """Checked inputs: what :func:`calibrate` will fit, known before any simulation."""

    robot: str
    root: Path
    classes: list[str]
    mapping: dict[str, str]


def check_calibration(robot: str, dataset: str, root: str | os.PathLike,
                      classes: Sequence[str] | None, mapping, trials: int, seconds: float,
                      drives: int, workers: int, seed: int, sampler: str) -> Plan:
    """Every input checked, each bad one a ValueError naming it (no data read yet)."""
    from terrain_env.experiments.collect import SETTLE_S
    from terrain_env.utils.limits import MAX_PARALLEL, MAX_RUN_S, MAX_SEED

    root, table = check_real_classes(robot, dataset, root, classes, mapping, "calibrate-sim",
                                     "calibrate")
    for k, v, lo, hi in (("trials", trials, 1, MAX_TRIALS), ("drives", drives, 1, MAX_DRIVES),
                         ("workers", workers, 1, MAX_PARALLEL), ("seed", seed, 0, MAX_SEED)):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ValueError(f"{k} must be a whole number in [{lo}, {hi}], got {v!r}")
    if not (isinstance(seconds, int | float) and 2.0 <= seconds <= MAX_RUN_S):
        raise ValueError(f"seconds must be in [2, {MAX_RUN_S:g}] (the statistics need 2 s after "
                         f"the {SETTLE_S:g} s settle), got {seconds!r}")
    if sampler not in SAMPLERS:
        raise ValueError(f"unknown sampler {sampler!r}; allowed: {list(SAMPLERS)}")
    return Plan(robot, root, list(table), table)


def check_real_classes(robot: str, dataset: str, root: str | os.PathLike,
                       classes: Sequence[str] | None, mapping, command: str, verb: str,
                       min_classes: int = 1, need_files: bool = False
                       ) -> tuple[Path, dict[str, str]]:
    """The checks ``calibrate-sim`` and ``sim2real`` share, before any data is read: the robot,
    the data set, the root and its class folders, and the class -> material map (each
    material from one class). Returns the root and ``{class: material}`` in class order."""
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r} for {command}; allowed: {list(ROBOTS)} "
                         f"(rover variants)")
    if dataset not in DATASETS:
        raise ValueError(f"unknown dataset {dataset!r}; allowed: {list(DATASETS)}")
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"dataset root {str(root)!r} is not a directory (expected "
                         f"<root>/<CLASS>/imu_N.csv[.gz] with pro_N.csv[.gz] beside it)")
    table = parse_mapping(mapping)  # unknown materials: an error naming the allowed ones
    folders = sorted(p.name for p in root.iterdir() if p.is_dir() and p.name[0] not in "._")
    names = [c for c in DEFAULT_MAPPING if c in folders] if classes is None else list(classes)
    if not names:
        raise ValueError(f"no class to {verb}: {root} has none of {list(DEFAULT_MAPPING)} "
                         f"(expected <root>/<CLASS>/imu_N.csv[.gz])")
    if len(set(names)) != len(names):
        raise ValueError(f"classes repeat: {names}")
    if len(names) < min_classes:
        raise ValueError(f"a classifier needs at least {min_classes} classes, got {names}")
    for c in names:
        if c not in table:
            raise ValueError(f"unknown class {c!r}: no material for it; give --mapping "
                             f"{c}=material (known: {sorted(table)})")
        if c not in folders:
            raise ValueError(f"class {c!r} has no folder under {root}; folders: {folders}")
        files = [p.name for p in (root / c).iterdir()] if need_files else []
        for kind in ("imu", "pro") if need_files else ():
            if not any(n.startswith(kind + "_") and n.endswith((".csv", ".csv.gz"))
                       for n in files):
                raise ValueError(f"class folder {root / c} has no {kind}_N.csv[.gz] files "
                                 f"(a run needs imu_N and pro_N side by side)")
    used = [table[c] for c in names]
    twice = sorted({m for m in used if used.count(m) > 1})
    if twice:
        raise ValueError(f"materials {twice} are mapped from several classes; a class needs "
                         f"a material of its own")
    return root, {c: table[c] for c in names}


def calibrate(robot: str, root: str | os.PathLike, out: str | os.PathLike, *,
              dataset: str = "borealtc", classes: Sequence[str] | None = None,
              mapping: str | Mapping[str, str] | None = None, trials: int = 30,
              seconds: float = 4.0, drives: int = 4, workers: int = 1, seed: int = 0,
              sampler: str = "cmaes", force: bool = False, progress: bool = True,
              log: Callable[[str], None] = print) -> dict:
    """Fit each class's material; write ``out/materials.json`` and ``out/calibration.md``.

    A study already in ``out`` is resumed (its settings must match); ``trials`` is the total.
    Returns the ``materials.json`` document."""
    import optuna
    from optuna.trial import TrialState

    from terrain_env.experiments.executor import make_executor
    from terrain_env.experiments.tune import _versions, make_sampler
    from terrain_env.robots.rover.model import get_rover

    plan = check_calibration(robot, dataset, root, classes, mapping, trials, seconds, drives,
                             workers, seed, sampler)
    check_outputs(calibrate_paths(out), {"--root": plan.root}, force, "force=True")
    began = time.perf_counter()
    data, split = load_split(plan.root, plan.classes)  # runs without a motor file: listed below
    targets = real_targets(data, split)
    top = float(get_rover(robot).max_speed)
    impact = get_rover(robot).vibration is not None  # the ground's share of its vibration
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    results: dict[str, dict] = {}
    fitted: dict[str, TerrainMaterial] = {}
    with make_executor("local", workers) as ex:
        for cls in plan.classes:
            t0 = time.perf_counter()
            base = get_material(plan.mapping[cls])
            space = parameter_space(base, impact)
            real = targets[cls]["median"]
            speeds = drive_speeds(targets[cls]["speeds"], drives, top)
            settings = {"robot": robot, "dataset": dataset, "class": cls,
                        "material": base.name, "seconds": float(seconds), "speeds": speeds,
                        "seeds": [DRIVE_SEED0, DRIVE_SEED0 + len(speeds) - 1], "seed": seed,
                        "sampler": sampler, "calibration": split[cls]["calibration"],
                        "space": [dataclasses.astuple(p) for p in space]}
            settings = json.loads(json.dumps(settings))  # as the study stores it
            study = optuna.create_study(
                study_name=cls, direction="minimize", load_if_exists=True,
                storage=f"sqlite:///{(out / f'study-{cls}.db').resolve()}")
            known = study.user_attrs.get("settings")
            if known is None:
                study.set_user_attr("settings", settings)
                study.enqueue_trial(catalog_params(base, impact))
            elif known != settings:
                diff = sorted(k for k in settings if known.get(k) != settings[k])
                raise ValueError(f"{str(out / f'study-{cls}.db')!r} holds a study with other "
                                 f"settings ({diff}); calibrate into another --out or remove it")
            for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
                study.tell(t.number, state=TrialState.FAIL)  # interrupted: drawn again
            done = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
            x0 = catalog_params(base, impact)
            n_startup = max(1, min(10, trials // 3))
            while done < trials:
                study.sampler = make_sampler(sampler, (seed * 1_000_003 + done) % 2**32,
                                             n_startup, x0)
                trial = study.ask()
                values = {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log)
                          for p in space}
                sim = simulate(ex, robot, apply_params(base, values), speeds, seconds,
                               DRIVE_SEED0)
                trial.set_user_attr("sim", sim)
                study.tell(trial, _score(sim, real))
                done += 1
                if progress:
                    log(f"  {cls} trial {done}/{trials}: distance {_score(sim, real):.3f}")
            complete = sorted(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)),
                              key=lambda t: t.number)[:trials]
            best = min(complete, key=lambda t: (t.value, t.number))
            before_sim = simulate(ex, robot, base, speeds, seconds, DRIVE_SEED0)
            before = _score(before_sim, real)
            improved = best.value < before
            mat = apply_params(base, best.params) if improved else base
            after_sim = best.user_attrs["sim"] if improved else before_sim
            after = best.value if improved else before
            check_before = _score(simulate(ex, robot, base, speeds, seconds, CHECK_SEED0), real)
            check_after = _score(simulate(ex, robot, mat, speeds, seconds, CHECK_SEED0), real) \
                if improved else check_before
            fitted[base.name] = mat
            results[cls] = {
                "material": base.name, "split": split[cls],
                "calibration_runs_used": targets[cls]["moving"], "speeds": speeds,
                "real": real, "real_runs": targets[cls]["runs"],
                "sim_before": before_sim, "sim_after": after_sim,
                "distance_before": before, "distance_after": after,
                "check_before": check_before, "check_after": check_after,
                "improved": bool(improved), "best_trial": best.number if improved else None,
                "trials": len(complete),
                "params": {p.name: float(best.params[p.name]) if improved else p.start
                           for p in space},
                "catalog_params": catalog_params(base, impact),
                "bounds": {p.name: {"low": p.low, "high": p.high, "log": p.log}
                           for p in space},
                "seconds_taken": round(time.perf_counter() - t0, 1)}
            log(f"{cls} -> {base.name}: distance {before:.3f} -> {after:.3f} (check seeds "
                f"{check_before:.3f} -> {check_after:.3f}), {len(complete)} trials, "
                f"{time.perf_counter() - t0:.0f} s")
    doc = {"format": FORMAT, "robot": robot, "dataset": dataset, "root": str(plan.root),
           "mapping": plan.mapping,
           "settings": {"trials": trials, "seconds": float(seconds), "drives": drives,
                        "seed": seed, "sampler": sampler, "drive_seeds": DRIVE_SEED0,
                        "check_seeds": CHECK_SEED0, "rate_hz": RATE_HZ,
                        "min_speed": MIN_SPEED},
           "split": {"rule": "per class: sorted run ids permuted by default_rng([SPLIT_SEED, "
                             "crc32(class)]); the first n // 2 calibrate, the rest evaluate",
                     "seed": SPLIT_SEED,
                     "classes": {c: split[c] for c in plan.classes}},
           "statistics": list(statistic_names(True)),
           "distance": "mean over statistics of ln(sim / real)^2 (floored at 1e-12)",
           "skipped_runs": data.meta.get("skipped", []),
           "classes": results,
           "materials": {n: material_to_json(m) for n, m in fitted.items()},
           "seconds_taken": round(time.perf_counter() - began, 1),
           "versions": _versions()}
    write_json(out / "materials.json", doc)
    write_atomic(out / "calibration.md", report(doc))
    return doc


def _fmt(x: float | None) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.3g}"


def report(doc: Mapping[str, Any]) -> str:
    """``calibration.md``: the distance per class before and after, then per statistic."""
    s = doc["settings"]
    lines = [f"# Material calibration: {doc['robot']} on {doc['dataset']}", "",
             f"{s['trials']} trials per class ({s['sampler']}, seed {s['seed']}), drives of "
             f"{s['seconds']:g} s at up to {s['drives']} speeds (the calibration runs' wheel "
             f"speeds), seeds from {s['drive_seeds']}; check seeds from {s['check_seeds']} "
             f"(never searched). Distance: {doc['distance']}.", "",
             "| class | material | runs (calibration / evaluation) | speeds (m/s) | "
             "before | after | check before | check after |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for cls, r in doc["classes"].items():
        sp = ", ".join(f"{v:.2f}" for v in r["speeds"])
        lines.append(f"| {cls} | {r['material']} | {len(r['calibration_runs_used'])} of "
                     f"{len(r['split']['calibration'])} / {len(r['split']['evaluation'])} | "
                     f"{sp} | {r['distance_before']:.3f} | {r['distance_after']:.3f} | "
                     f"{r['check_before']:.3f} | {r['check_after']:.3f} |")
    lines += ["", "Calibration runs: those of the calibration half whose mean wheel speed is at "
              f"least {s['min_speed']} m/s.", ""]
    for cls, r in doc["classes"].items():
        lines += [f"## {cls} ({r['material']})", "",
                  "| statistic | real | sim before | sim after |", "| --- | --- | --- | --- |"]
        before, after = r["sim_before"] or {}, r["sim_after"] or {}
        for k, v in r["real"].items():
            lines.append(f"| {k} | {_fmt(v)} | {_fmt(before.get(k))} | {_fmt(after.get(k))} |")
        lines += ["", "| parameter | catalogue | fitted | bounds |", "| --- | --- | --- | --- |"]
        for k, v in r["params"].items():
            b = r["bounds"][k]
            lines.append(f"| {k} | {_fmt(r['catalog_params'][k])} | {_fmt(v)} | "
                         f"{_fmt(b['low'])}-{_fmt(b['high'])}{' (log)' if b['log'] else ''} |")
        lines.append("")
    return "\n".join(lines)


__all__ = ["BANDS_HZ", "DEFAULT_MAPPING", "FORMAT", "ROBOTS", "apply_params", "calibrate",
           "calibrate_paths", "calibrated", "calibration_split", "check_calibration", "distance",
           "load_calibrated", "parameter_space", "parse_mapping", "statistic_names",
           "statistics"]
