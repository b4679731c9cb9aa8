"""Sensor noise: white noise, bias random walk, quantisation, saturation, sample-and-hold.

Figures are data-sheet values of the parts a small rover or quadruped carries (see
``NOISE_PRESETS``); all of it is vectorised over a block of samples so the per-step cost is a
handful of numpy calls. MuJoCo's own sensor ``noise`` attribute is metadata only, so noise is
added here, seeded from the env's ``np_random``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ChannelNoise:
    """Noise model of one channel (SI units of the channel)."""

    white_std: float = 0.0  # per-sample standard deviation
    bias_std: float = 0.0  # initial bias drawn per episode
    bias_walk: float = 0.0  # bias random-walk density, unit / sqrt(s)
    lsb: float = 0.0  # quantisation step (0 = none)
    limit: float = np.inf  # saturation at +-limit
    hold: int = 1  # sample-and-hold factor: a new reading every `hold` physics samples


G = 9.80665
# Data-sheet figures. ADXL345 at +-16 g, 13 bit (3.9 mg/LSB, ~1.5 LSB rms at 400 Hz);
# ITG-3200 at +-2000 deg/s, 16 bit (0.38 deg/s rms); HMC5883L at +-1.3 Ga, 12 bit, 0.2 uT rms
# (read at 100 Hz, a quarter of the physics rate).
NOISE_PRESETS: dict[str, ChannelNoise] = {
    "acc": ChannelNoise(0.06, 0.05, 0.002, 32 * G / 8192, 16 * G),
    "gyro": ChannelNoise(np.radians(0.38), np.radians(0.5), np.radians(0.01),
                         np.radians(4000) / 65536, np.radians(2000)),
    "mag": ChannelNoise(0.2, 1.0, 0.0, 260.0 / 4096, 130.0, hold=4),
    "quat": ChannelNoise(0.002),
    "wheel_pos": ChannelNoise(0.0, 0.0, 0.0, 2 * np.pi / 4096),
    "wheel_vel": ChannelNoise(0.02, 0.0, 0.0, 0.001),
    "joint_pos": ChannelNoise(0.0, 0.0, 0.0, 2 * np.pi / 16384),
    "joint_vel": ChannelNoise(0.02, 0.0, 0.0, 0.001),
    "torque": ChannelNoise(0.05, 0.0, 0.0, 0.01),
    "joint_torque": ChannelNoise(0.05, 0.0, 0.0, 0.01),
    "foot_vel": ChannelNoise(0.0),  # computed from noisy joint encoders, no extra noise
    "foot_force": ChannelNoise(0.5, 0.0, 0.0, 0.1, 500.0),
    "cmd": ChannelNoise(),
}


def noise_for(channel: str) -> ChannelNoise:
    """The preset whose name prefixes ``channel`` (longest match), or no noise."""
    best = ""
    for key in NOISE_PRESETS:
        if channel.startswith(key + "_") and len(key) > len(best):
            best = key
    return NOISE_PRESETS[best] if best else ChannelNoise()


class SensorNoise:
    """Applies per-channel noise to ``[n_samples, n_channels]`` blocks, statefully."""

    def __init__(self, channels: Sequence[str], dt: float,
                 overrides: dict[str, ChannelNoise] | None = None):
        specs = [(overrides or {}).get(c) or noise_for(c) for c in channels]
        self.dt = dt
        f = np.float64
        self.white = np.array([s.white_std for s in specs], f)
        self.bias_std = np.array([s.bias_std for s in specs], f)
        self.walk = np.array([s.bias_walk for s in specs], f) * np.sqrt(dt)
        self.lsb = np.array([s.lsb for s in specs], f)
        self.limit = np.array([s.limit for s in specs], f)
        self.hold = np.array([s.hold for s in specs], np.int64)
        # Quantisation as two full-width ops: round(x * inv) * step. Channels without
        # quantisation get a 1e-9 step, far below float32 resolution of the output.
        step = np.where(self.lsb > 0, self.lsb, 1e-9)
        self._inv_step, self._step = 1.0 / step, step
        self._finite_limit = bool(np.isfinite(self.limit).any())
        self._holds = {int(h): np.flatnonzero(self.hold == h) for h in set(self.hold.tolist())
                       if h > 1}
        self._has_walk = bool(np.any(self.walk > 0))
        self._hold_rows: dict[int, np.ndarray] = {}
        self._col_index = np.arange(len(specs))
        self.rng = np.random.default_rng(0)
        self.bias = np.zeros(len(specs))
        self.count = 0
        self._last = np.zeros(len(specs))
        self._pool = np.zeros((0, len(specs)))
        self._pool_pos = 0

    def reset(self, rng: np.random.Generator) -> None:
        """New episode: new generator, new initial biases."""
        self.rng = rng
        self.bias = self.bias_std * rng.standard_normal(len(self.bias_std))
        self.count = 0
        self._last = np.zeros_like(self.bias)
        self._pool = np.zeros((0, len(self.white)))
        self._pool_pos = 0

    def _refill(self, n: int) -> None:
        """Draw white noise and the bias random walk ahead for ``max(n, 4096)`` samples.

        The pool holds bias + walk + white noise per sample, so a block costs one add.
        """
        size = max(n, 4096)
        c = len(self.white)
        pool = self.rng.standard_normal((size, c)) * self.white
        if self._has_walk:
            walk = np.cumsum(self.rng.standard_normal((size, c)) * self.walk, axis=0)
            walk += self.bias
            self.bias = walk[-1].copy()
            pool += walk
        else:
            pool += self.bias
        self._pool, self._pool_pos = pool, 0

    def _hold(self, out: np.ndarray, n: int) -> np.ndarray:
        """Sample-and-hold: held channels repeat their last fresh reading."""
        if all(self.count % h == 0 and n % h == 0 for h in self._holds):
            # aligned block (the usual case): one gather with precomputed source rows
            rows = self._hold_rows.get(n)
            if rows is None:
                rows = np.tile(np.arange(n)[:, None], (1, out.shape[1]))
                for h, cols in self._holds.items():
                    rows[:, cols] = (np.arange(n) - np.arange(n) % h)[:, None]
                self._hold_rows[n] = rows
            out = out[rows, self._col_index]
        else:
            for h, cols in self._holds.items():
                phase = (self.count + np.arange(n)) % h
                src = np.maximum.accumulate(np.where(phase == 0, np.arange(n), -1))
                held = out[np.maximum(src, 0)][:, cols]
                stale = src < 0
                if stale.any():
                    held[stale] = self._last[cols]
                out[:, cols] = held
        self._last = out[-1]
        return out

    def apply(self, block: np.ndarray) -> np.ndarray:
        """Noisy copy of ``block`` (float64 in, float64 out)."""
        n = block.shape[0]
        if self._pool_pos + n > len(self._pool):
            self._refill(n)
        out = block + self._pool[self._pool_pos:self._pool_pos + n]
        self._pool_pos += n
        out *= self._inv_step
        np.round(out, out=out)
        out *= self._step
        if self._finite_limit:
            np.minimum(out, self.limit, out=out)
            np.maximum(out, -self.limit, out=out)
        if self._holds:
            out = self._hold(out, n)
        self.count += n
        return out
