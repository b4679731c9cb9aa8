"""The compiled per-step kernels compute what their plain-Python / numpy references do."""

from __future__ import annotations

import numpy as np
import pytest

from terrain_env.robots import rover
from terrain_env.robots.quadruped import QuadrupedModel
from terrain_env.robots.quadruped.kernels import foot_velocities
from terrain_env.robots.rover import kernels as rk
from terrain_env.sensors import kernels
from terrain_env.sensors.noise import ChannelNoise, SensorNoise
from terrain_env.tasks.traverse import VibrationMeter, _vibration
from terrain_env.terrain.kernels import material_ids


def _noise(channels=("acc_x", "gyro_z", "mag_x", "wheel_pos_FL", "cmd_vx")) -> SensorNoise:
    n = SensorNoise(channels, 0.0025)
    n.reset(np.random.default_rng(3))
    return n


def test_noise_kernel_equals_its_python_source() -> None:
    a, b = _noise(), _noise()
    block = np.random.default_rng(0).normal(size=(8, 5))
    a._refill(8), b._refill(8)
    out_c, out_p = np.empty((8, 5), np.float32), np.empty((8, 5), np.float32)
    args = (a._white_cols, a.white, a._walk_cols, a.walk)
    kernels.apply_noise(block, a._white_draws, a._walk_draws, 0, *args, a.bias, a._inv_step,
                        a._step, a.limit, a.hold, a._last, 0, out_c)
    kernels.apply_noise.py_func(block, b._white_draws, b._walk_draws, 0, *args, b.bias,
                                b._inv_step, b._step, b.limit, b.hold, b._last, 0, out_p)
    np.testing.assert_array_equal(out_c, out_p)
    np.testing.assert_array_equal(a.bias, b.bias)


def test_noise_holds_quantises_and_does_not_depend_on_block_size() -> None:
    block = np.random.default_rng(1).normal(size=(24, 5)) * 50
    whole = _noise().apply(block)
    n = _noise()
    parts = np.concatenate([n.apply(block[i:i + 3]) for i in range(0, 24, 3)])
    np.testing.assert_array_equal(whole, parts)  # state (bias, hold, draws) carries over
    mag = whole[:, 2]
    assert np.all(mag.reshape(6, 4) == mag[::4, None])  # read every 4th sample, held
    assert len(np.unique(mag[::4])) == 6
    lsb = ChannelNoise(lsb=2 * np.pi / 4096).lsb
    np.testing.assert_allclose(whole[:, 3] / lsb, np.round(whole[:, 3] / lsb), atol=1e-3)
    np.testing.assert_array_equal(whole[:, 4], block[:, 4].astype(np.float32))  # no noise


def test_select_channels_with_held_and_per_row_extras() -> None:
    raw = np.arange(40.0).reshape(4, 10)
    idx = np.array([7, 2, 5])
    out = np.empty((4, 5))
    kernels.select_channels(raw, idx, np.array([[1.0, 2.0]]), out)
    np.testing.assert_array_equal(out[:, :3], raw[:, idx])
    np.testing.assert_array_equal(out[:, 3:], [[1.0, 2.0]] * 4)
    extra = np.arange(8.0).reshape(4, 2)
    kernels.select_channels(raw, idx, extra, out)
    np.testing.assert_array_equal(out[:, 3:], extra)


def test_vibration_ring_buffer_equals_moving_average_definition() -> None:
    rng = np.random.default_rng(2)
    acc0, w = rng.normal(size=3), 5
    blocks = [rng.normal(size=(8, 3)) for _ in range(4)]
    meter = VibrationMeter(w)
    meter.reset(acc0)
    got = [meter(b, 0.01) for b in blocks]
    seq = np.concatenate([np.tile(acc0, (w, 1)), *blocks])
    ref = []
    for k in range(4):
        s = 0.0
        for i in range(8):
            j = w + 8 * k + i  # index of this sample in seq; average of the w ending here
            s += float(np.sum((seq[j] - seq[j - w + 1: j + 1].mean(axis=0)) ** 2))
        ref.append(s * 0.01)
    np.testing.assert_allclose(got, ref, rtol=1e-12)
    h = np.tile(acc0, (w, 1))
    assert _vibration.py_func(blocks[0], h, 0)[0] == pytest.approx(got[0] / 0.01, rel=1e-12)


def test_rover_observation_stats_match_numpy() -> None:
    rng = np.random.default_rng(4)
    s = rng.normal(size=(8, 20)).astype(np.float32)
    q = rng.normal(size=4)
    s[:, 6:10] = q / np.linalg.norm(q)
    layout = rover.OBSERVATION
    obs = np.zeros(layout.size, np.float32)
    rk.observation_stats(s, 0, 3, 6, 10, 14, 0.1, layout.offsets(rover.STREAM_FIELDS), obs)
    f = {k: obs[v] for k, v in layout.structure.items()}
    m = s.astype(np.float64).mean(axis=0)
    np.testing.assert_allclose(f["speed_estimate"], m[10:14].sum() * 0.1 / 4, rtol=1e-6)
    np.testing.assert_allclose(f["gyro_mean"], m[3:6], rtol=1e-6)
    np.testing.assert_allclose(f["acc_mean"], m[0:3], rtol=1e-6)
    np.testing.assert_allclose(f["acc_std"], s[:, 0:3].astype(np.float64).std(axis=0),
                               rtol=1e-5)
    np.testing.assert_allclose(f["torque_mean"], m[14:18], rtol=1e-6)
    w, x, y, z = s[-1, 6:10].astype(np.float64)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    assert f["roll_pitch"][0] == pytest.approx(roll, abs=1e-6)


def test_material_ids_and_power_slip_match_numpy() -> None:
    xe, ye = np.array([0.0, 1.0, 3.0]), np.array([-1.0, 0.0, 1.0])
    flat = np.array([0, 1, 2, 3])
    pts = np.array([[0.5, -0.5, 0], [2.0, 0.5, 0], [5.0, 0.0, 0], [1.0, 0.0, 0]])
    out = np.zeros(4, np.int64)
    material_ids(pts, np.arange(4), xe, ye, flat, 2, out)
    assert out.tolist() == [0, 3, -1, 3]
    raw = np.random.default_rng(5).normal(size=(8, 12))
    power, slip = rk.power_and_slip(raw, 0, 4, 8, np.full(4, 0.025))
    assert power == pytest.approx(np.abs(raw[:, 0:4] * raw[:, 4:8]).sum())
    assert slip == pytest.approx(np.abs(raw[:, 0:4] @ np.full(4, 0.025) - raw[:, 8]).sum())


def test_foot_velocity_kernel_matches_jacobian() -> None:
    kin = QuadrupedModel.load().kinematics
    rng = np.random.default_rng(6)
    q = rng.uniform(-0.5, 0.5, size=(8, 4, 3))
    qd = rng.normal(size=(8, 4, 3))
    s = np.zeros((8, 40), np.float32)
    s[:, 0:12], s[:, 12:24] = q.reshape(8, 12), qd.reshape(8, 12)
    foot_velocities(s, 0, 24, *kin.geometry.lengths)
    ref = kin.foot_velocity(s[:, 0:12].astype(np.float64).reshape(8, 4, 3),
                            s[:, 12:24].astype(np.float64).reshape(8, 4, 3))
    np.testing.assert_allclose(s[:, 24:36], ref.reshape(8, 12), rtol=1e-5, atol=1e-6)


def test_fft_features_match_numpy_definition() -> None:
    from classifiers.features.fft import fft_features

    X = np.random.default_rng(7).normal(size=(6, 100, 3)) * 3 + 1
    X[0, :, 1] = 2.0  # a constant axis: std 0, left unscaled
    std = X.std(axis=1, keepdims=True)
    z = (X - X.mean(axis=1, keepdims=True)) / np.where(std > 0, std, 1.0)
    mag = np.abs(np.fft.fft(z, n=64, axis=1))
    lo, span = mag.min(axis=1, keepdims=True), np.ptp(mag, axis=1, keepdims=True)
    ref = ((mag - lo) / np.where(span > 0, span, 1.0)).transpose(0, 2, 1).reshape(6, -1)
    np.testing.assert_allclose(fft_features(X, 64), ref, rtol=1e-12, atol=1e-12)


def test_rolling_resistance_opposes_rotation_and_is_zero_off_the_map() -> None:
    qvel, qfrc = np.array([5.0, -5.0, 0.0, 5.0]), np.zeros(4)
    rk.rolling_resistance(np.array([0, 1, 1, -1]), np.array([0.01, 0.03]), 2.0, qvel,
                          np.arange(4), qfrc)
    np.testing.assert_allclose(qfrc[:3], [-0.02 * np.tanh(10), 0.06 * np.tanh(10), 0.0])
    assert qfrc[3] == 0.0
