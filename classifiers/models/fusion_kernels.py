"""Compiled (numba) eval kernels of ``FusionNet`` for ``EvalPlan`` (fusion_blocks.py).

Each kernel computes one part of the network, window by window, with BatchNorm already folded
into the weights: the time tunnels (and their optional per-tunnel linear adapter), a dense
layer, and the trunk + label heads. Inner loops run over output channels (contiguous,
vectorised), so the sums are the network's, in another order (float32 rounding). The trunk
skips the zero entries of its ReLU input: their weight rows are never read, which halves the
memory traffic of its 4 MB weight matrix (exact: a zero input adds nothing).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def time_tunnels(x, ws, bs, wh, bh, wp, bp, w3, b3, w5, b5, wrq, wra, br, z, col):
    """Time branch of ``x [B, T, g]`` into ``z[:, col:col + g * T2 * 4w]`` (tunnel, time, channel).

    Per tunnel ``j`` (weights ``[g, ...]``, taps before channels, outputs last): stem k3 s2 ``ws
    [3, 2w]`` -> ``h [T1, 2w]``; ``wh [2w, 3w]`` (1x1 convs of b3, b5, b1 on ``h``) and ``wp
    [2w, w]`` (1x1 of the pooled branch on maxpool(h)) -> ``a [T1, 4w]``; k3 ``w3 [3, w, w]`` on
    ``a[:, :w]`` and k5 ``w5 [5, w, w]`` on ``a[:, w:2w]`` -> ``q [T1, 2w]``; reduce k3 s2 on the
    channels ``[q, a[:, 2w:]]`` (``wrq``, ``wra``: ``[3, 2w, 4w]``); ReLU after every layer.
    """
    n_b, n_t, g = x.shape
    c2, c3 = ws.shape[2], wh.shape[2]
    w = c3 // 3
    c4 = 4 * w
    t1 = (n_t + 1) // 2
    t2 = (t1 + 1) // 2
    h = np.empty((t1, c2), np.float32)
    a = np.empty((t1, c4), np.float32)
    q = np.empty((t1, c2), np.float32)
    r = np.empty(c4, np.float32)
    for b in range(n_b):
        for j in range(g):
            for t in range(t1):  # stem
                for o in range(c2):
                    h[t, o] = bs[j, o]
                for k in range(3):
                    ti = 2 * t + k - 1
                    if 0 <= ti < n_t:
                        v = x[b, ti, j]
                        for o in range(c2):
                            h[t, o] += v * ws[j, k, o]
                for o in range(c2):
                    h[t, o] = max(h[t, o], 0.0)
            for t in range(t1):  # 1x1 convs on h and on maxpool k3 s1 of h
                for o in range(c3):
                    a[t, o] = bh[j, o]
                for o in range(w):
                    a[t, c3 + o] = bp[j, o]
                lo, hi = max(t - 1, 0), min(t + 2, t1)
                for c in range(c2):
                    v = h[t, c]
                    for o in range(c3):
                        a[t, o] += v * wh[j, c, o]
                    m = h[lo, c]
                    for s in range(lo + 1, hi):
                        m = max(m, h[s, c])
                    for o in range(w):
                        a[t, c3 + o] += m * wp[j, c, o]
                for o in range(c4):
                    a[t, o] = max(a[t, o], 0.0)
            for t in range(t1):  # k3 on a[:, :w], k5 on a[:, w:2w]
                for o in range(w):
                    q[t, o] = b3[j, o]
                    q[t, w + o] = b5[j, o]
                for k in range(5):
                    ti = t + k - 2
                    if 0 <= ti < t1:
                        if 1 <= k <= 3:
                            for c in range(w):
                                v = a[ti, c]
                                for o in range(w):
                                    q[t, o] += v * w3[j, k - 1, c, o]
                        for c in range(w):
                            v = a[ti, w + c]
                            for o in range(w):
                                q[t, w + o] += v * w5[j, k, c, o]
                for o in range(c2):
                    q[t, o] = max(q[t, o], 0.0)
            for t in range(t2):  # reduce k3 s2 on [q, a[:, 2w:]]
                for o in range(c4):
                    r[o] = br[j, o]
                for k in range(3):
                    ti = 2 * t + k - 1
                    if 0 <= ti < t1:
                        for c in range(c2):
                            v = q[ti, c]
                            for o in range(c4):
                                r[o] += v * wrq[j, k, c, o]
                            v = a[ti, c2 + c]
                            for o in range(c4):
                                r[o] += v * wra[j, k, c, o]
                base = col + (j * t2 + t) * c4
                for o in range(c4):
                    z[b, base + o] = max(r[o], 0.0)


@njit(cache=True)
def grouped_linear(src, w, bias, z, col):
    """Per-group linear ``src [B, g, n] @ w [g, n, m] + bias [g, m]`` into ``z[:, col:]``."""
    n_b, g, n = src.shape
    m = w.shape[2]
    acc = np.empty(m, np.float32)
    for b in range(n_b):
        for j in range(g):
            for o in range(m):
                acc[o] = bias[j, o]
            for c in range(n):
                v = src[b, j, c]
                for o in range(m):
                    acc[o] += v * w[j, c, o]
            for o in range(m):
                z[b, col + j * m + o] = acc[o]


@njit(cache=True)
def dense_relu(v, wt, bias, z, col):
    """``relu(v [B, n] @ wt [n, m] + bias)`` into ``z[:, col:col + m]``."""
    n_b, n = v.shape
    m = wt.shape[1]
    acc = np.empty(m, np.float32)
    for b in range(n_b):
        for o in range(m):
            acc[o] = bias[o]
        for k in range(n):
            s = v[b, k]
            for o in range(m):
                acc[o] += s * wt[k, o]
        for o in range(m):
            z[b, col + o] = max(acc[o], 0.0)


@njit(cache=True)
def trunk_heads(z, wt, bias, wt1, b1, w2, b2):
    """Trunk ``relu(z @ wt + bias)`` (zero entries of ``z`` skipped), then the
    heads: ``relu(. @ wt1 + b1)`` ``[B, n * lh]`` and head ``i``'s output ``. [i*lh:(i+1)*lh] @
    w2[i] + b2[i]``. Returns the logits ``[B, n]`` (float32)."""
    n_b, n_in = z.shape
    m = wt.shape[1]
    n_lab, lh = w2.shape
    out = np.empty((n_b, n_lab), np.float32)
    acc = np.empty(m, np.float32)
    hid = np.empty(m, np.float32)
    h1 = np.empty(n_lab * lh, np.float32)
    for b in range(n_b):
        for o in range(m):
            acc[o] = bias[o]
        for k in range(n_in):
            s = z[b, k]
            if s != 0.0:
                for o in range(m):
                    acc[o] += s * wt[k, o]
        for o in range(m):
            hid[o] = max(acc[o], 0.0)
        for o in range(n_lab * lh):
            h1[o] = b1[o]
        for k in range(m):
            s = hid[k]
            if s != 0.0:
                for o in range(n_lab * lh):
                    h1[o] += s * wt1[k, o]
        for i in range(n_lab):
            t = np.float32(b2[i])
            for k in range(lh):
                t += max(h1[i * lh + k], 0.0) * w2[i, k]
            out[b, i] = t
    return out
