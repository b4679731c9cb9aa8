"""Wheeled rovers: constants, MJCF paths, skid-steer kinematics.

Two variants (``RoverEnv(robot=...)``): ``"jackal"`` (default), Jackal-like, 17 kg, as in
paper 000; ``"small"``, a 0.6 kg robot with 65 mm wheels like paper 001's (all four wheels
driven here; the paper's robot drives two).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

_ASSETS = Path(__file__).parent / "assets"
WHEELS = ("FL", "FR", "RL", "RR")
LEFT = np.array([1.0, 0.0, 1.0, 0.0])  # FL, RL


@dataclass(frozen=True)
class RoverSpec:
    """One rover variant: its MJCF and the numbers its controllers need."""

    name: str
    asset: str
    wheel_radius: float  # m
    track: float  # m, left-right wheel distance
    max_speed: float  # m/s, full drive
    max_yaw_rate: float = 2.0  # rad/s
    # Skid steering needs more wheel-speed difference than an ideal differential drive: the
    # effective track is larger than the geometric one (~1.5x measured on concrete here).
    track_factor: float = 1.5
    max_wheel_speed: float = 30.0  # rad/s
    start_height: float = 0.15  # m, chassis start above the ground

    @property
    def effective_track(self) -> float:
        return self.track_factor * self.track

    def wheel_speeds(self, v: float, yaw_rate: float) -> np.ndarray:
        """Wheel angular velocities (FL, FR, RL, RR) for a body speed and yaw rate."""
        lim, half = self.max_wheel_speed, yaw_rate * self.effective_track / 2
        left = min(max((v - half) / self.wheel_radius, -lim), lim)
        right = min(max((v + half) / self.wheel_radius, -lim), lim)
        return np.array([left, right, left, right])


ROVERS: dict[str, RoverSpec] = {
    "jackal": RoverSpec("jackal", str(_ASSETS / "rover.xml"), 0.098, 0.375, 2.0),
    "small": RoverSpec("small", str(_ASSETS / "rover_small.xml"), 0.0325, 0.14, 0.6,
                       max_yaw_rate=3.0, max_wheel_speed=25.0, start_height=0.06),
}


def get_rover(name: str) -> RoverSpec:
    try:
        return ROVERS[name]
    except KeyError:
        raise ValueError(f"unknown rover {name!r}; allowed: {sorted(ROVERS)}") from None


# The default (Jackal-like) rover's numbers, for code that needs no variant.
_J = ROVERS["jackal"]
ASSET, WHEEL_RADIUS, TRACK, MAX_SPEED = _J.asset, _J.wheel_radius, _J.track, _J.max_speed
EFFECTIVE_TRACK, MAX_YAW_RATE, MAX_WHEEL_SPEED = _J.effective_track, _J.max_yaw_rate, \
    _J.max_wheel_speed
YAW_KP = 3.0  # yaw-rate loop (velocity mode): proportional gain on the gyro error
YAW_KI = 6.0  # 1/s, integral gain
YAW_INT_MAX = 4.0  # rad/s, anti-windup bound of the integral term
ACCEL_LIMIT = 1.0  # m/s^2, commanded speed rate limits (+ / -), scaled by max_speed / 2
DECEL_LIMIT = 1.5

STREAM_SENSORS = (
    "acc", "gyro", "mag", "quat",
    *(f"wheel_pos_{w}" for w in WHEELS), *(f"wheel_vel_{w}" for w in WHEELS),
    *(f"torque_{w}" for w in WHEELS),
)
COMMAND_CHANNELS = ("cmd_vx", "cmd_wz")


def wheel_speeds(v: float, yaw_rate: float) -> np.ndarray:
    """Wheel speeds of the default rover (see ``RoverSpec.wheel_speeds``)."""
    return _J.wheel_speeds(v, yaw_rate)
