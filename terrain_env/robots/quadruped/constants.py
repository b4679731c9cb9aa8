"""The quadruped's names and numbers: legs and joints, stream channels, action modes and the
observation fields (declared once here; the env, its kernels and its docs read them)."""

from __future__ import annotations

import numpy as np

from terrain_env.robots.observation import ObservationLayout, ObsField

LEGS: tuple[str, ...] = ("FL", "FR", "RL", "RR")
LEG_JOINTS: tuple[str, ...] = ("hip", "thigh", "calf")
#: our model's names (a user MJCF names its own through ``QuadrupedSpec``)
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}_joint" for leg in LEGS for j in LEG_JOINTS)
FOOT_GEOMS: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEGS)
FOOT_SITES: tuple[str, ...] = tuple(f"{leg}_foot_site" for leg in LEGS)
IMU_SITE = "imu"

#: suffix of every joint channel, in the order FL, FR, RL, RR x (hip, thigh, calf)
JOINT_SUFFIXES = tuple(f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS)
#: MJCF sensors of the stream, in order (the env adds them to any user model under these names)
STREAM_SENSORS = ("acc", "gyro", *(f"joint_pos_{s}" for s in JOINT_SUFFIXES),
                  *(f"joint_vel_{s}" for s in JOINT_SUFFIXES),
                  *(f"joint_torque_{s}" for s in JOINT_SUFFIXES),
                  *(f"foot_force_{leg}" for leg in LEGS))
#: stream channels computed in Python: foot velocities from the encoders, the body command
FOOT_VEL_CHANNELS = tuple(f"foot_vel_{leg}_{a}" for leg in LEGS for a in "xyz")
COMMAND_CHANNELS = ("cmd_vx", "cmd_vy", "cmd_vz", "cmd_wx", "cmd_wy", "cmd_wz")

JOINT_ACTION_SCALE = np.tile([0.3, 0.6, 0.6], 4)  # rad per unit action around the stance pose

#: action mode -> (action size, meaning)
ACTION_MODES: dict[str, tuple[int, str]] = {
    "gait": (6, "normalised (vx, vy, yaw rate, step frequency, step height, body height) for "
                "the built-in trot generator (ranges in ``robots.quadruped.gait.GAIT_RANGES``)"),
    "joints": (12, "joint target offsets around the standing pose (x 0.3 rad hip, 0.6 rad "
                   "thigh and calf), FL FR RL RR x (hip, thigh, calf), to position actuators"),
}


def observation_layout(action_mode: str) -> ObservationLayout:
    """The observation fields for ``action_mode`` (the last action's size follows the mode)."""
    return ObservationLayout((
        ObsField("gravity", 3, "1", "gravity direction in the trunk frame (unit vector)",
                 -1.0, 1.0),
        ObsField("gyro", 3, "rad/s", "trunk angular velocity, last sample"),
        ObsField("joint_pos", 12, "rad", "joint angles minus the standing pose"),
        ObsField("joint_vel", 12, "rad/s", "joint velocities"),
        ObsField("foot_contact", 4, "1", "foot force above the contact threshold (0 or 1)",
                 0.0, 1.0),
        ObsField("command", 3, "m/s, rad/s", "the task's command (vx, vy, yaw rate)"),
        ObsField("gait_phase", 2, "1", "sin and cos of the gait phase", -1.0, 1.0),
        ObsField("last_action", ACTION_MODES[action_mode][0], "1", "the previous action",
                 -1.0, 1.0),
    ))


#: the fields ``kernels.observation`` fills, in its offsets' order
KERNEL_FIELDS = ("gravity", "gyro", "joint_pos", "joint_vel", "foot_contact", "command",
                 "gait_phase", "last_action")
