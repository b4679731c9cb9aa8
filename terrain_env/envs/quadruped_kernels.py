"""Compiled per-step pieces of ``QuadrupedEnv`` (numba; see ``terrain_env.sensors.kernels``).

Column arguments are start indices of contiguous groups in the raw sensordata block or the
stream block.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def slip_and_work(raw, force0, foot_vel0, torque0, joint_vel0, contact_n):
    """Over the block: summed horizontal speed of the feet in contact (normal force above
    ``contact_n``; world-frame foot velocities) and summed motor power |tau qdot|."""
    slip, power = 0.0, 0.0
    for i in range(raw.shape[0]):
        for leg in range(4):
            if raw[i, force0 + leg] > contact_n:
                vx, vy = raw[i, foot_vel0 + 3 * leg], raw[i, foot_vel0 + 3 * leg + 1]
                slip += math.sqrt(vx * vx + vy * vy)
        for j in range(12):
            power += abs(raw[i, torque0 + j] * raw[i, joint_vel0 + j])
    return slip, power


@njit(cache=True)
def observation(s, quat, gyro0, joint0, force0, stance, contact_n, cmd, phase, last_action,
                obs):
    """Fill the observation (``QuadrupedEnv.observation_structure`` order) from the stream's
    last sample: gravity in the trunk frame, gyro, joint positions minus the stance, joint
    velocities, foot contacts, command (vx, vy, yaw rate), gait phase (sin, cos), last action.
    """
    r = s.shape[0] - 1
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    obs[0] = 2 * (w * y - x * z)
    obs[1] = -2 * (w * x + y * z)
    obs[2] = 2 * (x * x + y * y) - 1
    for a in range(3):
        obs[3 + a] = s[r, gyro0 + a]
    for j in range(12):
        obs[6 + j] = s[r, joint0 + j] - stance[j]
        obs[18 + j] = s[r, joint0 + 12 + j]
    for leg in range(4):
        obs[30 + leg] = 1.0 if s[r, force0 + leg] > contact_n else 0.0
    ph = 2 * math.pi * phase
    obs[34], obs[35], obs[36] = cmd[0], cmd[1], cmd[5]
    obs[37], obs[38] = math.sin(ph), math.cos(ph)
    for k in range(last_action.shape[0]):
        obs[39 + k] = last_action[k]


@njit(cache=True)
def lowest_z(points, rows):
    """Smallest z of ``points[rows]`` (the lowest foot)."""
    z = points[rows[0], 2]
    for k in range(1, rows.shape[0]):
        z = min(z, points[rows[k], 2])
    return z


@njit(cache=True)
def joint_targets(stance, action, scale, lo, hi, acts, ctrl):
    """``ctrl[acts] = clip(stance + action * scale, lo, hi)`` (joints action mode)."""
    for j in range(acts.shape[0]):
        ctrl[acts[j]] = min(max(stance[j] + action[j] * scale[j], lo[j]), hi[j])
