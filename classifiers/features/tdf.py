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
    window's last sample.
    """

    def __init__(self, n_channels: int, window: int, hop: int, th: np.ndarray,
                 th_slope: np.ndarray, max_block: int = 256):
        if window < 3 or hop < 1:
            raise ValueError(f"need window >= 3 and hop >= 1 samples, got {window}, {hop}")
        self.n_channels, self.window, self.hop = int(n_channels), int(window), int(hop)
        self.th = np.broadcast_to(np.asarray(th, float), (n_channels,)).copy()
        self.th_slope = np.broadcast_to(np.asarray(th_slope, float), (n_channels,)).copy()
        self.max_block = max(int(max_block), 1)
        self.reset()

    def reset(self) -> None:
        C = self.n_channels
        self.n_seen = 0
        self._prev = np.zeros((2, C))
        self._starts = np.zeros(0, dtype=np.int64)
        self._acc = np.zeros((0, _N_ACC, C))
        self._max = np.zeros((0, C))
        self._min = np.zeros((0, C))

    def update(self, block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        block = np.asarray(block, dtype=np.float64)
        if block.ndim == 1:
            block = block[None]
        if block.ndim != 2 or block.shape[1] != self.n_channels:
            raise ValueError(f"expected samples [n, {self.n_channels}], got {block.shape}")
        if 0 < len(block) <= self.max_block:
            return self._update(block)
        ends, feats = [], []
        for i in range(0, len(block), self.max_block):
            e, f = self._update(block[i : i + self.max_block])
            ends.append(e)
            feats.append(f)
        if not ends:
            return np.zeros(0, dtype=np.int64), np.zeros((0, self.n_channels, len(TDF_NAMES)))
        return np.concatenate(ends), np.concatenate(feats)

    def _update(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(x)
        b0, b1 = self.n_seen, self.n_seen + n
        first = -(-b0 // self.hop) * self.hop
        new = np.arange(first, b1, self.hop, dtype=np.int64)
        if len(new):
            C = self.n_channels
            self._starts = np.concatenate([self._starts, new])
            self._acc = np.concatenate([self._acc, np.zeros((len(new), _N_ACC, C))])
            self._max = np.concatenate([self._max, np.full((len(new), C), -np.inf)])
            self._min = np.concatenate([self._min, np.full((len(new), C), np.inf)])
        if b0 == 0:  # the first samples have no predecessors: masked below, any value will do
            self._prev[:] = x[0]
        if n == 1:
            self._update_one(x[0])
        else:
            self._update_block(x, b0, b1)
        self.n_seen = b1
        done = self._starts + self.window <= b1
        if not done.any():
            return np.zeros(0, dtype=np.int64), np.zeros((0, self.n_channels, len(TDF_NAMES)))
        out_end = self._starts[done] + self.window - 1
        out = _finish(self._acc[done], self._max[done], self._min[done], self.window)
        keep = ~done
        self._starts, self._acc = self._starts[keep], self._acc[keep]
        self._max, self._min = self._max[keep], self._min[keep]
        return out_end, out

    def _update_one(self, x: np.ndarray) -> None:
        """One sample: every open window adds the same increments; the windows that started one
        or two samples ago have no pair or triple yet, so those accumulators stay exactly 0 (as in
        the masked block path, which makes the two bit-identical)."""
        c = _contributions(x, self._prev[1], self._prev[0], self.th, self.th_slope)
        self._acc += c
        rel = self.n_seen - self._starts
        if len(rel) and rel[-1] <= 1:  # the newest windows are last
            self._acc[rel == 0, 2:] = 0.0
            self._acc[rel == 1, 5] = 0.0
        np.maximum(self._max, x, out=self._max)
        np.minimum(self._min, x, out=self._min)
        self._prev[0] = self._prev[1]
        self._prev[1] = x

    def _update_block(self, x: np.ndarray, b0: int, b1: int) -> None:
        xe = np.concatenate([self._prev, x])
        c = _contributions(x, xe[1:-1], xe[:-2], self.th, self.th_slope)  # [n, 6, C]
        g = np.arange(b0, b1)[None, :]
        s = self._starts[:, None]
        inside = g < s + self.window
        m1 = (g >= s) & inside
        m2 = (g >= s + 1) & inside
        m3 = (g >= s + 2) & inside
        mask = np.stack([m1, m1, m2, m2, m2, m3], axis=-1)[..., None]  # [K, n, 6, 1]
        contrib = np.where(mask, c[None], 0.0)
        stacked = np.concatenate([self._acc[:, None], contrib], axis=1)
        self._acc = np.add.accumulate(stacked, axis=1)[:, -1]
        m1c = m1[..., None]
        self._max = np.maximum(self._max, np.where(m1c, x[None], -np.inf).max(axis=1))
        self._min = np.minimum(self._min, np.where(m1c, x[None], np.inf).min(axis=1))
        self._prev = xe[-2:].copy()
