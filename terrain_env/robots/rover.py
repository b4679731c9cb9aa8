"""The Jackal-like rover: constants, MJCF path, skid-steer kinematics."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ASSET = str(Path(__file__).parent / "assets" / "rover.xml")
WHEELS = ("FL", "FR", "RL", "RR")
LEFT = np.array([1.0, 0.0, 1.0, 0.0])  # FL, RL
WHEEL_RADIUS = 0.098  # m
TRACK = 0.375  # m, left-right wheel distance
# Skid steering needs more wheel-speed difference than an ideal differential drive: the
# effective track is larger than the geometric one (measured ~1.5x on concrete here).
EFFECTIVE_TRACK = 1.5 * TRACK
MAX_SPEED = 2.0  # m/s
MAX_YAW_RATE = 2.0  # rad/s
MAX_WHEEL_SPEED = 25.0  # rad/s
ACCEL_LIMIT = 1.0  # m/s^2, commanded speed rate limits (+ / -)
DECEL_LIMIT = 1.5

STREAM_SENSORS = (
    "acc", "gyro", "mag", "quat",
    *(f"wheel_pos_{w}" for w in WHEELS), *(f"wheel_vel_{w}" for w in WHEELS),
    *(f"torque_{w}" for w in WHEELS),
)
COMMAND_CHANNELS = ("cmd_vx", "cmd_wz")


def wheel_speeds(v: float, yaw_rate: float) -> np.ndarray:
    """Wheel angular velocities (FL, FR, RL, RR) for a body speed and yaw rate (skid steer)."""
    lim = MAX_WHEEL_SPEED
    left = min(max((v - yaw_rate * EFFECTIVE_TRACK / 2) / WHEEL_RADIUS, -lim), lim)
    right = min(max((v + yaw_rate * EFFECTIVE_TRACK / 2) / WHEEL_RADIUS, -lim), lim)
    return np.array([left, right, left, right])
