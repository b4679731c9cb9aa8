"""``terrain-env calibrate-sim --rest``: fit a rover's IMU white noise to real recordings of the
robot standing still.

Standing still, a real IMU reads its own noise and what the idling robot adds; nothing the
ground does. So the IMU's per-axis white noise is fitted there, apart from the moving runs the
materials and the chassis vibration are fitted on:

* **Real stretches** (:func:`rest_stretches`): every stretch of at least :data:`MIN_REST_S`
  in which both wheel speeds (``velL``, ``velR``) read under :data:`REST_SPEED`, less
  :data:`TRIM_S` at each end; from the calibration half of ``calibrate-sim``'s split
  (:func:`calibrate.calibration_split`), the evaluation half's stretches are the check.
* **Statistics** (:func:`rest_statistics`): per IMU axis at 100 Hz, the standard deviation
  after a 1 s moving average and the median absolute sample-to-sample step (what the
  time-domain features' thresholds and counts read); the target is each one's median over
  the stretches.
* **Simulated** (:func:`simulate_rest`): the robot told to stand still (velocity mode, zero
  action) on asphalt for ``seconds`` after a 1 s settle, train-block seeds, its stream as the
  env gives it (noise, motor and chassis effects), resampled to 100 Hz as ``sim2real`` does;
  a statistic is the median over the seeds.
* **Fit** (:func:`fit_rest`): one value per axis, its white noise (``ChannelNoise.white_std``
  per 400 Hz sample), which both of its statistics grow with; a fixed-point iteration
  ``w <- w * sqrt(std_real / std_sim * step_real / step_sim)`` from the robot's current noise,
  on the same seeds every iteration (common random numbers), keeping the iterate of least
  distance (the mean over the 12 statistics of ``ln(sim / real)^2``). The biases, their walk,
  quantisation and ranges stay as they are: a 1 s moving average removes what a bias does in
  a few seconds, so these stretches do not tell it.

Writes ``DIR/rest.json`` (the fitted ``imu_noise``, per-iteration distances, the tables,
settings, versions) and ``DIR/rest.md`` (the per-axis table real / before / after, on the
calibration half and the check half).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from terrain_env.experiments import calibrate as cal
from terrain_env.sensors.noise import ChannelNoise, noise_for
from terrain_env.utils.files import write_results
from terrain_env.utils.outputs import Output, check_outputs

RATE_HZ = cal.RATE_HZ
AXES = cal.IMU_AXES
REST_SPEED = 1e-3  # m/s: both sides' wheel speed under it reads as standing still
MIN_REST_S = 3.0  # shortest stretch used, before trimming
TRIM_S = 1.0  # cut at each end of a stretch (the stop and the start)
SETTLE_S = 1.0  # simulated: what is dropped at the start (the drop onto the ground)
MAX_ITERATIONS = 100
STATS = tuple(f"{kind}_{a}" for kind in ("std", "step") for a in AXES)


def rest_statistics(x: np.ndarray, rate_hz: float = RATE_HZ) -> dict[str, float]:
    """Per axis of ``x [n, 6]`` (the IMU axes at ``rate_hz``): ``std_AXIS``, the standard
    deviation after a 1 s moving average, and ``step_AXIS``, the median absolute step."""
    from scipy.ndimage import uniform_filter1d

    x = np.asarray(x, np.float64)
    if x.ndim != 2 or x.shape[1] != len(AXES) or len(x) < rate_hz:  # one moving average
        raise ValueError(f"rest_statistics needs [n >= {rate_hz:g}, 6] samples, got "
                         f"{x.shape}")
    hp = x - uniform_filter1d(x, int(round(rate_hz)), axis=0, mode="nearest")
    sd, step = hp.std(axis=0), np.median(np.abs(np.diff(x, axis=0)), axis=0)
    return {**{f"std_{a}": float(v) for a, v in zip(AXES, sd, strict=True)},
            **{f"step_{a}": float(v) for a, v in zip(AXES, step, strict=True)}}


def rest_stretches(dataset, run_ids: Sequence[str] | None = None) -> list[dict]:
    """The real standing-still stretches of ``dataset`` (BorealTC with motor data; only the
    runs ``run_ids`` when given), each ``{"run_id", "start", "x" [n, 6] at 100 Hz}``."""
    ch = list(dataset.channels)
    if abs(float(dataset.sample_rate_hz) - RATE_HZ) > 1e-6:
        raise ValueError(f"rest_stretches expects {RATE_HZ:g} Hz data, got "
                         f"{dataset.sample_rate_hz}")
    cols = [ch.index(a) for a in AXES]
    keep = None if run_ids is None else set(run_ids)
    n_min, trim = int(MIN_REST_S * RATE_HZ), int(TRIM_S * RATE_HZ)
    out = []
    for r in dataset.runs:
        rid = r["attrs"]["run_id"]
        if keep is not None and rid not in keep:
            continue
        x = np.asarray(r["sensors"], np.float64)
        still = ((np.abs(x[:, ch.index("velL")]) < REST_SPEED)
                 & (np.abs(x[:, ch.index("velR")]) < REST_SPEED))
        edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            if b - a >= n_min:
                out.append({"run_id": rid, "start": int(a),
                            "x": x[a + trim:b - trim][:, cols]})
    return out


def median_statistics(rows: Sequence[Mapping[str, float]]) -> dict[str, float]:
    if not rows:
        raise ValueError("no stretch to take statistics over")
    return {k: float(np.median([r[k] for r in rows])) for k in STATS}


def rest_distance(sim: Mapping[str, float], real: Mapping[str, float]) -> float:
    """Mean over the 12 statistics of ``ln(sim / real)^2`` (``calibrate.distance``)."""
    return cal.distance(sim, real, STATS)


def imu_noise_of(robot: str) -> dict[str, ChannelNoise]:
    """The robot's IMU noise per axis channel: its spec's ``imu_noise`` over the presets."""
    from terrain_env.robots.rover.model import get_rover

    own = dict(get_rover(robot).imu_noise)
    return {a: own.get(a, noise_for(a)) for a in AXES}


def simulate_rest(robot: str, seed: int, seconds: float,
                  noise: Mapping[str, ChannelNoise] | None = None, **env_kw) -> np.ndarray:
    """The IMU axes ``[n, 6]`` at 100 Hz of ``robot`` told to stand still on asphalt for
    ``seconds`` after a :data:`SETTLE_S` settle (episode ``seed``); ``noise`` overrides the
    IMU channels' noise (None: the robot's own); ``env_kw`` go to ``RoverEnv``."""
    from terrain_env.envs.rover import RoverEnv
    from terrain_env.experiments.reproduce.common import single_material_layout

    kw = dict(env_kw)
    if noise is not None:
        kw["noise_overrides"] = {**kw.get("noise_overrides", {}), **noise}
    env = RoverEnv(layout=single_material_layout("asphalt", 10.0), robot=robot,
                   action_mode="velocity", lane_assist=False, **kw)
    try:
        env.reset(seed=int(seed))
        n = int(round((seconds + SETTLE_S) / env.dt))
        zero = np.zeros(env.action_space.shape, np.float32)
        blocks = [env.step(zero)[4]["sensors"] for _ in range(n)]
        names = list(env.sensor_channels)
        rate = env.sensor_rate_hz
    finally:
        env.close()
    x = np.concatenate(blocks)[:, [names.index(a) for a in AXES]]
    return cal.resample(x, rate, RATE_HZ)[int(SETTLE_S * RATE_HZ):]


def _sim_statistics(robot: str, seeds: Sequence[int], seconds: float,
                    noise: Mapping[str, ChannelNoise]) -> dict[str, float]:
    return median_statistics([rest_statistics(simulate_rest(robot, s, seconds, noise))
                              for s in seeds])


def rest_paths(out: str | os.PathLike) -> list[Output]:
    """What ``calibrate-sim --rest`` writes: the folder, ``rest.json`` and ``rest.md``."""
    out = Path(out)
    return [Output(out, "folder", "--out"),
            Output(out / "rest.json", "json", "written by calibrate-sim in --out",
                   named=False, keys=("format", "imu_noise")),
            Output(out / "rest.md", "text", "written by calibrate-sim in --out", named=False)]


def fit_rest(robot: str, root: str | os.PathLike, out: str | os.PathLike, *,
             dataset: str = "borealtc", classes: Sequence[str] | None = None,
             mapping: str | Mapping[str, str] | None = None, iterations: int = 8,
             seconds: float = 6.0, seeds: int = 4, force: bool = False,
             log: Callable[[str], None] = print) -> dict:
    """Fit the robot's per-axis IMU white noise to the real stretches standing still (module
    docstring); write ``out/rest.json`` and ``out/rest.md``. ``iterations=0`` measures the
    robot's current noise only. Returns the ``rest.json`` document."""
    from terrain_env.experiments.tune import _versions

    if (isinstance(iterations, bool) or not isinstance(iterations, int)
            or not 0 <= iterations <= MAX_ITERATIONS):
        raise ValueError(f"iterations must be a whole number in [0, {MAX_ITERATIONS}], got "
                         f"{iterations!r}")
    plan = cal.check_calibration(robot, dataset, root, classes, mapping, 1, seconds, seeds,
                                 1, 0, "cmaes")
    check_outputs(rest_paths(out), {"--root": plan.root}, force, "force=True")
    began = time.perf_counter()
    data, split = cal.load_split(plan.root, plan.classes)
    fit_ids = [r for c in plan.classes for r in split[c]["calibration"]]
    check_ids = [r for c in plan.classes for r in split[c]["evaluation"]]
    fit_st, check_st = rest_stretches(data, fit_ids), rest_stretches(data, check_ids)
    if not fit_st:
        raise ValueError("no stretch of the calibration half stands still (both wheel speeds "
                         f"under {REST_SPEED} m/s for {MIN_REST_S:g} s)")
    real = median_statistics([rest_statistics(s["x"]) for s in fit_st])
    real_check = (median_statistics([rest_statistics(s["x"]) for s in check_st])
                  if check_st else None)
    log(f"{len(fit_st)} stretches standing still in the calibration half, {len(check_st)} in "
        f"the evaluation half")
    drive_seeds = [cal.DRIVE_SEED0 + k for k in range(seeds)]
    check_seeds = [cal.CHECK_SEED0 + k for k in range(seeds)]
    start = imu_noise_of(robot)
    noise = dict(start)
    history = []
    best = None
    for it in range(iterations + 1):
        sim = _sim_statistics(robot, drive_seeds, seconds, noise)
        d = rest_distance(sim, real)
        history.append({"iteration": it, "distance": d,
                        "white_std": {a: noise[a].white_std for a in AXES}})
        log(f"  iteration {it}: distance {d:.4f}")
        if best is None or d < best[0]:
            best = (d, dict(noise), sim)
        if it == iterations:
            break
        new = {}
        for a in AXES:
            ratio = math.sqrt(real[f"std_{a}"] / max(sim[f"std_{a}"], cal.FLOOR)
                              * real[f"step_{a}"] / max(sim[f"step_{a}"], cal.FLOOR))
            new[a] = dataclasses.replace(noise[a], white_std=noise[a].white_std * ratio)
        noise = new
    fitted = {a: dataclasses.replace(n, white_std=float(f"{n.white_std:.4g}"))
              for a, n in best[1].items()}  # 4 significant digits, as the spec holds them
    sim_after = _sim_statistics(robot, drive_seeds, seconds, fitted)
    sim_before = _sim_statistics(robot, drive_seeds, seconds, start)
    check_before = _sim_statistics(robot, check_seeds, seconds, start)
    check_after = _sim_statistics(robot, check_seeds, seconds, fitted)
    doc = {"format": cal.FORMAT, "fit": "rest", "robot": robot, "dataset": dataset,
           "root": str(plan.root), "classes": list(plan.classes),
           "settings": {"iterations": iterations, "seconds": float(seconds), "seeds": seeds,
                        "drive_seeds": cal.DRIVE_SEED0, "check_seeds": cal.CHECK_SEED0,
                        "rate_hz": RATE_HZ, "rest_speed": REST_SPEED,
                        "min_rest_s": MIN_REST_S, "trim_s": TRIM_S, "settle_s": SETTLE_S},
           "split": {"rule": "calibrate-sim's (calibrate.calibration_split)",
                     "seed": cal.SPLIT_SEED},
           "stretches": {"calibration": [(s["run_id"], s["start"], len(s["x"]))
                                         for s in fit_st],
                         "evaluation": [(s["run_id"], s["start"], len(s["x"]))
                                        for s in check_st]},
           "distance": "mean over the 12 statistics of ln(sim / real)^2",
           "real": real, "real_check": real_check,
           "sim_before": sim_before, "sim_after": sim_after,
           "check_before": check_before, "check_after": check_after,
           "distance_before": rest_distance(sim_before, real),
           "distance_after": rest_distance(sim_after, real),
           "check_distance_before": (rest_distance(check_before, real_check)
                                     if real_check else None),
           "check_distance_after": (rest_distance(check_after, real_check)
                                    if real_check else None),
           "history": history,
           "imu_noise_before": {a: dataclasses.asdict(start[a]) for a in AXES},
           "imu_noise": {a: dataclasses.asdict(fitted[a]) for a in AXES},
           "seconds_taken": round(time.perf_counter() - began, 1), "versions": _versions()}
    write_results(out, doc, "rest.json", report(doc), "rest.md")
    return doc


def _row(name: str, s: Mapping[str, float]) -> str:
    return f"| {name} | " + " | ".join(f"{s[f'std_{a}']:.3g} / {s[f'step_{a}']:.3g}"
                                       for a in AXES) + " |"


def report(doc: Mapping) -> str:
    """``rest.md``: the per-axis table and the fitted white noise."""
    s = doc["settings"]
    n_fit, n_check = (len(doc["stretches"][k]) for k in ("calibration", "evaluation"))
    lines = [f"# IMU at rest: {doc['robot']} on {doc['dataset']}", "",
             f"{s['iterations']} iterations on {s['seeds']} standing drives of "
             f"{s['seconds']:g} s (seeds from {s['drive_seeds']}), checked on seeds from "
             f"{s['check_seeds']}. Distance {doc['distance_before']:.3f} -> "
             f"{doc['distance_after']:.3f} on the calibration half's {n_fit} stretches"
             + (f", {doc['check_distance_before']:.3f} -> {doc['check_distance_after']:.3f} "
                f"on the evaluation half's {n_check} (check seeds)"
                if doc["real_check"] else "") + ".", "",
             "Per axis: std after a 1 s moving average / median |step| (m/s^2, rad/s), "
             "100 Hz.", "", "| source | " + " | ".join(AXES) + " |",
             "| --- |" + " --- |" * len(AXES),
             _row(f"real, calibration half ({n_fit})", doc["real"]),
             _row("sim before", doc["sim_before"]), _row("sim after", doc["sim_after"])]
    if doc["real_check"]:
        lines += [_row(f"real, evaluation half ({n_check})", doc["real_check"]),
                  _row("sim before, check seeds", doc["check_before"]),
                  _row("sim after, check seeds", doc["check_after"])]
    lines += ["", "| channel | white_std before | fitted |", "| --- | --- | --- |"]
    for a in AXES:
        lines.append(f"| {a} | {doc['imu_noise_before'][a]['white_std']:.4g} | "
                     f"{doc['imu_noise'][a]['white_std']:.4g} |")
    lines.append("")
    return "\n".join(lines)


__all__ = ["fit_rest", "imu_noise_of", "rest_distance", "rest_paths", "rest_statistics",
           "rest_stretches", "simulate_rest"]
