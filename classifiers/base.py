"""Interfaces shared by every terrain classifier, and the registry of named methods.

Two protocols:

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

from classifiers.features.motor import MOTOR_CHANNELS, ChannelPlan, derivable, resolve_motor
from terrain_env.terrain.labels import LABEL_NAMES  # owned by the materials; no simulator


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
    columns the method reads, given the names of the columns it was offered (and the derived
    motor channels those allow). A method with a ``motor_channels`` parameter also reads those
    motor channels (:mod:`classifiers.features.motor`), appended last: ``used_channels_`` are
    the method's inputs, ``stream_channels_`` the stream columns they are made from.

    ``default_hop_s`` is the time between windows that the method's paper uses online (its
    window stride): ``OnlineClassifier`` and ``TerrainBelief`` take it when no ``hop_s`` is
    given. 0.05 s unless a method says otherwise (``fusion2025``: 0.1 s, stride 5 at 50 Hz).

    Optional hooks ``OnlineClassifier`` uses when a method has them: ``streaming_extractor(hop)``
    + ``proba_from_streaming(features)`` (features updated sample by sample, ``sarcevic2023``)
    and ``window_predictor()``, a ``window [T, channels] -> probabilities`` function bound to
    the weights at call time (``fusion2025``: the per-window lookups done once).
    """

    multilabel: bool = False
    default_hop_s: float = 0.05
    #: how ``novelty_score`` scores a window unless ``fit(..., novelty=)`` says otherwise (one
    #: of ``classifiers.novelty.NOVELTY_METHODS``): "class-gaussian" (per-class Gaussians on
    #: spectral features of the window), "mahalanobis" (shared-covariance distance to the
    #: nearest class on ``novelty_inputs``) or "max_softmax" (1 - the top calibrated probability)
    novelty_method: str = "class-gaussian"
    #: label ``predict_open`` gives windows above the novelty threshold
    unknown_label: str = "unknown"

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
    def fit(self, X: np.ndarray, y: np.ndarray, calibration: str | None = None,
            groups: np.ndarray | None = None, holdout: float = 0.25,
            novelty_fpr: float = 0.05, cv: int | None = None,
            novelty: str | None = None) -> WindowClassifier:
        """Fit on windows ``X`` [n, T, C] and labels ``y``.

        ``calibration`` ("temperature", "temperature-floor", "isotonic", "auto" or None) and a
        novelty threshold are fitted on a held-out part of the training windows: a
        ``holdout`` share of each class's
        ``groups`` (run ids; windows of one run stay together), or of its windows when a class
        has a single group or no groups are given. The model is then fitted on the rest only.
        With ``calibration=None`` and no ``groups`` the model uses every window, and the
        novelty threshold (the score that a share ``novelty_fpr`` of known windows exceeds)
        comes from the training windows, which makes it optimistic.

        ``cv=k`` (an integer >= 2) cross-fits instead of holding out: k copies of the model are
        fitted on k-1 folds of the ``groups`` (each class's runs spread over the folds), the
        calibration map and the novelty threshold are fitted on the out-of-fold outputs of
        every training window, and the model itself is then fitted on every window. It costs
        k + 1 fits and uses every run for calibration, where a held-out share of a few runs
        gives a noisy map (scikit-learn's ``CalibratedClassifierCV(ensemble=False)``).

        ``novelty``: the ``novelty_score`` to fit (``classifiers.novelty.NOVELTY_METHODS``;
        None: the class's ``novelty_method``), kept as ``novelty_method_``.
        """
        from classifiers import calibration as cal
        from classifiers.novelty import check_novelty_method

        self.novelty_method_ = check_novelty_method(self.novelty_method if novelty is None
                                                    else novelty)

        if calibration is not None and calibration not in cal.CALIBRATIONS:
            raise ValueError(f"unknown calibration {calibration!r}; allowed: "
                             f"{list(cal.CALIBRATIONS)} or None")
        if not 0 < holdout < 1 or not 0 < novelty_fpr < 1:
            raise ValueError(f"holdout and novelty_fpr must be in (0, 1), got {holdout!r} and "
                             f"{novelty_fpr!r}")
        X_all, y_all = np.asarray(X), np.asarray(y)
        if cv is not None:
            if isinstance(cv, bool) or not isinstance(cv, int | np.integer) or cv < 2:
                raise ValueError(f"cv must be an integer >= 2 (the number of cross-fitting "
                                 f"folds) or None, got {cv!r}")
            return self._fit_cross(X_all, y_all, calibration, groups, int(cv), novelty_fpr)
        if calibration is None and groups is None:
            self._fit_plain(X_all, y_all)
            self._fit_novelty(X_all, y_all, None, novelty_fpr)
            self.calibration_ = None
            return self
        train, held = _holdout_split(y_all, groups, holdout, self.multilabel,
                                     getattr(self, "random_state", None))
        self._fit_plain(X_all[train], y_all[train])
        if self.multilabel:
            t_held = np.asarray(y_all[held], np.float64)
        else:
            t_held = np.searchsorted(self.classes_, y_all[held])
        p = self._predict_proba(self._check_X(X_all[held], fitting=False))
        g_held = None if groups is None else np.asarray(groups)[held]
        self._calibration_set = (p, t_held, g_held)  # for _recalibrate; not saved
        if calibration is not None:
            self._set_calibrator(cal.fit_calibrator(calibration, p, t_held, self.multilabel,
                                                    g_held))
        else:
            self.calibration_ = None
        self._fit_novelty(X_all[train], y_all[train], X_all[held], novelty_fpr)
        return self

    def _fit_cross(self, X: np.ndarray, y: np.ndarray, calibration: str | None,
                   groups: np.ndarray | None, cv: int, fpr: float) -> WindowClassifier:
        """``fit(..., cv=k)``: calibration and novelty threshold from out-of-fold outputs."""
        from sklearn.base import clone

        from classifiers import calibration as cal
        from classifiers.novelty import threshold_at_fpr

        folds = cv_folds(y, groups, cv, self.multilabel, getattr(self, "random_state", None))
        proba: np.ndarray | None = None
        nov = np.full(len(y), np.nan)
        for held in folds:
            train = np.setdiff1d(np.arange(len(y)), held)
            m = clone(self)
            m.novelty_method_ = self.novelty_method_
            m._fit_plain(X[train], y[train])
            if not self.multilabel and len(m.classes_) != len(np.unique(y)):
                raise ValueError(f"a cross-fitting fold lacks a class ({cv} folds); "
                                 "give each class at least 2 runs, or fewer folds")
            Xs = m._check_X(X[held], fitting=False)
            p = m._predict_proba(Xs)
            if proba is None:
                proba = np.empty((len(y), p.shape[1]))
            proba[held] = p
            g = m._novelty_features(X[train], y[train])
            if g is not None:
                nov[held] = g.score(m._novelty_inputs_for(self.novelty_method_, Xs))
        self._fit_plain(X, y)
        t = np.asarray(y, np.float64) if self.multilabel else np.searchsorted(self.classes_, y)
        self._calibration_set = (proba, t, groups)  # for _recalibrate; not saved
        if calibration is not None:
            self._set_calibrator(cal.fit_calibrator(calibration, proba, t, self.multilabel,
                                                    groups))
        else:
            self.calibration_ = None
        self._fit_novelty(X, y, None, fpr)
        if self._novelty_model is None:  # the score is a function of the calibrated output
            nov = self._score_from_proba(self.calibrated(proba))
        self.novelty_threshold_ = threshold_at_fpr(nov, fpr)
        self.novelty_threshold_from_ = f"out-of-fold windows ({cv}-fold cross-fit)"
        return self

    def _recalibrate(self, kind: str | None) -> WindowClassifier:
        """Refit the calibration map (``kind``, or None for none) on the held-out or
        out-of-fold outputs kept from the last ``fit(..., groups=)`` or ``fit(..., cv=)``;
        the model and the novelty threshold stay as they are."""
        from classifiers import calibration as cal

        kept = getattr(self, "_calibration_set", None)
        if kept is None:
            raise ValueError("no held-out outputs kept: fit with groups= or cv= first")
        if kind is None:
            self.calibration_ = None
        else:
            self._set_calibrator(cal.fit_calibrator(kind, kept[0], kept[1], self.multilabel,
                                                    kept[2] if len(kept) > 2 else None))
        return self

    def calibrate(self, X: np.ndarray, y: np.ndarray, kind: str = "temperature"
                  ) -> WindowClassifier:
        """Calibrate a fitted model on a calibration set of its own classes."""
        from classifiers import calibration as cal

        if not hasattr(self, "classes_"):
            raise ValueError(f"{type(self).__name__} is not fitted: call fit(X, y) first")
        y = np.asarray(y)
        if self.multilabel:
            t = np.asarray(y, np.float64)
        else:
            lacking = sorted(set(np.unique(y).tolist()) - set(self.classes_.tolist()))
            if lacking:
                raise ValueError(f"calibration set has class(es) {lacking} the model lacks; "
                                 f"its classes: {self.classes_.tolist()}")
            t = np.searchsorted(self.classes_, y)
        self.calibration_ = None  # calibrate the raw probabilities
        p = self._predict_proba(self._check_X(X, fitting=False))
        self._set_calibrator(cal.fit_calibrator(kind, p, t, self.multilabel))
        return self

    def _fit_plain(self, X: np.ndarray, y: np.ndarray) -> None:
        X = self._check_X(X, fitting=True)
        y = np.asarray(y)
        if y.shape[0] != X.shape[0]:
            raise ValueError(f"X has {X.shape[0]} windows but y has {y.shape[0]} labels")
        if self.multilabel:
            y = np.asarray(y, dtype=np.float32)
            if y.ndim != 2:
                raise ValueError(f"multi-label y must be [n_windows, n_labels], got {y.shape}")
            n = y.shape[1]
            self.classes_ = np.array(LABEL_NAMES[:n] if n <= len(LABEL_NAMES) else
                                     [f"label{i}" for i in range(n)])
            y_fit = y
        else:
            if y.ndim != 1:
                raise ValueError(f"y must be 1-D class labels, got shape {y.shape}")
            self.classes_, y_fit = np.unique(y, return_inverse=True)
        self._fit(X, y_fit)

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        X = self._check_X(X, fitting=False)
        return self.calibrated(self._predict_proba(X))

    # -- calibration and novelty ---------------------------------------------------------------
    def _set_calibrator(self, c) -> None:
        for key in ("temperature", "iso_x", "iso_y", "floor"):  # none left from an earlier map
            self.__dict__.pop(f"calibration_{key}_", None)
        for key, value in c.state().items():
            setattr(self, "calibration_" if key == "kind" else f"calibration_{key}_", value)
        self.calibration_multilabel_ = bool(self.multilabel)
        self._calibrator = c

    def calibrated(self, proba: np.ndarray) -> np.ndarray:
        """``proba`` through the fitted calibration map (unchanged when there is none)."""
        if getattr(self, "calibration_", None) is None:
            return proba
        c = getattr(self, "_calibrator", None)
        if c is None:  # loaded from a file: rebuild from the saved arrays
            from classifiers.calibration import Calibrator

            c = self._calibrator = Calibrator(
                self.calibration_, bool(getattr(self, "calibration_multilabel_", False)),
                getattr(self, "calibration_temperature_", None),
                getattr(self, "calibration_iso_x_", None),
                getattr(self, "calibration_iso_y_", None),
                getattr(self, "calibration_floor_", None))
        return c(proba)

    def _fit_novelty(self, X_train: np.ndarray, y_train: np.ndarray, X_held: np.ndarray | None,
                     fpr: float) -> None:
        from classifiers.novelty import NOVELTY_STATE_KEYS, threshold_at_fpr

        for key in {k for keys in NOVELTY_STATE_KEYS.values() for k in keys}:
            self.__dict__.pop(f"novelty_{key}", None)  # none left from an earlier score
        self._novelty_model = g = self._novelty_features(X_train, y_train)
        if g is not None:
            for key, value in g.state().items():
                setattr(self, f"novelty_{key}", value)
        ref = X_train if X_held is None else X_held
        self.novelty_threshold_ = threshold_at_fpr(self.novelty_score(ref), fpr)
        self.novelty_fpr_ = float(fpr)
        self.novelty_threshold_from_ = "training windows" if X_held is None else \
            "held-out windows"

    def refit_novelty(self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None = None,
                      novelty: str | None = None, holdout: float = 0.25,
                      novelty_fpr: float | None = None) -> WindowClassifier:
        """Fit another ``novelty_score`` (``novelty``; None: the class default) for the fitted
        classifier, without touching its weights or calibration: the novelty model on the
        training windows ``X``, ``y`` and its threshold on a held-out ``holdout`` share of
        the ``groups`` (the whole set without groups). It compares scores on one model."""
        from classifiers.novelty import check_novelty_method

        if not hasattr(self, "classes_"):
            raise ValueError(f"{type(self).__name__} is not fitted: call fit(X, y) first")
        self.novelty_method_ = check_novelty_method(self.novelty_method if novelty is None
                                                    else novelty)
        fpr = getattr(self, "novelty_fpr_", 0.05) if novelty_fpr is None else novelty_fpr
        X, y = np.asarray(X), np.asarray(y)
        if groups is None:
            self._fit_novelty(X, y, None, fpr)
            return self
        train, held = _holdout_split(y, groups, holdout, self.multilabel,
                                     getattr(self, "random_state", None))
        self._fit_novelty(X[train], y[train], X[held], fpr)
        return self

    def _active_novelty(self) -> str:
        """The fitted novelty method (a model saved before ``novelty_method_`` existed has the
        shared-covariance one)."""
        fitted = getattr(self, "novelty_method_", None)
        if fitted is not None:
            return str(fitted)
        return "mahalanobis" if hasattr(self, "novelty_precision_") else self.novelty_method

    def _novelty_features(self, X: np.ndarray, y: np.ndarray):
        """The fitted feature-space novelty model, or None (``max_softmax`` and multi-label
        methods score their outputs instead)."""
        from classifiers.novelty import NOVELTY_MODELS

        method = self._active_novelty()
        if method not in NOVELTY_MODELS or self.multilabel:
            return None
        Xs = self._check_X(X, fitting=False)
        return NOVELTY_MODELS[method]().fit(self._novelty_inputs_for(method, Xs),
                                            np.asarray(y))

    def _novelty_inputs_for(self, method: str, Xs: np.ndarray) -> np.ndarray:
        """Feature vectors of ``method``: spectral features of the method's input channels for
        ``class-gaussian``, the method's own ``novelty_inputs`` for ``mahalanobis``."""
        from classifiers.novelty import spectral_features

        return spectral_features(Xs) if method == "class-gaussian" else self.novelty_inputs(Xs)

    def _score_from_proba(self, p: np.ndarray) -> np.ndarray:
        from classifiers.novelty import max_softmax_score

        if self.multilabel:  # distance of each label from a sure 0 or 1, averaged
            return np.mean(1.0 - np.abs(2.0 * p - 1.0), axis=1)
        return max_softmax_score(p)

    def novelty_score(self, X: np.ndarray) -> np.ndarray:
        """How unlike every training class each window is (higher: less like any), ``[n]``."""
        return self._novelty(self._check_X(X, fitting=False))

    def novelty_inputs(self, Xs: np.ndarray) -> np.ndarray:
        """Feature vectors ``[n, d]`` the Mahalanobis novelty is fitted on, from windows already
        reduced to the method's inputs: generic vibration features (per channel: mean, std,
        RMS of the first difference, log power in 4 bands) unless a method has its own."""
        from classifiers.novelty import window_features

        return window_features(Xs)

    def _novelty_model_loaded(self):
        """The fitted feature-space novelty model (rebuilt from the saved arrays after a
        load)."""
        from classifiers.novelty import NOVELTY_MODELS, NOVELTY_STATE_KEYS

        g = getattr(self, "_novelty_model", None)
        if g is None:
            method = self._active_novelty()
            g = self._novelty_model = NOVELTY_MODELS[method].from_state(
                {k: getattr(self, f"novelty_{k}") for k in NOVELTY_STATE_KEYS[method]})
        return g

    def window_novelty_scorer(self, n_samples: int):
        """A callable scoring one window ``[n_samples, C]`` of the method's inputs as
        ``novelty_score`` does, faster, for the loop; None where the batch path is all there
        is (``mahalanobis`` on a method's own inputs, ``max_softmax``)."""
        from classifiers.novelty import WindowSpectralScorer

        if not hasattr(self, "novelty_centres_") or self._active_novelty() != "class-gaussian":
            return None
        return WindowSpectralScorer(self._novelty_model_loaded(), n_samples)

    def _novelty(self, Xs: np.ndarray) -> np.ndarray:
        """``novelty_score`` of windows already reduced to the method's inputs."""
        if hasattr(self, "novelty_centres_"):
            return self._novelty_model_loaded().score(
                self._novelty_inputs_for(self._active_novelty(), Xs))
        return self._score_from_proba(self.calibrated(self._predict_proba(Xs)))

    def predict_open(self, X: np.ndarray) -> np.ndarray:
        """``predict``, with ``unknown_label`` where the novelty score is above the threshold
        chosen at fit time (``novelty_fpr_`` of held-out known windows exceed it)."""
        if self.multilabel:
            raise ValueError(f"{type(self).__name__} is multi-label: predict_open names "
                             "classes; use novelty_score")
        if not hasattr(self, "novelty_threshold_"):
            raise ValueError(f"{type(self).__name__} has no novelty threshold: fit it again")
        labels = np.asarray(self.predict(X), dtype=object)
        labels[self.novelty_score(X) > self.novelty_threshold_] = self.unknown_label
        return labels

    def predict(self, X: np.ndarray) -> np.ndarray:
        proba = self.predict_proba(X)
        if self.multilabel:
            return (proba >= 0.5).astype(np.float32)
        return self.classes_[np.argmax(proba, axis=1)]

    # -- persistence (classifiers.io) -----------------------------------------------------------
    #: fitted attributes that are rebuilt by ``_after_load`` instead of being saved
    _transient_state: tuple[str, ...] = ()

    def _get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """Fitted state as (JSON-able dict, numeric arrays); used by ``classifiers.io.save``.

        The default takes every public attribute ending in ``_``: numeric arrays go to the
        weights file, string arrays, tuples and plain scalars to the JSON metadata. Methods
        holding other objects list them in ``_transient_state`` and rebuild them in
        ``_after_load``.
        """
        meta: dict = {}
        arrays: dict[str, np.ndarray] = {}
        for key, value in vars(self).items():
            if not key.endswith("_") or key.startswith("_") or key in self._transient_state:
                continue
            if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
                arrays[key] = np.ascontiguousarray(value)
            else:
                meta[key] = _to_json(value, f"{type(self).__name__}.{key}")
        return meta, arrays

    def _set_state(self, meta: dict, arrays: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`_get_state`."""
        for key, value in meta.items():
            setattr(self, key, _from_json(value))
        for key, value in arrays.items():
            setattr(self, key, value)
        self._after_load()

    def _after_load(self) -> None:
        """Rebuild what ``_transient_state`` names (default: nothing)."""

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
            used = self.required_channels(names + derivable(names))
            motor = resolve_motor(getattr(self, "motor_channels", None), names,
                                  type(self).__name__)
            used += [c for c in motor if c not in used]
            plan = ChannelPlan(names, used)
            self.used_channels_ = tuple(used)
            self.stream_channels_ = plan.stream
            self.channel_index_ = plan.stream_index
            self.window_samples_ = int(X.shape[1])
            self._channel_plan = plan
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
        return self.channel_plan().apply(X[:, :, self.channel_index_])

    def channel_plan(self) -> ChannelPlan:
        """How the ``stream_channels_`` columns become the ``used_channels_`` inputs."""
        plan = getattr(self, "_channel_plan", None)
        if plan is None:  # loaded, or fitted before stream_channels_ existed
            stream = tuple(getattr(self, "stream_channels_", self.used_channels_))
            plan = self._channel_plan = ChannelPlan(stream, self.used_channels_)
        return plan

    def motor_mask(self) -> np.ndarray:
        """Boolean over ``used_channels_``: which inputs are motor channels."""
        return np.array([c in MOTOR_CHANNELS for c in self.used_channels_], dtype=bool)


def check_shapes(model: object, expected: dict[str, tuple[int, ...]]) -> None:
    """ValueError naming the first fitted array whose shape differs from ``expected`` (for a
    loaded model's ``_validate_loaded``: a consistently rewritten weight could broadcast)."""
    for key, shape in expected.items():
        got = np.shape(getattr(model, key))
        if got != shape:
            raise ValueError(f"{type(model).__name__}.{key} has shape {got}; the other fitted "
                             f"arrays imply {shape}")


def _split_keys(y: np.ndarray, groups: np.ndarray | None, multilabel: bool, seed):
    """The seeded generator, the checked groups and the per-window class key (one key for
    a multi-label method) that the held-out and cross-fitting splits deal by."""
    rng = np.random.default_rng(seed if isinstance(seed, int | np.integer) else 0)
    if groups is not None:
        groups = np.asarray(groups)
        if len(groups) != len(y):
            raise ValueError(f"groups has {len(groups)} entries for {len(y)} windows")
    keys = np.zeros(len(y), np.int64) if multilabel else np.unique(y, return_inverse=True)[1]
    return rng, groups, keys


def _holdout_split(y: np.ndarray, groups: np.ndarray | None, share: float, multilabel: bool,
                   seed) -> tuple[np.ndarray, np.ndarray]:
    """Train and held-out window indices: ``share`` of each class's groups held out (at least
    one, never all), or of its windows when it has one group or none are given."""
    rng, groups, keys = _split_keys(y, groups, multilabel, seed)
    n = len(y)
    held = np.zeros(n, bool)
    for k in np.unique(keys):
        idx = np.flatnonzero(keys == k)
        gs = np.unique(groups[idx]) if groups is not None else np.zeros(0)
        if len(gs) >= 2:
            pick = rng.permutation(gs)[:max(1, min(len(gs) - 1, round(share * len(gs))))]
            held[idx[np.isin(groups[idx], pick)]] = True
        elif len(idx) >= 2:
            held[idx[rng.permutation(len(idx))[:max(1, min(len(idx) - 1,
                                                            round(share * len(idx))))]]] = True
        else:
            raise ValueError("every class needs at least 2 windows to hold some out for "
                             f"calibration; class {k} has {len(idx)}")
    return np.flatnonzero(~held), np.flatnonzero(held)


def cv_folds(y: np.ndarray, groups: np.ndarray | None, k: int, multilabel: bool,
              seed) -> list[np.ndarray]:
    """``k`` held-out index sets covering every window once: each class's groups shuffled and
    dealt round the folds (so no fold holds all of a class with 2+ groups), or, for a class
    with one group or none given, its windows in ``k`` contiguous stretches (neighbouring
    windows overlap: a random deal would put near copies on both sides)."""
    rng, groups, keys = _split_keys(y, groups, multilabel, seed)
    n = len(y)
    fold = np.full(n, -1, np.int64)
    for c in np.unique(keys):
        idx = np.flatnonzero(keys == c)
        gs = np.unique(groups[idx]) if groups is not None else np.zeros(0)
        if len(gs) >= 2:
            start = int(rng.integers(k))  # classes with few runs do not all skip one fold
            for j, g in enumerate(rng.permutation(gs)):
                fold[idx[groups[idx] == g]] = (start + j) % k
        elif len(idx) >= k:
            fold[idx] = np.arange(len(idx)) * k // len(idx)
        else:
            raise ValueError(f"{k}-fold cross-fitting needs at least {k} windows of every "
                             f"class; class {c} has {len(idx)}")
    return [np.flatnonzero(fold == f) for f in range(k) if (fold == f).any()]


def _to_json(value, where: str):
    """Plain data -> JSON value; tuples and string arrays are tagged so they come back typed."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "US":
            return {"__str_array__": value.tolist()}
        if value.dtype.kind in "biuf":
            return {"__array__": value.tolist(), "dtype": value.dtype.str}
        raise TypeError(f"{where}: cannot save an array of dtype {value.dtype}")
    if isinstance(value, tuple):
        return {"__tuple__": [_to_json(v, where) for v in value]}
    if isinstance(value, list):
        return [_to_json(v, where) for v in value]
    if isinstance(value, dict):
        return {str(k): _to_json(v, where) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"{where}: cannot save a {type(value).__name__}; list it in _transient_state")


def _from_json(value):
    if isinstance(value, dict):
        if "__str_array__" in value:
            return np.array(value["__str_array__"])
        if "__array__" in value:
            return np.array(value["__array__"], dtype=np.dtype(value["dtype"]))
        if "__tuple__" in value:
            return tuple(_from_json(v) for v in value["__tuple__"])
        return {k: _from_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_from_json(v) for v in value]
    return value


def evenly_spaced(n: int, max_n: int | None) -> np.ndarray:
    """Indices of at most ``max_n`` of ``n`` items, evenly spaced (None: all): a cheaper training
    set of overlapping windows, which are near copies of their neighbours."""
    if max_n is None or n <= int(max_n):
        return np.arange(n)
    if int(max_n) < 1:
        raise ValueError(f"max_train_windows must be None or >= 1, got {max_n!r}")
    return np.linspace(0, n - 1, int(max_n)).round().astype(np.int64)


def require(channels: Sequence[str], wanted: Sequence[str], method: str) -> list[str]:
    """Return ``wanted`` if every name is in ``channels``, else a ValueError naming the missing."""
    missing = [c for c in wanted if c not in channels]
    if missing:
        raise ValueError(
            f"{method} needs channels {missing} that are not in the data; "
            f"available: {list(channels)}"
        )
    return list(wanted)


SENSOR_GROUPS: tuple[str, ...] = ("acc", "gyro", "mag")


def sensor_channels(channels: Sequence[str], sensors: Sequence[str] | str | None,
                    method: str) -> list[str]:
    """Channels of the IMU sensor groups ``sensors`` (``acc``/``gyro``/``mag``; None = all present).

    A channel belongs to group ``g`` when its name starts with ``g_`` (``acc_x``, ``gyro_z``).
    """
    present = [g for g in SENSOR_GROUPS if any(c.startswith(g + "_") for c in channels)]
    if sensors is None:
        if not present:
            raise ValueError(f"{method} found no acc_*, gyro_* or mag_* channels in "
                             f"{list(channels)}")
        groups = present
    else:
        wanted = [sensors] if isinstance(sensors, str) else list(sensors)
        bad = [s for s in wanted if s not in SENSOR_GROUPS]
        if bad or not wanted:
            raise ValueError(f"sensors must be a non-empty subset of {SENSOR_GROUPS}, "
                             f"got {sensors!r}")
        missing = [s for s in wanted if s not in present]
        if missing:
            raise ValueError(f"{method} needs {missing} channels (acc_*, gyro_*, mag_*) that "
                             f"are not in the data; available: {list(channels)}")
        groups = wanted
    return [c for c in channels if c.split("_")[0] in groups]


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


def get_class(name: str) -> Callable[..., WindowClassifier]:
    """The class registered as ``name`` (ValueError listing the names if unknown)."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown classifier {name!r}; available: {available()}")
    return _REGISTRY[name]


def make(name: str, **params) -> WindowClassifier:
    """Build the registered method ``name`` with constructor parameters ``params``."""
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ValueError(f"unknown classifier {name!r}; available: {available()}")
    cls = _REGISTRY[name]
    valid = cls._get_param_names()
    bad = [k for k in params if k not in valid]
    if bad:
        raise ValueError(f"unknown parameter(s) {bad} for {name!r}; valid: {valid}")
    return cls(**params)
