"""Trot generator: phase oscillator + cycloid swing + linear stance + leg IK -> joint targets.

Diagonal pairs (FL+RR, FR+RL) alternate with duty factor 0.5. What made it walk:
a cycloid fore-aft swing (a linear one lands the foot too fast and brakes the body), feet a few
cm behind the hips, 3 Hz steps. Two IMU feedbacks fix what open loop cannot: heading (an
open-loop trot drifts tens of degrees in 20 s on bricks) and trunk pitch/roll (on a 12 deg
slope the open-loop trot slides back and falls): an integral loop trims the leg lengths to keep
the trunk level. Foot targets stay in the trunk frame: placing them in the gravity frame makes
the trunk's pitch neutrally stable (it fell within 2 s).

``step_target`` gives one joint target per control step (IK of 4 feet in Python floats, cheaper
than numpy on 4 elements); the env holds it over the substeps, which walks as well as
interpolating (``step`` interpolates, for callers that want per-substep targets).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from terrain_env.robots.quadruped.kernels import trot_targets
from terrain_env.robots.quadruped.model import QuadrupedModel
from terrain_env.utils.quaternion import pitch_of, roll_of, yaw_of

LEG_PHASE = np.array([0.0, 0.5, 0.5, 0.0])  # FL, FR, RL, RR: trot


@dataclass(frozen=True)
class GaitCommand:
    """One command to the trot generator (SI units)."""

    vx: float = 0.0  # forward speed, m/s
    vy: float = 0.0  # lateral speed, m/s
    yaw_rate: float = 0.0  # rad/s
    step_freq: float = 3.0  # steps (full cycles) per second, Hz
    step_height: float = 0.07  # swing apex above stance, m
    body_height: float | None = None  # trunk height, m; None: the robot's standing height
    stance_width: float = 0.0  # extra lateral foot offset, m (outwards)


# Range of each GaitCommand field that a normalised action in [-1, 1] maps onto.
GAIT_RANGES: dict[str, tuple[float, float]] = {
    "vx": (-0.6, 1.2),
    "vy": (-0.4, 0.4),
    "yaw_rate": (-1.5, 1.5),
    "step_freq": (2.0, 4.0),
    "step_height": (0.03, 0.12),
    "body_height": (0.26, 0.33),
}
GAIT_ACTION_FIELDS: tuple[str, ...] = tuple(GAIT_RANGES)


_LO = [lo for lo, _ in GAIT_RANGES.values()]
_SPAN = [hi - lo for lo, hi in GAIT_RANGES.values()]
_SCALED = [n in ("vx", "vy", "step_height", "body_height") for n in GAIT_RANGES]


def command_from_action(action: np.ndarray, scale: float = 1.0) -> GaitCommand:
    """Map a normalised 6-vector (vx, vy, yaw rate, freq, step height, body height) to SI.

    ``scale`` stretches lengths and speeds for robots of another size (1 = ours).
    """
    # plain floats: six values per control step, numpy's per-call cost dominated
    v = [lo + (min(max(x, -1.0), 1.0) + 1.0) * 0.5 * span
         for x, lo, span in zip(np.asarray(action, dtype=float).tolist(), _LO, _SPAN,
                                strict=True)]
    if scale != 1.0:
        v = [x * scale if sc else x for x, sc in zip(v, _SCALED, strict=True)]
    return GaitCommand(*v)


def action_from_command(cmd: GaitCommand, scale: float = 1.0) -> np.ndarray:
    """Inverse of ``command_from_action`` (for scripted policies that think in SI units)."""
    out = np.zeros(len(GAIT_RANGES), dtype=np.float32)
    for k, (name, (lo, hi)) in enumerate(GAIT_RANGES.items()):
        v = getattr(cmd, name)
        if v is None:
            v = 0.295
        if name in ("vx", "vy", "step_height", "body_height"):
            v = v / scale
        out[k] = 2.0 * (v - lo) / (hi - lo) - 1.0
    return np.clip(out, -1.0, 1.0)


class TrotGenerator:
    """Stateful trot: call ``reset`` at episode start, then ``step`` once per control step."""

    def __init__(
        self,
        robot: QuadrupedModel,
        foot_x: float = -0.05,
        yaw_gain: float = 1.5,
        level_gains: tuple[float, float] = (0.0, 1.0),
        duty: float = 0.5,
        smoothing_s: float = 0.25,
    ) -> None:
        self.robot = robot
        self.foot_x = foot_x
        self.yaw_gain = yaw_gain
        self.level_kp, self.level_ki = level_gains
        self.duty = duty
        self.smoothing_s = smoothing_s
        g = robot.kinematics.geometry
        self._hip_xy = g.hip[:, :2] + np.stack((np.zeros(4), g.thigh[:, 1]), axis=1)
        self._nom_x = self._hip_xy[:, 0] + foot_x
        self._side = np.sign(self._hip_xy[:, 1])
        self._radius = float(np.mean(robot.model.geom_size[robot.foot_geom_ids, 0]))
        ctrl = robot.model.actuator_ctrlrange[robot.actuator_ids]
        self._lo, self._hi = ctrl[:, 0].copy(), ctrl[:, 1].copy()
        self.reset()

    def reset(self, yaw: float = 0.0) -> None:
        """Zero the phase and the integrators; hold the current heading."""
        self.phase = 0.0
        self.heading = yaw
        self._level_int = np.zeros(2)  # integrated (roll, pitch) trims
        self._last_q: np.ndarray | None = None
        self._filtered: tuple[float, ...] | None = None
        self.yaw_rate_cmd = 0.0  # yaw rate actually commanded after heading feedback

    def foot_targets(self, cmd: GaitCommand, phase: float,
                     rp_trim: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """Foot targets ``[4, 3]`` in the trunk frame at oscillator ``phase`` in [0, 1).

        The vectorised reference of what ``step_target`` computes leg by leg (for plots and
        tests); ``rp_trim`` are the roll/pitch leg-length trims in rad.
        """
        height = self.robot.standing_height if cmd.body_height is None else cmd.body_height
        w = self.yaw_rate_cmd
        nom_x = self._nom_x
        nom_y = self._hip_xy[:, 1] + self._side * cmd.stance_width if cmd.stance_width else \
            self._hip_xy[:, 1]
        t_stance = self.duty / max(cmd.step_freq, 1e-3)
        ph = (phase + LEG_PHASE) % 1.0
        stance = ph < self.duty
        s_sw = (ph - self.duty) * (1.0 / (1.0 - self.duty))
        cos_sw = np.cos(2.0 * np.pi * s_sw)
        # stance: linear 0.5 -> -0.5; swing: cycloid -0.5 -> 0.5 (zero speed at both ends)
        u = np.where(stance, 0.5 - ph * (1.0 / self.duty),
                     s_sw - np.sin(2.0 * np.pi * s_sw) * (0.5 / np.pi) - 0.5)
        lift = np.where(stance, 0.0, 0.5 * cmd.step_height * (1.0 - cos_sw))
        # trunk frame: the legs hold the trunk rigidly (that is what stabilises pitch and roll);
        # slow trims of the leg lengths level it on slopes.
        out = np.empty((4, 3))
        out[:, 0] = nom_x + u * ((cmd.vx - w * nom_y) * t_stance)
        out[:, 1] = nom_y + u * ((cmd.vy + w * nom_x) * t_stance)
        out[:, 2] = (lift - (height - self._radius) - out[:, 0] * math.sin(rp_trim[1])
                     + out[:, 1] * math.sin(rp_trim[0]))
        return out

    def _smooth(self, cmd: GaitCommand, duration: float) -> GaitCommand:
        """First-order low-pass of the command (time constant ``smoothing_s``).

        Why: a gait switch at a terrain border (or a jumpy RL action) changes step height,
        frequency and stride at once; unfiltered, the swing feet jump and the robot tipped
        over at the concrete -> snow border in 3 of 4 runs.
        """
        height = self.robot.standing_height if cmd.body_height is None else cmd.body_height
        new = (cmd.vx, cmd.vy, cmd.yaw_rate, cmd.step_freq, cmd.step_height, height,
               cmd.stance_width)
        if self._filtered is None or self.smoothing_s <= 0:
            self._filtered = new
        else:
            k = duration / (self.smoothing_s + duration)
            self._filtered = tuple(f + k * (n - f) for f, n in zip(self._filtered, new,
                                                                   strict=True))
        return GaitCommand(*self._filtered)

    def step_target(self, cmd: GaitCommand, quat: np.ndarray, duration: float) -> np.ndarray:
        """Advance the oscillator by ``duration`` s; joint targets ``[12]`` for its end.

        ``quat`` is the trunk orientation from the IMU (w, x, y, z). Holding this target over
        a 20 ms control step walks as well as interpolating it (tested), and costs one IK call.
        """
        cmd = self._smooth(cmd, duration)
        w, x, y, z = quat.tolist() if isinstance(quat, np.ndarray) else (float(v) for v in quat)
        roll, pitch, yaw = roll_of(w, x, y, z), pitch_of(w, x, y, z), yaw_of(w, x, y, z)
        self.heading += cmd.yaw_rate * duration
        err = (self.heading - yaw + math.pi) % (2.0 * math.pi) - math.pi
        self.yaw_rate_cmd = min(2.0, max(-2.0, cmd.yaw_rate + self.yaw_gain * err))
        li = self._level_int
        li[0] = min(0.35, max(-0.35, li[0] + self.level_ki * roll * duration))
        li[1] = min(0.35, max(-0.35, li[1] + self.level_ki * pitch * duration))
        trim = (self.level_kp * roll + li[0], self.level_kp * pitch + li[1])
        self.phase = (self.phase + cmd.step_freq * duration) % 1.0
        return self._targets(cmd, trim)

    def _targets(self, cmd: GaitCommand, trim: tuple[float, float]) -> np.ndarray:
        """``foot_targets`` + IK + joint limits, compiled leg by leg (the gait-mode hot path)."""
        height = self.robot.standing_height if cmd.body_height is None else cmd.body_height
        c = (cmd.vx, cmd.vy, cmd.yaw_rate, cmd.step_freq, cmd.step_height, height,
             cmd.stance_width)
        out = np.empty(12)
        trot_targets(self.phase, LEG_PHASE, self.duty, np.array(c), self.yaw_rate_cmd,
                     math.sin(trim[0]), math.sin(trim[1]), self._nom_x, self._hip_xy[:, 1],
                     self._side, self._radius, self.robot.kinematics.leg_consts, self._lo,
                     self._hi, out)
        return out

    def step(self, cmd: GaitCommand, quat: np.ndarray, n_substeps: int, dt: float) -> np.ndarray:
        """Targets ``[n_substeps, 12]`` for a block of physics steps, linearly interpolated."""
        q_end = self.step_target(cmd, quat, n_substeps * dt)
        q_start = q_end if self._last_q is None else self._last_q
        self._last_q = q_end
        alpha = np.arange(1, n_substeps + 1, dtype=float)[:, None] / n_substeps
        return q_start + alpha * (q_end - q_start)

