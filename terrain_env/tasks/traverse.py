"""Task ``traverse``: drive a course to its end along a winding lane, cheaply and smoothly.

Per control step (DESIGN section 4's prototype, which made the best speed differ by terrain)::

    r = dx                                       progress along the course (m)
        - w_vib   * sum_sub |a - a_avg|^2 dt     vibration (a_avg: 0.1 s moving average)
        - w_en    * (sum |tau w| dt + P_load dt) energy, with a fixed on-board load
        - w_slip  * slip_dist                    wheel slip distance (m)
        - w_lane  * e_y^2 dt                     offset from the lane centre
        - 10 on a failure (lane lost, tipped over, left the arena, physics blew up)

Weights differ from DESIGN's prototype (vibration 0.0015 -> 0.03, lane 5 -> 1): this simulator's
rover shakes about 4x less (RMS) than the prototype's, and with the prototype's weights one
speed (~2 m/s) was near-best on every material but ice; these make the best speed differ
(concrete 2.0, sand 0.8, gravel 0.4 m/s), found by re-weighting one grid search of the
unweighted terms (docs/tasks.md).

The lane is ``y = A sin(2 pi x / wavelength)``; a Stanley-style steering law keeps the rover on
it when ``lane_assist`` is on (the agent's yaw command is added as a correction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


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

    def __post_init__(self) -> None:
        for k, v in self.__dict__.items():
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"traverse config {k} must be finite and >= 0, got {v!r}")


def lane_centre(cfg: TraverseConfig, x):
    """Lane centre y and heading (rad) at course position x."""
    k = 2 * np.pi / cfg.lane_wavelength_m
    return cfg.lane_amplitude_m * np.sin(k * x), np.arctan(cfg.lane_amplitude_m * k * np.cos(k * x))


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


def stanley_yaw_rate(e_y: float, e_psi: float, speed: float, gain: float = 2.0,
                     k_yaw: float = 3.0) -> float:
    """Yaw-rate command that steers back onto the lane (Stanley law, as a rate)."""
    return -k_yaw * (e_psi + math.atan2(gain * e_y, abs(speed) + 0.5))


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
