"""Sensor noise: white noise, bias random walk, quantisation, saturation, sample-and-hold.

Figures are data-sheet values of the parts a small rover or quadruped carries (see
``NOISE_PRESETS``); a block costs one compiled kernel (``kernels.apply_noise``). MuJoCo's own
sensor ``noise`` attribute is metadata only, so noise is added here, seeded from the env's
``np_random``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from terrain_env.sensors.kernels import apply_noise
from terrain_env.utils.checks import check_int, check_real


@dataclass(frozen=True)
class ChannelNoise:
    """Noise model of one channel (SI units of the channel)."""

    white_std: float = 0.0  # per-sample standard deviation
    bias_std: float = 0.0  # initial bias drawn per episode
    bias_walk: float = 0.0  # bias random-walk density, unit / sqrt(s)
    lsb: float = 0.0  # quantisation step (0 = none)
    limit: float = np.inf  # saturation at +-limit
    hold: int = 1  # sample-and-hold factor: a new reading every `hold` physics samples

    def __post_init__(self) -> None:
        for k in ("white_std", "bias_std", "bias_walk", "lsb"):
            check_real(f"ChannelNoise {k}", getattr(self, k), 0.0)
        check_real("ChannelNoise limit", self.limit, 0.0, strict=True, inf_ok=True)
        check_int("ChannelNoise hold", self.hold, 1, 10**6)  # 10**6: 40 min at 400 Hz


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


def check_overrides(overrides, channels: Sequence[str]) -> dict[str, ChannelNoise]:
    """``noise_overrides`` as {channel: ChannelNoise}: keys must be stream channels (a typo
    would be ignored silently), values a ``ChannelNoise`` or a dict of its fields."""
    if overrides is None:
        return {}
    if not isinstance(overrides, dict):
        raise ValueError(f"noise_overrides must be a dict {{channel: ChannelNoise}} or None, "
                         f"got {overrides!r}")
    unknown = [k for k in overrides if k not in channels]
    if unknown:
        raise ValueError(f"noise_overrides names unknown channel(s) {unknown}; allowed: "
                         f"{list(channels)}")
    out = {}
    for k, v in overrides.items():
        if isinstance(v, dict):
            allowed = list(ChannelNoise.__dataclass_fields__)
            bad = [f for f in v if f not in allowed]
            if bad:
                raise ValueError(f"noise_overrides[{k!r}] has unknown field(s) {bad}; allowed: "
                                 f"{allowed}")
            v = ChannelNoise(**v)
        if not isinstance(v, ChannelNoise):
            raise ValueError(f"noise_overrides[{k!r}] must be a ChannelNoise or a dict of its "
                             f"fields, got {v!r}")
        out[k] = v
    return out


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
        overrides = check_overrides(overrides, channels)
        specs = [overrides.get(c) or noise_for(c) for c in channels]
        self.dt = dt
        f = np.float64
        self.white = np.array([s.white_std for s in specs], f)
        self.bias_std = np.array([s.bias_std for s in specs], f)
        self.walk = np.array([s.bias_walk for s in specs], f) * np.sqrt(dt)
        self.lsb = np.array([s.lsb for s in specs], f)
        self.limit = np.array([s.limit for s in specs], f)
        self.hold = np.array([s.hold for s in specs], np.int64)
        # Quantisation: round(x * inv) * step. Channels without quantisation get a 1e-9 step,
        # far below the float32 resolution of the output.
        step = np.where(self.lsb > 0, self.lsb, 1e-9)
        self._inv_step, self._step = 1.0 / step, step
        self._white_cols = np.flatnonzero(self.white > 0)
        self._walk_cols = np.flatnonzero(self.walk > 0)
        self.rng = np.random.default_rng(0)
        self.bias = np.zeros(len(specs))
        self.count = 0
        self._last = np.zeros(len(specs))
        self._white_draws = self._walk_draws = np.zeros((0, 0), np.float32)
        self._draw_pos = 0

    def reset(self, rng: np.random.Generator) -> None:
        """New episode: new generator, new initial biases."""
        self.rng = rng
        self.bias = self.bias_std * rng.standard_normal(len(self.bias_std))
        self.count = 0
        self._last = np.zeros_like(self.bias)
        self._white_draws = self._walk_draws = np.zeros((0, 0), np.float32)
        self._draw_pos = 0

    def _refill(self, n: int) -> None:
        """Draw the standard normals of the white noise and the bias walk ahead, for
        ``max(n, 4096)`` samples, of the channels that have them (float32 draws: drawing is
        most of the stream's cost)."""
        size = max(n, 4096)
        self._white_draws = self.rng.standard_normal((size, len(self._white_cols)),
                                                     dtype=np.float32)
        self._walk_draws = self.rng.standard_normal((size, len(self._walk_cols)),
                                                    dtype=np.float32)
        self._draw_pos = 0

    def apply(self, block: np.ndarray) -> np.ndarray:
        """Noisy float32 copy of ``block`` (float64 ``[n, channels]``)."""
        n = block.shape[0]
        if self._draw_pos + n > len(self._white_draws):
            self._refill(n)
        out = np.empty(block.shape, np.float32)
        apply_noise(block, self._white_draws, self._walk_draws, self._draw_pos,
                    self._white_cols, self.white, self._walk_cols, self.walk, self.bias,
                    self._inv_step, self._step, self.limit, self.hold, self._last, self.count,
                    out)
        self._draw_pos += n
        self.count += n
        return out
