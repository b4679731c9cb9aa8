"""Sensor stream: one sample of named channels per physics substep.

MuJoCo sensors are declared in the robot's MJCF; :class:`SensorStream` maps their
``sensordata`` columns to channel names (``acc_x``, ``wheel_vel_FL``...), splits off
ground-truth sensors (names starting ``true_``) that are not part of the stream, and applies the
noise model to a whole ``[frame_skip, n]`` block at once (compiled kernels).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from terrain_env.sensors.kernels import select_channels
from terrain_env.sensors.noise import ChannelNoise, SensorNoise, check_overrides

_SUFFIXES = {3: ("x", "y", "z"), 4: ("w", "x", "y", "z")}


def sensor_columns(model: mujoco.MjModel) -> dict[str, slice]:
    """Columns of every named sensor in ``sensordata``."""
    out = {}
    for i in range(model.nsensor):
        adr, dim = int(model.sensor_adr[i]), int(model.sensor_dim[i])
        out[model.sensor(i).name] = slice(adr, adr + dim)
    return out


def channel_names(model: mujoco.MjModel, sensors: Sequence[str]) -> tuple[list[str], np.ndarray]:
    """Channel names and sensordata indices of ``sensors`` (vector sensors get x/y/z suffixes)."""
    cols = sensor_columns(model)
    names, idx = [], []
    for s in sensors:
        if s not in cols:
            raise ValueError(f"model has no sensor {s!r}; it has {sorted(cols)}")
        sl = cols[s]
        dim = sl.stop - sl.start
        suffixes = _SUFFIXES.get(dim, tuple(str(k) for k in range(dim))) if dim > 1 else ("",)
        for k, suf in enumerate(suffixes):
            names.append(f"{s}_{suf}" if suf else s)
            idx.append(sl.start + k)
    return names, np.array(idx, dtype=np.int64)


class SensorStream:
    """Selects, orders and corrupts per-substep sensor samples.

    ``process(raw, extra)`` takes the raw ``[n, nsensordata]`` block captured after each
    ``mj_step`` and ``extra`` columns computed in Python (commands, foot velocities...) and
    returns the float32 stream ``[n, len(channels)]``.
    """

    def __init__(self, model: mujoco.MjModel, sensors: Sequence[str],
                 extra_channels: Sequence[str] = (), noise: bool = True,
                 noise_overrides: dict[str, ChannelNoise] | None = None):
        names, self.index = channel_names(model, sensors)
        self.channels: tuple[str, ...] = tuple(names) + tuple(extra_channels)
        self.n_extra = len(extra_channels)
        # checked with noise off too: a bad override must not pass silently
        noise_overrides = check_overrides(noise_overrides, self.channels)
        self.noise = SensorNoise(self.channels, model.opt.timestep, noise_overrides) if noise \
            else None
        self._block = np.empty((0, len(self.channels)))
        self._no_extra = np.zeros((1, 0))

    def reset(self, rng: np.random.Generator) -> None:
        if self.noise is not None:
            self.noise.reset(rng)

    def process(self, raw: np.ndarray, extra=None, disturb=None) -> np.ndarray:
        """``extra``: [n, n_extra] values, or n_extra scalars held over the block.

        ``disturb(block)``: adds physical disturbances to the clean float64 block in place
        (e.g. the rover's motor effects) before the sensor noise, without copying ``raw``.
        """
        n = raw.shape[0]
        if self._block.shape[0] != n:
            self._block = np.empty((n, len(self.channels)))
        block = self._block
        if self.n_extra:
            extra = np.asarray(extra, np.float64)
            select_channels(raw, self.index, extra if extra.ndim == 2 else extra[None], block)
        else:
            select_channels(raw, self.index, self._no_extra, block)
        if disturb is not None:
            disturb(block)
        if self.noise is not None:
            return self.noise.apply(block)
        return block.astype(np.float32)
