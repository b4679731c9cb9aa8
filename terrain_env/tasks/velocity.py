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
(docs/quadruped.md has the grid search that shows it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np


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

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            vals = np.atleast_1d(np.asarray(v, dtype=float))
            if not np.all(np.isfinite(vals)):
                raise ValueError(f"velocity config {f.name} must be finite, got {v!r}")
            if f.name.endswith("_range"):
                if vals.shape != (2,) or vals[0] > vals[1]:
                    raise ValueError(f"velocity config {f.name} must be (lo, hi), got {v!r}")
            elif np.any(vals < 0):
                raise ValueError(f"velocity config {f.name} must be >= 0, got {v!r}")
        if self.resample_s <= 0:
            raise ValueError(f"velocity config resample_s must be > 0, got {self.resample_s!r}")

    @classmethod
    def from_any(cls, cfg: VelocityConfig | dict | None) -> VelocityConfig:
        """Accept a config, a dict of overrides (unknown keys named), or None."""
        if cfg is None:
            return cls()
        if isinstance(cfg, cls):
            return cfg
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(cfg) - allowed)
        if unknown:
            raise ValueError(
                f"unknown velocity config key(s) {unknown}; allowed: {sorted(allowed)}")
        return cls(**cfg)


TERMS = ("tracking", "yaw", "slip", "energy", "stability", "fall")


class VelocityTask:
    """Command schedule and reward of the velocity task; stateless apart from the command."""

    def __init__(self, config: VelocityConfig) -> None:
        self.config = config
        self.command = np.zeros(6)  # (vx, vy, vz, wx, wy, wz), heading frame
        self._next_resample = 0.0

    def reset(self, rng: np.random.Generator) -> None:
        self._next_resample = 0.0
        self.update_command(0.0, rng)

    def update_command(self, t: float, rng: np.random.Generator) -> bool:
        """Resample the command when ``t`` reaches the next resample time; True if it did."""
        if t + 1e-9 < self._next_resample:
            return False
        c = self.config
        self.command = np.array([rng.uniform(*c.vx_range), rng.uniform(*c.vy_range), 0.0,
                                 0.0, 0.0, rng.uniform(*c.yaw_rate_range)])
        self._next_resample = t + c.resample_s
        return True

    def reward(
        self,
        v_heading: np.ndarray,  # [2] trunk velocity in the heading frame, m/s
        ang_vel: np.ndarray,  # [3] trunk angular velocity (trunk frame), rad/s
        slip_m: float,  # foot slip distance over the step, m
        energy_j: float,  # mechanical work of the motors over the step, J
        fell: bool,
        dt: float,
    ) -> tuple[float, dict[str, float]]:
        """Reward of one control step and its terms (they sum to the reward)."""
        c, cmd = self.config, self.command
        e_v = float((v_heading[0] - cmd[0]) ** 2 + (v_heading[1] - cmd[1]) ** 2)
        e_w = float((ang_vel[2] - cmd[5]) ** 2)
        terms = {
            "tracking": c.tracking_weight * math.exp(-e_v / c.tracking_sigma**2) * dt,
            "yaw": c.yaw_weight * math.exp(-e_w / c.yaw_sigma**2) * dt,
            "slip": -c.slip_weight * slip_m,
            "energy": -c.energy_weight * energy_j,
            "stability": -c.stability_weight * float(ang_vel[0] ** 2 + ang_vel[1] ** 2) * dt,
            "fall": -c.fall_penalty if fell else 0.0,
        }
        return float(sum(terms.values())), terms

    def fallen(self, trunk_z: float, lowest_foot_z: float, up_z: float,
               standing_height: float) -> str | None:
        """Why the robot counts as fallen ("fell_low", "tilted"), or None."""
        c = self.config
        if up_z < np.cos(np.radians(c.max_tilt_deg)):
            return "tilted"
        if trunk_z - lowest_foot_z < c.min_height_frac * standing_height:
            return "fell_low"
        return None
