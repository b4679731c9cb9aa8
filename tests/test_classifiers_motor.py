"""Motor channels: every method fits and predicts with them; the simulated rover exposes them
under BorealTC's names, so one classifier runs on real and simulated streams."""

from __future__ import annotations

import numpy as np
import pytest

import classifiers
from classifiers import io
from classifiers.features.motor import MOTOR_BASE, MOTOR_CHANNELS, ChannelPlan, motor_summary
from classifiers.online import OnlineClassifier, run_offline

IMU = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")
FEET = tuple(f"foot_vel_{leg}_{a}" for leg in ("FL", "FR", "RL", "RR") for a in "xyz")
CHANNELS = IMU + FEET + MOTOR_BASE
N, T = 60, 25


def motor_dataset(seed: int = 0, n: int = N):
    """Three classes that differ only in their motor current level: IMU channels are noise."""
    rng = np.random.default_rng(seed)
    cls = np.arange(n) % 3
    X = rng.normal(scale=0.3, size=(n, T, len(CHANNELS)))
    X[:, :, 2] += 9.8
    cur = CHANNELS.index("curL")
    X[:, :, cur] += 4.0 * cls[:, None]
    X[:, :, cur + 1] += 2.0 * cls[:, None]
    return X, np.array(["ice", "loam", "snow"])[cls]


def build(name: str, **extra):
    cls = classifiers.get_class(name)
    params = {**getattr(cls, "test_params", {}), **extra}
    if "motor_channels" in cls._get_param_names():
        params["motor_channels"] = MOTOR_CHANNELS
    else:  # fusion2025 names its inputs
        params["input_channels"] = IMU + FEET + MOTOR_CHANNELS
    return classifiers.make(name, sample_rate_hz=50.0, channels=CHANNELS, **params)


@pytest.mark.parametrize("name", classifiers.available())
def test_every_method_fits_and_predicts_with_motor_channels(name, tmp_path):
    clf = build(name)
    X, y = motor_dataset()
    if clf.multilabel:
        y = np.stack([y == "ice", y == "loam", y == "snow", y == "ice"], 1).astype(np.float32)
    clf.fit(X, y)
    assert set(MOTOR_CHANNELS) <= set(clf.used_channels_)
    assert set(MOTOR_BASE) <= set(clf.stream_channels_)
    assert not {"cur_sum", "vel_diff"} & set(clf.stream_channels_)  # derived, not read
    proba = clf.predict_proba(X)
    assert proba.shape == (N, len(clf.classes_)) and np.all(np.isfinite(proba))
    path = tmp_path / "m.safetensors"
    io.save(clf, path)
    np.testing.assert_array_equal(io.load(path).predict_proba(X), proba)
    # the columns are found by name: shuffled stream columns give the same probabilities
    # (methods that take every offered channel take them in the stream's order)
    order = np.random.default_rng(1).permutation(len(CHANNELS))
    again = build(name).set_params(channels=[CHANNELS[i] for i in order])
    again.fit(X[:, :, order], y)
    if again.used_channels_ == clf.used_channels_:
        np.testing.assert_allclose(again.predict_proba(X[:, :, order]), proba, atol=1e-6)


@pytest.mark.parametrize("name", ["svm-fft", "rf-tdf", "sarcevic2023", "tcn"])
def test_motor_channels_carry_the_class(name):
    X, y = motor_dataset(n=150)
    longer = {"tcn": {"epochs": 30},
              "sarcevic2023": {"max_epochs": 300, "hidden_sizes": (8,), "restarts": 3}}
    clf = build(name, **longer.get(name, {})).fit(X, y)
    Xt, yt = motor_dataset(seed=5)
    assert np.mean(clf.predict(Xt) == yt) > 0.75  # chance: 1/3
    imu_only = classifiers.make(name, sample_rate_hz=50.0, channels=CHANNELS,
                                **getattr(classifiers.get_class(name), "test_params", {}))
    assert not set(MOTOR_CHANNELS) & set(imu_only.fit(X, y).used_channels_)  # opt-in only


def test_channel_plan_derives_sums_and_differences_exactly():
    rng = np.random.default_rng(0)
    offered = ["velR", "acc_x", "curL", "velL", "curR"]
    x = rng.normal(size=(4, 7, len(offered)))
    plan = ChannelPlan(offered, ["acc_x", "cur_diff", "curL", "vel_sum"])
    assert plan.stream == ("acc_x", "curL", "curR", "velL", "velR")
    out = plan.apply(x[:, :, plan.stream_index])
    col = {c: x[:, :, offered.index(c)] for c in offered}
    np.testing.assert_array_equal(out[..., 0], col["acc_x"])
    np.testing.assert_array_equal(out[..., 1], col["curL"] - col["curR"])
    np.testing.assert_array_equal(out[..., 2], col["curL"])
    np.testing.assert_array_equal(out[..., 3], col["velL"] + col["velR"])
    assert motor_summary(x[..., :2]).shape == (4, 8)


def test_bad_motor_channels_are_clear_errors():
    X, y = motor_dataset()
    with pytest.raises(ValueError, match=r"unknown motor channels \['torque'\]"):
        classifiers.make("rf-tdf", channels=CHANNELS, motor_channels=["torque"]).fit(X, y)
    with pytest.raises(ValueError, match="string 'curL'"):
        classifiers.make("rf-tdf", channels=CHANNELS, motor_channels="curL").fit(X, y)
    with pytest.raises(ValueError, match=r"needs motor channels \['cur_sum'\]"):
        classifiers.make("rf-tdf", channels=IMU, motor_channels=["cur_sum"]).fit(X[..., :6], y)


def test_simulated_rover_streams_motor_channels_for_a_borealtc_style_classifier():
    import gymnasium as gym

    import terrain_env  # noqa: F401
    from terrain_env.robots.rover.constants import MOTOR_CHANNELS as ENV_MOTOR
    from terrain_env.robots.rover.constants import WHEEL_NM_PER_AMP

    assert ENV_MOTOR == MOTOR_BASE
    env = gym.make("terrain_env/Rover-v0", layout="mixed").unwrapped
    _, info = env.reset(seed=0)
    ch = list(env.sensor_channels)
    assert ch[-4:] == list(MOTOR_BASE) and info["sensors"].shape[1] == len(ch)
    blocks = []
    for t in range(150):
        _, _, term, trunc, info = env.step(np.array([0.5, 0.2 * np.sin(t / 20)], np.float32))
        blocks.append(info["sensors"])
        if term or trunc:
            break
    s = np.concatenate(blocks).astype(np.float64)
    c = {n: s[:, ch.index(n)] for n in ch}
    np.testing.assert_allclose(c["curL"], np.abs(c["torque_FL"] + c["torque_RL"])
                               / WHEEL_NM_PER_AMP, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(c["velR"], 0.5 * (c["wheel_vel_FR"] + c["wheel_vel_RR"])
                               * env.robot.wheel_radius, rtol=1e-6, atol=1e-6)
    # a classifier fitted on BorealTC-like 100 Hz windows (IMU + motor) runs on the 400 Hz stream
    rng = np.random.default_rng(0)
    Xb = rng.normal(size=(40, 170, 10))
    names = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z") + MOTOR_BASE
    clf = classifiers.make("sarcevic2023", sample_rate_hz=100.0, channels=names,
                           motor_channels=MOTOR_CHANNELS, hidden_sizes=(3,), restarts=1,
                           max_epochs=3).fit(Xb, np.repeat(["a", "b"], 20))
    online = OnlineClassifier(clf, env.sensor_rate_hz, ch, hop_s=0.1)
    beliefs = run_offline(online, s, chunk=8)
    assert beliefs and np.allclose(beliefs[-1][1].sum(), 1.0)
