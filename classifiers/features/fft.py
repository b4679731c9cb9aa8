"""Bai et al. (2019) vibration features: per-axis z-score, FFT magnitude, per-axis [0, 1] scaling.

A 1 s window at 100 Hz gives 100 samples per axis; ``n_fft`` points (100 in the paper) of the full
FFT magnitude are kept per axis (the paper keeps all 100, symmetric half included), then each axis
is scaled to [0, 1] and the axes are concatenated (3 x 100 = 300 inputs). Windows of another length
are zero-padded or truncated to ``n_fft`` samples, as ``numpy.fft.fft(x, n)`` does.
"""

from __future__ import annotations

import numpy as np


def fft_features(X: np.ndarray, n_fft: int = 100) -> np.ndarray:
    """Windows ``[n, T, A]`` -> ``[n, A * n_fft]`` feature vectors."""
    if int(n_fft) != n_fft or n_fft < 2:
        raise ValueError(f"n_fft must be an integer >= 2, got {n_fft!r}")
    X = np.asarray(X, dtype=np.float64)
    std = X.std(axis=1, keepdims=True)
    z = (X - X.mean(axis=1, keepdims=True)) / np.where(std > 0, std, 1.0)
    mag = np.abs(np.fft.fft(z, n=int(n_fft), axis=1))  # [n, n_fft, A]
    lo = mag.min(axis=1, keepdims=True)
    span = mag.max(axis=1, keepdims=True) - lo
    scaled = (mag - lo) / np.where(span > 0, span, 1.0)
    return scaled.transpose(0, 2, 1).reshape(len(X), -1)
