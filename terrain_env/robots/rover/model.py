"""Wheeled rovers: the variants' specs, MJCF paths, skid-steer kinematics, motor effects.

Three variants (``RoverEnv(robot=...)``): ``"jackal"`` (default), Jackal-like, 17 kg, as in
paper 000; ``"small"``, a 0.6 kg robot with 65 mm wheels like paper 001's (all four wheels
driven here; the paper's robot drives two); ``"husky"``, a Clearpath Husky A200, the robot of
the BorealTC recordings (``HUSKY`` below gives each number's source).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from terrain_env.robots.rover.constants import MAX_SPEED, WHEEL_RADIUS
from terrain_env.robots.rover.vibration import ChassisVibration
from terrain_env.sensors.noise import NOISE_PRESETS, ChannelNoise
from terrain_env.utils.checks import check_choice

_XMLS = Path(__file__).parent / "xmls"


@dataclass(frozen=True)
class MotorEffects:
    """What the drive motors do to the IMU, beyond moving the robot.

    * Magnetic interference: each side's motors, a few cm from the magnetometer, add a field
      proportional to their current (~ torque); direction fixed per side. This is why a
      magnetometer senses terrain load (rolling resistance, slope) on real rovers (paper 001).
    * Gear-mesh vibration: a tone at ``gear_teeth`` x the wheel rotation frequency on the
      accelerometer, amplitude proportional to |torque|: its frequency follows the speed, a
      nuisance that makes classifiers trained at one speed fail at another.
    """

    mag_ut_per_nm: float = 1.5  # microtesla per N m of one side's summed torque
    mag_dir_left: tuple[float, float, float] = (0.35, 0.2, 0.9)
    mag_dir_right: tuple[float, float, float] = (0.35, -0.2, 0.9)
    gear_teeth: int = 18
    gear_acc_per_nm: float = 0.25  # m/s^2 of tone per N m of |torque| (each wheel)

    def matrices(self, torque_scale: float) -> tuple[np.ndarray, np.ndarray]:
        """[4 torques -> 3 mag axes] coupling, and per-wheel tone amplitude per N m."""
        left = np.asarray(self.mag_dir_left) / np.linalg.norm(self.mag_dir_left)
        right = np.asarray(self.mag_dir_right) / np.linalg.norm(self.mag_dir_right)
        k = self.mag_ut_per_nm / torque_scale
        mag = np.stack([left, right, left, right]) * k  # FL, FR, RL, RR
        return mag, np.full(4, self.gear_acc_per_nm / torque_scale)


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
    # (dx, y) points (m, from the start position) whose highest ground sets the start height,
    # so the rover never starts inside a ramp; the env adds points under every wheel
    ground_probe: tuple[tuple[float, float], ...] = ((-0.2, 0.0), (0.2, 0.0))
    # typical drive torque (N m), so motor effects scale to the robot's size
    torque_scale: float = 1.0
    motor: MotorEffects = MotorEffects()
    # unresolved chassis and IMU-mount vibration (``vibration``); None: the rigid model alone
    vibration: ChassisVibration | None = None
    # the IMU's own noise per channel, (channel, ChannelNoise) pairs over the data-sheet
    # presets (``sensors.noise.NOISE_PRESETS``); a user's ``noise_overrides`` go over these
    imu_noise: tuple[tuple[str, ChannelNoise], ...] = ()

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
    "jackal": RoverSpec("jackal", str(_XMLS / "rover.xml"), WHEEL_RADIUS, 0.375, MAX_SPEED),
    "small": RoverSpec("small", str(_XMLS / "rover_small.xml"), 0.0325, 0.14, 0.6,
                       max_yaw_rate=3.0, max_wheel_speed=25.0, start_height=0.06,
                       torque_scale=0.01),
}

#: Clearpath Husky A200, so simulated drives can be set beside BorealTC's real ones.
#:
#: * Clearpath's Husky data sheet: 50 kg, 990 x 670 x 390 mm overall, 330 mm (13 in) wheels
#:   (radius 0.1651 m), track 555 mm, wheelbase 512 mm, 130 mm ground clearance, top speed
#:   1.0 m/s, 4WD skid steer. The MJCF (``xmls/rover_husky.xml``) puts 39.45 kg in the chassis
#:   and 2.637 kg in each wheel (the wheel mass of Clearpath's ``husky_description`` URDF):
#:   50.0 kg in all.
#: * Clearpath's ``husky_control/config/control.yaml``: 2.0 rad/s top yaw rate, and a wheel
#:   separation multiplier of 1.875 (the skid-steer effective track, ``track_factor``).
#: * IMU: the BorealTC README and data-set notes give its rate (100 Hz in the recordings'
#:   time stamps) but neither its part, placement nor ranges. The model uses Clearpath's
#:   standard IMU mount (URDF ``imu_joint``: 0.19 m ahead of and 0.149 m above the bottom
#:   plate's centre) and the rovers' IMU ranges (+-16 g, +-2000 deg/s,
#:   ``terrain_env.sensors.noise.NOISE_PRESETS``), which hold every BorealTC reading (at most
#:   14.3 g and 1.3 rad/s), with its white noise fitted at rest (``HUSKY_IMU_NOISE``). The
#:   stream runs at the physics rate, 400 Hz, as on every rover; consumers of BorealTC-rate
#:   data resample it.
#: * ``max_wheel_speed`` 9 rad/s: 1.0 m/s is 6.1 rad/s on a 0.1651 m wheel, plus room for the
#:   lane assist's steering at top speed (the Jackal's margin, 1.5x). ``torque_scale`` 5:
#:   mass x wheel radius relative to the Jackal (cruise torque scales so), so the motor
#:   effects keep the Jackal's size per typical torque; with no Husky figures for them, they
#:   are priors for a calibration against BorealTC (``terrain-env calibrate-sim``).
#: * ``start_height``: the chassis centre rests 0.252 m up (0.132 m clearance + 0.12 m half
#:   height); it starts 13 mm higher, above the highest ground under its wheels' outer edges
#:   (``ground_probe``): its 0.67 m width reaches into the next tile of a grid, where a ramp
#:   would otherwise hold a wheel.
#: The Husky's chassis vibration (``vibration``): ``ChassisVibration``'s priors fitted to
#: BorealTC's calibration half on each IMU axis's variance and band powers in eight bands
#: (4 significant digits of ``terrain-env calibrate-sim --robot husky --vibration --trials
#: 1500 --seconds 8``, docs/results/2026-12-22-husky-spectra.md; the grounds' fitted factors
#: are the data-set materials' ``impact_*`` fields). A 4.3 Hz horizontal and a 10.6 Hz
#: vertical mode, heavily damped (73 %: the real spectra are broad, 2-50 Hz), a tone 39
#: times per wheel turn (BorealTC's ice shows it at 12-15 Hz), lever arms of 1.8-3.5 m (not
#: physical: the rocking the gyros read is larger than a mount deflection explains).
HUSKY_VIBRATION = ChassisVibration(
    mount_freq_xy_hz=4.330, mount_freq_z_hz=10.62, damping_ratio=0.7271, impact_ms2=12.0,
    ripple_ms2=1.305, ripple_per_nm=0.02127, ripple_order=38.74,
    axis_gain=(1.0, 1.065, 0.2240), rock_radius_m=(2.310, 1.840, 3.459))
#: The Husky's IMU white noise per axis (``ChannelNoise.white_std`` per 400 Hz sample; the
#: rest of each channel is the preset's): fitted to BorealTC's stretches standing still (both
#: wheel speeds under 1 mm/s, the calibration half) on each axis's std after a 1 s moving
#: average and median absolute step at 100 Hz (4 significant digits of ``terrain-env
#: calibrate-sim --robot husky --rest --seconds 6``,
#: docs/results/2026-12-25-husky-imu-at-rest.md).
#: The accelerometers read 2.4-4.8x the ADXL345 data sheet's 0.06 m/s^2, the gyros 0.49-0.81x
#: the ITG-3200's 0.38 deg/s: the recordings' IMU is not named, and its rest includes the
#: powered robot's own hum.
HUSKY_IMU_NOISE: tuple[tuple[str, ChannelNoise], ...] = tuple(
    (f"{kind}_{axis}", dataclasses.replace(NOISE_PRESETS[kind], white_std=w))
    for kind, axis, w in (("acc", "x", 0.2892), ("acc", "y", 0.2683), ("acc", "z", 0.1463),
                          ("gyro", "x", 0.003226), ("gyro", "y", 0.003765),
                          ("gyro", "z", 0.005376)))
HUSKY = RoverSpec("husky", str(_XMLS / "rover_husky.xml"), 0.1651, 0.555, 1.0,
                  max_yaw_rate=2.0, track_factor=1.875, max_wheel_speed=9.0,
                  start_height=0.265, torque_scale=5.0, motor=MotorEffects(),
                  vibration=HUSKY_VIBRATION, imu_noise=HUSKY_IMU_NOISE,
                  ground_probe=tuple((dx, y) for dx in (-0.42, 0.0, 0.42)
                                     for y in (-0.335, 0.0, 0.335)))
ROVERS["husky"] = HUSKY


DEFAULT_ROVER = "jackal"  # the rover env's ``robot`` default


def get_rover(name: str) -> RoverSpec:
    check_choice("rover", name, sorted(ROVERS))  # also for unhashable names
    return ROVERS[name]


def top_speed(robot: str, rover: str | None = None) -> float | None:
    """The top speed (m/s) of env ``robot`` ("rover" with spec ``rover``, default
    ``DEFAULT_ROVER``), the bound of the speeds its controllers command; None for the
    quadruped, whose controllers command gaits."""
    if robot != "rover":
        return None
    return float(get_rover(DEFAULT_ROVER if rover is None else rover).max_speed)


@contextlib.contextmanager
def robot_vibration(name: str, vibration: ChassisVibration | None) -> Iterator[RoverSpec]:
    """Inside the block, rover ``name`` has the chassis vibration model ``vibration`` (None:
    none) in this process, for the envs built there; its spec is restored on leaving."""
    saved = get_rover(name)
    if vibration is not None and not isinstance(vibration, ChassisVibration):
        raise ValueError(f"vibration must be a ChassisVibration or None, got {vibration!r}")
    ROVERS[name] = dataclasses.replace(saved, vibration=vibration)
    try:
        yield ROVERS[name]
    finally:
        ROVERS[name] = saved
