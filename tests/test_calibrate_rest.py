"""The Husky's IMU at rest: its fitted white noise in the spec and the stream, the drive holding
still, the rest statistics, and ``calibrate-sim --rest`` on made-up recordings."""

from __future__ import annotations

import json

import numpy as np
import pytest

import terrain_env  # noqa: F401  (registers the envs)
from terrain_env.envs.rover import RoverEnv
from terrain_env.experiments import calibrate_rest as cr
from terrain_env.robots.rover.drive import RoverDrive
from terrain_env.robots.rover.model import HUSKY_IMU_NOISE, get_rover
from terrain_env.sensors.noise import NOISE_PRESETS, ChannelNoise

#: the white noise ``calibrate-sim --robot husky --rest --seconds 6`` fitted (model.py)
FITTED = {"acc_x": 0.2892, "acc_y": 0.2683, "acc_z": 0.1463, "gyro_x": 0.003226,
          "gyro_y": 0.003765, "gyro_z": 0.005376}


def _stream_white(env: RoverEnv) -> dict[str, float]:
    ch = list(env.stream.channels)
    return {a: float(env.stream.noise.white[ch.index(a)]) for a in FITTED}


def test_the_husky_streams_its_fitted_imu_noise_and_the_others_the_presets() -> None:
    assert {k: n.white_std for k, n in HUSKY_IMU_NOISE} == FITTED
    assert dict(get_rover("husky").imu_noise) == dict(HUSKY_IMU_NOISE)
    for k, n in HUSKY_IMU_NOISE:  # only the white noise is fitted; the rest is the preset's
        preset = NOISE_PRESETS[k.split("_")[0]]
        assert (n.bias_std, n.bias_walk, n.lsb, n.limit) == (preset.bias_std, preset.bias_walk,
                                                             preset.lsb, preset.limit)
    env = RoverEnv(robot="husky")
    assert _stream_white(env) == pytest.approx(FITTED)
    env.close()
    env = RoverEnv(robot="husky", noise_overrides={"acc_x": ChannelNoise(0.5)})
    assert _stream_white(env)["acc_x"] == 0.5 and _stream_white(env)["acc_y"] == 0.2683
    env.close()
    env = RoverEnv(robot="jackal")
    assert set(_stream_white(env).values()) == {NOISE_PRESETS["acc"].white_std,
                                                NOISE_PRESETS["gyro"].white_std}
    env.close()


def test_a_rover_told_to_stand_still_holds_its_wheels() -> None:
    drive = RoverDrive(get_rover("husky"), "velocity")
    drive.gyro_z = 0.02  # a gyro bias: the yaw loop would turn the robot in place to null it
    for _ in range(10):
        wheels, yaw = drive.wheel_targets(np.zeros(2), 0.02, None)
        assert wheels.tolist() == [0.0] * 4 and yaw == 0.0 and drive.yaw_int == 0.0
    wheels, _ = drive.wheel_targets(np.array([0.0, 0.5]), 0.02, None)  # a turn on the spot
    assert wheels[0] < 0 < wheels[1]
    wheels, _ = drive.wheel_targets(np.array([0.3, 0.0]), 0.02, None)  # driving: the loop acts
    assert wheels[0] != wheels[1] and drive.yaw_int != 0.0


def test_rest_statistics_of_white_noise() -> None:
    rng = np.random.default_rng(0)
    x = rng.standard_normal((20000, 6)) * np.array([0.1, 0.2, 0.3, 1e-3, 2e-3, 3e-3])
    s = cr.rest_statistics(x)
    sd = np.array([s[f"std_{a}"] for a in cr.AXES])
    step = np.array([s[f"step_{a}"] for a in cr.AXES])
    scale = np.array([0.1, 0.2, 0.3, 1e-3, 2e-3, 3e-3])
    assert sd / scale == pytest.approx(np.full(6, np.sqrt(0.99)), rel=0.02)
    assert step / scale == pytest.approx(np.full(6, 0.6745 * np.sqrt(2)), rel=0.03)
    with pytest.raises(ValueError, match="rest_statistics needs"):
        cr.rest_statistics(x[:50])


def _standing_run(folder, n: int, seconds: float, rng, acc: float, gyro: float) -> None:
    """A made-up BorealTC run standing still: white IMU noise, both wheel speeds 0."""
    t = np.arange(int(seconds * 100)) / 100
    imu = np.column_stack([t, *(gyro * rng.standard_normal((3, len(t)))),
                           *(acc * rng.standard_normal((2, len(t)))),
                           9.81 + acc * rng.standard_normal(len(t))])
    tp = np.arange(0.0, seconds, 0.1)
    pro = np.column_stack([tp, np.full(len(tp), 0.5), np.full(len(tp), 0.5),
                           np.zeros(len(tp)), np.zeros(len(tp))])
    np.savetxt(folder / f"imu_{n:02d}.csv", imu, delimiter=",",
               header="time,wx,wy,wz,ax,ay,az", comments="")
    np.savetxt(folder / f"pro_{n:02d}.csv", pro, delimiter=",",
               header="time,curL,curR,velL,velR", comments="")


def test_the_rest_fit_moves_towards_a_made_up_target(tmp_path, cli) -> None:
    root = tmp_path / "borealtc"
    rng = np.random.default_rng(0)
    for cls in ("ASPHALT", "ICE"):
        (root / cls).mkdir(parents=True)
        for n in range(2):
            _standing_run(root / cls, n, 6.0, rng, acc=0.05, gyro=0.004)
    out = tmp_path / "rest"
    code, stdout, err = cli(["calibrate-sim", "--robot", "husky", "--root", str(root), "--rest",
                             "--trials", "3", "--seconds", "2", "--drives", "1", "--out",
                             str(out)])
    assert code == 0, err
    doc = json.loads((out / "rest.json").read_text())
    assert len(doc["stretches"]["calibration"]) == 2 and doc["real_check"] is not None
    assert doc["distance_after"] < 0.5 * doc["distance_before"]
    fitted = doc["imu_noise"]
    # the made-up accelerometers are quieter than the Husky's, the gyros louder
    assert all(fitted[a]["white_std"] < FITTED[a] for a in ("acc_x", "acc_y", "acc_z"))
    assert all(fitted[a]["white_std"] > FITTED[a] for a in ("gyro_x", "gyro_y", "gyro_z"))
    assert "| real, calibration half (2) |" in (out / "rest.md").read_text()
    assert "white_std" in stdout
    # the same command again, the same numbers (seeded drives)
    code, _, err = cli(["calibrate-sim", "--robot", "husky", "--root", str(root), "--rest",
                        "--trials", "3", "--seconds", "2", "--drives", "1", "--out",
                        str(tmp_path / "again")])
    assert code == 0, err
    again = json.loads((tmp_path / "again" / "rest.json").read_text())
    assert again["imu_noise"] == fitted and again["history"] == doc["history"]
    code, _, err = cli(["calibrate-sim", "--robot", "husky", "--root", str(root), "--rest",
                        "--vibration", "--out", str(tmp_path / "both")])
    assert code == 2 and "two fits" in err
