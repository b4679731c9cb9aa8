"""``tcn``, the compact temporal model: front ends, learning, errors (the generic suite covers
shapes, determinism, save/load and channel errors)."""

from __future__ import annotations

import numpy as np
import pytest

import classifiers
from classifiers.models.tcn import frame_means, log_spectrogram

IMU = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")
RATE = 100.0


def tones(n: int = 90, T: int = 100, seed: int = 0):
    """Three classes: a vibration at 8, 20 or 35 Hz on every axis, random phase and gain."""
    rng = np.random.default_rng(seed)
    cls = np.arange(n) % 3
    f = np.array([8.0, 20.0, 35.0])[cls]
    t = np.arange(T) / RATE
    phase = rng.uniform(0, 2 * np.pi, (n, 1, len(IMU)))
    gain = rng.uniform(0.5, 2.0, (n, 1, 1))
    X = gain * np.sin(2 * np.pi * f[:, None, None] * t[None, :, None] + phase)
    X += rng.normal(scale=0.3, size=X.shape)
    X[:, :, 2] += 9.8
    return X, np.array(["a", "b", "c"])[cls]


def test_log_spectrogram_finds_the_tone_in_every_frame():
    t = np.arange(170) / RATE
    x = np.sin(2 * np.pi * 25.0 * t)[None, :, None] + 5.0  # an offset: removed per frame
    S = log_spectrogram(x, frame=32, hop=8)
    assert S.shape == (1, 18, 17)
    assert np.all(S[0].argmax(axis=1) == 8)  # 25 Hz / (100 Hz / 32) = bin 8
    np.testing.assert_allclose(frame_means(np.ones((2, 170, 3)), 32, 8), np.ones((2, 18, 3)))


@pytest.mark.parametrize("frontend", ["spectrogram", "raw"])
def test_tcn_learns_tones_with_either_front_end(frontend, one_torch_thread):
    X, y = tones()
    extra = {} if frontend == "spectrogram" else {"kernel_size": 5, "dilations": (1, 2, 4)}
    clf = classifiers.make("tcn", sample_rate_hz=RATE, channels=IMU, frontend=frontend,
                           epochs=15, random_state=0, n_threads=1, **extra).fit(X, y)
    Xt, yt = tones(seed=1)
    assert np.mean(clf.predict(Xt) == yt) > 0.9
    assert clf.n_parameters_ < 60_000  # compact


def test_tcn_max_train_windows_and_schedule(one_torch_thread):
    X, y = tones()
    a = classifiers.make("tcn", sample_rate_hz=RATE, channels=IMU, epochs=2, random_state=0,
                         n_threads=1, max_train_windows=30, schedule="constant").fit(X, y)
    b = classifiers.make("tcn", sample_rate_hz=RATE, channels=IMU, epochs=2, random_state=0,
                         n_threads=1, max_train_windows=30, schedule="constant").fit(X, y)
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))
    assert len(a.history_) == 2


@pytest.mark.parametrize(("params", "match"), [
    ({"frontend": "wavelet"}, "frontend must be one of"),
    ({"frame_s": 2.0}, "frame <= 100"),
    ({"widths": (8, 8), "dilations": (1,)}, "equally long"),
    ({"kernel_size": 4}, "odd"),
    ({"schedule": "step"}, "schedule must be one of"),
    ({"max_train_windows": 0}, "max_train_windows"),
])
def test_bad_parameters_are_clear_errors(params, match):
    X, y = tones(n=12)
    clf = classifiers.make("tcn", sample_rate_hz=RATE, channels=IMU, epochs=1, n_threads=1,
                           **params)
    with pytest.raises(ValueError, match=match):
        clf.fit(X, y)
