"""Bai et al. (2019): FFT features + a three-layer back-propagation network with momentum.

Network (paper eqs. 1-7): ``H = sigmoid(W1 I + a)``, ``O = W2 H + b`` (linear output), error
``e = Y - O`` against one-hot targets, training error reported as the RMS error. Weights and
thresholds move along the negative gradient of the squared error with learning rate ``eta`` and the
additional momentum term ``alpha * (w(k-1) - w(k-2))``. The paper prints the thresholds with a
minus sign in the forward pass and a plus sign in the update, and ``b = b + e`` without ``eta``;
those signs contradict each other, so the thresholds enter with ``+`` here, which makes every
update of eqs. 5-6 the gradient step (and ``b`` also scaled by ``eta``). ``update="online"``
(default, as the paper) updates after every window in a shuffled order; ``"batch"`` after the
mean over all windows.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from classifiers.base import WindowClassifier, check_shapes, register, require
from classifiers.features.fft import fft_features
from classifiers.features.motor import motor_summary


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))  # overflow-free logistic


class BPNetwork:
    """The bare n-l-m network with the paper's momentum update (numpy, float64)."""

    def __init__(self, W1: np.ndarray, a: np.ndarray, W2: np.ndarray, b: np.ndarray):
        self.W1, self.a, self.W2, self.b = W1, a, W2, b  # [l, n], [l], [m, l], [m]
        self._prev = [np.zeros_like(p) for p in self.params]  # w(k-1) - w(k-2)

    @classmethod
    def init(cls, n: int, l: int, m: int, rng: np.random.Generator) -> BPNetwork:
        """Weights U(-1, 1) / sqrt(fan-in), so the 300 inputs do not saturate the sigmoid."""
        return cls(rng.uniform(-1, 1, (l, n)) / np.sqrt(n), rng.uniform(-1, 1, l) / np.sqrt(n),
                   rng.uniform(-1, 1, (m, l)) / np.sqrt(l), rng.uniform(-1, 1, m) / np.sqrt(l))

    @property
    def params(self) -> list[np.ndarray]:
        return [self.W1, self.a, self.W2, self.b]

    def forward(self, I: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inputs ``[k, n]`` -> hidden ``H [k, l]`` and output ``O [k, m]``."""
        H = _sigmoid(I @ self.W1.T + self.a)
        return H, H @ self.W2.T + self.b

    def step(self, I: np.ndarray, Y: np.ndarray, eta: float, alpha: float) -> None:
        """One update from the mean over the rows of ``I [k, n]`` and targets ``Y [k, m]``."""
        H, O = self.forward(I)
        e = Y - O  # [k, m]
        k = len(I)
        back = (e @ self.W2) * H * (1.0 - H)  # H_j (1 - H_j) sum_k w_jk e_k
        deltas = [back.T @ I / k, back.mean(axis=0), e.T @ H / k, e.mean(axis=0)]
        for p, d, prev in zip(self.params, deltas, self._prev, strict=True):
            change = eta * d + alpha * prev
            p += change
            prev[...] = change


@register("bai2019")
class Bai2019Classifier(WindowClassifier):
    """FFT magnitudes of the acceleration axes into a 300-25-5 BP network (Bai et al., 2019).

    Probabilities are the linear outputs clipped at 1e-6 and normalised to sum to one (the network
    is trained on one-hot targets, so its outputs already approximate class probabilities).
    ``loss_curve_`` is the RMS training error after each epoch (paper Fig. 8; set ``alpha=0`` for
    the curve without momentum). Motor channels (``motor_channels``, not in the paper) add
    their window mean, std, min and max, standardised with the training windows' statistics.
    """

    test_params: ClassVar[dict] = {"epochs": 3, "hidden": 5}  # small: generic test suite

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 axes: Sequence[str] = ("acc_x", "acc_y", "acc_z"), n_fft: int = 100,
                 hidden: int = 25, eta: float = 0.1, alpha: float = 0.05, epochs: int = 100,
                 update: str = "online", random_state: int | None = 0,
                 motor_channels: Sequence[str] | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.axes = axes
        self.n_fft = n_fft
        self.hidden = hidden
        self.eta = eta
        self.alpha = alpha
        self.epochs = epochs
        self.update = update
        self.random_state = random_state
        self.motor_channels = motor_channels

    def required_channels(self, channels: Sequence[str]) -> list[str]:
        if isinstance(self.axes, str) or len(self.axes) == 0:
            raise ValueError(f"axes must be a non-empty sequence of channel names, "
                             f"got {self.axes!r}")
        return require(channels, list(self.axes), "bai2019")

    def _check_params(self) -> None:
        if self.update not in ("online", "batch"):
            raise ValueError(f"update must be 'online' or 'batch', got {self.update!r}")
        for name in ("hidden", "epochs"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if not self.eta > 0 or not 0 <= self.alpha < 1:
            raise ValueError(f"need eta > 0 and 0 <= alpha < 1, got {self.eta!r}, {self.alpha!r}")

    def features(self, X: np.ndarray, fit: bool = False) -> np.ndarray:
        """Channel-selected windows ``[n, T, A (+ M)]`` -> the paper's ``[n, A * n_fft]``
        vectors (+ the ``4 M`` standardised motor statistics, whose scaling ``fit`` sets)."""
        motor = self.motor_mask()
        F = fft_features(X[..., ~motor], self.n_fft)
        if not motor.any():
            return F
        S = motor_summary(X[..., motor])
        if fit:
            self.motor_mean_ = S.mean(axis=0)
            std = S.std(axis=0)
            self.motor_scale_ = np.where(std > 1e-12, std, 1.0)
        return np.concatenate([F, (S - self.motor_mean_) / self.motor_scale_], axis=1)

    def _fit(self, X: np.ndarray, y: np.ndarray) -> None:
        self._check_params()
        F = self.features(X, fit=True)
        m = len(self.classes_)
        Y = np.eye(m)[y]
        rng = np.random.default_rng(self.random_state)
        net = BPNetwork.init(F.shape[1], int(self.hidden), m, rng)
        curve = []
        for _ in range(int(self.epochs)):
            if self.update == "online":
                for i in rng.permutation(len(F)):
                    net.step(F[i : i + 1], Y[i : i + 1], self.eta, self.alpha)
            else:
                net.step(F, Y, self.eta, self.alpha)
            curve.append(float(np.sqrt(np.mean((net.forward(F)[1] - Y) ** 2))))
        self.W1_, self.a_, self.W2_, self.b_ = net.params
        self.loss_curve_ = np.array(curve)

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """Raw linear outputs ``[n, m]`` of the network."""
        X = self._check_X(X, fitting=False)
        return self._outputs(X)

    def _outputs(self, X: np.ndarray) -> np.ndarray:
        H = _sigmoid(self.features(X) @ self.W1_.T + self.a_)
        return H @ self.W2_.T + self.b_

    def _validate_loaded(self) -> None:
        h, d, k = np.shape(self.W1_)[0], np.shape(self.W1_)[-1], len(self.classes_)
        check_shapes(self, {"W1_": (h, d), "a_": (h,), "W2_": (k, h), "b_": (k,)})

    def _predict_proba(self, X: np.ndarray) -> np.ndarray:
        p = np.clip(self._outputs(X), 1e-6, None)
        return p / p.sum(axis=1, keepdims=True)
