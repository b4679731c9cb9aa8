"""Reactive blind controllers: speed (rover) or gait (quadruped) from the robot's own filtered
proprioception, with no terrain belief.

They answer the benchmark's sharpest question: does *knowing* the terrain pay beyond what a
robot can feel? Each reads only what a real robot has (IMU, encoders, motor torques, its own
commands), never the simulator's ground truth (``info["terrain"]``, ``"wheel_slip"``,
``"foot_slip"``, ``"position"``, ``"velocity"``).

Every signal is an *index*, scaled so that it reads about 1 on the harshest ground of the
benchmark's materials and 0 to 0.3 on smooth, hard floors; the gains are then all in the same
unit (m/s, or harshness, per unit index) and comparable. The scales were measured on the default
robots (the Jackal-like rover, the 12-DoF quadruped). Signals are low-pass filtered with one
time constant ``tau`` and act on the command as a linear law clipped to limits; all gains zero
is the constant controller, which :meth:`blind_params` gives exactly.

Why these signals and not raw vibration alone: vibration grows with speed on every ground, so a
law on raw vibration slows itself down on smooth ground too and closes a speed loop (slower ->
calmer -> faster) that can oscillate. The rover's roughness index is therefore a rate *per metre
travelled* and its load index a rolling-resistance *coefficient*, both nearly independent of
speed (terrain properties, not consequences of the command); the raw vibration term (what the
rover task's reward charges) is kept as a third input, stabilised by the filter and the env's
speed rate limit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numba import njit

from policies.scripted.quadruped import (
    GAIT_BOUNDS,
    GAIT_DOCS,
    GAIT_KEYS,
    GAIT_TABLE,
    GaitSetting,
    _table_setting,
)
from policies.scripted.rover import (
    SPEED_LOW,
    _drive,
    blind_speed,
    clip_speed,
    load_speed_table,
    top_of,
)
from policies.scripted.space import Param, ParamSpace, TunableController
from terrain_env.robots.rover import MAX_SPEED

G = 9.80665  # m/s^2
TAU_BOUNDS = (0.05, 5.0)  # s, filter time constant (log scale)
GAIN_MAX = 3.0  # m/s per unit index: above the speed range, so one index alone can reach v_min


def _alpha(dt: float, tau: float) -> float:
    """Discrete first-order low-pass weight for a step of ``dt`` and time constant ``tau``."""
    return 1.0 - math.exp(-dt / tau)


def _cols(channels: Sequence[str], names: Sequence[str]) -> np.ndarray:
    return np.array([channels.index(n) for n in names], np.int64)


# -- rover -------------------------------------------------------------------------------------
#: index scales (the value that reads as 1), measured on single-material courses at 0.4-2 m/s
VIB_REF = 4.0  # m/s^2 RMS about the step mean: uneven bricks at 2 m/s (concrete 0.5-1.2)
ROUGH_REF = 0.6  # rad/m of roll/pitch rate per metre: gravel, bricks (concrete ~0.05)
LOAD_REF = 0.25  # rolling-resistance coefficient: sand at 0.4-2 m/s (concrete ~0.02)
STALL_SPEED = 0.6  # m/s: below it the soft wheel servo (torque <= kv x target wheel speed)
# cannot push out of sand or over brick edges, and the rover stalls (default v_min)
ROUGH_FLOOR = 0.3  # m/s: odometry speed below which roughness is taken per 0.3 m (at rest)
WHEELS = ("FL", "FR", "RL", "RR")


def _rover_mechanics(env) -> tuple[float, float]:
    """(mass, kg; wheel bearing drag, N m s/rad): robot constants a rover team knows (weighed,
    and the no-load drag measured with the wheels off the ground), read from its model."""
    import mujoco

    model = env.unwrapped.model
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "wheel_FL")
    if body < 0 or joint < 0:
        raise ValueError("the reactive rover needs a model with a 'chassis' body and a "
                         "'wheel_FL' joint (the rover variants' names)")
    return float(model.body_subtreemass[body]), float(model.dof_damping[model.jnt_dofadr[joint]])


@njit(cache=True)
def _rover_stats(s, acc, rate, wvel, trq):  # pragma: no cover - compiled
    """(acc RMS about the step mean, roll/pitch rate RMS, mean wheel speed, mean wheel torque,
    mean forward specific force) of one sensor block; one pass, no temporaries."""
    n = s.shape[0]
    var = 0.0
    fx = 0.0
    for k in range(acc.size):
        c = acc[k]
        m = 0.0
        for i in range(n):
            m += s[i, c]
        m /= n
        if k == 0:
            fx = m
        for i in range(n):
            e = s[i, c] - m
            var += e * e
    r2 = 0.0
    for c in rate:
        for i in range(n):
            r2 += s[i, c] * s[i, c]
    w = 0.0
    for c in wvel:
        for i in range(n):
            w += s[i, c]
    tq = 0.0
    for c in trq:
        for i in range(n):
            tq += s[i, c]
    return (np.sqrt(var / n), np.sqrt(r2 / (rate.size * n)), w / (wvel.size * n),
            tq / (trq.size * n), fx)


class RoverReactive(TunableController):
    """Blind, closed loop: commanded speed from filtered vibration, roughness and load.

    Per control step, from the step's sensor block (``n`` samples):

    * ``vib``: RMS of the accelerometer about its step mean, m/s^2, / ``VIB_REF``;
    * ``rough``: RMS roll/pitch rate over odometry speed, rad/m, / ``ROUGH_REF`` (bumps felt per
      metre, so nearly speed-free);
    * ``load``: rolling-resistance coefficient, drive force minus what the IMU's forward
      specific force explains (inertia and grade: m f_x), over the weight:
      ``(sum(tau - b w) / r - m f_x) / (m g)``, / ``LOAD_REF``. In this simulator the wheel
      speed servo is proportional, so the wheel-odometry droop below the command is this same
      load (droop = tau r / kv); the torque reads it with less noise.

    Each index is clipped at 0, low-pass filtered (time constant ``tau``) and the speed is
    ``clip(v_max - k_vib vib - k_rough rough - k_load load, min(v_min, v_max), v_max)``; the
    env rate-limits the commanded speed on top. Slip proper (rim speed against ground speed) is
    not observable without a ground-speed sensor; soft, slippy ground shows as load here.
    """

    name, robot, uses_belief = "reactive", "rover", False
    doc = "speed from its own filtered vibration, roughness and load signals (blind)"

    @classmethod
    def space(cls, classes: Sequence[str] = (), top_speed: float | None = None) -> ParamSpace:
        top = top_of(top_speed)
        return ParamSpace((
            Param("v_max", SPEED_LOW, top, doc="speed on smooth, easy ground, m/s"),
            Param("v_min", SPEED_LOW, top,
                  doc="slowest speed, m/s (taken as v_max when above it)"),
            Param("k_vib", 0.0, GAIN_MAX, doc="m/s off per unit vibration index "
                                              f"(acc RMS / {VIB_REF:g} m/s^2)"),
            Param("k_rough", 0.0, GAIN_MAX, doc="m/s off per unit roughness index "
                                                f"(roll/pitch rate per metre / {ROUGH_REF:g} "
                                                "rad/m)"),
            Param("k_load", 0.0, GAIN_MAX, doc="m/s off per unit load index (rolling-"
                                               f"resistance coefficient / {LOAD_REF:g})"),
            Param("tau", *TAU_BOUNDS, log=True, doc="signal filter time constant, s"),
        ))

    @classmethod
    def default_params(cls, classes: Sequence[str] = (),
                       materials: Sequence[str] | None = None,
                       top_speed: float | None = None) -> dict[str, float]:
        """Hand-set gains (roughness first: it separates the materials best); ``v_max`` the
        table's speed for the course's easiest material, since the law only slows down from it
        (``v_max`` at the blind speed scored 6.1 against the constant's 13.7 on
        ``sarcevic2023``); ``v_min`` the blind speed capped at ``STALL_SPEED``."""
        table = load_speed_table()
        speeds = table["speeds"]
        known = [speeds[m] for m in (materials or ()) if m in speeds]
        v_max = clip_speed(max(known) if known else MAX_SPEED, top_speed)
        v_min = float(np.clip(min(blind_speed(table, materials), STALL_SPEED), SPEED_LOW, v_max))
        return {"v_max": v_max, "v_min": v_min, "k_vib": 0.4, "k_rough": 2.0, "k_load": 0.4,
                "tau": 0.3}

    @classmethod
    def blind_params(cls, constant: Mapping[str, float],
                     classes: Sequence[str] = ()) -> dict[str, float]:
        v = float(constant["speed"])
        return {"v_max": v, "v_min": SPEED_LOW, "k_vib": 0.0, "k_rough": 0.0, "k_load": 0.0,
                "tau": 0.3}

    def __init__(self, params: Mapping[str, float], env) -> None:
        base = env.unwrapped
        ch = list(base.sensor_channels)
        self._acc = _cols(ch, [f"acc_{a}" for a in "xyz"])  # acc_x first: forward
        self._rate = _cols(ch, ["gyro_x", "gyro_y"])
        self._wvel = _cols(ch, [f"wheel_vel_{w}" for w in WHEELS])
        self._trq = _cols(ch, [f"torque_{w}" for w in WHEELS])
        self.drive = _drive(env)
        self.radius = float(base.robot.wheel_radius)
        self.mass, self.drag = _rover_mechanics(env)
        self.v_max = float(params["v_max"])
        self.v_min = min(float(params["v_min"]), self.v_max)
        self.gains = (float(params["k_vib"]), float(params["k_rough"]), float(params["k_load"]))
        self.alpha = _alpha(float(base.dt), float(params["tau"]))
        self.state = [0.0, 0.0, 0.0]  # filtered vib, rough, load indices (start: smooth)
        self.speed = self.v_max  # the last commanded target, m/s

    def indices(self, s: np.ndarray) -> tuple[float, float, float]:
        """The step's raw (unfiltered) vibration, roughness and load indices."""
        vib, rate, omega, torque, fx = _rover_stats(s, self._acc, self._rate, self._wvel,
                                                    self._trq)
        force = 4.0 * (torque - self.drag * omega) / self.radius
        c_rr = (force - self.mass * fx) / (self.mass * G)
        return (vib / VIB_REF, rate / max(omega * self.radius, ROUGH_FLOOR) / ROUGH_REF,
                c_rr / LOAD_REF)

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        x, al = self.state, self.alpha
        for i, u in enumerate(self.indices(info["sensors"])):
            if u == u:  # a NaN reading (a physics error) leaves the filter where it was
                x[i] += al * (max(u, 0.0) - x[i])
        kv, kr, kl = self.gains
        target = self.v_max - (kv * x[0] + kr * x[1] + kl * x[2])
        self.speed = min(max(target, self.v_min), self.v_max)
        return np.array([self.speed / self.drive, 0.0], np.float32)


# -- quadruped ---------------------------------------------------------------------------------
#: index calibration (reads 0 at the first value, 1 at the second), measured at the blind gait
#: (speed factor 1.2, 0.04 m, 4 Hz) on concrete and on uneven bricks / snow
RATE_REF = (0.15, 0.57)  # rad/s, trunk roll/pitch rate RMS (trot rocking .. bricks)
SLIP_REF = (0.10, 0.22)  # m/s, stance-foot velocity spread (concrete .. snow, sand, grass)
EFFORT_REF = (3.2, 4.2)  # N m, joint torque RMS (flat .. bricks)
SLOW_MAX = 1.0  # speed factor off per unit harshness
LIFT_MAX = 0.08  # m of extra step height per unit harshness
LEGS = ("FL", "FR", "RL", "RR")


def _index(value: float, ref: tuple[float, float]) -> float:
    return (value - ref[0]) / (ref[1] - ref[0])


@njit(cache=True)
def _quadruped_stats(s, rate, torque, force, vx, vy, contact_n):  # pragma: no cover - compiled
    """(roll/pitch rate RMS, joint torque RMS, stance-foot velocity spread; NaN when no foot
    is down) of one sensor block."""
    n = s.shape[0]
    r2 = 0.0
    for c in rate:
        for i in range(n):
            r2 += s[i, c] * s[i, c]
    t2 = 0.0
    for c in torque:
        for i in range(n):
            t2 += s[i, c] * s[i, c]
    dev = 0.0
    k = 0
    for i in range(n):
        m, sx, sy, sxx = 0, 0.0, 0.0, 0.0
        for f in range(force.size):
            if s[i, force[f]] > contact_n:
                x, y = s[i, vx[f]], s[i, vy[f]]
                m += 1
                sx += x
                sy += y
                sxx += x * x + y * y
        if m > 0:
            dev += sxx - (sx * sx + sy * sy) / m
            k += m
    slip = np.sqrt(max(dev, 0.0) / k) if k > 0 else np.nan
    return np.sqrt(r2 / (rate.size * n)), np.sqrt(t2 / (torque.size * n)), slip


class QuadrupedReactive(TunableController):
    """Blind, closed loop: a base trot slowed and lifted by filtered rocking, slip and effort.

    Per control step, from the step's sensor block:

    * ``rate``: trunk roll/pitch rate RMS (gyro), rad/s: tripping and rocking on rough ground;
    * ``slip``: RMS spread of the stance feet's horizontal velocities (encoder foot velocities
      of the feet whose force is above the task's contact threshold) about their mean, m/s:
      feet on firm ground move together under the trunk, slipping ones do not;
    * ``effort``: joint torque RMS, N m: pushing through soft ground, climbing, stumbling.

    Each becomes an index (``*_REF``: 0 on flat ground at the blind gait, 1 on the harsh one),
    clipped at 0 and low-pass filtered (``tau``); their weighted sum is the harshness ``h =
    k_rate rate + k_slip slip + k_effort effort``. The gait: speed factor ``speed_factor - slow
    h``, step height ``step_height + lift h`` (both clipped to ``GAIT_BOUNDS``), step frequency
    fixed. Slowing and lifting are separate gains because they pay differently: on a course
    with a fixed horizon, slowing on rough ground keeps the robot there longer, while a higher
    step on rough ground alone stops the tripping (measured on ``fusion2025``). Slowing calms
    the rocking, so the filter keeps the loop from chasing its own effect.
    """

    name, robot, uses_belief = "reactive", "quadruped", False
    doc = "base gait slowed and lifted by its own filtered rocking, slip and effort (blind)"

    @classmethod
    def space(cls, classes: Sequence[str] = (), top_speed: float | None = None) -> ParamSpace:
        base = [Param(k, *GAIT_BOUNDS[k], doc=f"{GAIT_DOCS[k]} on easy ground")
                for k in GAIT_KEYS]
        return ParamSpace((
            *base,
            Param("k_rate", 0.0, 1.0, doc="harshness per unit rocking index (roll/pitch rate "
                                          f"RMS, {RATE_REF[0]:g} -> 0, {RATE_REF[1]:g} rad/s "
                                          "-> 1)"),
            Param("k_slip", 0.0, 1.0, doc="harshness per unit slip index (stance-foot velocity "
                                          f"spread, {SLIP_REF[0]:g} -> 0, {SLIP_REF[1]:g} m/s "
                                          "-> 1)"),
            Param("k_effort", 0.0, 1.0, doc="harshness per unit effort index (joint torque "
                                            f"RMS, {EFFORT_REF[0]:g} -> 0, {EFFORT_REF[1]:g} "
                                            "N m -> 1)"),
            Param("slow", 0.0, SLOW_MAX, doc="speed factor off per unit harshness"),
            Param("lift", 0.0, LIFT_MAX, doc="m of step height added per unit harshness"),
            Param("tau", *TAU_BOUNDS, log=True, doc="signal filter time constant, s"),
        ))

    @classmethod
    def default_params(cls, classes: Sequence[str] = (),
                       materials: Sequence[str] | None = None,
                       top_speed: float | None = None) -> dict[str, float]:
        """The table's blind gait, lifted (not slowed) on rocking and slip: slowing lost on
        ``fusion2025`` (it keeps the robot on the bricks), a 2 cm per unit lift won."""
        import json

        return {**_table_setting(json.loads(GAIT_TABLE.read_text())["blind"]),
                "k_rate": 1.0, "k_slip": 0.5, "k_effort": 0.0, "slow": 0.0, "lift": 0.02,
                "tau": 1.0}

    @classmethod
    def blind_params(cls, constant: Mapping[str, float],
                     classes: Sequence[str] = ()) -> dict[str, float]:
        out = {k: float(constant[k]) for k in GAIT_KEYS}
        out.update(k_rate=0.0, k_slip=0.0, k_effort=0.0, slow=0.0, lift=0.0, tau=1.0)
        return out

    def __init__(self, params: Mapping[str, float], env) -> None:
        base = env.unwrapped
        ch = list(base.sensor_channels)
        self._rate = _cols(ch, ["gyro_x", "gyro_y"])
        self._torque = _cols(ch, [c for c in ch if c.startswith("joint_torque_")])
        self._force = _cols(ch, [f"foot_force_{leg}" for leg in LEGS])
        self._vx = _cols(ch, [f"foot_vel_{leg}_x" for leg in LEGS])
        self._vy = _cols(ch, [f"foot_vel_{leg}_y" for leg in LEGS])
        self.contact_n = float(base.task_config.contact_force_n)
        self.base = GaitSetting(**{k: float(params[k]) for k in GAIT_KEYS})
        self.gains = (float(params["k_rate"]), float(params["k_slip"]),
                      float(params["k_effort"]))
        self.slow, self.lift = float(params["slow"]), float(params["lift"])
        self.alpha = _alpha(float(base.dt), float(params["tau"]))
        self.state = [0.0, 0.0, 0.0]  # filtered rate, slip, effort indices (start: flat)
        self.setting = self.base  # the gait of the last step

    def indices(self, s: np.ndarray) -> tuple[float, float, float]:
        """The step's raw (unfiltered) rocking, slip and effort indices (slip NaN, so the
        filter holds, when no foot is down: a stumble)."""
        rate, effort, slip = _quadruped_stats(s, self._rate, self._torque, self._force,
                                              self._vx, self._vy, self.contact_n)
        return _index(rate, RATE_REF), _index(slip, SLIP_REF), _index(effort, EFFORT_REF)

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        x, al = self.state, self.alpha
        for i, u in enumerate(self.indices(info["sensors"])):
            if u == u:  # a NaN reading (a physics error) leaves the filter where it was
                x[i] += al * (max(u, 0.0) - x[i])
        kr, ks, ke = self.gains
        h = kr * x[0] + ks * x[1] + ke * x[2]
        if h > 0.0 and (self.slow > 0.0 or self.lift > 0.0):
            b = self.base
            sf_lo, _ = GAIT_BOUNDS["speed_factor"]
            _, sh_hi = GAIT_BOUNDS["step_height"]
            self.setting = GaitSetting(speed_factor=max(b.speed_factor - self.slow * h, sf_lo),
                                       step_height=min(b.step_height + self.lift * h, sh_hi),
                                       step_freq=b.step_freq)
        else:
            self.setting = self.base
        return self.setting.action(info["command"])
