"""Novelty: how unlike every training class a window is, and the threshold that calls it
"unknown" at a stated false-alarm rate.

Two scores, by what suits the model:

* :class:`GaussianNovelty` for feature models: class-conditional Gaussians with one shared,
  shrunk (Ledoit-Wolf) covariance on standardised feature vectors; the score is the smallest
  Mahalanobis distance to a class mean. A window from ground the robot never drove on lies
  far from every class even when the classifier's softmax is confident.
* :func:`max_softmax_score` for networks: ``1 - max p`` (Hendrycks & Gimpel 2017).

:func:`threshold_at_fpr` picks the threshold on held-out windows of known classes, so that a
fraction ``fpr`` of known ground is called unknown; :func:`auroc` and :func:`fpr_at_tpr` are the
open-set metrics.
"""

from __future__ import annotations

import numpy as np


class GaussianNovelty:
    """Smallest Mahalanobis distance to a class mean under one shared covariance."""

    def fit(self, features: np.ndarray, y: np.ndarray) -> GaussianNovelty:
        from sklearn.covariance import LedoitWolf

        F = np.asarray(features, np.float64)
        y = np.asarray(y)
        if F.ndim != 2 or len(F) != len(y) or len(F) < 2:
            raise ValueError(f"features must be [n >= 2, d] with one label each, got {F.shape} "
                             f"and {y.shape}")
        self.mean_ = F.mean(axis=0)
        self.scale_ = np.where(F.std(axis=0) > 1e-12, F.std(axis=0), 1.0)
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

    def state(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in ("mean_", "scale_", "centres_", "precision_")}

    @classmethod
    def from_state(cls, state: dict[str, np.ndarray]) -> GaussianNovelty:
        g = cls()
        for k, v in state.items():
            setattr(g, k, np.asarray(v, np.float64))
        return g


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
