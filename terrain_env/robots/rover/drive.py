"""The rover's drive: an action becomes wheel-speed targets.

Velocity and speed modes rate-limit the commanded speed and close a yaw-rate loop on the
(noisy) gyro: skid steering needs a wheel-speed split that depends on the ground's grip, so
feed-forward alone barely turns on concrete; told to stand still (no speed, no yaw rate) the
wheels hold and the loop rests. The lane assist (a Stanley law, as a rate, plus
the lane's curvature as feed-forward) steers onto the task's lane. Wheels mode passes wheel
speeds through.
"""

from __future__ import annotations

import math

import numpy as np

from terrain_env.robots.rover.constants import (
    ACCEL_LIMIT,
    DECEL_LIMIT,
    LEFT,
    MAX_SPEED,
    YAW_INT_MAX,
    YAW_KI,
    YAW_KP,
)
from terrain_env.robots.rover.model import RoverSpec


class RoverDrive:
    """Per-episode drive state (commanded speed, gyro reading, yaw integrator)."""

    def __init__(self, robot: RoverSpec, action_mode: str):
        self.robot = robot
        self.action_mode = action_mode
        self.reset()

    def reset(self) -> None:
        self.v_cmd = 0.0  # m/s, the rate-limited speed being commanded
        self.gyro_z = 0.0  # rad/s, last gyro reading (the yaw loop's feedback)
        self.yaw_int = 0.0

    def wheel_targets(self, a: np.ndarray, dt: float,
                      lane: tuple[float, float, float] | None) -> tuple[np.ndarray, float]:
        """Wheel angular-velocity targets (FL, FR, RL, RR) and the commanded yaw rate.

        ``lane``: (lateral offset, heading error, curvature) of the lane for the assist, or
        None when the assist is off.
        """
        rob = self.robot
        if self.action_mode == "wheels":
            left, right = a * rob.max_speed / rob.wheel_radius
            self.v_cmd = float(a.mean() * rob.max_speed)
            return (np.where(LEFT > 0, left, right),
                    float((a[1] - a[0]) * rob.max_speed / rob.effective_track))
        target = float(a[0]) * rob.max_speed
        if self.action_mode == "speed":
            target = 0.5 * (target + rob.max_speed)
        scale = rob.max_speed / MAX_SPEED  # rate limits scale with the robot
        self.v_cmd += min(max(target - self.v_cmd, -DECEL_LIMIT * scale * dt),
                          ACCEL_LIMIT * scale * dt)
        yaw_rate = float(a[1]) * rob.max_yaw_rate if self.action_mode == "velocity" else 0.0
        if lane is not None:
            e_y, e_psi, curvature = lane
            yaw_rate += stanley_yaw_rate(e_y, e_psi, self.v_cmd) + self.v_cmd * curvature
        yaw_rate = min(max(yaw_rate, -rob.max_yaw_rate), rob.max_yaw_rate)
        if self.v_cmd == 0.0 and yaw_rate == 0.0:
            # told to stand still: the wheels hold, as a drive controller's zero command does.
            # The yaw loop would turn the robot in place to null the gyro's bias (cm/s at the
            # rims for a 1 deg/s bias), where BorealTC's Husky at rest reads under 1 mm/s
            self.yaw_int = 0.0
            return np.zeros(4), 0.0
        err = yaw_rate - self.gyro_z
        self.yaw_int = min(max(self.yaw_int + YAW_KI * err * dt, -YAW_INT_MAX), YAW_INT_MAX)
        return rob.wheel_speeds(self.v_cmd, yaw_rate + YAW_KP * err + self.yaw_int), yaw_rate


def stanley_yaw_rate(e_y: float, e_psi: float, speed: float, gain: float = 2.0,
                     k_yaw: float = 3.0) -> float:
    """Yaw-rate command that steers back onto the lane (Stanley law, as a rate)."""
    return -k_yaw * (e_psi + math.atan2(gain * e_y, abs(speed) + 0.5))
