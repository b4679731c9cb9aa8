"""Task ``traverse``: drive a course to its end along a winding lane, cheaply and smoothly.

Per control step (terms land in ``info`` as ``reward_<term>``, sum = reward)::

    progress  = dx                                   along the course (m)
    vibration = -w_vib   * sum_sub |a - a_avg|^2 dt  a_avg: 0.1 s causal moving average
    energy    = -w_en    * (sum |tau w| dt + P_load dt)   with a fixed on-board load
    slip      = -w_slip  * slip distance             wheel rim speed vs ground speed (m)
    lane      = -w_lane  * e_y^2 dt                  offset from the lane centre
    failure   = -penalty on a failure (lane lost, tipped over, left the arena, physics error)

Why these weights: with equal weights one speed (~2 m/s) is near-best on every material but
ice; these make the best speed differ by terrain (concrete 2.0, sand 0.8, gravel 0.4 m/s), so
knowing the ground can pay (docs/results/2026-12-13-rover-speed-table.md has the grid search).

The lane is ``y = A sin(2 pi x / wavelength)``; the rover's lane assist
(:mod:`terrain_env.robots.rover.drive`) steers onto it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from terrain_env.tasks.base import check_config, config_from_any
from terrain_env.utils.quaternion import yaw_of


@dataclass(frozen=True)
class TraverseConfig:
    """Weights and limits of the traverse task."""

    vibration_weight: float = 0.03
    energy_weight: float = 0.003
    load_power_w: float = 40.0
    slip_weight: float = 1.0
    lane_weight: float = 1.0
    failure_penalty: float = 10.0
    lane_amplitude_m: float = 0.15
    lane_wavelength_m: float = 4.0
    max_lane_offset_m: float = 0.5
    max_tilt_deg: float = 45.0
    vibration_window_s: float = 0.1
    finish_margin_m: float = 0.3
    time_limit_s: float = 120.0  # truncation: even the slowest scheduled speed finishes a preset

    def __post_init__(self) -> None:
        # the lane's wavelength divides, the time limit sets the episode
        check_config(self, "traverse", positive=("lane_wavelength_m", "time_limit_s"))

    @classmethod
    def from_any(cls, cfg: TraverseConfig | dict | None) -> TraverseConfig:
        """Accept a config, a dict of overrides (unknown keys named), or None."""
        return config_from_any(cls, cfg, "traverse")


def lane_errors(cfg: TraverseConfig, x: float, y: float, yaw: float) -> tuple[float, float]:
    """Lateral offset e_y (m, + = left of the lane) and heading error (rad); scalar math."""
    k = 2 * math.pi / cfg.lane_wavelength_m
    yc = cfg.lane_amplitude_m * math.sin(k * x)
    psi = math.atan(cfg.lane_amplitude_m * k * math.cos(k * x))
    return float(y) - yc, math.atan2(math.sin(yaw - psi), math.cos(yaw - psi))


def lane_curvature(cfg: TraverseConfig, x: float) -> float:
    """Signed curvature (1/m) of the lane centre at x: the feed-forward of the steering law."""
    k = 2 * math.pi / cfg.lane_wavelength_m
    d1 = cfg.lane_amplitude_m * k * math.cos(k * x)
    d2 = -cfg.lane_amplitude_m * k * k * math.sin(k * x)
    return d2 / (1 + d1 * d1) ** 1.5


class VibrationMeter:
    """Sum of |a - a_avg|^2 dt over a block; a_avg is a causal moving average of ``window``
    samples carried across blocks (started from the reading at reset, not from zero)."""

    def __init__(self, window: int):
        self.window = max(int(window), 1)
        self.history = np.zeros((self.window, 3))  # ring buffer of the last `window` samples
        self._head = 0  # index of the oldest sample in `history`

    def reset(self, acc0: np.ndarray | None = None) -> None:
        self.history = np.tile(np.zeros(3) if acc0 is None else acc0, (self.window, 1))
        self._head = 0

    def __call__(self, acc: np.ndarray, dt: float) -> float:
        cost, self._head = _vibration(acc, self.history, self._head)
        return cost * dt


@njit(cache=True)
def _vibration(acc, history, head):
    """Push each sample of ``acc`` into the ring buffer and sum |a - mean(buffer)|^2."""
    w = history.shape[0]
    total = 0.0
    for i in range(acc.shape[0]):
        for a in range(3):
            history[head, a] = acc[i, a]
        head = (head + 1) % w
        for a in range(3):
            m = 0.0
            for j in range(w):
                m += history[j, a]
            d = acc[i, a] - m / w
            total += d * d
    return total, head


TERMS = ("progress", "vibration", "energy", "slip", "lane", "failure")
#: reward term -> meaning (the env docstring's reward table)
TERM_DOCS = {
    "progress": "metres gained along the course",
    "vibration": "-w_vib x sum of squared high-passed acceleration x dt",
    "energy": "-w_en x (wheel motor work + on-board load x dt), J",
    "slip": "-w_slip x wheel slip distance, m",
    "lane": "-w_lane x lane offset^2 x dt",
    "failure": "-penalty when the lane is lost, the rover tips or leaves the arena",
}
TERMINATIONS = ("finished", "off_arena", "tipped", "lane_lost")


class TraverseTask:
    """The ``traverse`` task on a ``RoverEnv`` (see the module docstring for the reward)."""

    name: ClassVar[str] = "traverse"
    terms: ClassVar[tuple[str, ...]] = TERMS
    failure_term: ClassVar[str] = "failure"

    def __init__(self, config: TraverseConfig | dict | None = None):
        self.config = TraverseConfig.from_any(config)
        self.lane = (0.0, 0.0)  # (lateral offset m, heading error rad) of the current state
        self.slip_speed = 0.0  # m/s, mean |rim speed - ground speed| over the last step
        self._vib: VibrationMeter | None = None

    def course_progress(self, x: float) -> float:
        """Fraction of the course done at position ``x``."""
        return (x - self._x_start) / self._span

    def _lane_now(self, env: Any) -> tuple[float, float]:
        q = env.data.qpos
        return lane_errors(self.config, q[0], q[1], yaw_of(q[3], q[4], q[5], q[6]))

    def initialize_episode(self, env: Any, rng: np.random.Generator) -> None:
        x0, x1 = float(env.arena.bounds[0]), float(env.arena.bounds[1])
        self._course_end = x1 - self.config.finish_margin_m
        self._x_start, self._span = x0, x1 - x0
        window = round(self.config.vibration_window_s * env.sensor_rate_hz)
        if self._vib is None or self._vib.window != max(int(window), 1):
            self._vib = VibrationMeter(window)
        self._vib.reset(env.data.sensordata[env.acc_cols])
        self.slip_speed = 0.0
        self.lane = self._lane_now(env)

    def before_step(self, env: Any, action: np.ndarray) -> None:
        self._x_before = float(env.data.qpos[0])

    def after_step(self, env: Any, ok: bool, rng: np.random.Generator) -> None:
        self._ok = ok
        self.lane = self._lane_now(env) if ok else (0.0, 0.0)
        self.slip_speed = env.wheel_slip_sum / env.frame_skip if ok else 0.0

    def should_terminate(self, env: Any) -> str | None:
        d, cfg = env.data, self.config
        x0, x1, y0, y1 = env.arena.bounds
        x, y = d.qpos[0], d.qpos[1]
        if x >= self._course_end:
            return "finished"
        if not (x0 <= x <= x1 and y0 <= y <= y1) or d.qpos[2] < -0.5:
            return "off_arena"
        if env.chassis_up_z() < np.cos(np.radians(cfg.max_tilt_deg)):
            return "tipped"
        if abs(self.lane[0]) > cfg.max_lane_offset_m:
            return "lane_lost"
        return None

    def reward_terms(self, env: Any, failed: bool) -> dict[str, float]:
        cfg, dt, sub_dt = self.config, env.dt, env.model.opt.timestep
        vib = self._vib(env.raw_block[:, env.acc_cols], sub_dt)
        return {
            "progress": float(env.data.qpos[0]) - self._x_before if self._ok else 0.0,
            "vibration": -cfg.vibration_weight * vib,
            "energy": -cfg.energy_weight * (env.wheel_power_sum * sub_dt
                                            + cfg.load_power_w * dt),
            "slip": -cfg.slip_weight * env.wheel_slip_sum * sub_dt,
            "lane": -cfg.lane_weight * self.lane[0] ** 2 * dt,
            "failure": -cfg.failure_penalty if failed else 0.0,
        }
