"""Reference classifiers (scikit-learn): RBF SVM on FFT magnitudes or TDFs, random forest on TDFs.

Saving never pickles: the random forest is kept as flat tree arrays and predicted by our own
traversal (same comparisons as scikit-learn: float32 features against float64 thresholds); the
SVMs keep the fitted ``SVC``'s own arrays (support vectors, dual coefficients, Platt
parameters), put back on load without refitting when the scikit-learn version is the one that
saved them and a stored probe predicts as it did; otherwise (another version) they are
refitted from the standardised training features, also kept (libsvm is deterministic for a
fixed ``random_state``, so predictions are identical; a refit of a BorealTC-sized set takes
tens of seconds).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from sklearn.ensemble import RandomForestClassifier
from sklearn.svm import SVC

from classifiers.base import WindowClassifier, evenly_spaced, register, sensor_channels
from classifiers.features.motor import motor_summary
from classifiers.features.tdf import estimate_thresholds, tdf_batch


def fft_magnitudes(X: np.ndarray) -> np.ndarray:
    """One-sided FFT magnitude of each mean-removed channel, ``[n, T, C] -> [n, C * (T//2+1)]``."""
    mag = np.abs(np.fft.rfft(X - X.mean(axis=1, keepdims=True), axis=1))
    return np.log1p(mag).transpose(0, 2, 1).reshape(len(X), -1)


class _FeatureModel(WindowClassifier):
    """Standardised features of the IMU channels (and of ``motor_channels``, if asked) into a
    scikit-learn model."""

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 sensors: Sequence[str] | None = None, random_state: int | None = 0,
                 motor_channels: Sequence[str] | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.sensors = sensors
        self.random_state = random_state
        self.motor_channels = motor_channels

    def required_channels(self, channels: Sequence[str]) -> list[str]:
        return sensor_channels(channels, self.sensors, self.registry_name)

    def _features(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _standardised(self, X: np.ndarray) -> np.ndarray:
        return (self._features(X) - self.mean_) / self.scale_

    def _fit(self, X: np.ndarray, y: np.ndarray) -> None:
        if hasattr(self, "threshold_scale"):
            self.th_, self.th_slope_ = estimate_thresholds(X, self.threshold_scale)
        F = self._features(X)
        self.mean_ = F.mean(axis=0)
        std = F.std(axis=0)
        self.scale_ = np.where(std > 1e-12, std, 1.0)
        self._fit_model((F - self.mean_) / self.scale_, y)

    def _fit_model(self, Z: np.ndarray, y: np.ndarray) -> None:
        raise NotImplementedError


class _SVMModel(_FeatureModel):
    """RBF SVM; ``max_train_windows`` caps the training set (evenly spaced subset) for speed."""

    _transient_state = ("model_",)

    def _fit_model(self, Z: np.ndarray, y: np.ndarray) -> None:
        if not self.C > 0:
            raise ValueError(f"C must be > 0, got {self.C!r}")
        keep = evenly_spaced(len(Z), self.max_train_windows)  # libsvm is O(n^2)
        Z, y = Z[keep], y[keep]
        self.train_features_, self.train_labels_ = Z.astype(np.float64), y.astype(np.int64)
        self._refit()
        self._keep_svc()

    def _new_svc(self) -> SVC:
        return SVC(C=self.C, gamma=self.gamma, probability=True, random_state=self.random_state)

    def _refit(self) -> None:
        with warnings.catch_warnings():  # scikit-learn 1.9 deprecates probability=True
            warnings.simplefilter("ignore", FutureWarning)
            self.model_ = self._new_svc()
            self.model_.fit(self.train_features_, self.train_labels_)

    def _keep_svc(self) -> None:
        """The fitted SVC's attributes as saveable state: numeric arrays as ``svc_array_<i>_``
        (in the weights file), the rest in ``svc_meta_``, with a probe of its outputs."""
        import sklearn

        for key in [k for k in vars(self) if k.startswith("svc_array_")]:
            delattr(self, key)
        meta, names = {}, []
        for key, value in sorted(vars(self.model_).items()):
            if not (key.startswith("_") or key.endswith("_")):
                continue  # a constructor parameter: the constructor sets it
            if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
                setattr(self, f"svc_array_{len(names)}_", value)
                names.append(key)
            else:
                meta[key] = value
        probe = self.train_features_[:8]
        self.svc_meta_ = {"attrs": meta, "arrays": tuple(names),
                          "sklearn": sklearn.__version__,
                          "probe": self.model_.predict_proba(probe).round(12).tolist()}

    def _after_load(self) -> None:
        if not self._restore_svc():
            self._refit()

    def _restore_svc(self) -> bool:
        """Put the saved SVC back without refitting; False where it cannot be trusted."""
        import sklearn

        state = getattr(self, "svc_meta_", None)
        if not state or state.get("sklearn") != sklearn.__version__:
            return False
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", FutureWarning)
                model = self._new_svc()
            for key, value in state["attrs"].items():
                setattr(model, key, value)
            for i, key in enumerate(state["arrays"]):
                setattr(model, key, np.asarray(getattr(self, f"svc_array_{i}_")))
            probe = model.predict_proba(self.train_features_[:8])
        except (AttributeError, KeyError, TypeError, ValueError):
            return False
        if not np.allclose(probe, np.asarray(state["probe"]), rtol=0, atol=1e-9):
            return False
        self.model_ = model
        return True

    def _predict_proba(self, X: np.ndarray) -> np.ndarray:
        proba = np.zeros((len(X), len(self.classes_)))
        proba[:, self.model_.classes_] = self.model_.predict_proba(self._standardised(X))
        return proba


@register("svm-fft")
class SVMFFTClassifier(_SVMModel):
    """RBF SVM with Platt probabilities on log FFT magnitudes of the IMU channels; motor
    channels enter as their window mean, std, min and max (``motor_summary``)."""

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 sensors: Sequence[str] | None = None, C: float = 10.0,
                 gamma: str | float = "scale",
                 max_train_windows: int | None = None,
                 random_state: int | None = 0, motor_channels: Sequence[str] | None = None):
        super().__init__(sample_rate_hz, channels, sensors, random_state, motor_channels)
        self.max_train_windows = max_train_windows
        self.C = C
        self.gamma = gamma

    def _features(self, X: np.ndarray) -> np.ndarray:
        motor = self.motor_mask()
        if not motor.any():
            return fft_magnitudes(X)
        return np.concatenate([fft_magnitudes(X[..., ~motor]), motor_summary(X[..., motor])], 1)


@register("tdf-svm")
class TDFSVMClassifier(_SVMModel):
    """RBF SVM with Platt probabilities on all nine time-domain features of every IMU channel
    (and motor channel)."""

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 sensors: Sequence[str] | None = None, C: float = 10.0,
                 gamma: str | float = "scale",
                 threshold_scale: float = 0.25, max_train_windows: int | None = None,
                 random_state: int | None = 0, motor_channels: Sequence[str] | None = None):
        super().__init__(sample_rate_hz, channels, sensors, random_state, motor_channels)
        self.max_train_windows = max_train_windows
        self.C = C
        self.gamma = gamma
        self.threshold_scale = threshold_scale

    def _features(self, X: np.ndarray) -> np.ndarray:
        return tdf_batch(X, self.th_, self.th_slope_).reshape(len(X), -1)


@register("rf-tdf")
class RFTDFClassifier(_FeatureModel):
    """Random forest on all nine time-domain features of every IMU channel (and motor
    channel)."""

    _transient_state = ()
    test_params: ClassVar[dict] = {"n_estimators": 10}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 sensors: Sequence[str] | None = None, n_estimators: int = 200,
                 min_samples_leaf: int = 1, threshold_scale: float = 0.25,
                 random_state: int | None = 0, motor_channels: Sequence[str] | None = None):
        super().__init__(sample_rate_hz, channels, sensors, random_state, motor_channels)
        self.n_estimators = n_estimators
        self.min_samples_leaf = min_samples_leaf
        self.threshold_scale = threshold_scale

    def _features(self, X: np.ndarray) -> np.ndarray:
        return tdf_batch(X, self.th_, self.th_slope_).reshape(len(X), -1)

    def _fit_model(self, Z: np.ndarray, y: np.ndarray) -> None:
        rf = RandomForestClassifier(n_estimators=int(self.n_estimators),
                                    min_samples_leaf=int(self.min_samples_leaf),
                                    random_state=self.random_state, n_jobs=-1)
        rf.fit(Z, y)
        trees = [e.tree_ for e in rf.estimators_]
        offsets = np.cumsum([0] + [t.node_count for t in trees])
        m = len(self.classes_)
        value = np.zeros((offsets[-1], m))
        for t, o in zip(trees, offsets[:-1], strict=False):
            v = t.value[:, 0, :]
            value[o : o + t.node_count, rf.classes_] = v / v.sum(axis=1, keepdims=True)
        shift = np.concatenate([np.where(t.children_left >= 0, t.children_left + o, -1)
                                for t, o in zip(trees, offsets[:-1], strict=False)])
        self.tree_roots_ = offsets[:-1].astype(np.int64)
        self.tree_left_ = shift.astype(np.int64)
        self.tree_right_ = np.concatenate([np.where(t.children_right >= 0, t.children_right + o, -1)
                                           for t, o in zip(trees, offsets[:-1], strict=False)])
        self.tree_feature_ = np.concatenate([t.feature for t in trees]).astype(np.int64)
        self.tree_threshold_ = np.concatenate([t.threshold for t in trees])
        self.tree_value_ = value

    def _predict_proba(self, X: np.ndarray) -> np.ndarray:
        Z = self._standardised(X).astype(np.float32)
        node = np.repeat(self.tree_roots_[:, None], len(Z), axis=1)  # [trees, n]
        cols = np.arange(len(Z))[None, :]
        while True:
            inner = self.tree_left_[node] >= 0
            if not inner.any():
                break
            go_left = Z[cols, np.maximum(self.tree_feature_[node], 0)] <= self.tree_threshold_[node]
            nxt = np.where(go_left, self.tree_left_[node], self.tree_right_[node])
            node = np.where(inner, nxt, node)
        proba = np.zeros((len(Z), self.tree_value_.shape[1]))
        for row in node:  # sequential sum over trees, as scikit-learn accumulates
            proba += self.tree_value_[row]
        return proba / len(node)
