"""Run-to-run variability: per-reset draws of material parameters, IMU mounting and payload.

Two real recordings on one material differ: the ground is wetter or looser, the IMU sits a
little differently on its mount, the robot carries another load. ``material_variation=s``
(an env option) draws those differences at every reset from the ranges below, scaled by
``s`` (0: none, 1: the realistic setting, up to ``MAX_VARIATION``). The draws happen at reset
only, so stepping costs the same.

The ranges are priors, chosen from the sources named beside each; they are to be replaced by
the calibration spread of ``terrain-env calibrate-sim``'s per-run statistics. Multiplicative
ranges are log-symmetric: a factor ``(1 + r) ** (s * u)`` with ``u`` uniform in [-1, 1], so
any ``s`` keeps a parameter positive.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from terrain_env.terrain.materials import TerrainMaterial

#: the largest ``material_variation`` accepted (3x the realistic ranges)
MAX_VARIATION = 3.0
#: material factors at ``material_variation=1``: a parameter is scaled by up to (1 + r) or
#: 1 / (1 + r). Friction: a surface class spans about +-15 % with moisture, temperature and
#: wear (dry asphalt 0.7-0.9). Rolling resistance: textbook coefficients span about 1.5x within
#: a class (asphalt 0.010-0.015, dirt road 0.04-0.08). Texture amplitude: 30 %, a guess of
#: the same order (surface texture of one road class varies along it and with wear).
#: Softness (solref time constant, solimp width): 20 %, loose soil and snow compaction vary
#: between recordings.
FRICTION_RANGE = 0.15
ROLLING_RANGE = 0.5
ROUGHNESS_RANGE = 0.3
SOFTNESS_RANGE = 0.2
#: lug-impact excitation (``impact_excitation``, the Husky's vibration model): 70 %. BorealTC's
#: calibration runs spread the log of the horizontal vibration level (acc x and y, mean over
#: the five classes) by 0.32 from run to run; the simulated Husky at the same speeds, with
#: every other draw, by 0.07 (``examples/session_spread.py``), so the ground's excitation
#: must spread it by sqrt(0.32^2 - 0.07^2) = 0.31 = ln(1.7) / sqrt(3) (a log-uniform factor).
#: Measured with it: 0.22 on the training seeds that set it, 0.27 on report seeds; ice, whose
#: shaking is mostly the drivetrain tone (no draw varies it), stays too alike (0.11-0.20
#: against 0.45-0.56 real)
IMPACT_RANGE = 0.7
#: the stiffest contact time constant drawn (s): the catalogue's stiffest, so a draw never
#: makes a contact stiffer than the physics step was sized for
MIN_SOLREF_S = 0.012
#: IMU mounting misalignment, degrees per axis at variation 1: board-to-chassis mounting
#: tolerance of a few screws and standoffs (about 1-2 degrees) plus the sensor's own axis
#: misalignment (ADXL345 / ITG-3200: about +-1 % cross-axis sensitivity, 0.6 degrees)
MISALIGN_DEG = 2.0
#: IMU bias at variation 1, per axis, uniform +-: accelerometer 0.2 m/s^2 (half the
#: ADXL345's +-40 mg zero-g offset, what a level calibration at start leaves); gyro 1 deg/s
#: (the ITG-3200's zero-rate offset after a start-up calibration drifts about this much with
#: temperature over a recording)
ACC_BIAS = 0.2
GYRO_BIAS_DEG = 1.0
#: payload on the chassis (rover) or trunk (quadruped) at variation 1: 0-20 % of the robot's
#: mass, uniform (a sensor box, a battery swap, a small cargo)
PAYLOAD_FRACTION = 0.2


#: the env option's default: the realistic setting (at 1 the simulated Husky's run-to-run spread
#: of vibration levels is 0.27 against BorealTC's 0.32, ``examples/session_spread.py``)
DEFAULT_VARIATION = 1.0

#: the option's description in the env docstrings (and so in docs/environments.md)
VARIATION_DOC = """``material_variation`` (float in [0, 3], default 1.0, the realistic setting;
0: off, every reset on the catalogue's materials; other values scale every range): run-to-run
variability drawn at each reset from the reset seed, at no per-step cost. Each material of the
layout gets its friction scaled by up to 1.15x or 1/1.15x, rolling resistance 1.5x, texture
amplitude 1.3x, softness (solref time constant, solimp width) 1.2x and the Husky's lug-impact
excitation 1.7x; the IMU site is rotated by up to 2 degrees per axis and its accelerometer and
gyro get a bias of up to +-0.2 m/s^2 and +-1 deg/s per axis (with ``sensor_noise`` on); the
chassis or trunk carries a payload of 0-20 % of the robot's mass. The draws are in
``env.variation_draw``. The ranges are priors (sources in ``terrain_env.envs.variation``);
with them the simulated Husky's recordings on one ground differ about as much as BorealTC's
(``examples/session_spread.py``). A varied reset rebuilds the model even with a fixed
``texture_seed`` (the texture cache serves only unvaried resets)."""


def _factor(rng: np.random.Generator, r: float, s: float) -> float:
    return float((1.0 + r) ** (s * rng.uniform(-1.0, 1.0)))


def vary_material(m: TerrainMaterial, rng: np.random.Generator, s: float) -> TerrainMaterial:
    """A copy of ``m`` with friction, rolling resistance, texture amplitude, softness and
    lug-impact excitation scaled by one draw each (the same name and labels: it is still the
    same material)."""
    f, roll = _factor(rng, FRICTION_RANGE, s), _factor(rng, ROLLING_RANGE, s)
    rough, soft, width = (_factor(rng, ROUGHNESS_RANGE, s), _factor(rng, SOFTNESS_RANGE, s),
                          _factor(rng, SOFTNESS_RANGE, s))
    impact = _factor(rng, IMPACT_RANGE, s)
    slide, spin, rolling = m.friction
    tau, damp = m.solref
    dmin, dmax, w = m.solimp
    return dataclasses.replace(
        m, friction=(slide * f, spin * f, rolling * roll),
        solref=(max(tau * soft, min(tau, MIN_SOLREF_S)), damp),
        solimp=(dmin, dmax, w * width), roughness_rms_m=m.roughness_rms_m * rough,
        impact_excitation=min(m.impact_excitation * impact, 100.0))  # the field's bound


@dataclass(frozen=True)
class VariationDraw:
    """What one reset drew: varied materials (in the tile map's order), IMU mounting rotation
    (quaternion w, x, y, z, applied to the IMU site), IMU biases, and the payload as a
    fraction of the robot's mass."""

    materials: tuple[TerrainMaterial, ...]
    imu_quat: np.ndarray
    acc_bias: np.ndarray
    gyro_bias: np.ndarray
    payload_fraction: float


def draw_variation(rng: np.random.Generator, materials: tuple[TerrainMaterial, ...],
                 s: float) -> VariationDraw:
    """One reset's draws, in a fixed order (materials, mounting, biases, payload)."""
    mats = tuple(vary_material(m, rng, s) for m in materials)
    angles = np.radians(MISALIGN_DEG * s) * rng.uniform(-1.0, 1.0, 3)
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, angles / max(np.linalg.norm(angles), 1e-12),
                              float(np.linalg.norm(angles)))
    acc = ACC_BIAS * s * rng.uniform(-1.0, 1.0, 3)
    gyro = np.radians(GYRO_BIAS_DEG) * s * rng.uniform(-1.0, 1.0, 3)
    payload = PAYLOAD_FRACTION * s * float(rng.uniform())
    return VariationDraw(mats, quat, acc, gyro, payload)
