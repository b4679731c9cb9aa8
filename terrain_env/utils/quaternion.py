"""Quaternion (w, x, y, z) to Euler angles: the one copy every robot, task and kernel uses.

Compiled with numba so the per-step kernels call them inline; Python callers get the same
numbers (scalar arguments, so the call costs well under a microsecond).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def roll_of(w: float, x: float, y: float, z: float) -> float:
    """Rotation about x (rad), ZYX convention."""
    return math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))


@njit(cache=True)
def pitch_of(w: float, x: float, y: float, z: float) -> float:
    """Rotation about y (rad), ZYX convention; clipped at +-pi/2."""
    return math.asin(min(max(2 * (w * y - z * x), -1.0), 1.0))


@njit(cache=True)
def yaw_of(w: float, x: float, y: float, z: float) -> float:
    """Heading: rotation about the world z axis (rad), ZYX convention."""
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
