"""Feature extractors: streaming TDF equals batch, Bai FFT features, FDF, BP update by hand."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from classifiers.features import (
    TDF_NAMES,
    StreamingTDF,
    estimate_thresholds,
    fdf_batch,
    fft_features,
    tdf_batch,
)
from classifiers.models.bp_network import BPNetwork


def _windows(x, ends, W):
    return np.stack([x[e - W + 1 : e + 1] for e in ends])


@settings(max_examples=40, deadline=None)
@given(x=arrays(np.float64, st.tuples(st.integers(3, 120), st.integers(1, 3)),
                elements=st.floats(-5, 5, allow_nan=False)),
       window=st.integers(3, 20), hop=st.integers(1, 7), th=st.floats(0, 1),
       chunks=st.lists(st.integers(1, 13), min_size=1, max_size=30))
def test_streaming_tdf_equals_batch(x, window, hop, th, chunks):
    C = x.shape[1]
    s = StreamingTDF(C, window, hop, np.full(C, th), np.full(C, th**2))
    ends, feats, i, k = [], [], 0, 0
    while i < len(x):  # arbitrary chunking
        n = chunks[k % len(chunks)]
        e, f = s.update(x[i : i + n])
        ends.append(e)
        feats.append(f)
        i, k = i + n, k + 1
    ends, feats = np.concatenate(ends), np.concatenate(feats)
    expected_ends = np.arange(0, len(x) - window + 1, hop) + window - 1
    np.testing.assert_array_equal(ends, expected_ends)
    if len(ends):
        batch = tdf_batch(_windows(x, ends, window), np.full(C, th), np.full(C, th**2))
        np.testing.assert_array_equal(feats, batch)  # bit-identical, not just close


def test_tdf_hand_values():
    x = np.array([1.0, -1.0, 2.0, 2.0, -3.0])[None, :, None]
    f = dict(zip(TDF_NAMES, tdf_batch(x, np.array([0.5]), np.array([0.25]))[0, 0], strict=True))
    assert f["MAV"] == pytest.approx(9 / 5)
    assert f["RMS"] == pytest.approx(np.sqrt(19 / 5))
    assert f["WL"] == 2 + 3 + 0 + 5
    assert f["NZC"] == 3  # 1->-1, -1->2, 2->-3
    assert f["WAMP"] == 3  # |diff| >= 0.5: 2, 3, 5
    assert f["NSSC"] == 1  # only at -1: (-1 - 1) * (-1 - 2) = 6 >= 0.25
    assert (f["MAX"], f["MIN"], f["PTP"]) == (2.0, -3.0, 5.0)


def test_thresholds_from_noise_and_bad_scale():
    X = np.random.default_rng(0).normal(size=(5, 50, 2))
    th, ths = estimate_thresholds(X, 0.5)
    assert th.shape == (2,) and np.all(th > 0) and np.allclose(ths, th**2)
    with pytest.raises(ValueError, match="threshold_scale"):
        estimate_thresholds(X, -1)


def test_fft_features_shape_and_range():
    X = np.random.default_rng(1).normal(size=(4, 100, 3)) + 9.8
    F = fft_features(X, 100)
    assert F.shape == (4, 300)
    assert F.min() == 0.0 and F.max() == 1.0
    assert fft_features(X[:, :60], 100).shape == (4, 300)  # zero-padded to n_fft
    with pytest.raises(ValueError, match="n_fft"):
        fft_features(X, 1)


def test_fdf_peak_and_mean_frequency_of_a_sine():
    t = np.arange(200) / 100.0
    X = np.sin(2 * np.pi * 10 * t)[None, :, None]
    f = fdf_batch(X, 100.0)[0, 0]
    assert f[5] == pytest.approx(10.0)  # peak frequency
    assert f[2] == pytest.approx(10.0, abs=0.5)  # mean frequency
    assert f[1] == pytest.approx(10.0, abs=0.5)  # median frequency


def test_bp_step_matches_hand_computation():
    W1, a = np.array([[0.1, -0.2], [0.3, 0.4]]), np.array([0.05, -0.05])
    W2, b = np.array([[0.2, -0.1]]), np.array([0.1])
    net = BPNetwork(W1.copy(), a.copy(), W2.copy(), b.copy())
    I, Y, eta = np.array([[1.0, 0.5]]), np.array([[1.0]]), 0.1
    H = 1 / (1 + np.exp(-(W1 @ I[0] + a)))
    e = Y[0] - (W2 @ H + b)
    back = H * (1 - H) * (W2.T @ e)
    net.step(I, Y, eta, alpha=0.05)
    np.testing.assert_allclose(net.W2, W2 + eta * np.outer(e, H))
    np.testing.assert_allclose(net.b, b + eta * e)
    np.testing.assert_allclose(net.W1, W1 + eta * np.outer(back, I[0]))
    np.testing.assert_allclose(net.a, a + eta * back)
    # second step adds momentum alpha * (w(k-1) - w(k-2))
    before, change = net.W2.copy(), net.W2 - W2
    H2 = 1 / (1 + np.exp(-(net.W1 @ I[0] + net.a)))
    e2 = Y[0] - (net.W2 @ H2 + net.b)
    net.step(I, Y, eta, alpha=0.05)
    np.testing.assert_allclose(net.W2, before + eta * np.outer(e2, H2) + 0.05 * change)
