"""Frequency-domain feature set used by Sarcevic et al. (2023) for comparison (their ref. [39]).

Seven features per channel from the one-sided power spectrum of the mean-removed window (the mean
is removed so that gravity or the Earth's field does not dominate the DC bin): spectral energy,
median frequency, mean frequency, mean power, peak magnitude, peak frequency and the variance of
the central frequency (power-weighted variance of frequency around the mean frequency).
"""

from __future__ import annotations

import numpy as np

FDF_NAMES: tuple[str, ...] = (
    "spectral_energy", "median_freq", "mean_freq", "mean_power", "peak_magnitude", "peak_freq",
    "var_central_freq",
)


def fdf_batch(X: np.ndarray, sample_rate_hz: float) -> np.ndarray:
    """Windows ``[n, T, C]`` -> features ``[n, C, 7]``."""
    X = np.asarray(X, dtype=np.float64)
    T = X.shape[1]
    spec = np.fft.rfft(X - X.mean(axis=1, keepdims=True), axis=1)  # [n, F, C]
    mag = np.abs(spec)
    power = mag**2 / T
    f = np.fft.rfftfreq(T, d=1.0 / sample_rate_hz)[None, :, None]
    total = power.sum(axis=1)
    safe = np.where(total > 0, total, 1.0)
    mean_f = (f * power).sum(axis=1) / safe
    var_f = (((f - mean_f[:, None]) ** 2) * power).sum(axis=1) / safe
    cum = np.cumsum(power, axis=1)
    med_idx = np.argmax(cum >= 0.5 * total[:, None], axis=1)
    med_f = f[0, :, 0][med_idx]
    peak_idx = np.argmax(mag, axis=1)
    peak_f = f[0, :, 0][peak_idx]
    return np.stack(
        [total, med_f, mean_f, power.mean(axis=1), mag.max(axis=1), peak_f, var_f], axis=-1
    )
