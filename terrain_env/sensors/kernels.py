"""Compiled per-block kernels of the sensor stream (numba, cached on disk after the first use).

A control step's stream block is small (8 x ~30 values), so numpy's per-call overhead, not the
arithmetic, dominated the env's cost: one compiled loop replaces ~10 array calls. Each kernel
is plain Python under ``njit``; ``kernel.py_func`` runs the same code uncompiled (the tests
compare the two).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def select_channels(raw, index, extra, out):
    """``out[:, :m] = raw[:, index]``; the remaining columns get ``extra`` (one row, held
    over the block, or one row per sample)."""
    n, m = raw.shape[0], index.shape[0]
    per_row = extra.shape[0] == n and extra.ndim == 2
    for i in range(n):
        for c in range(m):
            out[i, c] = raw[i, index[c]]
    n_extra = out.shape[1] - m
    if n_extra:
        for i in range(n):
            r = i if per_row else 0
            for c in range(n_extra):
                out[i, m + c] = extra[r, c]


@njit(cache=True)
def apply_noise(block, white, walk, pos, white_cols, white_std, walk_cols, walk_std, bias,
                inv_step, step, limit, hold, last, count, out):
    """Noisy float32 copy of ``block`` into ``out``.

    Per sample i: advance the bias random walk of the ``walk_cols`` channels by the pre-drawn
    standard normals ``walk[pos + i]`` (``bias`` is updated in place), add the bias and the
    white noise ``white[pos + i]`` of the ``white_cols`` channels, quantise (round to
    ``step``), saturate at +-``limit``, and sample-and-hold channels with ``hold > 1``: a fresh
    reading when the global sample index ``count + i`` is a multiple of ``hold``, else the last
    fresh one (kept in ``last``).
    """
    n, c = block.shape
    noisy = np.empty(c)
    for i in range(n):
        r = pos + i
        for k in range(walk_cols.shape[0]):
            j = walk_cols[k]
            bias[j] += walk[r, k] * walk_std[j]
        for j in range(c):
            noisy[j] = block[i, j] + bias[j]
        for k in range(white_cols.shape[0]):
            j = white_cols[k]
            noisy[j] += white[r, k] * white_std[j]
        g = count + i
        for j in range(c):
            h = hold[j]
            if h > 1 and g % h != 0:
                out[i, j] = last[j]
                continue
            v = np.round(noisy[j] * inv_step[j]) * step[j]
            lim = limit[j]
            if v > lim:
                v = lim
            elif v < -lim:
                v = -lim
            last[j] = v
            out[i, j] = v
