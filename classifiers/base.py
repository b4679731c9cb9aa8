"""Interfaces shared by every terrain classifier, and the registry of named methods.

Two protocols (DESIGN section 5):

* window classifiers follow scikit-learn: ``fit(X, y) -> self``, ``predict_proba``, ``predict``,
  learned state ends in ``_``. ``X`` is ``[n_windows, n_samples, n_channels]`` whose columns are
  named by the constructor parameter ``channels``; each method picks the columns it needs by name.
* online classifiers (``OnlineTerrainClassifier``) consume a sample stream and emit a belief.

``classifiers.make(name, **params)`` builds a registered method; ``available()`` lists them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

LABEL_NAMES: tuple[str, ...] = ("roughness", "slippage", "softness", "slope")


@runtime_checkable
class OnlineTerrainClassifier(Protocol):
    """A classifier that reads a sample stream and emits a terrain belief."""

    classes: tuple[str, ...]  # class names, or label names for a multi-label method
    sample_rate_hz: float  # rate of the stream it is fed
    channels: tuple[str, ...]  # stream columns it is fed, in order

    def reset(self) -> None: ...

    def update(self, samples: np.ndarray) -> np.ndarray | None:
        """Feed ``[n, len(channels)]`` samples; return the newest belief, or None if none yet."""
        ...


class WindowClassifier(ClassifierMixin, BaseEstimator):
    """Base of every window classifier: validation, channel selection, window-length check.

    Subclasses store constructor arguments unchanged (scikit-learn convention) and implement
    ``_fit(X, y_idx)`` and ``_predict_proba(X)`` on already-validated, channel-selected windows
    (``y_idx`` are integer class indices into ``classes_``). ``required_channels`` says which
    columns the method reads, given the names of the columns it was offered.
    """

    multilabel: bool = False

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = ()):
        self.sample_rate_hz = sample_rate_hz
        self.channels = channels

    # -- to override -------------------------------------------------------------------------
    def required_channels(self, channels: Sequence[str]) -> list[str]:
        """Names (a subset of ``channels``) this method reads; raise ValueError if some lack."""
        return list(channels)

    def _fit(self, X: np.ndarray, y: np.ndarray) -> None:
        raise NotImplementedError

    def _predict_proba(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    # -- public API ----------------------------------------------------------------------------
    def fit(self, X: np.ndarray, y: np.ndarray) -> WindowClassifier:
        X = self._check_X(X, fitting=True)
        y = np.asarray(y)
        if y.shape[0] != X.shape[0]:
            raise ValueError(f"X has {X.shape[0]} windows but y has {y.shape[0]} labels")
        if self.multilabel:
            y = np.asarray(y, dtype=np.float32)
            if y.ndim != 2:
                raise ValueError(f"multi-label y must be [n_windows, n_labels], got {y.shape}")
            self.classes_ = np.array(LABEL_NAMES[: y.shape[1]] if y.shape[1] <= 4 else
                                     [f"label{i}" for i in range(y.shape[1])])
            y_fit = y
        else:
            if y.ndim != 1:
                raise ValueError(f"y must be 1-D class labels, got shape {y.shape}")
            self.classes_, y_fit = np.unique(y, return_inverse=True)
        self._fit(X, y_fit)
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        X = self._check_X(X, fitting=False)
        return self._predict_proba(X)

    def predict(self, X: np.ndarray) -> np.ndarray:
        proba = self.predict_proba(X)
        if self.multilabel:
            return (proba >= 0.5).astype(np.float32)
        return self.classes_[np.argmax(proba, axis=1)]

    # -- validation ----------------------------------------------------------------------------
    def _check_X(self, X: np.ndarray, fitting: bool) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 3:
            raise ValueError(
                f"X must be [n_windows, n_samples, n_channels], got an array of shape {X.shape}"
            )
        names = list(self.channels)
        if X.shape[2] != len(names):
            raise ValueError(
                f"X has {X.shape[2]} channels but `channels` names {len(names)}: {names}"
            )
        if fitting:
            used = self.required_channels(names)
            self.used_channels_ = tuple(used)
            self.channel_index_ = np.array([names.index(c) for c in used], dtype=np.int64)
            self.window_samples_ = int(X.shape[1])
        else:
            if not hasattr(self, "window_samples_"):
                raise ValueError(f"{type(self).__name__} is not fitted: call fit(X, y) first")
            if X.shape[1] != self.window_samples_:
                raise ValueError(
                    f"windows have {X.shape[1]} samples but the classifier was fitted on "
                    f"{self.window_samples_}-sample windows"
                )
        if not np.all(np.isfinite(X)):
            raise ValueError("X contains NaN or infinite values")
        return X[:, :, self.channel_index_]


def require(channels: Sequence[str], wanted: Sequence[str], method: str) -> list[str]:
    """Return ``wanted`` if every name is in ``channels``, else a ValueError naming the missing."""
    missing = [c for c in wanted if c not in channels]
    if missing:
        raise ValueError(
            f"{method} needs channels {missing} that are not in the data; available: {list(channels)}"
        )
    return list(wanted)


_REGISTRY: dict[str, Callable[..., WindowClassifier]] = {}


def register(name: str) -> Callable[[type], type]:
    """Class decorator: make a method available as ``classifiers.make(name)``."""

    def deco(cls: type) -> type:
        _REGISTRY[name] = cls
        cls.registry_name = name
        return cls

    return deco


def available() -> list[str]:
    """Names accepted by :func:`make`."""
    return sorted(_REGISTRY)


def make(name: str, **params) -> WindowClassifier:
    """Build the registered method ``name`` with constructor parameters ``params``."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown classifier {name!r}; available: {available()}")
    cls = _REGISTRY[name]
    valid = cls._get_param_names()
    bad = [k for k in params if k not in valid]
    if bad:
        raise ValueError(f"unknown parameter(s) {bad} for {name!r}; valid: {valid}")
    return cls(**params)
