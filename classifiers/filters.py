"""Beliefs over time: an HMM forward (Bayes) filter over terrain classes.

Terrain persists: a patch lasts ``patch_m / speed`` seconds, so a belief that forgets nothing
between windows throws information away, and one that trusts each window alone flickers. The
filter's state is the posterior over classes; per window it predicts with a sticky transition
(stay with probability ``1 - switch``, else move to another class uniformly) and multiplies by
the window's likelihood. A calibrated classifier gives ``p(class | window)``; dividing by the
class prior it was trained with turns that into a likelihood up to a constant.

With a window likelihood ratio ``r`` in favour of the new class after a border, the posterior's
argmax switches within ``border_delay_windows(switch, r, n_classes)`` windows (the prediction
step keeps every class at least ``switch / (n - 1)``): the filter's persistence trades
flicker against decision delay, and this bound is the delay it costs.
"""

from __future__ import annotations

import math

import numpy as np

FILTERS = ("none", "ema", "bayes")


def switch_probability(hop_s: float, patch_m: float, speed_mps: float) -> float:
    """Chance that a border passes between two windows ``hop_s`` apart: a Poisson process of
    borders every ``patch_m`` metres driven at ``speed_mps``."""
    for name, v in (("hop_s", hop_s), ("patch_m", patch_m), ("speed_mps", speed_mps)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    return float(1.0 - math.exp(-hop_s * speed_mps / patch_m))


def border_delay_windows(switch: float, ratio: float, n_classes: int) -> int:
    """Windows until the argmax follows a border, for a constant window likelihood ratio
    ``ratio`` (> 1) of the new class over the old one, starting from the filter's floor."""
    if not ratio > 1:
        raise ValueError(f"ratio must be > 1, got {ratio!r}")
    floor = switch / max(n_classes - 1, 1)
    return max(1, math.ceil(math.log((1 - switch) / floor) / math.log(ratio)))


class BayesFilter:
    """Forward filter over ``n_classes`` with a symmetric sticky transition.

    ``update(proba)`` takes one window's class probabilities (calibrated; divided by
    ``class_prior`` when given, the training prior) and returns the new posterior.
    """

    def __init__(self, n_classes: int, switch: float, class_prior: np.ndarray | None = None):
        if not (isinstance(n_classes, int | np.integer) and n_classes >= 1):
            raise ValueError(f"n_classes must be a positive integer, got {n_classes!r}")
        if not (isinstance(switch, int | float) and 0 <= switch < 1):
            raise ValueError(f"switch must be a probability in [0, 1), got {switch!r}")
        self.n_classes = int(n_classes)
        self.switch = float(switch)
        prior = np.full(n_classes, 1.0 / n_classes) if class_prior is None else \
            np.asarray(class_prior, np.float64)
        if prior.shape != (n_classes,) or not np.all(prior > 0):
            raise ValueError(f"class_prior must be {n_classes} positive numbers, got {prior!r}")
        self._inv_prior = 1.0 / (prior / prior.sum())
        self.reset()

    def reset(self) -> None:
        self.posterior = np.full(self.n_classes, 1.0 / self.n_classes)

    def predict(self) -> np.ndarray:
        """The prior of the next window: stay, or move to another class uniformly."""
        p, s, n = self.posterior, self.switch, self.n_classes
        if n == 1:
            return p.copy()
        return (1.0 - s) * p + s * (1.0 - p) / (n - 1)

    def update(self, proba: np.ndarray) -> np.ndarray:
        lik = np.asarray(proba, np.float64) * self._inv_prior
        if lik.shape != (self.n_classes,) or not np.all(np.isfinite(lik)):
            raise ValueError(f"proba must be {self.n_classes} finite probabilities, got {proba!r}")
        post = self.predict() * np.maximum(lik, 1e-300)
        total = post.sum()
        self.posterior = post / total if total > 0 else np.full(self.n_classes,
                                                                1.0 / self.n_classes)
        return self.posterior

    def entropy(self) -> float:
        """Entropy of the posterior (nats): 0 when sure, log(n) when it knows nothing."""
        p = self.posterior[self.posterior > 0]
        return float(-(p * np.log(p)).sum())


def replay(filt: BayesFilter, probas: np.ndarray) -> np.ndarray:
    """The filter run over a sequence of window probabilities ``[n, K]`` from reset."""
    filt.reset()
    return np.stack([filt.update(p).copy() for p in np.asarray(probas)]) if len(probas) else \
        np.zeros((0, filt.n_classes))
