"""Multi-sensor heatmap image of a window (paper 002, section 2.4).

Each row of the image is one sensor channel, each column one time sample; values are min-max
normalised per channel with bounds learned on the *training* set, so every row shares one colour
scale and the 2-D convolution can relate channels to each other. With the paper's 18 channels at
50 Hz and 0.5 s windows the image is 18 x 25.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MinMaxBounds", "fit_minmax", "apply_minmax", "heatmap_image"]


class MinMaxBounds:
    """Per-channel ``lo``/``hi`` bounds; a constant channel gets a unit span (no division by 0)."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray):
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        if lo.shape != hi.shape or lo.ndim != 1:
            raise ValueError(f"lo and hi must be 1-D of equal length, got {lo.shape}, {hi.shape}")
        if np.any(hi < lo):
            raise ValueError(f"hi < lo for channel(s) {np.flatnonzero(hi < lo).tolist()}")
        self.lo = lo
        self.hi = hi

    @property
    def span(self) -> np.ndarray:
        span = self.hi - self.lo
        return np.where(span > 0, span, 1.0)


def fit_minmax(X: np.ndarray) -> MinMaxBounds:
    """Per-channel min and max over all windows and samples of ``X`` [n, samples, channels]."""
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 3 or X.shape[0] == 0:
        raise ValueError(f"X must be a non-empty [n, samples, channels] array, got {X.shape}")
    return MinMaxBounds(X.min(axis=(0, 1)), X.max(axis=(0, 1)))


def apply_minmax(X: np.ndarray, bounds: MinMaxBounds, clip: bool = False) -> np.ndarray:
    """Scale ``X`` [..., channels] to [0, 1] with training bounds; unseen data may leave [0, 1].

    ``clip=True`` saturates like a colour scale does (the paper's heatmap is an image).
    """
    X = np.asarray(X, dtype=np.float64)
    if X.shape[-1] != bounds.lo.shape[0]:
        raise ValueError(f"X has {X.shape[-1]} channels, bounds have {bounds.lo.shape[0]}")
    Z = (X - bounds.lo) / bounds.span
    return np.clip(Z, 0.0, 1.0) if clip else Z


def heatmap_image(window: np.ndarray, bounds: MinMaxBounds) -> np.ndarray:
    """The normalised heatmap of one window [samples, channels] (or a batch [n, samples, channels]).

    Returns ``[channels, samples]`` (``[n, channels, samples]`` for a batch) in [0, 1], float32:
    rows are sensors in channel order, columns are time, as in the paper's Figure 6.
    """
    window = np.asarray(window)
    if window.ndim not in (2, 3):
        raise ValueError(f"window must be [samples, channels] or [n, samples, channels], "
                         f"got {window.shape}")
    Z = apply_minmax(window, bounds, clip=True)
    return np.swapaxes(Z, -1, -2).astype(np.float32)
