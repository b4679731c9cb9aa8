"""Compiled checks shared by every env's step (numba; see ``terrain_env.sensors.kernels``)."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def clip_finite(a, low, high):
    """Clip ``a`` to [low, high] in place; False (and ``a`` unchanged) if any entry is NaN/inf."""
    for k in range(a.shape[0]):
        if not math.isfinite(a[k]):
            return False
    for k in range(a.shape[0]):
        a[k] = min(max(a[k], low[k]), high[k])
    return True


@njit(cache=True)
def state_ok(qpos, qvel, max_speed):
    """Positions finite and every velocity finite with |v| below ``max_speed``."""
    for k in range(qpos.shape[0]):
        if not math.isfinite(qpos[k]):
            return False
    for k in range(qvel.shape[0]):
        if not abs(qvel[k]) < max_speed:  # also False for NaN
            return False
    return True
