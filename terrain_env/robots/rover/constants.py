"""The rover's names and numbers: wheels, drive limits, stream channels, action modes and the
observation fields (declared once here; the env, its kernels and its docs read them)."""

from __future__ import annotations

import numpy as np

from terrain_env.robots.observation import ObservationLayout, ObsField

WHEELS = ("FL", "FR", "RL", "RR")
LEFT = np.array([1.0, 0.0, 1.0, 0.0])  # FL, RL

# The default (Jackal-like) rover's numbers, for code that needs no variant.
WHEEL_RADIUS = 0.098  # m, the reference wheel (material rolling levers are given for it)
MAX_SPEED = 2.0  # m/s, full drive
YAW_KP = 3.0  # yaw-rate loop (velocity mode): proportional gain on the gyro error
YAW_KI = 6.0  # 1/s, integral gain
YAW_INT_MAX = 4.0  # rad/s, anti-windup bound of the integral term
ACCEL_LIMIT = 1.0  # m/s^2, commanded speed rate limits (+ / -), scaled by max_speed / 2
DECEL_LIMIT = 1.5

#: MJCF sensors that form the stream, in order (vector sensors get _x/_y/_z channels)
STREAM_SENSORS = (
    "acc", "gyro", "mag", "quat",
    *(f"wheel_pos_{w}" for w in WHEELS), *(f"wheel_vel_{w}" for w in WHEELS),
    *(f"torque_{w}" for w in WHEELS),
)
#: stream channels computed in Python: the executed speed and yaw-rate command
COMMAND_CHANNELS = ("cmd_vx", "cmd_wz")
#: motor channels appended after the noisy stream, named as BorealTC's Husky reports them
#: (``classifiers.features.motor.MOTOR_BASE``): each side's motor current (A, a magnitude, as
#: the Husky reports it) and wheel speed (m/s). Computed from the noisy torque and wheel-speed
#: columns, with no random draw of their own, so the other channels are unchanged.
MOTOR_CHANNELS = ("curL", "curR", "velL", "velR")
#: wheel torque per ampere of one side's motor (both wheels of a side on it, as on the Husky).
#: An assumption, not a datasheet figure: 1 N m/A puts the Jackal-like rover's cruise current
#: (about 2.6 N m per side at 0.5 m/s on concrete) near the 2.3 A median that BorealTC's Husky
#: draws on asphalt and flooring. Classifiers standardise their inputs, so only the currents'
#: relative changes between terrains matter to them.
WHEEL_NM_PER_AMP = 1.0

#: action mode -> (action size, meaning)
ACTION_MODES: dict[str, tuple[int, str]] = {
    "velocity": (2, "forward speed (x max speed, rate-limited) and yaw rate (x max yaw rate; "
                    "added to the lane assist's steering)"),
    "speed": (1, "forward speed only, (a + 1) / 2 x max speed, the lane assist steers; a zero "
                 "action drives at half speed"),
    "wheels": (2, "left and right wheel speeds (x max speed), no assist"),
}

OBSERVATION = ObservationLayout((
    ObsField("speed_estimate", 1, "m/s", "mean wheel speed x wheel radius"),
    ObsField("speed_command", 1, "m/s", "the rate-limited speed being commanded"),
    ObsField("gyro_mean", 3, "rad/s", "gyroscope mean over the last control step"),
    ObsField("acc_mean", 3, "m/s^2", "accelerometer mean (gravity included)"),
    ObsField("acc_std", 3, "m/s^2", "accelerometer standard deviation: vibration"),
    ObsField("roll_pitch", 2, "rad", "from the IMU's orientation, last sample", -np.pi, np.pi),
    ObsField("lane_offset", 1, "m", "lateral offset from the lane centre (+ = left)"),
    ObsField("heading_error", 1, "rad", "heading minus the lane's direction", -np.pi, np.pi),
    ObsField("torque_mean", 4, "N m", "wheel motor torques, mean over the step (FL FR RL RR)"),
    ObsField("progress", 1, "1", "fraction of the course done"),
))

#: the fields ``kernels.observation_stats`` fills from the stream, in its offsets' order
STREAM_FIELDS = ("speed_estimate", "gyro_mean", "acc_mean", "acc_std", "roll_pitch",
                 "torque_mean")
