"""``terrain-env calibrate-sim --vibration``: fit a rover's chassis vibration model and each
class material's ``impact_excitation`` to real recordings' IMU statistics.

The model (:mod:`terrain_env.robots.rover.vibration`) only post-processes the IMU columns of
the stream from the wheels' angle, speed and torque, so the search drives are simulated once,
without it, and every trial adds the vibration to those recordings with the env's own kernel
(:func:`~terrain_env.robots.rover.vibration.add_vibration`): a trial costs milliseconds, not
drives. The fit is then checked on drives simulated *with* the model, on train-block seeds the
search never saw (``calibrate.CHECK_SEED0``).

* Targets, split, speeds and distance are ``calibrate-sim``'s (:mod:`.calibrate`): the median
  statistics of the calibration half's moving runs; the drives at quantiles of their wheel
  speeds. The distance here is over the IMU statistics alone (per-axis variance after a 1 s
  moving average, each axis's band powers): the model leaves the motor channels as they
  are. The objective is the mean distance over the classes.
* Fitted: the robot-wide mount frequencies, damping, drivetrain tone (level, load growth,
  order), the y and z excitation shares and the three rocking lever arms, plus per class's
  material its ``impact_excitation`` and ``impact_bandwidth_hz``. ``impact_ms2`` and the x
  share stay at their priors: they set the scale the materials' factors are read against.
* Search: Optuna's CMA-ES from the priors (``ChassisVibration()``, every material at 1),
  seeded; parameters in log scale within :func:`vibration_space`'s bounds (the materials
  start at 1 and 30 Hz).

Writes ``DIR/materials.json`` (``calibrate-sim``'s format: the classes' materials with their
fitted ``impact_excitation``, the split, and a ``vibration`` entry with the fitted robot
parameters; :func:`robot_vibration` puts them in place, ``sim2real --materials`` reads both)
and ``DIR/vibration.md`` (distances and per-axis tables before and after).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from terrain_env.experiments import calibrate as cal
from terrain_env.robots.rover.model import robot_vibration
from terrain_env.robots.rover.vibration import ChassisVibration, add_vibration
from terrain_env.terrain.materials import get_material
from terrain_env.utils.files import write_results
from terrain_env.utils.outputs import Output, check_outputs

IMU_STATS = tuple(n for n in cal.statistic_names(False))
MAX_TRIALS = 20_000


@dataclasses.dataclass(frozen=True)
class Bound:
    """One fitted value: its name, start, bounds and whether it is searched in log scale."""

    name: str
    start: float
    low: float
    high: float
    log: bool = True


#: where the search starts: the priors (``ChassisVibration()``, every material at 1 and 30 Hz)
#: or the robot's present model and the materials' present impact fields
STARTS = ("prior", "current")


def vibration_space(classes: Sequence[str], start: ChassisVibration | None = None,
                    grounds: Mapping[str, tuple[float, float]] | None = None
                    ) -> tuple[Bound, ...]:
    """The fitted values: robot parameters from ``start`` (default: the priors), one impact
    factor and bandwidth per class (``grounds``; default 1 and 30 Hz)."""
    p = ChassisVibration() if start is None else start
    g = grounds or {}
    return (
        Bound("mount_freq_xy_hz", p.mount_freq_xy_hz, 4.0, 45.0),
        Bound("mount_freq_z_hz", p.mount_freq_z_hz, 4.0, 45.0),
        Bound("damping_ratio", p.damping_ratio, 0.03, 0.8),
        Bound("ripple_ms2", p.ripple_ms2, 0.01, 10.0),
        Bound("ripple_per_nm", p.ripple_per_nm, 0.001, 1.0),
        Bound("ripple_order", p.ripple_order, 4.0, 90.0),
        Bound("ripple_speed_exp", p.ripple_speed_exp, 0.0, 2.0, log=False),
        Bound("axis_gain_y", p.axis_gain[1], 0.2, 5.0),
        Bound("axis_gain_z", p.axis_gain[2], 0.1, 5.0),
        Bound("rock_radius_roll_m", p.rock_radius_m[0], 0.05, 5.0),
        Bound("rock_radius_pitch_m", p.rock_radius_m[1], 0.05, 5.0),
        Bound("rock_radius_yaw_m", p.rock_radius_m[2], 0.05, 5.0),
        *(Bound(f"impact_{c}", g.get(c, (1.0, 30.0))[0], 0.02, 20.0) for c in classes),
        *(Bound(f"bandwidth_{c}", g.get(c, (1.0, 30.0))[1], 3.0, 150.0) for c in classes),
    )


def split_values(values: Mapping[str, float], classes: Sequence[str],
                 base: ChassisVibration | None = None
                 ) -> tuple[ChassisVibration, dict[str, tuple[float, float]]]:
    """A trial's values as the robot's model (``base``, default the priors, with the fitted
    fields replaced) and ``{class: (impact_excitation, impact_bandwidth_hz)}``."""
    p = ChassisVibration() if base is None else base
    v = dict(values)
    vib = dataclasses.replace(
        p, mount_freq_xy_hz=v["mount_freq_xy_hz"], mount_freq_z_hz=v["mount_freq_z_hz"],
        damping_ratio=v["damping_ratio"], ripple_ms2=v["ripple_ms2"],
        ripple_per_nm=v["ripple_per_nm"], ripple_order=v["ripple_order"],
        ripple_speed_exp=v.get("ripple_speed_exp", p.ripple_speed_exp),
        axis_gain=(p.axis_gain[0], v["axis_gain_y"], v["axis_gain_z"]),
        rock_radius_m=(v["rock_radius_roll_m"], v["rock_radius_pitch_m"],
                       v["rock_radius_yaw_m"]))
    return vib, {c: (float(v[f"impact_{c}"]), float(v[f"bandwidth_{c}"])) for c in classes}


# -- drives -------------------------------------------------------------------------------------
def _record(job: tuple) -> dict | None:
    """One drive's stream (None if it failed): without the model (``vibration`` None) or with
    the given one; module-level for the executors."""
    robot, material, speed, seconds, seed, vibration = job
    from terrain_env.experiments.reproduce.common import record_session

    with cal.calibrated({material.name: material}), robot_vibration(robot, vibration):
        try:
            rec = record_session("rover", material.name, speed, seconds, seed, variant=robot,
                                 material_variation=0.0)
        except ValueError:
            return None
    return {"x": rec["sensors"], "channels": list(rec["_channels"]), "rate": rec["_rate"],
            "seed": seed}


def imu_statistics(x: np.ndarray, channels: Sequence[str], rate: float) -> dict[str, float]:
    """The IMU statistics of one stream (``calibrate.statistics`` without the motor ones)."""
    idx = [list(channels).index(c) for c in cal.IMU_AXES]
    return cal.statistics(np.asarray(x)[:, idx], cal.IMU_AXES, rate)


def class_statistics(drives: Sequence[dict], vib: ChassisVibration | None,
                     ground: tuple[float, float], wheel_radius: float) -> dict[str, float]:
    """Median IMU statistics over a class's clean drives, with ``vib`` added on ``ground``
    (``impact_excitation``, ``impact_bandwidth_hz``); None: as they are."""
    rows = []
    for d in drives:
        x = d["x"] if vib is None else add_vibration(d["x"], d["channels"], d["rate"], vib,
                                                     wheel_radius, *ground, d["seed"])
        rows.append(imu_statistics(x, d["channels"], d["rate"]))
    return {k: float(np.median([r[k] for r in rows])) for k in rows[0]}


def std_table(stats: Mapping[str, float]) -> dict[str, float]:
    """Per IMU axis, the standard deviation after the 1 s moving average (sqrt of the
    variance statistic)."""
    return {a: float(np.sqrt(stats[f"var_{a}"])) for a in cal.IMU_AXES}


def real_std_table(target: Mapping) -> dict[str, float]:
    """Per axis, the median over a class's moving calibration runs of each run's standard
    deviation after the 1 s moving average (issue 13's table)."""
    runs = [target["runs"][r] for r in target["moving"]]
    return {a: float(np.median([np.sqrt(s[f"var_{a}"]) for s in runs])) for a in cal.IMU_AXES}


# -- the command --------------------------------------------------------------------------------
def vibration_paths(out: str | os.PathLike) -> list[Output]:
    return cal.calibrate_paths(out, "vibration.md")


def fit_vibration(robot: str, root: str | os.PathLike, out: str | os.PathLike, *,
                  dataset: str = "borealtc", classes: Sequence[str] | None = None,
                  mapping: str | Mapping[str, str] | None = None, trials: int = 600,
                  seconds: float = 8.0, drives: int = 4, workers: int = 1, seed: int = 0,
                  start: str = "prior", force: bool = False, progress: bool = True,
                  log: Callable[[str], None] = print) -> dict:
    """Fit the model and the impact factors; write ``out/materials.json`` and
    ``out/vibration.md``. ``trials=0`` measures only (the start is reported as the fit).
    ``start``: one of :data:`STARTS`. Returns the ``materials.json`` document."""
    import optuna

    from terrain_env.experiments.executor import make_executor
    from terrain_env.experiments.tune import _versions
    from terrain_env.robots.rover.model import get_rover

    if isinstance(trials, bool) or not isinstance(trials, int) or not 0 <= trials <= MAX_TRIALS:
        raise ValueError(f"trials must be a whole number in [0, {MAX_TRIALS}], got {trials!r}")
    if start not in STARTS:
        raise ValueError(f"start must be one of {list(STARTS)}, got {start!r}")
    plan = cal.check_calibration(robot, dataset, root, classes, mapping, max(trials, 1),
                                 seconds, drives, workers, seed, "cmaes")
    spec = get_rover(robot)
    if spec.vibration is None:
        raise ValueError(f"robot {robot!r} has no chassis vibration model to fit; robots with "
                         f"one: {[n for n in cal.ROBOTS if get_rover(n).vibration]}")
    check_outputs(vibration_paths(out), {"--root": plan.root}, force, "force=True")
    began = time.perf_counter()
    data, split = cal.load_split(plan.root, plan.classes)
    targets = cal.real_targets(data, split)
    speeds = {c: cal.drive_speeds(targets[c]["speeds"], drives, float(spec.max_speed))
              for c in plan.classes}
    mats = {c: get_material(plan.mapping[c]) for c in plan.classes}
    real = {c: {k: targets[c]["median"][k] for k in IMU_STATS} for c in plan.classes}

    def jobs(seed0: int, vib) -> list[tuple]:
        return [(robot, mats[c], float(v), float(seconds), seed0 + k, vib)
                for c in plan.classes for k, v in enumerate(speeds[c])]

    def by_class(js: list[tuple], res: list) -> dict[str, list[dict]]:
        out_: dict[str, list[dict]] = {c: [] for c in plan.classes}
        cls_of = {m.name: c for c, m in mats.items()}
        for j, r in zip(js, res, strict=True):
            if r is None:
                raise ValueError(f"the drive on {j[1].name} at {j[2]} m/s (seed {j[4]}) failed")
            out_[cls_of[j[1].name]].append(r)
        return out_

    t0 = time.perf_counter()
    with make_executor("local", workers) as ex:
        search_jobs = jobs(cal.DRIVE_SEED0, None)
        clean = by_class(search_jobs, ex.map(_record, search_jobs))
    log(f"recorded {len(search_jobs)} clean drives of {seconds:g} s in "
        f"{time.perf_counter() - t0:.0f} s")
    radius = float(spec.wheel_radius)
    base = spec.vibration if start == "current" else None
    grounds = {c: (m.impact_excitation, m.impact_bandwidth_hz) for c, m in mats.items()} \
        if start == "current" else None
    space = vibration_space(plan.classes, base, grounds)

    def objective(values: Mapping[str, float]) -> tuple[float, dict]:
        vib, impact = split_values(values, plan.classes, base)
        sims = {c: class_statistics(clean[c], vib, impact[c], radius) for c in plan.classes}
        return float(np.mean([cal.distance(sims[c], real[c]) for c in plan.classes])), sims

    prior = {b.name: b.start for b in space}
    best_values, best_score = prior, objective(prior)[0]
    if trials:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        with warnings.catch_warnings():  # x0 and sigma0: deprecated, still the way to start
            warnings.simplefilter("ignore", FutureWarning)
            sampler = optuna.samplers.CmaEsSampler(x0=prior, sigma0=0.5, seed=seed,
                                                   n_startup_trials=0,
                                                   warn_independent_sampling=False)
        study = optuna.create_study(direction="minimize", sampler=sampler)
        study.enqueue_trial(prior)
        t1 = time.perf_counter()
        for n in range(trials):
            trial = study.ask()
            values = {b.name: trial.suggest_float(b.name, b.low, b.high, log=b.log)
                      for b in space}
            score = objective(values)[0]
            study.tell(trial, score)
            if progress and (n + 1) % 50 == 0:
                log(f"  trial {n + 1}/{trials}: best distance {study.best_value:.3f} "
                    f"({time.perf_counter() - t1:.0f} s)")
        if study.best_value < best_score:
            best_values, best_score = dict(study.best_params), float(study.best_value)
    vib, impact = split_values(best_values, plan.classes, base)
    _, sims_after = objective(best_values)
    sims_before = {c: class_statistics(clean[c], None, (1.0, 30.0), radius)
                   for c in plan.classes}
    fitted_mats = {c: dataclasses.replace(mats[c], impact_excitation=round(impact[c][0], 4),
                                          impact_bandwidth_hz=round(impact[c][1], 2))
                   for c in plan.classes}
    # the check: drives simulated with the fitted model, on seeds the search never saw
    t2 = time.perf_counter()
    check = {}
    with make_executor("local", workers) as ex:
        for label, v, ms in (("before", None, mats), ("after", vib, fitted_mats)):
            js = [(robot, ms[c], float(s), float(seconds), cal.CHECK_SEED0 + k, v)
                  for c in plan.classes for k, s in enumerate(speeds[c])]
            rec = by_class(js, ex.map(_record, js))
            check[label] = {c: class_statistics(rec[c], None, (1.0, 30.0), radius)
                            for c in plan.classes}
    log(f"checked on {2 * len(search_jobs)} drives in {time.perf_counter() - t2:.0f} s")
    classes_doc = {}
    for c in plan.classes:
        classes_doc[c] = {
            "material": mats[c].name, "split": split[c],
            "calibration_runs_used": targets[c]["moving"], "speeds": speeds[c],
            "real": real[c], "sim_before": sims_before[c], "sim_after": sims_after[c],
            "check_before": check["before"][c], "check_after": check["after"][c],
            "distance_before": cal.distance(sims_before[c], real[c]),
            "distance_after": cal.distance(sims_after[c], real[c]),
            "check_distance_before": cal.distance(check["before"][c], real[c]),
            "check_distance_after": cal.distance(check["after"][c], real[c]),
            "impact_excitation": fitted_mats[c].impact_excitation,
            "impact_bandwidth_hz": fitted_mats[c].impact_bandwidth_hz,
            "std_real": real_std_table(targets[c]),
            "std_before": std_table(check["before"][c]),
            "std_after": std_table(check["after"][c])}
    doc = {"format": cal.FORMAT, "fit": "vibration", "robot": robot, "dataset": dataset,
           "root": str(plan.root), "mapping": plan.mapping,
           "settings": {"trials": trials, "seconds": float(seconds), "drives": drives,
                        "seed": seed, "sampler": "cmaes", "start": start,
                        "drive_seeds": cal.DRIVE_SEED0,
                        "check_seeds": cal.CHECK_SEED0, "rate_hz": cal.RATE_HZ,
                        "min_speed": cal.MIN_SPEED},
           "split": {"rule": "calibrate-sim's (calibrate.calibration_split)",
                     "seed": cal.SPLIT_SEED, "classes": {c: split[c] for c in plan.classes}},
           "statistics": list(IMU_STATS),
           "distance": "mean over the IMU statistics of ln(sim / real)^2; objective: the mean "
                       "over the classes",
           "objective_prior": objective(prior)[0], "objective_fitted": best_score,
           "space": [dataclasses.astuple(b) for b in space],
           "vibration": vib.to_dict(), "vibration_prior": ChassisVibration().to_dict(),
           "classes": classes_doc,
           "materials": {m.name: cal.material_to_json(m) for m in fitted_mats.values()},
           "seconds_taken": round(time.perf_counter() - began, 1), "versions": _versions()}
    write_results(out, doc, "materials.json", report(doc), "vibration.md")
    return doc


def load_vibration(path: str | os.PathLike) -> ChassisVibration | None:
    """The fitted model of a ``materials.json`` (None when it holds no vibration fit)."""
    doc = json.loads(Path(path).read_text())
    v = doc.get("vibration") if isinstance(doc, dict) else None
    if v is None:
        return None
    try:
        return ChassisVibration(**{k: tuple(x) if isinstance(x, list) else x
                                   for k, x in v.items()})
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: its vibration entry does not load ({e})") from e


def _row(name: str, t: Mapping[str, float]) -> str:
    return f"| {name} | " + " | ".join(
        f"{t[a]:.3f}" if a.startswith("acc") else f"{t[a]:.4f}" for a in cal.IMU_AXES) + " |"


def report(doc: Mapping) -> str:
    """``vibration.md``: distances per class, per-axis tables, the fitted parameters."""
    s = doc["settings"]
    lines = [f"# Vibration calibration: {doc['robot']} on {doc['dataset']}", "",
             f"{s['trials']} CMA-ES trials (seed {s['seed']}) on clean drives of "
             f"{s['seconds']:g} s (seeds from {s['drive_seeds']}), checked on drives with the "
             f"model (seeds from {s['check_seeds']}). Objective (mean distance over classes): "
             f"{doc['objective_prior']:.3f} (prior) -> {doc['objective_fitted']:.3f}.", "",
             "| class | material | impact_excitation | impact_bandwidth_hz | before | after | "
             "check before | check after |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for c, r in doc["classes"].items():
        lines.append(f"| {c} | {r['material']} | {r['impact_excitation']:.3g} | "
                     f"{r['impact_bandwidth_hz']:.3g} | "
                     f"{r['distance_before']:.3f} | {r['distance_after']:.3f} | "
                     f"{r['check_distance_before']:.3f} | {r['check_distance_after']:.3f} |")
    head = ("| | " + " | ".join(a.replace("_", " ") for a in cal.IMU_AXES) + " |\n"
            + "| --- " * 7 + "|")
    lines += ["", "Standard deviation after a 1 s moving average (m/s^2, rad/s), 100 Hz; real: "
              "median over the moving calibration runs; sim: the check drives' median "
              "variance.", "", head]
    for c, r in doc["classes"].items():
        lines += [_row(f"real {c}", r["std_real"]), _row(f"sim before {c}", r["std_before"]),
                  _row(f"sim after {c}", r["std_after"])]
    lines += ["", "| parameter | prior | fitted |", "| --- | --- | --- |"]
    for k, v in doc["vibration"].items():
        lines.append(f"| {k} | {doc['vibration_prior'][k]} | {v} |")
    lines.append("")
    return "\n".join(lines)


__all__ = ["fit_vibration", "load_vibration", "real_std_table", "split_values", "std_table",
           "vibration_paths", "vibration_space"]
