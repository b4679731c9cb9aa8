"""The Husky's chassis vibration model: its physics on known inputs, determinism under a seed,
parameter checks, the calibration on made-up recordings, and the other robots untouched."""

from __future__ import annotations

import dataclasses
import json
import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.signal import welch

import terrain_env  # noqa: F401  (registers the envs)
from terrain_env.experiments import calibrate_vibration as cv
from terrain_env.robots.rover.model import ROVERS, get_rover, robot_vibration
from terrain_env.robots.rover.vibration import (
    RANGES,
    ChassisVibration,
    VibrationState,
    add_vibration,
    hashed_normal,
    mount_matrices,
)
from terrain_env.terrain.materials import TerrainMaterial, get_material

CHANNELS = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z",
            *(f"wheel_pos_{w}" for w in ("FL", "FR", "RL", "RR")),
            *(f"wheel_vel_{w}" for w in ("FL", "FR", "RL", "RR")),
            *(f"torque_{w}" for w in ("FL", "FR", "RL", "RR")))
RATE = 400.0
RADIUS = 0.1651


def _rolling(seconds: float = 20.0, speed: float = 0.3, torque: float = 2.0) -> np.ndarray:
    """A clean stream of a rover rolling straight at ``speed`` (m/s) with ``torque`` per wheel."""
    n = int(seconds * RATE)
    x = np.zeros((n, len(CHANNELS)))
    w = speed / RADIUS
    x[:, CHANNELS.index("acc_z")] = 9.81
    for k, c in enumerate(CHANNELS):
        if c.startswith("wheel_pos"):
            x[:, k] = w * np.arange(n) / RATE
        elif c.startswith("wheel_vel"):
            x[:, k] = w
        elif c.startswith("torque"):
            x[:, k] = torque
    return x


def test_the_hashed_noise_is_standard_normal_and_depends_on_its_key_only() -> None:
    draws = np.array([hashed_normal(np.uint64(7), i, 0) for i in range(20000)])
    assert abs(draws.mean()) < 0.03 and draws.std() == pytest.approx(1.0, abs=0.03)
    assert hashed_normal(np.uint64(7), 5, 1) == hashed_normal(np.uint64(7), 5, 1)
    assert hashed_normal(np.uint64(7), 5, 1) != hashed_normal(np.uint64(8), 5, 1)
    assert abs(np.corrcoef(draws[:-1], draws[1:])[0, 1]) < 0.03


def test_the_mount_resonates_at_its_frequency() -> None:
    vib = ChassisVibration(mount_freq_xy_hz=12.0, mount_freq_z_hz=30.0, damping_ratio=0.05,
                           ripple_ms2=0.0, ripple_per_nm=0.0)
    y = add_vibration(_rolling(), CHANNELS, RATE, vib, RADIUS, 1.0, 200.0, seed=3)
    f, p = welch(y[:, :3], fs=RATE, nperseg=2048, axis=0)
    assert f[np.argmax(p[:, 0])] == pytest.approx(12.0, abs=1.0)
    assert f[np.argmax(p[:, 2])] == pytest.approx(30.0, abs=1.5)
    # the exact discretisation: a free mount follows the analytic damped oscillation
    A, _, C = mount_matrices(vib, 1 / RATE)
    z = np.array([1e-3, 0.0])
    for _ in range(100):
        z = A[0] @ z
    w, zeta, t = 2 * math.pi * 12.0, 0.05, 100 / RATE
    wd = w * math.sqrt(1 - zeta**2)
    exact = 1e-3 * math.exp(-zeta * w * t) * (math.cos(wd * t) + zeta * w / wd * math.sin(wd * t))
    assert z[0] == pytest.approx(exact, rel=1e-9, abs=1e-15)
    assert C[0].tolist() == pytest.approx([-w * w, -2 * 0.05 * w])


def test_the_vibration_grows_with_speed_ground_and_torque() -> None:
    vib = ChassisVibration(ripple_ms2=0.0, ripple_per_nm=0.0)

    def level(speed=0.3, impact=1.0, torque=2.0, v=vib) -> float:
        x = _rolling(speed=speed, torque=torque)
        return float((add_vibration(x, CHANNELS, RATE, v, RADIUS, impact, 30.0, 1)[:, 0]
                      - x[:, 0]).std())

    assert level(speed=1.2) == pytest.approx(2 * level(speed=0.3), rel=0.1)  # sqrt(speed)
    assert level(impact=3.0) == pytest.approx(3 * level(impact=1.0), rel=1e-6)
    assert level(impact=0.0) == 0.0
    tone = ChassisVibration(impact_ms2=0.0, ripple_ms2=0.5, ripple_per_nm=0.2)
    assert level(torque=10.0, v=tone) > 2 * level(torque=1.0, v=tone)
    assert level(speed=0.0, v=tone) == 0.0  # a standing robot's drivetrain is quiet
    # ripple_speed_exp p scales the tone by (v / 1 m/s)^p; p = 0 is the tone as it was
    for speed in (0.3, 1.5):
        grown = dataclasses.replace(tone, ripple_speed_exp=1.0)
        assert level(speed=speed, v=grown) == pytest.approx(speed * level(speed=speed, v=tone),
                                                            rel=1e-9)


def test_wheels_creeping_at_rest_strike_no_lugs() -> None:
    vib = ChassisVibration(ripple_ms2=0.0, ripple_per_nm=0.0)

    def level(speed: float) -> float:
        x = _rolling(speed=speed)
        return float((add_vibration(x, CHANNELS, RATE, vib, RADIUS, 1.0, 30.0, 1)[:, 0]
                      - x[:, 0]).std())

    # the solver's mm/s creep of a standing robot: the impacts have faded (tanh((v / 2 cm/s)^2))
    assert level(0.003) < 0.03 * math.sqrt(0.003 / 0.3) * level(0.3)
    # from the slowest calibration drive up, the square root alone
    assert level(0.05) == pytest.approx(math.sqrt(0.05 / 0.3) * level(0.3), rel=0.05)


def test_blocks_and_whole_stream_agree() -> None:
    x, vib = _rolling(seconds=2.0), ChassisVibration()
    whole = add_vibration(x, CHANNELS, RATE, vib, RADIUS, 1.0, 30.0, seed=11)
    st = VibrationState(vib, 1 / RATE, RADIUS)
    st.reset(11)
    out = x.copy()
    ids, table = np.zeros(5, np.int64), np.array([[1.0, 30.0]])
    for i in range(0, len(x), 8):  # the env's blocks of frame_skip samples
        st.apply(x[i:i + 8], 6, 10, 14, ids, table, out[i:i + 8], 0, 3)
    assert np.array_equal(out, whole)
    assert not np.array_equal(whole, add_vibration(x, CHANNELS, RATE, vib, RADIUS, 1.0, 30.0, 12))


def _drive(seed: int, steps: int = 130) -> tuple[np.ndarray, tuple[str, ...]]:
    env = gym.make("terrain_env/Rover-v0", robot="husky",
                   layout={"kind": "stripes", "materials": ["asphalt"]})
    env.reset(seed=seed)
    rows = [env.step(np.array([0.3, 0.0], np.float32))[4]["sensors"] for _ in range(steps)]
    channels = env.unwrapped.sensor_channels
    env.close()
    return np.concatenate(rows), channels


def test_the_husky_is_deterministic_under_a_seed_and_shakes() -> None:
    from terrain_env.experiments.calibrate import statistics

    (a, ch), (b, _), (c, _) = _drive(0), _drive(0), _drive(1)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    with robot_vibration("husky", None):
        quiet, _ = _drive(0)
    assert get_rover("husky").vibration is not None  # restored on leaving
    loud, calm = statistics(a[200:], ch, RATE), statistics(quiet[200:], ch, RATE)
    assert loud["var_acc_x"] > 4 * calm["var_acc_x"] and loud["var_acc_y"] > 4 * calm[
        "var_acc_y"]
    assert loud["motor_current"] == pytest.approx(calm["motor_current"], rel=0.2)


def test_the_other_rovers_have_no_vibration_model() -> None:
    assert ROVERS["jackal"].vibration is None and ROVERS["small"].vibration is None


@pytest.mark.parametrize(("change", "match"), [
    ({"damping_ratio": -1.0}, "damping_ratio must be >= 0.01 and <= 2 .*, got -1.0"),
    ({"mount_freq_xy_hz": 500.0}, "mount_freq_xy_hz must be >= 1 and <= 150 .*, got 500.0"),
    ({"ripple_order": float("nan")}, "ripple_order must be >= 0.5 .*, got nan"),
    ({"impact_ms2": "3"}, "impact_ms2 must be >= 0 and <= 200 .*, got '3'"),
    ({"axis_gain": (1.0, 1.0)}, r"axis_gain must give 3 values .*, got \(1.0, 1.0\)"),
    ({"rock_radius_m": (0.3, 0.0, 0.2)}, r"rock_radius_m\[1\] must be >= 0.02 .*, got 0.0"),
])
def test_bad_parameters_are_refused_with_the_value_and_the_range(change, match) -> None:
    with pytest.raises(ValueError, match="ChassisVibration " + match):
        ChassisVibration(**change)
    assert set(RANGES) == set(ChassisVibration.__dataclass_fields__)


def test_bad_impact_excitation_is_refused() -> None:
    base = get_material("asphalt")
    with pytest.raises(ValueError, match=r"impact_excitation must be a number in \[0, 100\]"):
        TerrainMaterial(**{**base.__dict__, "impact_excitation": -0.5})
    with pytest.raises(ValueError, match="ChassisVibration"):
        with robot_vibration("husky", {"damping_ratio": 0.1}):
            pass


def test_the_calibration_moves_towards_a_made_up_target(fake_borealtc, tmp_path, cli) -> None:
    root = fake_borealtc({"ICE": 2.0, "ASPHALT": 0.5}, runs=2, seconds=6.0)
    out = tmp_path / "vib"
    code, stdout, err = cli(["calibrate-sim", "--robot", "husky", "--root", str(root),
                             "--vibration", "--trials", "80", "--seconds", "3", "--drives",
                             "1", "--out", str(out)])
    assert code == 0, err
    doc = json.loads((out / "materials.json").read_text())
    assert doc["objective_fitted"] < doc["objective_prior"]
    rows = doc["classes"].values()
    assert np.mean([r["distance_after"] for r in rows]) < np.mean(
        [r["distance_before"] for r in rows])  # the objective: the mean over the classes
    assert all(set(r["real"]) == set(cv.IMU_STATS) for r in rows)
    # the made-up ICE shakes 4x as hard as the made-up ASPHALT: the fit orders the grounds so
    assert doc["classes"]["ICE"]["impact_excitation"] > doc["classes"]["ASPHALT"][
        "impact_excitation"]
    vib = cv.load_vibration(out / "materials.json")
    assert isinstance(vib, ChassisVibration) and vib.to_dict() == doc["vibration"]
    assert "| real ICE |" in (out / "vibration.md").read_text() and "impact" in stdout
    code, _, err = cli(["calibrate-sim", "--robot", "jackal", "--root", str(root),
                        "--vibration", "--trials", "0", "--out", str(tmp_path / "j")])
    assert code == 2 and "has no chassis vibration model" in err


def test_a_search_can_start_from_the_present_model(fake_borealtc, tmp_path) -> None:
    """``start="current"`` with no trial reports the robot's present model and the materials'
    present impact fields as the fit; an unknown start is refused before any drive."""
    root = fake_borealtc({"ICE": 2.0, "ASPHALT": 0.5}, runs=2, seconds=6.0)
    doc = cv.fit_vibration("husky", root, tmp_path / "cur", trials=0, seconds=3.0, drives=1,
                           start="current", progress=False, log=lambda s: None)
    assert doc["vibration"] == get_rover("husky").vibration.to_dict()
    assert doc["settings"]["start"] == "current"
    for cls, name in (("ICE", "ice"), ("ASPHALT", "asphalt")):
        m = get_material(name)
        assert doc["classes"][cls]["impact_excitation"] == pytest.approx(m.impact_excitation,
                                                                         abs=1e-4)
    space = {b.name: b for b in cv.vibration_space(["ICE"])}
    assert space["ripple_speed_exp"].start == 0.0 and not space["ripple_speed_exp"].log
    with pytest.raises(ValueError, match=r"start must be one of \['prior', 'current'\]"):
        cv.fit_vibration("husky", root, tmp_path / "bad", trials=0, start="middle")
