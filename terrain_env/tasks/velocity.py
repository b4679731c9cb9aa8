"""Task ``velocity``: track a commanded trunk velocity across the layout without falling.

Per control step of ``dt`` seconds (terms land in ``info`` as ``reward_<term>``, sum = reward)::

    tracking  = w_track * exp(-|v_xy - c_xy|^2 / sigma_v^2) * dt   heading-frame velocity
    yaw       = w_yaw   * exp(-(w_z - c_wz)^2 / sigma_w^2) * dt
    slip      = -w_slip * slip distance of feet in contact (m, sum over feet and substeps)
    energy    = -w_energy * sum |tau qdot| dt (J)
    stability = -w_stab * (w_x^2 + w_y^2) dt                      trunk roll/pitch rates
    fall      = -fall_penalty when the trunk drops or tilts out of range

Why this shape: tracking rewards speed up to the command, so crawling loses; a fall costs the
penalty plus every tracking reward left in the episode, so a gait that falls on ice or trips
on bricks loses to a slower or higher-stepping one; slip and energy make the careful setting
cost something on easy ground. Together they make the best gait depend on the terrain
(docs/results/2026-12-13-quadruped-gait-table.md has the grid search that shows it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from terrain_env.tasks.base import check_config, config_from_any


@dataclass(frozen=True)
class VelocityConfig:
    """Weights, command distribution and limits of the velocity task."""

    tracking_weight: float = 1.0
    tracking_sigma: float = 0.25  # m/s
    yaw_weight: float = 0.5
    yaw_sigma: float = 0.5  # rad/s
    slip_weight: float = 0.5  # per metre of foot slip
    energy_weight: float = 0.002  # per joule
    stability_weight: float = 0.05
    fall_penalty: float = 20.0
    vx_range: tuple[float, float] = (0.3, 1.0)  # command, m/s, U(lo, hi)
    vy_range: tuple[float, float] = (0.0, 0.0)
    yaw_rate_range: tuple[float, float] = (0.0, 0.0)  # rad/s
    resample_s: float = 5.0  # a new command every resample_s seconds
    min_height_frac: float = 0.5  # fall: trunk above the lowest foot < frac x standing height
    max_tilt_deg: float = 50.0  # fall: trunk tilt beyond this
    contact_force_n: float = 5.0  # foot counts as in contact above this normal force
    # a fixed horizon: the task pays per second, so an episode that ended at the course's end
    # would pay a slow robot more; presets are long enough not to be finished in 30 s
    time_limit_s: float = 30.0

    def __post_init__(self) -> None:
        # the sigmas divide, the resample period and time limit set the schedule
        check_config(self, "velocity", positive=("tracking_sigma", "yaw_sigma", "resample_s",
                                                 "time_limit_s"),
                     ranges=("vx_range", "vy_range", "yaw_rate_range"))

    @classmethod
    def from_any(cls, cfg: VelocityConfig | dict | None) -> VelocityConfig:
        """Accept a config, a dict of overrides (unknown keys named), or None."""
        return config_from_any(cls, cfg, "velocity")


TERMS = ("tracking", "yaw", "slip", "energy", "stability", "fall")
#: reward term -> meaning (the env docstring's reward table)
TERM_DOCS = {
    "tracking": "w_track x exp(-e_v^2 / sigma_v^2) x dt, e_v: heading-frame velocity error",
    "yaw": "w_yaw x exp(-(w_z - c_wz)^2 / sigma_w^2) x dt",
    "slip": "-w_slip x slip distance of the feet in contact, m",
    "energy": "-w_energy x motor work (sum of abs(tau qdot) dt), J",
    "stability": "-w_stab x (w_x^2 + w_y^2) x dt, trunk roll and pitch rates",
    "fall": "-fall_penalty when the trunk drops or tilts out of range or leaves the arena",
}
TERMINATIONS = ("finished", "off_arena", "tilted", "fell_low")
FINISH_MARGIN_M = 0.3  # the course counts as done this close to the arena's far end


class VelocityTask:
    """The ``velocity`` task on a ``QuadrupedEnv``: command schedule, reward, falls."""

    name: ClassVar[str] = "velocity"
    terms: ClassVar[tuple[str, ...]] = TERMS
    failure_term: ClassVar[str] = "fall"

    def __init__(self, config: VelocityConfig | dict | None = None) -> None:
        self.config = VelocityConfig.from_any(config)
        self.command = np.zeros(6)  # (vx, vy, vz, wx, wy, wz), heading frame
        self.time = 0.0
        self.slip_m = 0.0  # foot slip distance over the last step, m
        self._next_resample = 0.0

    def update_command(self, t: float, rng: np.random.Generator) -> bool:
        """Resample the command when ``t`` reaches the next resample time; True if it did."""
        if t + 1e-9 < self._next_resample:
            return False
        c = self.config
        self.command = np.array([rng.uniform(*c.vx_range), rng.uniform(*c.vy_range), 0.0,
                                 0.0, 0.0, rng.uniform(*c.yaw_rate_range)])
        self._next_resample = t + c.resample_s
        return True

    def initialize_episode(self, env: Any, rng: np.random.Generator) -> None:
        self.time, self.slip_m, self._next_resample = 0.0, 0.0, 0.0
        self.update_command(0.0, rng)

    def before_step(self, env: Any, action: np.ndarray) -> None:
        pass

    def after_step(self, env: Any, ok: bool, rng: np.random.Generator) -> None:
        """Measure the step against the command it ran under, then advance the schedule."""
        sub_dt = env.model.opt.timestep
        self.time += env.dt
        self.slip_m = env.foot_slip_sum * sub_dt if ok else 0.0
        self._energy = env.joint_power_sum * sub_dt if ok else 0.0
        # gyro: trunk angular velocity in the trunk frame (noise-free, for the reward)
        v, w = (env.heading_velocity(), env.trunk_ang_vel) if ok else (np.zeros(2),
                                                                       np.zeros(3))
        cmd = self.command
        self._e_v = float((v[0] - cmd[0]) ** 2 + (v[1] - cmd[1]) ** 2)
        self._e_w = float((w[2] - cmd[5]) ** 2)
        self._tilt_rate2 = float(w[0] ** 2 + w[1] ** 2)
        self.update_command(self.time, rng)

    def should_terminate(self, env: Any) -> str | None:
        x, y, z = env.trunk_position()
        x0, x1, y0, y1 = env.arena_bounds
        if x >= x1 - FINISH_MARGIN_M and y0 <= y <= y1:
            return "finished"
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return "off_arena"
        c = self.config
        if env.trunk_up_z() < np.cos(np.radians(c.max_tilt_deg)):
            return "tilted"
        if z - env.lowest_foot_z() < c.min_height_frac * env.robot.standing_height:
            return "fell_low"
        return None

    def reward_terms(self, env: Any, failed: bool) -> dict[str, float]:
        c, dt = self.config, env.dt
        return {
            "tracking": c.tracking_weight * math.exp(-self._e_v / c.tracking_sigma**2) * dt,
            "yaw": c.yaw_weight * math.exp(-self._e_w / c.yaw_sigma**2) * dt,
            "slip": -c.slip_weight * self.slip_m,
            "energy": -c.energy_weight * self._energy,
            "stability": -c.stability_weight * self._tilt_rate2 * dt,
            "fall": -c.fall_penalty if failed else 0.0,
        }
