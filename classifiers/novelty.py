"""Novelty: how unlike every training class a window is, and the threshold that calls it
"unknown" at a stated false-alarm rate.

Scores (``NOVELTY_METHODS``; a classifier takes one with ``fit(..., novelty=NAME)``):

* ``class-gaussian`` (:class:`ClassGaussianNovelty`, the default): one Gaussian per class, each
  with its own shrunk (Ledoit-Wolf) covariance, on :func:`spectral_features` of the window
  (log spread and log band power, no channel means). The score is the smallest negative log
  density over the classes. On BorealTC the spread of a class across runs differs from class
  to class (flooring runs lie close together, ice runs far apart), which one shared covariance
  cannot express; channel means (tilt, turning rate) follow the route, not the ground.
* ``mahalanobis`` (:class:`GaussianNovelty`): one shared covariance on the method's own
  ``novelty_inputs``; the score is the smallest Mahalanobis distance to a class mean.
* ``max_softmax`` (:func:`max_softmax_score`): ``1 - max p`` of the calibrated output
  (Hendrycks & Gimpel 2017).

:func:`threshold_at_fpr` picks the threshold on held-out windows of known classes, so that a
fraction ``fpr`` of known ground is called unknown; :func:`auroc` and :func:`fpr_at_tpr` are the
open-set metrics; :func:`running_mean` averages a score over the last windows of each run (the
evidence a filter in the loop accumulates).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: scores a window classifier can fit (``WindowClassifier.fit(..., novelty=)``)
NOVELTY_METHODS = ("class-gaussian", "mahalanobis", "max_softmax")


def check_novelty_method(name: str) -> str:
    """``name`` if it is one of ``NOVELTY_METHODS``, else a ValueError naming the allowed ones."""
    if not isinstance(name, str) or name not in NOVELTY_METHODS:
        raise ValueError(f"unknown novelty method {name!r}; allowed: {list(NOVELTY_METHODS)}")
    return name


def _standardise(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    std = F.std(axis=0)
    return F.mean(axis=0), np.where(std > 1e-12, std, 1.0)


def _check_fit_input(features: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    F, y = np.asarray(features, np.float64), np.asarray(y)
    if F.ndim != 2 or len(F) != len(y) or len(F) < 2:
        raise ValueError(f"features must be [n >= 2, d] with one label each, got {F.shape} "
                         f"and {y.shape}")
    return F, y


class _Saved:
    """The fitted arrays ``STATE_KEYS`` as a dict of arrays and back (saved beside a model)."""

    STATE_KEYS: tuple[str, ...] = ()

    def state(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in self.STATE_KEYS}

    @classmethod
    def from_state(cls, state: dict[str, np.ndarray]):
        g = cls()
        for k, v in state.items():
            setattr(g, k, np.asarray(v, np.float64))
        return g


class GaussianNovelty(_Saved):
    """Smallest Mahalanobis distance to a class mean under one shared covariance."""

    STATE_KEYS = ("mean_", "scale_", "centres_", "precision_")

    def fit(self, features: np.ndarray, y: np.ndarray) -> GaussianNovelty:
        from sklearn.covariance import LedoitWolf

        F, y = _check_fit_input(features, y)
        self.mean_, self.scale_ = _standardise(F)
        Z = (F - self.mean_) / self.scale_
        classes = np.unique(y)
        self.centres_ = np.stack([Z[y == c].mean(axis=0) for c in classes])
        resid = np.concatenate([Z[y == c] - Z[y == c].mean(axis=0) for c in classes])
        self.precision_ = LedoitWolf().fit(resid).precision_
        return self

    def score(self, features: np.ndarray) -> np.ndarray:
        # (z - c)' P (z - c) = |L'z - L'c|^2 with P = L L': one matrix product per window
        w = getattr(self, "_whiten", None)
        if w is None:
            L = np.linalg.cholesky(self.precision_)
            w = self._whiten = (L, self.centres_ @ L)
        L, centres = w
        Z = ((np.asarray(features, np.float64) - self.mean_) / self.scale_) @ L
        m = ((Z[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
        return np.sqrt(m.min(axis=1))



class ClassGaussianNovelty(_Saved):
    """Smallest negative log density over per-class Gaussians, each with its own shrunk
    (Ledoit-Wolf) covariance: ``min_c (z - m_c)' P_c (z - m_c) + log det S_c``.

    A class whose runs differ a lot gets a wide Gaussian, so its new runs are not called
    novel, while a tight class (one floor, one speed) still rejects what lies off it. A class
    with fewer than 2 windows cannot have a covariance: a ValueError; a singular one (fewer
    windows than features, no shrinkage) is floored at 1e-3 of its mean variance.
    """

    STATE_KEYS = ("mean_", "scale_", "centres_", "whiten_", "logdet_")

    def fit(self, features: np.ndarray, y: np.ndarray) -> ClassGaussianNovelty:
        from sklearn.covariance import LedoitWolf

        F, y = _check_fit_input(features, y)
        self.mean_, self.scale_ = _standardise(F)
        Z = (F - self.mean_) / self.scale_
        centres, whiten, logdet = [], [], []
        for c in np.unique(y):
            Zc = Z[y == c]
            if len(Zc) < 2:
                raise ValueError(f"class {str(c)!r} has {len(Zc)} window(s); a class covariance "
                                 "needs at least 2")
            lw = LedoitWolf().fit(Zc)
            cov, precision = lw.covariance_, lw.precision_
            ev = np.linalg.eigvalsh(cov)
            if ev[0] <= 1e-6 * max(ev.mean(), 1e-12):
                # a class of a few windows (a run split off by the hold-out) can get no
                # shrinkage and a singular covariance: floor it at 1e-3 of its mean variance
                cov = cov + 1e-3 * max(ev.mean(), 1e-12) * np.eye(len(cov))
                precision = np.linalg.inv(cov)
            centres.append(lw.location_)
            whiten.append(np.linalg.cholesky(precision))
            logdet.append(np.linalg.slogdet(cov)[1])
        self.centres_, self.whiten_ = np.stack(centres), np.stack(whiten)
        self.logdet_ = np.asarray(logdet, np.float64)
        return self

    def class_scores(self, features: np.ndarray) -> np.ndarray:
        """``[n, n_classes]``: each class's squared Mahalanobis distance plus its log det."""
        Z = (np.asarray(features, np.float64) - self.mean_) / self.scale_
        return np.stack([(((Z - m) @ L) ** 2).sum(axis=1) + ld for m, L, ld in
                         zip(self.centres_, self.whiten_, self.logdet_, strict=True)], axis=1)

    def score(self, features: np.ndarray) -> np.ndarray:
        return self.class_scores(features).min(axis=1)



class WindowSpectralScorer:
    """``model.score(spectral_features(w[None]))[0]`` for one window ``w [T, C]`` at a time:
    what the loop calls at every hop. One FFT and one compiled pass (features, whitening,
    the smallest class score) instead of a dozen array operations per window; equal to the
    batch path up to rounding (about 1e-12)."""

    def __init__(self, model: ClassGaussianNovelty, n_samples: int, n_bands: int = 8):
        edges = spectral_band_edges(n_samples, n_bands)
        self.edges = np.ascontiguousarray(edges, np.int64)
        self.n_samples = int(n_samples)
        # rows of L' are contiguous: (z - m) L = L' (z - m), L lower triangular
        self._args = (np.ascontiguousarray(model.mean_, np.float64),
                      np.ascontiguousarray(model.scale_, np.float64),
                      np.ascontiguousarray(model.centres_, np.float64),
                      np.ascontiguousarray(np.swapaxes(model.whiten_, 1, 2), np.float64),
                      np.ascontiguousarray(model.logdet_, np.float64))

    def __call__(self, window: np.ndarray) -> float:
        w = np.asarray(window, np.float64)
        if w.shape[0] != self.n_samples:
            raise ValueError(f"window has {w.shape[0]} samples, the scorer was built for "
                             f"{self.n_samples}")
        spec = np.fft.rfft(w, axis=0)  # the mean moves only bin 0, which no band uses
        return _spectral_class_score(w, spec, self.edges, *self._args)


@njit(cache=True)
def _spectral_class_score(w, spec, edges, mean, scale, centres, whiten_t, logdet):
    """:func:`spectral_features` of one window (log std, log RMS of the difference, log band
    powers, band-major), standardised, then ``min_k |L_k' (z - m_k)|^2 + logdet_k`` with
    ``whiten_t[k] = L_k'`` upper triangular."""
    T, C = w.shape
    nb = len(edges) - 1
    d = C * (2 + nb)
    f = np.empty(d)
    for c in range(C):
        m = 0.0
        for t in range(T):
            m += w[t, c]
        m /= T
        v = 0.0
        for t in range(T):
            e = w[t, c] - m
            v += e * e
        s = 0.0
        for t in range(T - 1):
            e = w[t + 1, c] - w[t, c]
            s += e * e
        f[c] = np.log(np.sqrt(v / T) + 1e-9)
        f[C + c] = np.log(np.sqrt(s / (T - 1)) + 1e-9)
    for b in range(nb):
        lo, hi = edges[b], edges[b + 1]
        for c in range(C):
            p = 0.0
            for k in range(lo, hi):
                z = spec[k, c]
                p += z.real * z.real + z.imag * z.imag
            f[2 * C + b * C + c] = np.log(p / (hi - lo) + 1e-12)
    for i in range(d):
        f[i] = (f[i] - mean[i]) / scale[i]
    best = np.inf
    r = np.empty(d)
    for k in range(len(logdet)):
        for i in range(d):
            r[i] = f[i] - centres[k, i]
        q = logdet[k]
        for row in range(d):
            y = 0.0
            for i in range(row, d):
                y += whiten_t[k, row, i] * r[i]
            q += y * y
        if q < best:
            best = q
    return best


#: the fitted feature-space model of each novelty method that has one, and its state keys
NOVELTY_MODELS: dict[str, type] = {"class-gaussian": ClassGaussianNovelty,
                                   "mahalanobis": GaussianNovelty}
NOVELTY_STATE_KEYS: dict[str, tuple[str, ...]] = {name: m.STATE_KEYS
                                                   for name, m in NOVELTY_MODELS.items()}


def spectral_band_edges(n_samples: int, n_bands: int = 8) -> np.ndarray:
    """The rfft bin edges of :func:`spectral_features`' log-spaced bands for windows of
    ``n_samples``: bin 1 to the last, fewer bands where low edges round to one bin."""
    n = n_samples // 2 + 1
    return np.unique(np.round(np.geomspace(1, n, n_bands + 1)).astype(int))


def spectral_features(X: np.ndarray, n_bands: int = 8) -> np.ndarray:
    """Per channel of windows ``[n, T, C]``: log standard deviation, log RMS of the first
    difference and log power in ``n_bands`` log-spaced frequency bands (``[n, C (2 +
    n_bands)]``; fewer bands for short windows, whose lowest edges round to the same FFT bin).
    No channel means: they follow slope and steering, which change from run to
    run on one ground; logs make the spread of a class comparable across speeds."""
    X = np.asarray(X, np.float64)
    if X.ndim != 3 or X.shape[1] < 4:
        raise ValueError(f"windows must be [n, T >= 4, C], got {X.shape}")
    centred = X - X.mean(axis=1, keepdims=True)
    spec = np.abs(np.fft.rfft(centred, axis=1)) ** 2
    edges = spectral_band_edges(X.shape[1], n_bands)
    power = [np.log(spec[:, a:b, :].mean(axis=1) + 1e-12)
             for a, b in zip(edges[:-1], edges[1:], strict=True)]
    rms_diff = np.sqrt(np.mean(np.diff(X, axis=1) ** 2, axis=1))
    return np.concatenate([np.log(X.std(axis=1) + 1e-9), np.log(rms_diff + 1e-9),
                           np.stack(power, axis=1).reshape(len(X), -1)], axis=1)


def running_mean(scores: np.ndarray, groups: np.ndarray, n: int) -> np.ndarray:
    """Causal mean of each window's score and the ``n - 1`` windows before it in the same run
    (``groups``: run ids; windows of a run in time order). What a filter that accumulates
    evidence over ``n`` hops sees; ``n = 1`` returns the scores."""
    s, g = np.asarray(scores, np.float64), np.asarray(groups)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be an integer >= 1 (windows), got {n!r}")
    if len(g) != len(s):
        raise ValueError(f"groups has {len(g)} entries for {len(s)} scores")
    out = s.copy()
    if n == 1:
        return out
    for r in dict.fromkeys(g.tolist()):
        i = np.flatnonzero(g == r)
        c = np.concatenate([[0.0], np.cumsum(s[i])])
        k = np.arange(1, len(i) + 1)
        lo = np.maximum(0, k - n)
        out[i] = (c[k] - c[lo]) / (k - lo)
    return out


def window_features(X: np.ndarray, n_bands: int = 4) -> np.ndarray:
    """Per-channel vibration features of windows ``[n, T, C]``: mean, standard deviation, RMS of
    the first difference and the log power in ``n_bands`` equal frequency bands."""
    X = np.asarray(X, np.float64)
    centred = X - X.mean(axis=1, keepdims=True)
    spec = np.abs(np.fft.rfft(centred, axis=1)) ** 2
    bands = np.array_split(np.arange(1, spec.shape[1]), n_bands)
    power = np.stack([np.log(spec[:, b, :].mean(axis=1) + 1e-12) for b in bands if len(b)],
                     axis=1)
    parts = [X.mean(axis=1), X.std(axis=1), np.sqrt(np.mean(np.diff(X, axis=1) ** 2, axis=1))]
    return np.concatenate([*parts, power.reshape(len(X), -1)], axis=1)


def max_softmax_score(proba: np.ndarray) -> np.ndarray:
    """``1 - max p``: high when the classifier spreads its belief."""
    return 1.0 - np.asarray(proba, np.float64).max(axis=1)


def threshold_at_fpr(known_scores: np.ndarray, fpr: float = 0.05) -> float:
    """The score above which only ``fpr`` of held-out known windows lie."""
    if not 0 < fpr < 1:
        raise ValueError(f"fpr must be in (0, 1), got {fpr!r}")
    s = np.asarray(known_scores, np.float64)
    if s.size == 0:
        raise ValueError("threshold_at_fpr needs held-out scores of known classes")
    return float(np.quantile(s, 1.0 - fpr))


def auroc(known_scores: np.ndarray, novel_scores: np.ndarray) -> float:
    """Area under the ROC curve of telling novel (positive) from known windows by the score."""
    from sklearn.metrics import roc_auc_score

    k, n = np.asarray(known_scores, float), np.asarray(novel_scores, float)
    return float(roc_auc_score(np.r_[np.zeros(len(k)), np.ones(len(n))], np.r_[k, n]))


def fpr_at_tpr(known_scores: np.ndarray, novel_scores: np.ndarray, tpr: float = 0.95) -> float:
    """Share of known windows flagged when the threshold catches ``tpr`` of the novel ones."""
    thr = np.quantile(np.asarray(novel_scores, float), 1.0 - tpr)
    return float(np.mean(np.asarray(known_scores, float) >= thr))
