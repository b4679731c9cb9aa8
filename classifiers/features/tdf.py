"""Sarcevic et al. (2023) time-domain features, computed sample by sample (streaming) or in batch.

Nine features per channel: MAV, NZC, NSSC, RMS, WL, WAMP, MAX, MIN, PTP. As in the paper each
processing window accumulates its features while samples arrive, needing at most the two previous
samples and no storage of the window: with overlapping windows (shift < length) a few windows are
open at once, each holding O(1) accumulators (``ceil(window / hop)`` of them, independent of the
stream length). The batch path accumulates in the same order, so both give bit-identical values.

Definitions (paper eqs. 1-9, with the usual EMG conventions where the printed formula is garbled):
NZC counts successive pairs with ``x_i * x_{i+1} < 0`` and ``|x_i - x_{i+1}| >= th``; NSSC counts
``(x_i - x_{i-1}) * (x_i - x_{i+1}) >= th_slope``; WAMP counts ``|x_i - x_{i+1}| >= th``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

TDF_NAMES: tuple[str, ...] = ("MAV", "NZC", "NSSC", "RMS", "WL", "WAMP", "MAX", "MIN", "PTP")
# the paper drops the features that depend on a sensor's unknown bias (gravity, Earth field)
BIASED_SENSOR_TDF: tuple[str, ...] = ("NZC", "NSSC", "WL", "WAMP", "PTP")

# additive accumulators: sum|x|, sum x^2, WL, WAMP, NZC, NSSC
_N_ACC = 6


def estimate_thresholds(X: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-channel thresholds from the noise level seen in training windows ``[n, T, C]``.

    The paper sets th from the sensor's peak-to-peak noise. Without a recording at rest we take the
    median absolute successive difference (dominated by the small, noise-like steps) times
    ``scale``; NSSC compares a product of two differences, so its threshold is the square.
    """
    if not np.isfinite(scale) or scale < 0:
        raise ValueError(f"threshold_scale must be a finite number >= 0, got {scale!r}")
    d = np.abs(np.diff(X, axis=1)).reshape(-1, X.shape[2])
    th = scale * np.median(d, axis=0)
    return th, th**2


def _finish(acc: np.ndarray, mx: np.ndarray, mn: np.ndarray, n: int) -> np.ndarray:
    """Accumulators ``[..., 6, C]`` + max/min ``[..., C]`` -> features ``[..., C, 9]``."""
    mav = acc[..., 0, :] / n
    rms = np.sqrt(acc[..., 1, :] / n)
    wl, wamp, nzc, nssc = acc[..., 2, :], acc[..., 3, :], acc[..., 4, :], acc[..., 5, :]
    return np.stack([mav, nzc, nssc, rms, wl, wamp, mx, mn, mx - mn], axis=-1)


def _contributions(x: np.ndarray, p1: np.ndarray, p2: np.ndarray, th: np.ndarray,
                   th_s: np.ndarray) -> np.ndarray:
    """Per-sample increments ``[..., n, 6, C]`` given the previous samples ``p1`` and ``p2``."""
    d = x - p1
    ad = np.abs(d)
    c = np.empty(x.shape[:-1] + (_N_ACC, x.shape[-1]))
    c[..., 0, :] = np.abs(x)
    c[..., 1, :] = x * x
    c[..., 2, :] = ad
    c[..., 3, :] = ad >= th
    c[..., 4, :] = (x * p1 < 0) & (ad >= th)
    c[..., 5, :] = (p1 - p2) * (p1 - x) >= th_s
    return c


def tdf_batch(X: np.ndarray, th: np.ndarray, th_slope: np.ndarray) -> np.ndarray:
    """All nine features of windows ``[n, T, C]`` -> ``[n, C, 9]`` (same values as streaming)."""
    X = np.asarray(X, dtype=np.float64)
    n, T, C = X.shape
    if T < 3:
        raise ValueError(f"time-domain features need windows of >= 3 samples, got {T}")
    p1 = np.concatenate([X[:, :1], X[:, :-1]], axis=1)
    p2 = np.concatenate([X[:, :2], X[:, :-2]], axis=1)
    c = _contributions(X, p1, p2, th, th_slope)
    c[:, 0, 2:] = 0.0  # no pair inside the window for its first sample
    c[:, :2, 5] = 0.0  # no triple for its first two samples
    acc = np.add.accumulate(c, axis=1)[:, -1]  # sequential, as the streaming update
    return _finish(acc, X.max(axis=1), X.min(axis=1), T)


class StreamingTDF:
    """Per-sample feature extractor over windows of ``window`` samples started every ``hop``.

    ``update(block)`` accepts any number of samples ``[n, C]`` (``n = 1`` is the per-sample update)
    and returns the windows completed by it as ``(end_index, features [m, C, 9])``; the result does
    not depend on how the stream is cut into blocks. ``end_index`` is the global index of the
    window's last sample. The open windows live in fixed slots (``ceil(window / hop)`` of them)
    updated by one compiled loop per block (``_tdf_update``).
    """

    def __init__(self, n_channels: int, window: int, hop: int, th: np.ndarray,
                 th_slope: np.ndarray, max_block: int = 256):
        if window < 3 or hop < 1:
            raise ValueError(f"need window >= 3 and hop >= 1 samples, got {window}, {hop}")
        self.n_channels, self.window, self.hop = int(n_channels), int(window), int(hop)
        self.th = np.broadcast_to(np.asarray(th, float), (n_channels,)).copy()
        self.th_slope = np.broadcast_to(np.asarray(th_slope, float), (n_channels,)).copy()
        self.max_block = max(int(max_block), 1)  # kept for API compatibility; any size works
        self._slots = -(-self.window // self.hop) + 1
        self.reset()

    def reset(self) -> None:
        C, K = self.n_channels, self._slots
        self.n_seen = 0
        self._prev = np.zeros((2, C))
        self._starts = np.full(K, -1, dtype=np.int64)  # -1: free slot
        self._acc = np.zeros((K, _N_ACC, C))
        self._max = np.zeros((K, C))
        self._min = np.zeros((K, C))

    def update(self, block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        block = np.asarray(block, dtype=np.float64)
        if block.ndim == 1:
            block = block[None]
        if block.ndim != 2 or block.shape[1] != self.n_channels:
            raise ValueError(f"expected samples [n, {self.n_channels}], got {block.shape}")
        n = len(block)
        cap = n // self.hop + 1
        ends = np.empty(cap, dtype=np.int64)
        feats = np.empty((cap, self.n_channels, len(TDF_NAMES)))
        m = _tdf_update(block, self.n_seen, self.window, self.hop, self.th, self.th_slope,
                        self._prev, self._starts, self._acc, self._max, self._min, ends, feats)
        self.n_seen += n
        return ends[:m], feats[:m]


@njit(cache=True)
def _tdf_update(x, n_seen, window, hop, th, th_s, prev, starts, acc, mx, mn, ends, feats):
    """Feed samples ``x [n, C]`` (global indices from ``n_seen``) to the open windows; write the
    completed ones to ``ends`` / ``feats`` and return how many. Accumulates in sample order, as
    ``tdf_batch``, so both give bit-identical features."""
    C = x.shape[1]
    n_out = 0
    for i in range(x.shape[0]):
        g = n_seen + i
        if g == 0:  # no predecessors: masked below, any value will do
            for c in range(C):
                prev[0, c] = x[0, c]
                prev[1, c] = x[0, c]
        if g % hop == 0:  # a new window starts here
            k = 0
            while starts[k] >= 0:
                k += 1
            starts[k] = g
            acc[k] = 0.0
            mx[k] = -np.inf
            mn[k] = np.inf
        for k in range(starts.shape[0]):
            s = starts[k]
            if s < 0:
                continue
            rel = g - s
            for c in range(C):
                v, p1, p2 = x[i, c], prev[1, c], prev[0, c]
                acc[k, 0, c] += abs(v)
                acc[k, 1, c] += v * v
                if rel >= 1:
                    ad = abs(v - p1)
                    acc[k, 2, c] += ad
                    acc[k, 3, c] += 1.0 if ad >= th[c] else 0.0
                    acc[k, 4, c] += 1.0 if (v * p1 < 0 and ad >= th[c]) else 0.0
                if rel >= 2:
                    acc[k, 5, c] += 1.0 if (p1 - p2) * (p1 - v) >= th_s[c] else 0.0
                mx[k, c] = max(mx[k, c], v)
                mn[k, c] = min(mn[k, c], v)
            if rel == window - 1:  # complete: finish the features, free the slot
                ends[n_out] = g
                for c in range(C):
                    feats[n_out, c, 0] = acc[k, 0, c] / window
                    feats[n_out, c, 1] = acc[k, 4, c]
                    feats[n_out, c, 2] = acc[k, 5, c]
                    feats[n_out, c, 3] = np.sqrt(acc[k, 1, c] / window)
                    feats[n_out, c, 4] = acc[k, 2, c]
                    feats[n_out, c, 5] = acc[k, 3, c]
                    feats[n_out, c, 6] = mx[k, c]
                    feats[n_out, c, 7] = mn[k, c]
                    feats[n_out, c, 8] = mx[k, c] - mn[k, c]
                n_out += 1
                starts[k] = -1
        for c in range(C):
            prev[0, c] = prev[1, c]
            prev[1, c] = x[i, c]
    return n_out
