"""Online wrapper: chunking never changes beliefs, and in-loop beliefs equal offline windows."""

import numpy as np
import pytest

import classifiers
from classifiers.data import Dataset, make_windows
from classifiers.online import OnlineClassifier, StreamResampler, run_offline

STREAM = ("wheel_vel_FL", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")
IMU = STREAM[1:]


def stream(seed=0, n=1600, rate=400.0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    x = rng.normal(scale=0.2, size=(n, len(STREAM)))
    x[:, 1:] += np.sin(2 * np.pi * 7 * t)[:, None] * (t > t[-1] / 2)[:, None]
    x[:, 3] += 9.8
    return x


def fitted(name, rate=100.0, window=32, **params):
    rng = np.random.default_rng(1)
    X = rng.normal(size=(60, window, len(IMU)))
    X[:30] += np.sin(np.arange(window) * 0.44)[None, :, None]
    y = np.repeat(["flat", "rough"], 30)
    return classifiers.make(name, sample_rate_hz=rate, channels=IMU, **params).fit(X, y)


@pytest.mark.parametrize("rates", [(400, 100), (100, 400), (400, 50), (400, 400)])
def test_resampler_is_chunking_invariant(rates):
    x = stream()[:, :2]
    whole = StreamResampler(*rates, 2).update(x)
    r = StreamResampler(*rates, 2)
    rng = np.random.default_rng(0)
    parts, i = [], 0
    while i < len(x):
        k = int(rng.integers(1, 40))
        parts.append(r.update(x[i : i + k]))
        i += k
    np.testing.assert_array_equal(np.concatenate(parts), whole)


def test_resampler_removes_aliasing_tone():
    t = np.arange(8000) / 400.0
    x = (np.sin(2 * np.pi * 5 * t) + np.sin(2 * np.pi * 130 * t))[:, None]  # 130 Hz aliases to 30
    r = StreamResampler(400, 100, 1)
    y = r.update(x)[200:, 0]
    ref = np.sin(2 * np.pi * 5 * (np.arange(200, 2000) / 100.0 - r.delay_s))
    assert np.abs(y - ref).max() < 0.01


@pytest.mark.parametrize("name", ["sarcevic2023", "bai2019"])
def test_chunking_invariance_and_in_loop_equals_offline(name):
    params = {"sarcevic2023": {"hidden_sizes": (3,), "restarts": 1, "max_epochs": 3},
              "bai2019": {"epochs": 2, "hidden": 4}}[name]
    clf = fitted(name, **params)
    x = stream()
    online = OnlineClassifier(clf, 400.0, STREAM, hop_s=0.05)
    whole = run_offline(online, x)
    for chunk in (1, 7, 64):
        parts = run_offline(online, x, chunk=chunk)
        assert [i for i, _ in parts] == [i for i, _ in whole]
        np.testing.assert_array_equal(np.array([b for _, b in parts]),
                                      np.array([b for _, b in whole]))
    # offline: the same stream resampled and windowed by classifiers.data
    ds = Dataset([{"sensors": x, "terrain": np.zeros(len(x), int)}], STREAM, 400.0, ("flat",))
    w = make_windows(ds, window_s=32 / 100, hop_s=0.05, rate_hz=100.0, channels=IMU)
    expected = clf.predict_proba(w.X.astype(np.float64))
    assert len(whole) == len(expected)
    np.testing.assert_allclose(np.array([b for _, b in whole]), expected, rtol=1e-5, atol=1e-6)


def test_update_returns_none_then_belief_and_age():
    clf = fitted("sarcevic2023", hidden_sizes=(3,), restarts=1, max_epochs=3)
    online = OnlineClassifier(clf, 400.0, STREAM)
    assert online.update(stream()[:10]) is None
    b = online.update(stream()[10:200])
    assert b.shape == (2,) and online.classes == ("flat", "rough")
    assert 0 <= online.belief_age_s < 0.05
    assert isinstance(online, classifiers.OnlineTerrainClassifier)


def test_smoothing_averages_beliefs():
    clf = fitted("bai2019", epochs=2, hidden=4)
    raw = run_offline(OnlineClassifier(clf, 400.0, STREAM), stream())
    smooth = run_offline(OnlineClassifier(clf, 400.0, STREAM, smoothing=0.5), stream())
    np.testing.assert_allclose(smooth[1][1], 0.5 * raw[0][1] + 0.5 * raw[1][1])


def test_construction_errors_are_clear():
    clf = fitted("bai2019", epochs=1, hidden=2)
    with pytest.raises(ValueError, match=r"lacks channels \['acc_x'\]"):
        OnlineClassifier(clf, 400.0, [c for c in STREAM if c != "acc_x"])
    with pytest.raises(ValueError, match="window_s"):
        OnlineClassifier(clf, 400.0, STREAM, window_s=1.0)
    with pytest.raises(ValueError, match="not fitted"):
        OnlineClassifier(classifiers.make("bai2019", channels=IMU), 400.0, STREAM)
    with pytest.raises(ValueError, match="smoothing"):
        OnlineClassifier(clf, 400.0, STREAM, smoothing=1.0)


def test_fusion_window_predictor_in_loop_equals_offline():
    """fusion2025's one-window predictor (taken at reset) gives predict_proba's numbers."""
    rng = np.random.default_rng(2)
    X = rng.normal(size=(40, 32, len(IMU)))
    Y = (rng.random((40, 4)) > 0.5).astype(np.float32)
    clf = classifiers.make("fusion2025", sample_rate_hz=100.0, channels=IMU, input_channels=IMU,
                           **classifiers.get_class("fusion2025").test_params).fit(X, Y)
    predict = clf.window_predictor()
    np.testing.assert_array_equal(predict(X[3]), clf.predict_proba(X[3:4])[0])
    x = stream()
    online = OnlineClassifier(clf, 400.0, STREAM)
    assert online.hop_s == 0.1  # the paper's stride
    whole = run_offline(online, x)
    np.testing.assert_array_equal(np.array([b for _, b in run_offline(online, x, chunk=7)]),
                                  np.array([b for _, b in whole]))
    ds = Dataset([{"sensors": x, "terrain": np.zeros(len(x), int)}], STREAM, 400.0, ("flat",))
    w = make_windows(ds, window_s=32 / 100, hop_s=0.1, rate_hz=100.0, channels=IMU)
    np.testing.assert_allclose(np.array([b for _, b in whole]),
                               clf.predict_proba(w.X.astype(np.float64)), rtol=1e-5, atol=1e-6)
    with __import__("torch").no_grad():  # weights changed: the next reset's predictor sees it
        clf.module_.trunk[0].weight.mul_(2.0)
    assert not np.array_equal(run_offline(online, x)[-1][1], whole[-1][1])
