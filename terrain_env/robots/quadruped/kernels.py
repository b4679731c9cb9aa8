"""Compiled hot paths of the quadruped (numba; see ``terrain_env.sensors.kernels``).

The per-step pieces of ``QuadrupedEnv`` (slip and work, the observation, joint targets), and
the legs': the trot's foot targets + inverse kinematics, and foot velocities over a stream
block. The leg kernels compute what ``TrotGait.foot_targets`` + ``LegKinematics.inverse`` and
``LegKinematics.foot_velocity`` compute with numpy (the tests compare them), leg by leg.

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
                off, obs):
    """Fill the observation from the stream's last sample: gravity in the trunk frame, gyro,
    joint positions minus the stance, joint velocities, foot contacts, command (vx, vy, yaw
    rate), gait phase (sin, cos), last action. ``off``: their offsets in ``obs``, in that order
    (``observation_layout(mode).offsets(KERNEL_FIELDS)``).
    """
    r = s.shape[0] - 1
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    obs[off[0]] = 2 * (w * y - x * z)
    obs[off[0] + 1] = -2 * (w * x + y * z)
    obs[off[0] + 2] = 2 * (x * x + y * y) - 1
    for a in range(3):
        obs[off[1] + a] = s[r, gyro0 + a]
    for j in range(12):
        obs[off[2] + j] = s[r, joint0 + j] - stance[j]
        obs[off[3] + j] = s[r, joint0 + 12 + j]
    for leg in range(4):
        obs[off[4] + leg] = 1.0 if s[r, force0 + leg] > contact_n else 0.0
    ph = 2 * math.pi * phase
    obs[off[5]], obs[off[5] + 1], obs[off[5] + 2] = cmd[0], cmd[1], cmd[5]
    obs[off[6]], obs[off[6] + 1] = math.sin(ph), math.cos(ph)
    for k in range(last_action.shape[0]):
        obs[off[7] + k] = last_action[k]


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


@njit(cache=True)
def inverse_leg(consts, leg, px, py, pz, out, k):
    """Joint angles of one foot at trunk-frame (px, py, pz) into ``out[k:k + 3]``.

    ``consts[leg]`` = hip x, y, z, abduction offset d, thigh l1, calf l2 (knee-behind branch;
    unreachable targets are clipped to the workspace)."""
    hx, hy, hz, d, l1, l2 = (consts[leg, 0], consts[leg, 1], consts[leg, 2], consts[leg, 3],
                             consts[leg, 4], consts[leg, 5])
    x, y, z = px - hx, py - hy, pz - hz
    zp = -math.sqrt(max(y * y + z * z - d * d, 1e-8))
    q0 = math.atan2(z, y) - math.atan2(zp, d)
    q0 = (q0 + math.pi) % (2.0 * math.pi) - math.pi
    cos_knee = (x * x + zp * zp - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    q2 = -math.acos(min(1.0, max(-1.0, cos_knee)))
    out[k] = q0
    out[k + 1] = math.atan2(-x, -zp) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    out[k + 2] = q2


@njit(cache=True)
def trot_targets(phase, leg_phase, duty, cmd, yaw_rate, sin_r, sin_p, nom_x, nom_y, side,
                 radius, consts, lo, hi, out):
    """Joint targets ``out[12]`` of the trot at oscillator ``phase``.

    ``cmd`` = (vx, vy, yaw rate, step freq, step height, body height, stance width), filtered;
    ``yaw_rate`` the commanded rate after heading feedback; stance: foot moves linearly
    0.5 -> -0.5 of the stride, swing: cycloid back with a (1 - cos) lift."""
    vx, vy, freq, step_h, height, width = cmd[0], cmd[1], cmd[3], cmd[4], cmd[5], cmd[6]
    t_stance = duty / max(freq, 1e-3)
    for leg in range(4):
        nx = nom_x[leg]
        ny = nom_y[leg] + side[leg] * width
        ph = (phase + leg_phase[leg]) % 1.0
        if ph < duty:
            u, lift = 0.5 - ph / duty, 0.0
        else:
            s_sw = (ph - duty) / (1.0 - duty)
            u = s_sw - math.sin(2.0 * math.pi * s_sw) / (2.0 * math.pi) - 0.5
            lift = 0.5 * step_h * (1.0 - math.cos(2.0 * math.pi * s_sw))
        px = nx + u * (vx - yaw_rate * ny) * t_stance
        py = ny + u * (vy + yaw_rate * nx) * t_stance
        pz = lift - (height - radius) - px * sin_p + py * sin_r
        inverse_leg(consts, leg, px, py, pz, out, 3 * leg)
    for j in range(12):
        out[j] = min(max(out[j], lo[j]), hi[j])


@njit(cache=True)
def foot_velocities(s, jp, fv, d, l1, l2):
    """Foot velocities relative to the trunk (trunk frame, J(q) qdot) from the stream's
    encoder columns: positions ``s[:, jp:jp+12]``, velocities ``s[:, jp+12:jp+24]`` (leg x
    (hip, thigh, calf)) -> ``s[:, fv:fv+12]`` (leg x (x, y, z)), in place. Planar legs only
    (thigh offset along y), as ``LegKinematics.foot_velocity``."""
    for i in range(s.shape[0]):
        for leg in range(4):
            j = jp + 3 * leg
            q0, q1 = float(s[i, j]), float(s[i, j + 1])
            q12 = q1 + float(s[i, j + 2])
            qd0, qd1, qd2 = float(s[i, j + 12]), float(s[i, j + 13]), float(s[i, j + 14])
            l2c12 = l2[leg] * math.cos(q12)
            l2s12 = l2[leg] * math.sin(q12)
            x_ab = -l1[leg] * math.sin(q1) - l2s12
            z_ab = -l1[leg] * math.cos(q1) - l2c12
            vz_ab = l2s12 * qd2 - x_ab * qd1
            c0, s0 = math.cos(q0), math.sin(q0)
            k = fv + 3 * leg
            s[i, k] = z_ab * qd1 - l2c12 * qd2
            s[i, k + 1] = -vz_ab * s0 - qd0 * (d[leg] * s0 + z_ab * c0)
            s[i, k + 2] = vz_ab * c0 + qd0 * (d[leg] * c0 - z_ab * s0)
