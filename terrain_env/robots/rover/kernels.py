"""Compiled per-step pieces of the rover env (numba; see ``terrain_env.sensors.kernels``).

Each replaced a handful of numpy calls on arrays of 4-30 values, where call overhead was the
whole cost. Column arguments are start indices of contiguous groups of the raw sensordata
block or of the stream block.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from terrain_env.utils.quaternion import pitch_of, roll_of


@njit(cache=True)
def rolling_resistance(ids, table, k, qvel, dofs, qfrc):
    """Torque opposing each wheel's rotation: roll coefficient of its material x ``k``
    (none for a wheel off the map, id -1)."""
    for w in range(dofs.shape[0]):
        i = ids[w]
        qfrc[dofs[w]] = -table[i] * k * math.tanh(2.0 * qvel[dofs[w]]) if i >= 0 else 0.0


@njit(cache=True)
def motor_effects(raw, trq0, wpos0, teeth, mag_coupling, gear_amp, block, mag0, acc_z):
    """Add the motors' magnetic field (torque @ coupling) and the gear-mesh tone
    (sum |torque| sin(teeth x wheel angle) x amplitude) to the stream block in place."""
    for i in range(raw.shape[0]):
        tone = 0.0
        for w in range(4):
            t = raw[i, trq0 + w]
            for a in range(3):
                block[i, mag0 + a] += t * mag_coupling[w, a]
            tone += abs(t) * math.sin(raw[i, wpos0 + w] * teeth) * gear_amp[w]
        block[i, acc_z] += tone


@njit(cache=True)
def power_and_slip(raw, wvel0, trq0, vel_col, rim_weights):
    """Sums over the block of the wheels' |torque x speed| (W) and of the slip speed
    |mean rim speed - forward ground speed| (m/s)."""
    power, slip = 0.0, 0.0
    for i in range(raw.shape[0]):
        rim = 0.0
        for w in range(4):
            power += abs(raw[i, wvel0 + w] * raw[i, trq0 + w])
            rim += raw[i, wvel0 + w] * rim_weights[w]
        slip += abs(rim - raw[i, vel_col])
    return power, slip


@njit(cache=True)
def observation_stats(s, acc0, gyro0, quat0, wvel0, trq0, radius, off, obs):
    """Fill the stream-derived fields of the observation: speed estimate, gyro/acc means, acc
    std, roll/pitch (last sample), torque means. ``off``: their offsets in ``obs``, in that
    order (``OBSERVATION.offsets(STREAM_FIELDS)``)."""
    n = s.shape[0]
    inv = 1.0 / n
    speed = 0.0
    for w in range(4):
        m = 0.0
        for i in range(n):
            m += s[i, wvel0 + w]
        speed += m
        t = 0.0
        for i in range(n):
            t += s[i, trq0 + w]
        obs[off[5] + w] = t * inv
    obs[off[0]] = speed * inv * radius / 4
    for a in range(3):
        g, m = 0.0, 0.0
        for i in range(n):
            g += s[i, gyro0 + a]
            m += s[i, acc0 + a]
        m *= inv
        var = 0.0
        for i in range(n):
            d = s[i, acc0 + a] - m
            var += d * d
        obs[off[1] + a] = g * inv
        obs[off[2] + a] = m
        obs[off[3] + a] = math.sqrt(var * inv)
    w, x = float(s[n - 1, quat0]), float(s[n - 1, quat0 + 1])
    y, z = float(s[n - 1, quat0 + 2]), float(s[n - 1, quat0 + 3])
    obs[off[4]] = roll_of(w, x, y, z)
    obs[off[4] + 1] = pitch_of(w, x, y, z)


@njit(cache=True)
def with_motor(s, t0, w0, nm_per_amp, radius, out):
    """Copy the stream block ``s`` into ``out`` and fill its last four columns with what a
    motor driver reports (curL, curR: |left/right torque| / (N m per A); velL, velR: the mean
    wheel speed of each side x radius), from the torque and wheel-speed columns at ``t0`` and
    ``w0`` (FL, FR, RL, RR), computed in float64."""
    n, c = s.shape
    for i in range(n):
        for j in range(c):
            out[i, j] = s[i, j]
        tq = (np.float64(s[i, t0]), np.float64(s[i, t0 + 1]), np.float64(s[i, t0 + 2]),
              np.float64(s[i, t0 + 3]))
        wv = (np.float64(s[i, w0]), np.float64(s[i, w0 + 1]), np.float64(s[i, w0 + 2]),
              np.float64(s[i, w0 + 3]))
        out[i, c] = abs(tq[0] + tq[2]) / nm_per_amp
        out[i, c + 1] = abs(tq[1] + tq[3]) / nm_per_amp
        out[i, c + 2] = 0.5 * (wv[0] + wv[2]) * radius
        out[i, c + 3] = 0.5 * (wv[1] + wv[3]) * radius
