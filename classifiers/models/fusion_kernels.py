"""Compiled (numba) eval kernels of ``FusionNet`` for ``EvalPlan`` (fusion_blocks.py).

Each kernel computes one part of the network, window by window, with BatchNorm already folded
into the weights: the time tunnels (and their optional per-tunnel linear adapter), the small
heatmap CNN, the command MLP, and the trunk + label heads; ``minmax_split`` makes the inputs.
Convolutions gather their taps (im2col) and multiply through BLAS (``np.dot``); the other
loops run over output channels (contiguous, vectorised). The sums are the network's in another
order (float32 rounding). The trunk skips the zero entries of its ReLU input: their weight rows
are never read, which halves the memory traffic of its 4 MB weight matrix (exact: a zero input
adds nothing). A window in the loop is three kernel calls: each call from Python costs a few
microseconds once the env has pushed the code and data out of the caches.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def time_tunnels(x, ws, bs, wa, ba, wq, bq, wr, br, z, col):
    """Time branch of ``x [B, T, g]`` into ``z[:, col:col + g * T2 * 4w]`` (tunnel, time, channel).

    Per tunnel ``j`` (weights ``[g, ...]``, inputs before outputs), ReLU after every layer: stem
    k3 s2 ``ws [3, 2w]`` -> ``h [T1, 2w]``; ``a [T1, 4w] = [h, maxpool3(h)] @ wa [4w, 4w]`` (the
    1x1 convs of b3, b5, b1 on ``h`` and of the pooled branch); ``q [T1, 2w]`` = the k3 conv of
    ``a[:, :w]`` and the k5 conv of ``a[:, w:2w]`` as one product of their taps ``[T1, 8w] @ wq
    [8w, 2w]``; the reduce k3 s2 on the channels ``[q, a[:, 2w:]]`` as ``[T2, 3 x 4w] @ wr
    [12w, 4w]``. The products are BLAS calls on gathered taps (im2col): register-blocked, far
    faster than accumulating 8-32 outputs at a time.
    """
    n_b, n_t, g = x.shape
    c2 = ws.shape[2]
    c4 = wa.shape[2]
    w = c4 // 4
    t1 = (n_t + 1) // 2
    t2 = (t1 + 1) // 2
    h = np.empty((t1, c2), np.float32)
    ph = np.empty((t1, 2 * c2), np.float32)
    pq = np.empty((t1, 8 * w), np.float32)
    pr = np.empty((t2, 3 * c4), np.float32)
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
            for t in range(t1):  # [h, maxpool k3 s1 of h]
                lo, hi = max(t - 1, 0), min(t + 2, t1)
                for c in range(c2):
                    ph[t, c] = h[t, c]
                    m = h[lo, c]
                    for s in range(lo + 1, hi):
                        m = max(m, h[s, c])
                    ph[t, c2 + c] = m
            a = np.dot(ph, wa[j])
            for t in range(t1):
                for o in range(c4):
                    a[t, o] = max(a[t, o] + ba[j, o], 0.0)
            for t in range(t1):  # taps: k3 of a[:, :w], then k5 of a[:, w:2w] (zero padded)
                for k in range(3):
                    ti = t + k - 1
                    for c in range(w):
                        pq[t, k * w + c] = a[ti, c] if 0 <= ti < t1 else 0.0
                for k in range(5):
                    ti = t + k - 2
                    for c in range(w):
                        pq[t, (3 + k) * w + c] = a[ti, w + c] if 0 <= ti < t1 else 0.0
            q = np.dot(pq, wq[j])
            for t in range(t2):  # taps of the reduce: per tap [relu(q), a[:, 2w:]]
                for k in range(3):
                    ti = 2 * t + k - 1
                    base = k * c4
                    if 0 <= ti < t1:
                        for c in range(c2):
                            pr[t, base + c] = max(q[ti, c] + bq[j, c], 0.0)
                            pr[t, base + c2 + c] = a[ti, c2 + c]
                    else:
                        for c in range(c4):
                            pr[t, base + c] = 0.0
            r = np.dot(pr, wr[j])
            for t in range(t2):
                base = col + (j * t2 + t) * c4
                for o in range(c4):
                    z[b, base + o] = max(r[t, o] + br[j, o], 0.0)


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


@njit(cache=True)
def conv3x3_relu(x, w, bias, stride):
    """``relu(conv2d(x, w, pad 1, stride) + bias)`` on channel-last images: ``x [B, H, W, ci]``,
    ``w [9 ci, co]`` (rows: tap-major, then input channel) -> ``[B, Ho, Wo, co]``; one BLAS
    product of the gathered taps (im2col)."""
    n_b, n_h, n_w, ci = x.shape
    co = w.shape[1]
    ho = (n_h - 1) // stride + 1
    wo = (n_w - 1) // stride + 1
    p = np.zeros((n_b * ho * wo, 9 * ci), np.float32)
    r = 0
    for b in range(n_b):
        for i in range(ho):
            for j in range(wo):
                for ky in range(3):
                    y = i * stride + ky - 1
                    if 0 <= y < n_h:
                        for kx in range(3):
                            xx = j * stride + kx - 1
                            if 0 <= xx < n_w:
                                base = (ky * 3 + kx) * ci
                                for c in range(ci):
                                    p[r, base + c] = x[b, y, xx, c]
                r += 1
    out = np.dot(p, w)
    for r in range(out.shape[0]):
        for o in range(co):
            out[r, o] = max(out[r, o] + bias[o], 0.0)
    return out.reshape(n_b, ho, wo, co)


@njit(cache=True)
def mean_pool(x, z, col):
    """Global average of ``x [B, H, W, c]`` over the image into ``z[:, col:col + c]``."""
    n_b, n_h, n_w, c = x.shape
    acc = np.empty(c, np.float32)
    for b in range(n_b):
        for o in range(c):
            acc[o] = 0.0
        for i in range(n_h):
            for j in range(n_w):
                for o in range(c):
                    acc[o] += x[b, i, j, o]
        for o in range(c):
            z[b, col + o] = acc[o] / (n_h * n_w)


@njit(cache=True)
def small_heatmap_image(img, ws, bs, strides, z, col):
    """The folded ``SmallHeatmapNet`` on ``img [B, H, W, 1]``: per layer ``i`` conv3x3 (``ws[i]``
    ``[9 ci, co]``, ``bs[i]``, ``strides[i]``) + ReLU, then the global mean into ``z[:, col:]``."""
    for i in range(len(ws)):
        img = conv3x3_relu(img, ws[i], bs[i], strides[i])
    mean_pool(img, z, col)


@njit(cache=True)
def small_heatmap(x, ws, bs, strides, z, col):
    """``small_heatmap_image`` of the native heatmap of ``x [B, T, sensors]``: the window
    clipped to [0, 1] as a ``[sensors x time]`` image (as ``HeatmapBranch``)."""
    n_b, n_t, n_s = x.shape
    img = np.empty((n_b, n_s, n_t, 1), np.float32)
    for b in range(n_b):
        for t in range(n_t):
            for c in range(n_s):
                img[b, c, t, 0] = min(max(x[b, t, c], 0.0), 1.0)
    small_heatmap_image(img, ws, bs, strides, z, col)


@njit(cache=True)
def command_trunk_heads(z, cmd, cw1, cb1, cw2, cb2, col, wt, bias, wt1, b1, w2, b2):
    """The command MLP of ``cmd [B, n_cmd]`` (two ``dense_relu``) into ``z[:, col:]``, then
    ``trunk_heads``: one call for the last part of the network."""
    hid = np.empty((cmd.shape[0], cw1.shape[1]), np.float32)
    dense_relu(cmd, cw1, cb1, hid, 0)
    dense_relu(hid, cw2, cb2, z, col)
    return trunk_heads(z, wt, bias, wt1, b1, w2, b2)


@njit(cache=True)
def minmax_split(X, lo, span, n_s):
    """The network's inputs from raw windows ``X [n, T, C]`` (float64): ``(X - lo) / span``,
    the first ``n_s`` channels as float32 ``[n, T, n_s]`` and the time mean of the rest (the
    commands) as float32 ``[n, C - n_s]``."""
    n, n_t, n_c = X.shape
    x = np.empty((n, n_t, n_s), np.float32)
    cmd = np.empty((n, n_c - n_s), np.float32)
    acc = np.empty(n_c - n_s)
    for b in range(n):
        for c in range(n_c - n_s):
            acc[c] = 0.0
        for t in range(n_t):
            for c in range(n_s):
                x[b, t, c] = (X[b, t, c] - lo[c]) / span[c]
            for c in range(n_s, n_c):
                acc[c - n_s] += (X[b, t, c] - lo[c]) / span[c]
        for c in range(n_c - n_s):
            cmd[b, c] = acc[c] / n_t
    return x, cmd
