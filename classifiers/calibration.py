"""Calibrated probabilities: temperature scaling, isotonic regression, and the metrics that say
whether a belief's probabilities mean what they say (ECE, Brier, NLL, reliability diagrams).

A controller acts on the belief, so "0.8" must be right 80 % of the time. Both calibrators work
on any classifier's probabilities, so every method calibrates the same way:

* ``temperature``: ``p_T = softmax(log p / T)`` (one T, fitted by NLL on held-out windows;
  per-label sigmoids ``sigmoid(logit p / T)`` for a multi-label method). It keeps the argmax,
  so accuracy is unchanged; the standard fix for over-confident networks.
* ``temperature-floor``: temperature scaling mixed with a uniform floor,
  ``(1 - e) p_T + e / K``, both fitted by NLL. A model that is confidently wrong on some runs
  (a true class at 1e-6) drives plain temperature scaling to a large T that flattens every
  window; the floor absorbs those windows instead. It keeps the argmax, and no class is ever
  ruled out, which a Bayes filter in the loop needs to recover from one bad window.
* ``isotonic``: a monotone map per class (scikit-learn's ``IsotonicRegression``) of the
  one-vs-rest probability, rows renormalised; more flexible, needs more held-out windows.
* ``auto``: whichever of no map (``identity``), ``temperature``, ``temperature-floor`` and
  ``isotonic`` gives the lowest NLL on held-out runs of the calibration set itself
  (:func:`choose_calibration`: each candidate fitted on some runs' outputs, scored on the
  others'). A map that only fits the runs it was fitted on loses there, so a model that is
  calibrated as it is keeps its probabilities.

State is plain arrays and floats, so a calibrated model saves with ``classifiers.io`` as any
other fitted attribute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

CALIBRATIONS = ("temperature", "temperature-floor", "isotonic", "auto")
#: what ``auto`` chooses from (``identity``: no map)
AUTO_CANDIDATES = ("identity", "temperature", "temperature-floor", "isotonic")
_EPS = 1e-12


def _as_index(y: np.ndarray, n_classes: int) -> np.ndarray:
    y = np.asarray(y)
    if y.ndim != 1 or y.dtype.kind not in "iu" or (len(y) and (y.min() < 0 or
                                                               y.max() >= n_classes)):
        raise ValueError(f"y must be class indices in [0, {n_classes}), got {y!r:.80}")
    return y.astype(np.int64)


def _softmax_t(logp: np.ndarray, t: float) -> np.ndarray:
    z = logp / t
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def _sigmoid_t(logit: np.ndarray, t: float | np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-logit / t))


def _logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-7, 1 - 1e-7)
    return np.log(p) - np.log1p(-p)


@dataclass
class Calibrator:
    """A fitted calibration map (``kind``: "temperature", "temperature-floor", "isotonic" or
    "identity", the map ``auto`` picks when none helps)."""

    kind: str
    multilabel: bool = False
    temperature: np.ndarray | None = None  # [1] or [n_labels]
    iso_x: np.ndarray | None = None  # [n_classes, n_points], padded by repeating the last point
    iso_y: np.ndarray | None = None
    floor: np.ndarray | None = None  # [1]: the uniform share e of temperature-floor

    def __call__(self, proba: np.ndarray) -> np.ndarray:
        p = np.asarray(proba, dtype=np.float64)
        if self.kind == "identity":
            return p
        if self.kind in ("temperature", "temperature-floor"):
            if self.multilabel:
                return _sigmoid_t(_logit(p), self.temperature)
            q = _softmax_t(np.log(np.clip(p, _EPS, None)), float(self.temperature[0]))
            if self.floor is not None:
                e = float(self.floor[0])
                q = (1.0 - e) * q + e / q.shape[1]
            return q
        out = np.empty_like(p)
        for k in range(p.shape[1]):
            out[:, k] = np.interp(p[:, k], self.iso_x[k], self.iso_y[k])
        if self.multilabel:
            return out
        s = out.sum(axis=1, keepdims=True)
        # a row every class map sent to 0: keep the uncalibrated row rather than divide by 0
        return np.where(s > _EPS, out / np.maximum(s, _EPS), p)

    # -- persistence: plain arrays, so classifiers.io saves them --------------------------------
    def state(self) -> dict[str, np.ndarray | str | bool]:
        out: dict = {"kind": self.kind, "multilabel": bool(self.multilabel)}
        for key in ("temperature", "iso_x", "iso_y", "floor"):
            if getattr(self, key) is not None:
                out[key] = np.asarray(getattr(self, key), np.float64)
        return out

    @classmethod
    def from_state(cls, state: dict) -> Calibrator:
        return cls(kind=str(state["kind"]), multilabel=bool(state["multilabel"]),
                   temperature=state.get("temperature"), iso_x=state.get("iso_x"),
                   iso_y=state.get("iso_y"), floor=state.get("floor"))


def fit_calibrator(kind: str, proba: np.ndarray, y: np.ndarray,
                   multilabel: bool = False, groups: np.ndarray | None = None) -> Calibrator:
    """Fit ``kind`` on held-out probabilities ``proba`` [n, K] and their truth ``y``
    (class indices; multi-label: [n, K] 0/1 with NaN where masked). ``groups`` (run ids of
    the windows) are what ``auto`` holds out to choose by."""
    if kind not in CALIBRATIONS:
        raise ValueError(f"unknown calibration {kind!r}; allowed: {list(CALIBRATIONS)} or None")
    p = np.asarray(proba, dtype=np.float64)
    if p.ndim != 2 or len(p) < 2:
        raise ValueError(f"calibration needs at least 2 held-out windows [n, K], got {p.shape}")
    if multilabel:
        if kind in ("temperature-floor", "auto"):
            raise ValueError(f"{kind} is for class probabilities; a multi-label "
                             "method takes 'temperature' or 'isotonic'")
        t = np.asarray(y, dtype=np.float64)
        if t.shape != p.shape:
            raise ValueError(f"multi-label truth must have the shape of proba {p.shape}, "
                             f"got {t.shape}")
        return _fit_multilabel(kind, p, t)
    yi = _as_index(y, p.shape[1])
    if kind == "auto":
        return _fit_class_map(choose_calibration(p, yi, groups)[0], p, yi)
    if kind == "temperature":
        logp = np.log(np.clip(p, _EPS, None))

        def nll_at(log_t: float) -> float:
            q = _softmax_t(logp, math.exp(log_t))
            return -float(np.mean(np.log(np.clip(q[np.arange(len(yi)), yi], _EPS, None))))

        res = minimize_scalar(nll_at, bounds=(math.log(0.05), math.log(20.0)), method="bounded")
        return Calibrator("temperature", temperature=np.array([math.exp(res.x)]))
    if kind == "temperature-floor":
        return _fit_floor(p, yi)
    xs, ys = [], []
    for k in range(p.shape[1]):
        x_k, y_k = _isotonic_points(p[:, k], (yi == k).astype(np.float64))
        xs.append(x_k)
        ys.append(y_k)
    return Calibrator("isotonic", iso_x=_pad(xs), iso_y=_pad(ys))


def _fit_class_map(kind: str, p: np.ndarray, yi: np.ndarray) -> Calibrator:
    """``kind`` of ``AUTO_CANDIDATES`` on class probabilities (``identity``: no map)."""
    return Calibrator("identity") if kind == "identity" else fit_calibrator(kind, p, yi)


def choose_calibration(proba: np.ndarray, y: np.ndarray, groups: np.ndarray | None = None,
                       n_splits: int = 3, random_state: int = 0
                       ) -> tuple[str, dict[str, float]]:
    """The candidate of ``AUTO_CANDIDATES`` with the lowest NLL on held-out runs, and every
    candidate's NLL: the windows' ``groups`` (runs) dealt into ``n_splits`` folds (shuffled
    with ``random_state``), each candidate fitted on the other folds and scored on each fold,
    pooled. Without groups, or with fewer than ``n_splits``, folds are contiguous stretches
    (neighbouring windows overlap). Ties go to the earlier (simpler) candidate."""
    p = np.asarray(proba, np.float64)
    yi = _as_index(y, p.shape[1])
    if isinstance(n_splits, bool) or not isinstance(n_splits, int | np.integer) or n_splits < 2:
        raise ValueError(f"n_splits must be an integer >= 2, got {n_splits!r}")
    n = len(yi)
    if groups is not None and len(np.unique(groups)) >= n_splits:
        groups = np.asarray(groups)
        if len(groups) != n:
            raise ValueError(f"groups has {len(groups)} entries for {n} windows")
        units = np.random.default_rng(random_state).permutation(np.unique(groups))
        fold_of = dict(zip(units.tolist(), (np.arange(len(units)) % n_splits).tolist(),
                           strict=True))
        fold = np.array([fold_of[u] for u in groups.tolist()])
    else:
        fold = np.arange(n) * n_splits // max(n, 1)
    if n < 2 * n_splits:
        raise ValueError(f"choosing a calibration needs at least {2 * n_splits} windows, got {n}")
    nll = {}
    for kind in AUTO_CANDIDATES:
        logs = np.empty(n)
        for f in range(n_splits):
            held, fit = fold == f, fold != f
            if not held.any() or fit.sum() < 2:
                continue
            q = _fit_class_map(kind, p[fit], yi[fit])(p[held])
            logs[held] = np.log(np.clip(q[np.arange(held.sum()), yi[held]], _EPS, None))
        nll[kind] = -float(np.mean(logs))
    best = min(AUTO_CANDIDATES, key=lambda k: (nll[k], AUTO_CANDIDATES.index(k)))
    return best, nll


def _fit_floor(p: np.ndarray, yi: np.ndarray) -> Calibrator:
    """Temperature in [0.05, 20] and floor share in [0, 0.5] minimising NLL (Nelder-Mead on
    log T and logit e, from T = 1, e = 2 %)."""
    from scipy.optimize import minimize
    from scipy.special import expit

    logp, k, rows = np.log(np.clip(p, _EPS, None)), p.shape[1], np.arange(len(yi))

    def unpack(th: np.ndarray) -> tuple[float, float]:
        t = math.exp(min(max(th[0], math.log(0.05)), math.log(20.0)))
        return t, 0.5 * float(expit(th[1]))

    def nll(th: np.ndarray) -> float:
        t, e = unpack(th)
        q = (1.0 - e) * _softmax_t(logp, t)[rows, yi] + e / k
        return -float(np.mean(np.log(np.clip(q, _EPS, None))))

    res = minimize(nll, np.array([0.0, math.log(0.02 / 0.48)]), method="Nelder-Mead",
                   options={"xatol": 1e-4, "fatol": 1e-7})
    t, e = unpack(res.x)
    return Calibrator("temperature-floor", temperature=np.array([t]), floor=np.array([e]))


def _fit_multilabel(kind: str, p: np.ndarray, t: np.ndarray) -> Calibrator:
    n_labels = p.shape[1]
    if kind == "temperature":
        temps = np.ones(n_labels)
        for j in range(n_labels):
            ok = ~np.isnan(t[:, j])
            if ok.sum() < 2:
                continue
            z, tj = _logit(p[ok, j]), t[ok, j]

            def nll_at(log_t: float, z=z, tj=tj) -> float:
                q = np.clip(_sigmoid_t(z, math.exp(log_t)), _EPS, 1 - _EPS)
                return -float(np.mean(tj * np.log(q) + (1 - tj) * np.log(1 - q)))

            temps[j] = math.exp(minimize_scalar(nll_at, bounds=(math.log(0.05), math.log(20.0)),
                                                method="bounded").x)
        return Calibrator("temperature", multilabel=True, temperature=temps)
    xs, ys = [], []
    for j in range(n_labels):
        ok = ~np.isnan(t[:, j])
        x_j, y_j = _isotonic_points(p[ok, j], t[ok, j]) if ok.sum() >= 2 else (
            np.array([0.0, 1.0]), np.array([0.0, 1.0]))
        xs.append(x_j)
        ys.append(y_j)
    return Calibrator("isotonic", multilabel=True, iso_x=_pad(xs), iso_y=_pad(ys))


def _isotonic_points(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from sklearn.isotonic import IsotonicRegression

    iso = IsotonicRegression(y_min=0.0, y_max=1.0, out_of_bounds="clip").fit(x, y)
    return np.asarray(iso.X_thresholds_, float), np.asarray(iso.y_thresholds_, float)


def _pad(rows: list[np.ndarray]) -> np.ndarray:
    n = max(len(r) for r in rows)
    return np.stack([np.concatenate([r, np.full(n - len(r), r[-1])]) for r in rows])


# -- metrics -----------------------------------------------------------------------------------
def expected_calibration_error(proba: np.ndarray, y: np.ndarray, n_bins: int = 15) -> float:
    """ECE: the confidence-weighted gap |accuracy - confidence| over ``n_bins`` equal bins of
    the top probability (Guo et al. 2017's definition)."""
    p = np.asarray(proba, dtype=np.float64)
    yi = _as_index(y, p.shape[1])
    conf = p.max(axis=1)
    hit = (p.argmax(axis=1) == yi).astype(np.float64)
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    ece = 0.0
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = (conf > lo) & (conf <= hi) if lo > 0 else (conf >= lo) & (conf <= hi)
        if m.any():
            ece += m.mean() * abs(hit[m].mean() - conf[m].mean())
    return float(ece)


def ece_interval(proba: np.ndarray, y: np.ndarray, groups: np.ndarray, n_bins: int = 15,
                 n_boot: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap interval of :func:`expected_calibration_error` over ``groups``
    (run ids): whole runs are resampled, since windows of one run share its errors and a
    window bootstrap would be far too narrow."""
    p = np.asarray(proba, dtype=np.float64)
    yi = _as_index(y, p.shape[1])
    g = np.asarray(groups)
    if len(g) != len(p):
        raise ValueError(f"groups has {len(g)} entries for {len(p)} windows")
    if not 0 < level < 1 or n_boot < 1:
        raise ValueError(f"level must be in (0, 1) and n_boot >= 1, got {level!r}, {n_boot!r}")
    conf = p.max(axis=1)
    gap = (p.argmax(axis=1) == yi) - conf
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    b = np.clip(np.searchsorted(edges, conf, side="left") - 1, 0, n_bins - 1)  # (lo, hi]
    runs, gi = np.unique(g, return_inverse=True)
    gaps = np.zeros((len(runs), n_bins))
    np.add.at(gaps, (gi, b), gap)  # per run and bin: the sum of accuracy - confidence
    sizes = np.bincount(gi, minlength=len(runs)).astype(np.float64)
    rng = np.random.default_rng(seed)
    w = rng.multinomial(len(runs), np.full(len(runs), 1.0 / len(runs)), size=n_boot)
    eces = np.abs(w @ gaps).sum(axis=1) / (w @ sizes)
    lo, hi = np.quantile(eces, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def brier_score(proba: np.ndarray, y: np.ndarray) -> float:
    """Mean over windows of the squared error between the probabilities and the one-hot truth."""
    p = np.asarray(proba, dtype=np.float64)
    yi = _as_index(y, p.shape[1])
    one = np.zeros_like(p)
    one[np.arange(len(yi)), yi] = 1.0
    return float(np.mean(np.sum((p - one) ** 2, axis=1)))


def negative_log_likelihood(proba: np.ndarray, y: np.ndarray) -> float:
    """Mean -log p(true class) (probabilities clipped at 1e-12)."""
    p = np.asarray(proba, dtype=np.float64)
    yi = _as_index(y, p.shape[1])
    return float(-np.mean(np.log(np.clip(p[np.arange(len(yi)), yi], _EPS, None))))


def calibration_metrics(proba: np.ndarray, y: np.ndarray, n_bins: int = 15) -> dict[str, float]:
    """``{"ece", "brier", "nll"}`` of class probabilities against class indices."""
    return {"ece": expected_calibration_error(proba, y, n_bins),
            "brier": brier_score(proba, y), "nll": negative_log_likelihood(proba, y)}


def reliability_diagram(proba: np.ndarray, y: np.ndarray, path, title: str = "",
                        n_bins: int = 15) -> None:
    """Accuracy against confidence per bin (bars) beside the diagonal, with the ECE; PNG."""
    import matplotlib

    from terrain_env.utils.files import save_figure

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = np.asarray(proba, dtype=np.float64)
    yi = _as_index(y, p.shape[1])
    conf, hit = p.max(axis=1), (p.argmax(axis=1) == yi)
    edges = np.linspace(0, 1, n_bins + 1)
    idx = np.clip(np.digitize(conf, edges[1:-1], right=True), 0, n_bins - 1)
    acc = np.array([hit[idx == b].mean() if np.any(idx == b) else np.nan for b in range(n_bins)])
    count = np.bincount(idx, minlength=n_bins)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(4.5, 5.2), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    centres = (edges[:-1] + edges[1:]) / 2
    ax.bar(centres, np.nan_to_num(acc), width=1 / n_bins, edgecolor="0.3", color="#4c72b0",
           label="accuracy")
    ax.plot([0, 1], [0, 1], "k--", lw=1, label="perfect calibration")
    ax.set_ylabel("accuracy")
    ax.set_ylim(0, 1)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{title}  ECE {expected_calibration_error(p, yi, n_bins):.3f}", fontsize=9)
    ax2.bar(centres, count, width=1 / n_bins, color="0.6")
    ax2.set_xlabel("confidence (top probability)")
    ax2.set_ylabel("windows")
    ax2.set_xlim(0, 1)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
