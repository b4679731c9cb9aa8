"""Chassis vibration the rigid-body simulation does not resolve, as the rover's IMU feels it.

A real skid-steer rover's IMU shakes even on smooth ground: drivetrain torque ripple and the
tyre lugs striking the ground excite the chassis and the IMU mount, whose compliance turns
those impulses into a resonant vibration. The MuJoCo model is rigid below its 400 Hz step and
its tyres roll as spheres, so none of that appears in the simulated stream. This model adds it
to the clean IMU columns of each stream block, before the sensor noise:

* **Excitation** (a base acceleration ``u`` of the mount, per axis ``k``, m/s^2)::

      u_k = axis_gain_k * (impact_ms2 * e * sqrt(v / 1 m/s) * tanh((v / 0.02)^2) * LP_b(n_k)(t)
                           + (ripple_ms2 + ripple_per_nm * |tau|) * (v / 1 m/s)^p
                             * tanh(v / 0.05) * r(t))

  ``v`` is the mean wheel rim speed (m/s), ``|tau|`` the mean wheel torque magnitude (N m),
  ``e`` the ground's ``impact_excitation`` (a material field; the mean over the four wheels'
  materials), ``n_k`` unit-variance differenced white noise (lug impacts: each kick is undone,
  so the base stays put and the input has no power at 0 Hz; their rate grows with the speed,
  so their power does, hence the square root; below ~2 cm/s the strikes fade out, see
  :data:`IMPACT_ON`), low-passed (first order) at the ground's
  ``impact_bandwidth_hz`` ``b`` (a material field, the wheels' mean: a lug strike on hard,
  brittle ground is short and wide-band, on soft ground long and dull) and ``r`` the
  drivetrain tone: unit-rms sines at ``ripple_order`` cycles per wheel revolution of each
  wheel's angle, so its pitch follows the wheel speed and its amplitude the transmitted
  torque (gear-mesh force) and, with ``ripple_speed_exp`` ``p`` > 0, the speed.
* **Mount**: per axis a base-excited spring-damper (natural frequency ``mount_freq_xy_hz``
  for x and y, ``mount_freq_z_hz`` for z, damping ratio ``damping_ratio``), integrated exactly
  for a held input (matrix exponential, once per build). The IMU reads the mount's absolute
  acceleration ``-(2 zeta w z' + w^2 z)`` of the relative deflection ``z``: the base input
  below the resonance, amplified ``~1 / (2 zeta)`` at it, attenuated above.
* **Rocking**: a deflecting mount tilts; the gyros read deflection rate / lever arm
  (``rock_radius_m``: roll and yaw from the lateral deflection, pitch from the fore-aft one).

Everything is seeded: the white noise is a counter-based hash of (episode seed, sample index,
axis), so a block's draws do not depend on how the episode is cut into blocks, and no
generator is consumed per step. One compiled kernel per block; the same kernel post-processes
a recorded clean stream (:func:`add_vibration`), which is what the calibration fits on.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from terrain_env.utils.checks import check_real

#: each parameter's allowed range (inclusive), checked at construction
RANGES: dict[str, tuple[float, float]] = {
    "mount_freq_xy_hz": (1.0, 150.0),
    "mount_freq_z_hz": (1.0, 150.0),
    "damping_ratio": (0.01, 2.0),
    "impact_ms2": (0.0, 200.0),
    "ripple_ms2": (0.0, 200.0),
    "ripple_per_nm": (0.0, 50.0),
    "ripple_order": (0.5, 200.0),
    "ripple_speed_exp": (0.0, 3.0),
    "axis_gain": (0.0, 10.0),
    "rock_radius_m": (0.02, 1000.0),
}
SPEED_ON = 0.05  # m/s: the drivetrain tone fades in over the first few cm/s (tanh(v / this))
#: m/s: the lug impacts fade in as ``tanh((v / IMPACT_ON)^2)``. The square root alone has an
#: infinite slope at 0: a Husky told to stand still, whose wheels creep and jitter at 2-8 mm/s
#: in the contact solver, had 0.04-0.09 of its 1 m/s impact level, and its accelerometers at
#: rest stepped 1.5-1.8x as much as BorealTC's, whose wheels read under 1 mm/s there
#: (``examples/standstill_noise.py``). A strike needs the tyre to roll onto a lug, and its
#: energy goes with the speed squared: under 2 cm/s they fade (at 3 mm/s to 0.02), while at
#: the slowest calibration drive (``calibrate.MIN_SPEED``, 0.05 m/s) the factor is 0.99999.
IMPACT_ON = 0.02


@dataclasses.dataclass(frozen=True)
class ChassisVibration:
    """The parameters of the unresolved chassis vibration (module docstring); all physical.

    Defaults are priors, each with its source; ``terrain-env calibrate-sim --vibration`` fits
    them to real recordings."""

    #: horizontal mount mode (Hz). Prior: a rubber-isolated electronics plate, 10-30 Hz
    #: typical; 17 Hz is the centre of the 15-20 Hz band where BorealTC's acc y peaks
    mount_freq_xy_hz: float = 17.0
    #: vertical mode (Hz). Prior: four tyres of ~50 kN/m (a 13 in pneumatic tyre at low
    #: pressure) under the 39 kg chassis, sqrt(4 k / m) / 2 pi = 11 Hz, stiffened by the mount
    mount_freq_z_hz: float = 14.0
    #: damping ratio of the modes. Prior: 0.1, rubber isolators and tyres (0.05-0.15)
    damping_ratio: float = 0.1
    #: rms base acceleration (m/s^2, 0-200 Hz, before the ground's low-pass) of lug impacts
    #: at 1 m/s on ground of impact_excitation 1. Prior: 12 m/s^2, which puts the mount's
    #: response near the real Husky's horizontal 2 m/s^2 on asphalt at its typical 0.2 m/s
    impact_ms2: float = 12.0
    #: drivetrain tone at no load (m/s^2 rms; motor commutation and gear-mesh ripple). Prior
    #: 0.5: the real Husky's ~0.8 m/s^2 on smooth ice, where the load is lowest
    ripple_ms2: float = 0.5
    #: tone growth per N m of mean wheel torque (m/s^2 per N m). Prior: 0.05 (the Jackal's
    #: gear tone of 0.25 per N m scaled by the Husky's torque scale 5)
    ripple_per_nm: float = 0.05
    #: tone cycles per wheel revolution. Prior: 18, the rovers' gear-mesh order
    ripple_order: float = 18.0
    #: the tone's growth with speed: its level is scaled by ``(v / 1 m/s) ** this``. Prior 0
    #: (a level set by the load alone); a gear-mesh force grows with the mesh speed, and the
    #: real Husky shakes more on smooth ice at 0.35 m/s than on flooring at 0.19 m/s
    ripple_speed_exp: float = 0.0
    #: excitation share per axis (x fore-aft: lug impacts, y lateral: scrub, z vertical).
    #: Prior (1, 1, 0.5): BorealTC's horizontal axes shake about twice the vertical one
    axis_gain: tuple[float, float, float] = (1.0, 1.0, 0.5)
    #: lever arms (m) turning mount deflection rate into roll, pitch and yaw rate. Prior: the
    #: IMU's height above the ground (0.28 m) for roll and pitch, its 0.19 m lead ahead of the
    #: chassis centre for yaw (Clearpath's husky_description IMU mount)
    rock_radius_m: tuple[float, float, float] = (0.28, 0.28, 0.19)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            lo, hi = RANGES[f.name]
            value = getattr(self, f.name)
            if isinstance(value, tuple | list):
                if len(value) != 3:
                    raise ValueError(f"ChassisVibration {f.name} must give 3 values (x, y, z "
                                     f"or roll, pitch, yaw), got {value!r}")
                for axis, v in zip("012", value, strict=True):
                    check_real(f"ChassisVibration {f.name}[{axis}]", v, lo, hi=hi)
                object.__setattr__(self, f.name, tuple(float(v) for v in value))
            else:
                check_real(f"ChassisVibration {f.name}", value, lo, hi=hi)

    def to_dict(self) -> dict[str, float | list[float]]:
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in dataclasses.asdict(self).items()}


def mount_matrices(vib: ChassisVibration, dt: float) -> tuple[np.ndarray, np.ndarray,
                                                                np.ndarray]:
    """Exact held-input discretisation of the three mounts: ``A [3, 2, 2]``, ``B [3, 2]`` and
    the output gains ``C [3, 2]`` (absolute acceleration = ``C @ (z, z')``)."""
    return _mount_matrices(vib.mount_freq_xy_hz, vib.mount_freq_z_hz, vib.damping_ratio,
                           float(dt))


@functools.lru_cache(maxsize=64)
def _mount_matrices(f_xy: float, f_z: float, zeta: float, dt: float):
    from scipy.linalg import expm

    A, B, C = np.zeros((3, 2, 2)), np.zeros((3, 2)), np.zeros((3, 2))
    for k, f in enumerate((f_xy, f_xy, f_z)):
        w = 2 * math.pi * f
        M = np.zeros((3, 3))  # augmented [[F, G], [0, 0]]: expm gives A and B at once
        M[:2, :2] = [[0.0, 1.0], [-w * w, -2 * zeta * w]]
        M[1, 2] = -1.0  # z'' = -u - 2 zeta w z' - w^2 z (z: deflection relative to the base)
        E = expm(M * dt)
        A[k], B[k] = E[:2, :2], E[:2, 2]
        C[k] = (-w * w, -2 * zeta * w)
    for a in (A, B, C):
        a.setflags(write=False)
    return A, B, C


class VibrationState:
    """Per-env state of the model: mount deflections, the episode seed, the sample count."""

    def __init__(self, vib: ChassisVibration, dt: float, wheel_radius: float):
        self.vib = vib
        self.A, self.B, self.C = mount_matrices(vib, dt)
        self.radius = float(wheel_radius)
        self.dt = float(dt)
        self.gain = np.asarray(vib.axis_gain, np.float64)
        self.inv_rock = 1.0 / np.asarray(vib.rock_radius_m, np.float64)
        self.state = np.zeros((3, 3))  # per axis: deflection, its rate, the low-passed kick
        self.phase = np.zeros(4)
        self.seed = np.uint64(0)
        self.count = 0
        #: the rocking the gyros got at the block's last sample (roll, pitch, yaw rate)
        self.last_gyro = np.zeros(3)

    def reset(self, seed: int) -> None:
        """A new episode: the mounts at rest, new noise and tone phases from ``seed``."""
        self.state[:] = 0.0
        self.seed = np.uint64(int(seed) % 2**64)
        self.phase = np.random.default_rng(int(seed)).uniform(0, 2 * math.pi, 4)
        self.count = 0
        self.last_gyro[:] = 0.0

    def apply(self, src: np.ndarray, wpos0: int, wvel0: int, trq0: int, ids: np.ndarray,
              impact_table: np.ndarray, block: np.ndarray, acc0: int, gyro0: int) -> None:
        """Add the vibration of the ``len(src)`` samples to ``block``'s acc and gyro columns in
        place; ``src`` holds the wheel angle, speed and torque columns (FL FR RL RR) at the
        given starts, ``ids[:4]`` the wheels' material ids into the rows of ``impact_table``
        (``impact_excitation``, ``impact_bandwidth_hz``; -1: no ground)."""
        v = self.vib
        vibrate(src, wpos0, wvel0, trq0, ids, impact_table, self.dt, self.radius, self.seed,
                self.count, self.A, self.B, self.C, self.state, self.gain, v.impact_ms2,
                v.ripple_ms2, v.ripple_per_nm, v.ripple_order, v.ripple_speed_exp, self.phase,
                self.inv_rock,
                SPEED_ON, IMPACT_ON, block, acc0, gyro0)
        self.count += src.shape[0]
        zd_x, zd_y = self.state[0, 1], self.state[1, 1]
        self.last_gyro[:] = (zd_y * self.inv_rock[0], zd_x * self.inv_rock[1],
                             zd_y * self.inv_rock[2])


_HALF_SQRT2 = math.sqrt(0.5)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True)
def _mix(x):
    """splitmix64's finaliser: a well-mixed 64-bit hash of ``x``."""
    x = (x ^ (x >> np.uint64(30))) * _M1
    x = (x ^ (x >> np.uint64(27))) * _M2
    return x ^ (x >> np.uint64(31))


@njit(cache=True)
def hashed_normal(seed, index, axis):
    """A standard normal drawn from (seed, sample index, axis) alone (Box-Muller)."""
    key = seed + _GOLDEN * np.uint64(index * 8 + axis + 1)
    h1 = _mix(key)
    h2 = _mix(h1 ^ _GOLDEN)
    u1 = (np.float64(h1 >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)
    u2 = np.float64(h2 >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True)
def vibrate(src, wpos0, wvel0, trq0, ids, impact_table, dt, radius, seed, count, A, B, C, state,
            gain, impact_ms2, ripple_ms2, ripple_per_nm, order, speed_exp, phase, inv_rock,
            speed_on, impact_on, block, acc0, gyro0):
    """The model of the module docstring over one block (``state`` updated in place)."""
    e, b, n = 0.0, 0.0, 0
    for w in range(4):
        if ids[w] >= 0:
            e += impact_table[ids[w], 0]
            b += impact_table[ids[w], 1]
            n += 1
    e = e / 4.0  # a wheel off the map (id -1) strikes nothing
    alpha = 1.0 - math.exp(-2.0 * math.pi * (b / n if n else 1.0) * dt)
    for i in range(src.shape[0]):
        v, tq, tone = 0.0, 0.0, 0.0
        for w in range(4):
            v += abs(src[i, wvel0 + w])
            tq += abs(src[i, trq0 + w])
            tone += math.sin(order * src[i, wpos0 + w] + phase[w])
        v *= radius / 4.0
        tq /= 4.0
        growth = 1.0 if speed_exp == 0.0 else (v ** speed_exp if v > 0.0 else 0.0)
        tone *= (ripple_ms2 + ripple_per_nm * tq) * growth * math.tanh(v / speed_on) \
            / math.sqrt(2.0)
        impact = impact_ms2 * e * math.sqrt(v) * math.tanh((v / impact_on) ** 2)
        for k in range(3):
            kick = hashed_normal(seed, count + i, k) - hashed_normal(seed, count + i - 1, k)
            state[k, 2] += alpha * (kick * _HALF_SQRT2 - state[k, 2])
            u = gain[k] * (impact * state[k, 2] + tone)
            z, zd = state[k, 0], state[k, 1]
            z1 = A[k, 0, 0] * z + A[k, 0, 1] * zd + B[k, 0] * u
            zd1 = A[k, 1, 0] * z + A[k, 1, 1] * zd + B[k, 1] * u
            state[k, 0], state[k, 1] = z1, zd1
            block[i, acc0 + k] += C[k, 0] * z1 + C[k, 1] * zd1
        block[i, gyro0] += state[1, 1] * inv_rock[0]  # roll: lateral deflection rate
        block[i, gyro0 + 1] += state[0, 1] * inv_rock[1]  # pitch: fore-aft
        block[i, gyro0 + 2] += state[1, 1] * inv_rock[2]  # yaw: lateral, ahead of the centre


def add_vibration(x: np.ndarray, channels: Sequence[str], rate_hz: float,
                  vib: ChassisVibration, wheel_radius: float, impact_excitation: float,
                  impact_bandwidth_hz: float, seed: int) -> np.ndarray:
    """A float64 copy of a recorded rover stream ``x [n, channels]`` (recorded without the
    model) with the vibration added, on one ground of ``impact_excitation`` and
    ``impact_bandwidth_hz``: the env's kernel
    over the whole stream, driven by the stream's wheel columns."""
    ch = list(channels)
    need = ["acc_x", "gyro_x", "wheel_pos_FL", "wheel_vel_FL", "torque_FL"]
    missing = [c for c in need if c not in ch]
    if missing:
        raise ValueError(f"add_vibration needs the rover channels {need}; missing {missing}")
    out = np.array(x, np.float64)
    st = VibrationState(vib, 1.0 / float(rate_hz), wheel_radius)
    st.reset(seed)
    ids = np.zeros(5, np.int64)
    table = np.array([[float(impact_excitation), float(impact_bandwidth_hz)]])
    st.apply(out, ch.index("wheel_pos_FL"), ch.index("wheel_vel_FL"), ch.index("torque_FL"),
             ids, table, out, ch.index("acc_x"), ch.index("gyro_x"))
    return out
