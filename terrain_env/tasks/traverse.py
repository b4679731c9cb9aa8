"""Task ``traverse``: drive a course to its end along a winding lane, cheaply and smoothly.

Per control step (DESIGN section 4's prototype, which made the best speed differ by terrain)::

    r = dx                                       progress along the course (m)
        - w_vib   * sum_sub |a - a_avg|^2 dt     vibration (a_avg: 0.1 s moving average)
        - w_en    * (sum |tau w| dt + P_load dt) energy, with a fixed on-board load
        - w_slip  * slip_dist                    wheel slip distance (m)
        - w_lane  * e_y^2 dt                     offset from the lane centre
        - 10 on a failure (lane lost, tipped over, left the arena, physics blew up)

The lane is ``y = A sin(2 pi x / wavelength)``; a Stanley-style steering law keeps the rover on
it when ``lane_assist`` is on (the agent's yaw command is added as a correction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TraverseConfig:
    """Weights and limits of the traverse task."""

    vibration_weight: float = 0.0015
    energy_weight: float = 0.003
    load_power_w: float = 40.0
    slip_weight: float = 1.0
    lane_weight: float = 5.0
    failure_penalty: float = 10.0
    lane_amplitude_m: float = 0.15
    lane_wavelength_m: float = 4.0
    max_lane_offset_m: float = 0.5
    max_tilt_deg: float = 45.0
    vibration_window_s: float = 0.1
    finish_margin_m: float = 0.3

    def __post_init__(self) -> None:
        for k, v in self.__dict__.items():
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"traverse config {k} must be finite and >= 0, got {v!r}")


def lane_centre(cfg: TraverseConfig, x):
    """Lane centre y and heading (rad) at course position x."""
    k = 2 * np.pi / cfg.lane_wavelength_m
    return cfg.lane_amplitude_m * np.sin(k * x), np.arctan(cfg.lane_amplitude_m * k * np.cos(k * x))


def lane_errors(cfg: TraverseConfig, x: float, y: float, yaw: float) -> tuple[float, float]:
    """Lateral offset e_y (m, + = left of the lane) and heading error (rad)."""
    yc, psi = lane_centre(cfg, x)
    return float(y - yc), float(np.arctan2(np.sin(yaw - psi), np.cos(yaw - psi)))


def stanley_yaw_rate(e_y: float, e_psi: float, speed: float, gain: float = 2.0,
                     k_yaw: float = 3.0) -> float:
    """Yaw-rate command that steers back onto the lane (Stanley law, as a rate)."""
    return float(-k_yaw * (e_psi + np.arctan2(gain * e_y, abs(speed) + 0.5)))


class VibrationMeter:
    """Sum of |a - a_avg|^2 dt over a block; a_avg is a causal moving average of ``window``
    samples carried across blocks (started from the reading at reset, not from zero)."""

    def __init__(self, window: int):
        self.window = max(int(window), 1)
        self.history = np.zeros((self.window, 3))

    def reset(self, acc0: np.ndarray | None = None) -> None:
        self.history = np.tile(np.zeros(3) if acc0 is None else acc0, (self.window, 1))

    def __call__(self, acc: np.ndarray, dt: float) -> float:
        w = self.window
        seq = np.concatenate([self.history, acc])
        c = np.cumsum(seq, axis=0)
        # mean of the w samples ending at each block sample (inclusive): c[j] - c[j - w]
        avg = (c[w:] - c[: len(acc)]) / w
        self.history = seq[-w:]
        d = acc - avg
        return float(np.einsum("ij,ij->", d, d) * dt)
