"""Sarcevic et al. (2023): time-domain (and/or spectral) features of IMU channels into an MLP.

Features per channel of the chosen sensor groups (``acc_*``, ``gyro_*``, ``mag_*``): the nine TDFs
(MAV, RMS, MAX and MIN dropped for accelerometer and magnetometer, whose bias - gravity, the Earth's
field - they would measure), the seven FDFs, or both. The MLP has one tanh hidden layer and a linear
output trained on one-hot targets with mean squared error, as in the paper; the hidden size is
chosen on a random 30 % validation part of the training windows over ``hidden_sizes`` with
``restarts`` random initialisations each (the paper: 1-40 neurons x 4; the default grid is coarser
for speed). Training is mini-batch Adam with early stopping after ``patience`` epochs without a
better validation error (the paper: scaled conjugate gradient, 20 validation failures).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from classifiers.base import (
    SENSOR_GROUPS,
    WindowClassifier,
    check_shapes,
    register,
    sensor_channels,
)
from classifiers.features.fdf import FDF_NAMES, fdf_batch
from classifiers.features.tdf import (
    BIASED_SENSOR_TDF,
    TDF_NAMES,
    StreamingTDF,
    estimate_thresholds,
    tdf_batch,
)

WINDOW_SIZES_S: tuple[float, ...] = (0.32, 0.64, 1.28)  # the paper's processing windows
SHIFT_S: float = 0.05  # the paper's window shift
__all__ = ["SENSOR_GROUPS", "Sarcevic2023Classifier", "mlp_forward", "train_mlp"]
FEATURE_SETS: tuple[str, ...] = ("tdf", "fdf", "tdf+fdf")


def train_mlp(X: np.ndarray, Y: np.ndarray, Xv: np.ndarray, Yv: np.ndarray, hidden: int,
              restarts: int, rng: np.random.Generator, max_epochs: int, patience: int,
              batch_size: int, lr: float) -> tuple[list[np.ndarray], float]:
    """Train ``restarts`` tanh MLPs at once (Adam, MSE); return the best and its val accuracy."""
    D, M, R = X.shape[1], Y.shape[1], restarts
    params = [rng.normal(0, 1 / np.sqrt(D), (R, D, hidden)), np.zeros((R, 1, hidden)),
              rng.normal(0, 1 / np.sqrt(hidden), (R, hidden, M)), np.zeros((R, 1, M))]
    m = [np.zeros_like(p) for p in params]
    v = [np.zeros_like(p) for p in params]
    best = [p.copy() for p in params]
    best_loss = np.full(R, np.inf)
    since = np.zeros(R, dtype=int)
    t = 0
    for _ in range(max_epochs):
        order = rng.permutation(len(X))
        for i in range(0, len(X), batch_size):
            idx = order[i : i + batch_size]
            xb, yb = X[idx], Y[idx]
            Hb = np.tanh(xb @ params[0] + params[1])  # [R, k, h]
            dO = 2.0 * (Hb @ params[2] + params[3] - yb) / (len(idx) * M)
            dH = (dO @ params[2].transpose(0, 2, 1)) * (1 - Hb**2)
            grads = [xb.T @ dH, dH.sum(axis=1, keepdims=True),
                     Hb.transpose(0, 2, 1) @ dO, dO.sum(axis=1, keepdims=True)]
            t += 1
            for p, g, mm, vv in zip(params, grads, m, v, strict=True):
                mm *= 0.9
                mm += 0.1 * g
                vv *= 0.999
                vv += 0.001 * g * g
                p -= lr * (mm / (1 - 0.9**t)) / (np.sqrt(vv / (1 - 0.999**t)) + 1e-8)
        loss = ((mlp_forward(params, Xv) - Yv) ** 2).mean(axis=(1, 2))
        better = loss < best_loss
        for p, b in zip(params, best, strict=True):
            b[better] = p[better]
        best_loss = np.where(better, loss, best_loss)
        since = np.where(better, 0, since + 1)
        if np.all(since >= patience):
            break
    acc = (mlp_forward(best, Xv).argmax(axis=2) == Yv.argmax(axis=1)).mean(axis=1)
    r = int(np.argmax(acc))
    return [b[r] for b in best], float(acc[r])


def mlp_forward(params: Sequence[np.ndarray], X: np.ndarray) -> np.ndarray:
    """Linear outputs of one (``[D, h]`` weights) or stacked (``[R, D, h]``) tanh MLPs."""
    return np.tanh(X @ params[0] + params[1]) @ params[2] + params[3]


@register("sarcevic2023")
class Sarcevic2023Classifier(WindowClassifier):
    """Streaming time-domain IMU features + tanh MLP (Sarcevic et al., 2023).

    ``reject_threshold``: ``predict`` returns ``"unknown"`` where the largest probability is below
    it (the paper's suggestion for terrains not seen in training). Probabilities are the linear
    outputs clipped at 1e-6 and normalised. Motor channels (``motor_channels``) get all nine
    TDFs, like the gyroscope (no sensor bias to hide), and stream like the IMU ones.
    """

    test_params: ClassVar[dict] = {"hidden_sizes": (3,), "restarts": 2, "max_epochs": 5}

    def __init__(self, sample_rate_hz: float = 400.0, channels: Sequence[str] = (),
                 features: str = "tdf", sensors: Sequence[str] | None = None,
                 threshold_scale: float = 0.25, hidden_sizes: Sequence[int] = (5, 10, 20, 40),
                 restarts: int = 4, max_epochs: int = 200, patience: int = 20,
                 batch_size: int = 256, learning_rate: float = 3e-3,
                 validation_fraction: float = 0.3, reject_threshold: float | None = None,
                 random_state: int | None = 0, motor_channels: Sequence[str] | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.features = features
        self.sensors = sensors
        self.threshold_scale = threshold_scale
        self.hidden_sizes = hidden_sizes
        self.restarts = restarts
        self.max_epochs = max_epochs
        self.patience = patience
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.validation_fraction = validation_fraction
        self.reject_threshold = reject_threshold
        self.random_state = random_state
        self.motor_channels = motor_channels

    # -- channels and features ---------------------------------------------------------------
    def required_channels(self, channels: Sequence[str]) -> list[str]:
        if self.features not in FEATURE_SETS:
            raise ValueError(f"features must be one of {FEATURE_SETS}, got {self.features!r}")
        return sensor_channels(channels, self.sensors, "sarcevic2023")

    def _tdf_mask(self) -> np.ndarray:
        """Boolean ``[C, 9]``: which TDFs each used channel contributes."""
        key = tuple(self.used_channels_)
        cached = getattr(self, "_mask_cache", None)  # built per hop in the loop: keep it
        if cached is None or cached[0] != key:
            biased = np.array([n in BIASED_SENSOR_TDF for n in TDF_NAMES])
            mask = np.array([biased if c.split("_")[0] in ("acc", "mag") else np.ones(9, bool)
                             for c in key])
            cached = self._mask_cache = (key, mask)
        return cached[1]

    def feature_names(self) -> list[str]:
        """Names of the feature-vector entries, in order."""
        names = []
        mask = self._tdf_mask()
        for i, c in enumerate(self.used_channels_):
            if "tdf" in self.features:
                names += [f"{c}:{n}" for n, keep in zip(TDF_NAMES, mask[i], strict=True) if keep]
            if "fdf" in self.features:
                names += [f"{c}:{n}" for n in FDF_NAMES]
        return names

    def _assemble(self, tdf: np.ndarray | None, fdf: np.ndarray | None) -> np.ndarray:
        """Per-channel ``[n, C, k]`` blocks -> ``[n, features]`` in :meth:`feature_names` order."""
        if fdf is None:
            return tdf[:, self._tdf_mask()]
        parts, keep = [fdf], [np.ones((fdf.shape[1], fdf.shape[2]), bool)]
        if tdf is not None:
            parts.insert(0, tdf)
            keep.insert(0, self._tdf_mask())
        full = np.concatenate(parts, axis=2)
        return full[:, np.concatenate(keep, axis=1)]

    def extract(self, X: np.ndarray) -> np.ndarray:
        """Channel-selected windows ``[n, T, C]`` -> raw (unstandardised) feature vectors."""
        tdf = tdf_batch(X, self.th_, self.th_slope_) if "tdf" in self.features else None
        fdf = fdf_batch(X, self.sample_rate_hz) if "fdf" in self.features else None
        return self._assemble(tdf, fdf)

    # -- training ----------------------------------------------------------------------------
    def _fit(self, X: np.ndarray, y: np.ndarray) -> None:
        if not 0 < self.validation_fraction < 1:
            raise ValueError(f"validation_fraction must be in (0, 1), got "
                             f"{self.validation_fraction!r}")
        sizes = [int(h) for h in self.hidden_sizes]
        if not sizes or min(sizes) < 1 or int(self.restarts) < 1:
            raise ValueError(f"need hidden_sizes >= 1 and restarts >= 1, got "
                             f"{self.hidden_sizes!r}, {self.restarts!r}")
        self.th_, self.th_slope_ = estimate_thresholds(X, self.threshold_scale)
        F = self.extract(X)
        self.mean_ = F.mean(axis=0)
        std = F.std(axis=0)
        self.scale_ = np.where(std > 1e-12, std, 1.0)
        Z = (F - self.mean_) / self.scale_
        Y = np.eye(len(self.classes_))[y]
        rng = np.random.default_rng(self.random_state)
        order = rng.permutation(len(Z))
        n_val = max(1, int(round(self.validation_fraction * len(Z))))
        val, tr = order[:n_val], order[n_val:]
        if len(tr) == 0:
            raise ValueError(f"too few windows ({len(Z)}) to hold out a validation part")
        best_acc, self.validation_scores_ = -1.0, {}
        for h in sizes:
            params, acc = train_mlp(Z[tr], Y[tr], Z[val], Y[val], h, int(self.restarts), rng,
                                    int(self.max_epochs), int(self.patience),
                                    int(self.batch_size), float(self.learning_rate))
            self.validation_scores_[str(h)] = acc
            if acc > best_acc:
                best_acc, best = acc, params
                self.hidden_ = h
        self.W1_, self.b1_, self.W2_, self.b2_ = best

    # -- inference ---------------------------------------------------------------------------
    def proba_from_features(self, F: np.ndarray) -> np.ndarray:
        """Raw feature vectors (from :meth:`extract` or the streaming path) -> probabilities."""
        out = mlp_forward([self.W1_, self.b1_, self.W2_, self.b2_], (F - self.mean_) / self.scale_)
        p = np.clip(out, 1e-6, None)
        return p / p.sum(axis=1, keepdims=True)

    def _validate_loaded(self) -> None:
        d, h, k = len(self.mean_), np.shape(self.W1_)[-1], len(self.classes_)
        check_shapes(self, {"scale_": (d,), "W1_": (d, h), "b1_": (1, h), "W2_": (h, k),
                            "b2_": (1, k)})

    def _predict_proba(self, X: np.ndarray) -> np.ndarray:
        return self.proba_from_features(self.extract(X))

    def predict(self, X: np.ndarray) -> np.ndarray:
        proba = self.predict_proba(X)
        labels = self.classes_[np.argmax(proba, axis=1)].astype(object)
        if self.reject_threshold is not None:
            labels[proba.max(axis=1) < float(self.reject_threshold)] = "unknown"
        return labels.astype(str)

    def streaming_extractor(self, hop: int) -> StreamingTDF | None:
        """O(1)-memory per-sample extractor for :mod:`classifiers.online` (TDF only), else None."""
        if self.features != "tdf":
            return None
        return StreamingTDF(len(self.used_channels_), self.window_samples_, hop, self.th_,
                            self.th_slope_)

    def proba_from_streaming(self, feats: np.ndarray) -> np.ndarray:
        """Output ``[m, C, 9]`` of :class:`StreamingTDF` -> probabilities."""
        return self.proba_from_features(self._assemble(feats, None))

    def novelty_inputs(self, Xs: np.ndarray) -> np.ndarray:
        """The model's own (unstandardised) feature vectors: the novelty sees what the MLP
        sees, and online it costs no second pass over the window."""
        return self.extract(Xs)

    def novelty_from_streaming(self, feats: np.ndarray) -> np.ndarray:
        """Output ``[m, C, 9]`` of :class:`StreamingTDF` -> ``novelty_score`` ``[m]`` (the
        ``mahalanobis`` novelty, which scores the model's own features)."""
        if self._active_novelty() != "mahalanobis":
            raise ValueError(f"novelty_from_streaming scores the 'mahalanobis' novelty; this "
                             f"model was fitted with {self._active_novelty()!r}")
        return self._novelty_model_loaded().score(self._assemble(feats, None))
