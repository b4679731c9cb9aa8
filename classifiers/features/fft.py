"""Bai et al. (2019) vibration features: per-axis z-score, FFT magnitude, per-axis [0, 1] scaling.

A 1 s window at 100 Hz gives 100 samples per axis; ``n_fft`` points (100 in the paper) of the full
FFT magnitude are kept per axis (the paper keeps all 100, symmetric half included), then each axis
is scaled to [0, 1] and the axes are concatenated (3 x 100 = 300 inputs). Windows of another length
are zero-padded or truncated to ``n_fft`` samples, as ``numpy.fft.fft(x, n)`` does.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def fft_features(X: np.ndarray, n_fft: int = 100) -> np.ndarray:
    """Windows ``[n, T, A]`` -> ``[n, A * n_fft]`` feature vectors."""
    if int(n_fft) != n_fft or n_fft < 2:
        raise ValueError(f"n_fft must be an integer >= 2, got {n_fft!r}")
    X = np.asarray(X, dtype=np.float64)
    mag = np.abs(np.fft.fft(_zscore(X), n=int(n_fft), axis=1))  # [n, n_fft, A]
    out = np.empty((len(X), X.shape[2] * int(n_fft)))
    _scale_axes(mag, out)
    return out


@njit(cache=True)
def _zscore(X):
    """Per window and axis: subtract the mean, divide by the (population) std if > 0."""
    n, T, A = X.shape
    z = np.empty_like(X)
    for i in range(n):
        for a in range(A):
            m = 0.0
            for t in range(T):
                m += X[i, t, a]
            m /= T
            v = 0.0
            for t in range(T):
                d = X[i, t, a] - m
                v += d * d
            sd = np.sqrt(v / T)
            if not sd > 0:
                sd = 1.0
            for t in range(T):
                z[i, t, a] = (X[i, t, a] - m) / sd
    return z


@njit(cache=True)
def _scale_axes(mag, out):
    """``mag [n, F, A]`` scaled to [0, 1] per window and axis -> ``out [n, A * F]`` (axis-major)."""
    n, F, A = mag.shape
    for i in range(n):
        for a in range(A):
            lo, hi = np.inf, -np.inf
            for f in range(F):
                lo = min(lo, mag[i, f, a])
                hi = max(hi, mag[i, f, a])
            span = hi - lo
            if not span > 0:
                span = 1.0
            for f in range(F):
                out[i, a * F + f] = (mag[i, f, a] - lo) / span
