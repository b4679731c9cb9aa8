"""``terrain-env collect``: scripted drives over a layout, recorded as an HDF5 dataset.

Rover: the traverse course at constant commanded speeds (lane following on). Quadruped: the
trot at constant speeds in several motion patterns (forward, turning, sideways, mixed), by
default at speed factor 1, 7 cm steps, 3 Hz, or at a given gait setting (``gait``). Every
physics substep is a sample: the noisy sensor stream, the true material under the robot (by
its position at that substep), the multi-label vector, and the 6-D command. Stripe orders are
shuffled per run so a classifier cannot learn the course order. File format:
:mod:`classifiers.data`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

import terrain_env
from classifiers.data import write_dataset
from terrain_env.terrain.layout import PRESETS, TerrainLayout
from terrain_env.utils.limits import MAX_RUN_S, MAX_RUNS, MAX_SEED
from terrain_env.utils.outputs import Output, check_outputs

ROBOTS = ("rover", "quadruped")
MOTIONS = ("forward", "turning", "sideways", "mixed")
SETTLE_S = 0.5  # dropped at the start of each run: the robot drops onto the ground


def _layout_for_collection(layout: str | dict) -> TerrainLayout:
    spec = dict(PRESETS[layout]) if isinstance(layout, str) and layout in PRESETS else layout
    lay = TerrainLayout.from_spec(spec)
    if lay.kind == "stripes":
        lay = TerrainLayout.from_spec({**lay.to_spec(), "shuffle": True})
    return lay


def max_speed(robot: str, variant: str | None = None) -> float:
    """The fastest commanded speed the robot drives (m/s): the rover's full drive, the
    quadruped gait's top forward speed. A faster one would be clipped, and the dataset would
    record a speed that was not driven."""
    if robot == "rover":
        from terrain_env.robots.rover.model import get_rover

        return float(get_rover(variant or "jackal").max_speed)
    from terrain_env.robots.quadruped.gait import GAIT_RANGES

    return float(GAIT_RANGES["vx"][1])


def _whole(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


GAIT_FIELDS = {"speed_factor": 1.0, "step_height": 0.07, "step_freq": 3.0}  # and defaults


def check_gait(robot: str, gait) -> dict[str, float] | None:
    """The quadruped's gait setting as a dict of :data:`GAIT_FIELDS` (missing ones at their
    defaults, the recordings' trot), None for None, or a ValueError naming the bad value.

    ``gait``: a dict or an object with those attributes (``policies.scripted.quadruped``'s
    ``GaitSetting``). ``speed_factor`` scales the forward speed as the gait scheduler does;
    ``step_height`` (m) and ``step_freq`` (Hz) must lie in the gait action's ranges."""
    if gait is None:
        return None
    if robot != "quadruped":
        raise ValueError(f"gait is a quadruped setting; the {robot} takes none, got {gait!r}")
    if isinstance(gait, dict):
        extra = sorted(set(gait) - set(GAIT_FIELDS))
        if extra:
            raise ValueError(f"unknown gait field(s) {extra}; allowed: {list(GAIT_FIELDS)}")
        values = {k: gait.get(k, v) for k, v in GAIT_FIELDS.items()}
    elif all(hasattr(gait, k) for k in GAIT_FIELDS):
        values = {k: getattr(gait, k) for k in GAIT_FIELDS}
    else:
        raise ValueError(f"gait must be None, a dict or a setting with fields "
                         f"{list(GAIT_FIELDS)}, got {gait!r}")
    from terrain_env.robots.quadruped.gait import GAIT_RANGES

    out = {}
    for k, v in values.items():
        lo, hi = (0.0, math.inf) if k == "speed_factor" else GAIT_RANGES[k]
        ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or not (lo < v <= hi if k == "speed_factor" else lo <= v <= hi):
            rng = "(0, inf)" if k == "speed_factor" else f"[{lo:g}, {hi:g}]"
            raise ValueError(f"gait {k} must be a number in {rng}, got {v!r}")
        out[k] = float(v)
    return out


def check_collection(robot: str, speeds: Sequence[float], runs: int, seconds: float, seed: int,
                     variant: str | None = None, gait=None) -> list[float]:
    """The speeds as floats, or a ValueError naming the value out of range and the range.

    With a quadruped ``gait``, the driven speeds (``speed_factor`` x speed) must lie in the
    range: a faster one would be clipped."""
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {list(ROBOTS)}")
    setting = check_gait(robot, gait)
    factor = 1.0 if setting is None else setting["speed_factor"]
    top = max_speed(robot, variant)
    try:
        values = [float(v) for v in speeds]
    except (TypeError, ValueError):
        raise ValueError(f"speeds must be numbers in (0, {top:g}] m/s, got {speeds!r}") from None
    bad = [v for v in values if not (math.isfinite(v) and 0 < v <= top)]
    if bad or not values:
        raise ValueError(f"speeds {bad or speeds!r} are out of range: the {robot} drives "
                         f"commanded speeds in (0, {top:g}] m/s")
    fast = [v for v in values if factor * v > top + 1e-9]
    if fast:
        raise ValueError(f"speeds {fast} at gait speed_factor {factor:g} drive faster than "
                         f"{top:g} m/s, the {robot}'s top speed; at most {top / factor:g}")
    if not _whole(runs) or not 1 <= runs <= MAX_RUNS:
        raise ValueError(f"runs must be a whole number in [1, {MAX_RUNS}], got {runs!r}")
    if not (isinstance(seconds, numbers.Real) and SETTLE_S < seconds <= MAX_RUN_S):
        raise ValueError(f"seconds must be in ({SETTLE_S:g}, {MAX_RUN_S:g}]: the first "
                         f"{SETTLE_S:g} s of each run are dropped while the robot settles, "
                         f"got {seconds!r}")
    if not _whole(seed) or not 0 <= seed <= MAX_SEED:
        raise ValueError(f"seed must be a whole number in [0, {MAX_SEED}], got {seed!r}")
    return values


def _make_env(robot: str, layout: TerrainLayout, variant: str | None = None,
              material_variation: float | None = None):
    kw = {} if material_variation is None else {"material_variation": material_variation}
    if robot == "rover":
        from terrain_env.envs.rover import RoverEnv

        return RoverEnv(layout=layout, robot=variant or "jackal", **kw)
    from terrain_env.envs.quadruped import QuadrupedEnv

    return QuadrupedEnv(layout=layout, action_mode="gait", **kw)


def _quadruped_action(motion: str, speed: float, t: float, gait: dict[str, float] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Normalised gait action and the 6-D command it stands for (``gait``: a
    :func:`check_gait` setting; the forward speed is scaled by its ``speed_factor``)."""
    from terrain_env.robots.quadruped.gait import GaitCommand, action_from_command

    vx, vy, wz = speed, 0.0, 0.0
    if motion == "turning":
        wz = 0.4 * np.sign(np.sin(2 * np.pi * t / 8.0) + 1e-9)
    elif motion == "sideways":
        vx, vy = 0.3 * speed, 0.2
    elif motion == "mixed":
        phase = int(t // 3.0) % 3
        vx, vy, wz = [(speed, 0.0, 0.0), (0.6 * speed, 0.0, 0.4), (0.5 * speed, 0.15, 0.0)][phase]
    if gait is None:
        cmd = GaitCommand(vx=vx, vy=vy, yaw_rate=wz)
    else:
        vx = gait["speed_factor"] * vx
        cmd = GaitCommand(vx=vx, vy=vy, yaw_rate=wz, step_freq=gait["step_freq"],
                          step_height=gait["step_height"])
    return action_from_command(cmd), np.array([vx, vy, 0, 0, 0, wz], np.float32)


def record_run(robot: str, layout: TerrainLayout, speed: float, seconds: float, seed: int,
               motion: str = "forward", variant: str | None = None, gait=None,
               material_variation: float | None = None) -> dict:
    """One scripted run; returns a dataset run dict (see ``classifiers.data``).

    ``variant``: the rover model (``"jackal"``, ``"small"``); ignored for the quadruped.
    ``gait``: the quadruped's gait setting (see :func:`check_gait`; None: the default trot).
    With one, the quadruped walks forward at ``speed_factor`` x ``speed`` (as the gait
    scheduler scales the task's command), the run's ``speed`` attribute and command column
    hold that driven speed, and its attributes add ``gait`` (the setting) and
    ``commanded_speed`` (``speed``).
    ``material_variation``: the env's run-to-run variability, drawn from ``seed`` (None: the
    env's default, the realistic setting; 0: none).
    """
    setting = check_gait(robot, gait)
    if setting is not None and setting["speed_factor"] * speed > max_speed(robot) + 1e-9:
        raise ValueError(f"speed {speed!r} at gait speed_factor {setting['speed_factor']:g} "
                         f"drives faster than {max_speed(robot):g} m/s, the quadruped's top "
                         f"speed")
    env = _make_env(robot, layout, variant, material_variation)
    env.reset(seed=seed)

    def action_of(i: int) -> tuple[np.ndarray, np.ndarray | None]:
        if robot == "rover":
            return np.array([speed / env.robot.max_speed, 0.0], np.float32), None
        return _quadruped_action(motion, speed, i * env.dt, setting)

    attrs = {"speed": speed, "seed": seed, "motion": motion, "robot": robot,
             "variant": variant or ("jackal" if robot == "rover" else "default")}
    if setting is not None:
        attrs.update(speed=setting["speed_factor"] * speed, commanded_speed=speed, gait=setting)
    return _record(env, layout, seconds, action_of, attrs,
                   f"{robot} run with seed {seed} at {speed} m/s")


def record_replay(material: str, motion: np.ndarray, rate_hz: float, seed: int,
                  variant: str | None = None, material_variation: float | None = None,
                  margin_m: float = 2.0) -> dict:
    """The rover on one material driven through a logged motion: ``motion [n, 2]`` (forward
    speed m/s, yaw rate rad/s, sampled at ``rate_hz``; e.g. the mean wheel speed and the
    low-passed gyro of a real recording), commanded through the env's velocity mode and
    yaw-rate loop without the lane assist, after the settle standing still. So a simulated
    drive turns, stops and speeds up as the recording did. (Its wheel speeds are not
    replayed: how much a skid-steer turns for a wheel-speed difference depends on the ground
    and the tyres, which is what the simulator would have to get right first.) The patch is
    sized from the path plus ``margin_m`` and a tenth of the path length; the lane-offset
    termination is off. Returns a dataset run dict as :func:`record_run` (``motion``
    "replay")."""
    from terrain_env.envs.rover import RoverEnv
    from terrain_env.robots.rover import get_rover

    m = np.asarray(motion, np.float64)
    if m.ndim != 2 or m.shape[1] != 2 or len(m) < 2 or not np.all(np.isfinite(m)):
        raise ValueError(f"motion must be a finite [n >= 2, 2] array of forward speed (m/s) "
                         f"and yaw rate (rad/s), got shape {m.shape}")
    if not (isinstance(rate_hz, numbers.Real) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be a positive number, got {rate_hz!r}")
    rob = get_rover(variant or "jackal")
    v = np.clip(m[:, 0], -rob.max_speed, rob.max_speed)
    om = np.clip(m[:, 1], -rob.max_yaw_rate, rob.max_yaw_rate)
    psi = np.cumsum(om) / rate_hz
    x, y = np.cumsum(v * np.cos(psi)) / rate_hz, np.cumsum(v * np.sin(psi)) / rate_hz
    pad = margin_m + 0.1 * float(np.abs(v).sum()) / rate_hz
    layout = TerrainLayout.from_spec({
        "kind": "stripes", "materials": [material], "length_m": max(float(x.max()), 0.0) + pad,
        "width_m": 2.0 * (float(np.abs(y).max()) + pad),
        "lead_in_m": max(0.0, -float(x.min())) + pad})
    seconds = SETTLE_S + len(m) / rate_hz
    kw = {} if material_variation is None else {"material_variation": material_variation}
    env = RoverEnv(layout=layout, robot=variant or "jackal", action_mode="velocity",
                   lane_assist=False,
                   task_config={"max_lane_offset_m": 1e6, "time_limit_s": seconds + 1.0}, **kw)
    env.reset(seed=seed)
    n_settle, still = int(round(SETTLE_S / env.dt)), np.zeros(2, np.float32)
    a = np.stack([v / rob.max_speed, om / rob.max_yaw_rate], axis=1).astype(np.float32)

    def action_of(i: int) -> tuple[np.ndarray, None]:
        k = int((i - n_settle) * env.dt * rate_hz)
        return (still if k < 0 else a[min(k, len(a) - 1)]), None

    attrs = {"speed": float(np.abs(v).mean()), "seed": seed, "motion": "replay",
             "robot": "rover", "variant": variant or "jackal"}
    return _record(env, layout, seconds, action_of, attrs,
                   f"replay with seed {seed} on {material!r}")


def _record(env, layout: TerrainLayout, seconds: float, action_of, attrs: dict,
            what: str) -> dict:
    """Step ``env`` (reset) for ``seconds`` with ``action_of(step) -> (action, 6-D command or
    None: the rover's own commanded vx and wz)`` and close it: the dataset run dict of the
    streams after the settle, ``attrs`` with the episode's termination; a ValueError naming
    ``what`` when nothing was recorded."""
    classes = layout.classes
    channels, rate = env.sensor_channels, env.sensor_rate_hz
    streams: dict[str, list] = {"sensors": [], "terrain": [], "labels": [], "command": []}
    n_settle = int(round(SETTLE_S / env.dt))
    info: dict = {"termination": None}
    for i in range(int(round(seconds / env.dt))):
        action, cmd6 = action_of(i)
        _, _, term, trunc, info = env.step(action)
        if i >= n_settle:
            pos = env._substep_positions()
            ids = env.arena.material_id_at(pos[:, 0], pos[:, 1])
            names = env.arena.material_names
            glob = np.array([classes.index(names[k]) if k >= 0 else -1 for k in ids])
            keep = glob >= 0
            s = info["sensors"][keep]
            streams["sensors"].append(s)
            streams["terrain"].append(glob[keep])
            streams["labels"].append(env.arena.label_table[ids[keep]])
            if cmd6 is None:
                ch = env.sensor_channels
                c = np.zeros((len(s), 6), np.float32)
                c[:, 0], c[:, 5] = s[:, ch.index("cmd_vx")], s[:, ch.index("cmd_wz")]
            else:
                c = np.broadcast_to(cmd6, (len(s), 6))
            streams["command"].append(c)
        if term or trunc:
            break
    env.close()
    if not streams["sensors"]:
        raise ValueError(f"{what} recorded nothing: it ended ({info['termination']}) within "
                         f"the {SETTLE_S:g} s settle")
    return {**{k: np.concatenate(v) for k, v in streams.items()},
            "attrs": {**attrs, "termination": info["termination"]}, "_channels": channels,
            "_rate": rate}


def collect(robot: str, layout: str | dict, speeds: Sequence[float], runs: int, seconds: float,
            out: str | Path, seed: int = 0, motions: Sequence[str] = ("forward",),
            progress: bool = True, variant: str | None = None, force: bool = False,
            gait=None) -> Path:
    """Record ``runs`` runs per (speed, motion) and write them to ``out`` (HDF5).

    ``variant`` picks the rover model (``"jackal"`` default, ``"small"``: paper 001's size).
    ``gait``: the quadruped's gait setting for every run (:func:`record_run`; None: the
    default trot; the meta then holds it under ``gait``).
    ``out`` is checked before the first run (``terrain_env.utils.outputs``; ``force``
    writes over a file of another kind).
    """
    speeds = check_collection(robot, speeds, runs, seconds, seed, variant, gait)
    setting = check_gait(robot, gait)
    bad = [m for m in motions if m not in MOTIONS]
    if bad or not motions:
        raise ValueError(f"unknown motion(s) {bad or motions!r}; allowed: {list(MOTIONS)}")
    check_outputs([Output(Path(out), "hdf5", "out")], force=force, hint="force=True")
    lay = _layout_for_collection(layout)
    jobs = [(s, m, r) for s in speeds for m in motions for r in range(runs)]
    if seed + len(jobs) - 1 > MAX_SEED:
        raise ValueError(f"seeds {seed}..{seed + len(jobs) - 1} of the {len(jobs)} runs pass "
                         f"{MAX_SEED}; start lower")
    recs = []
    for k, (speed, motion, _) in enumerate(tqdm(jobs, desc=f"collect {robot}",
                                                disable=not progress)):
        rec = record_run(robot, lay, float(speed), seconds, seed + k, motion, variant, setting)
        rec["attrs"].update(run_id=k, layout=layout if isinstance(layout, str) else "custom")
        recs.append(rec)
    meta = {"sample_rate_hz": recs[0]["_rate"], "channels": list(recs[0]["_channels"]),
            "classes": list(lay.classes), "robot": robot, "layout": lay.to_spec(),
            "variant": variant,
            "software_version": terrain_env.__version__, "seed": seed,
            "label_names": ["roughness", "slippage", "softness", "slope"]}
    if setting is not None:
        meta["gait"] = setting
    for r in recs:
        del r["_channels"], r["_rate"]
    out = Path(out)
    write_dataset(out, recs, meta)
    return out
