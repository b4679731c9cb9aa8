"""Metrics and protocols: accuracy, per-class accuracy, confusion, macro F1, ECE, latency.

``evaluate_borealtc`` runs named methods on the real BorealTC data under the run-held-out or the
dataset paper's block protocol; ``train_on_dataset`` trains on a simulator HDF5 dataset with a
split by run (``terrain-env train`` calls it). ``python -m classifiers.evaluate --borealtc PATH``
prints the table in docs/results/2026-12-13-classifiers-borealtc.md.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np

import classifiers
from classifiers import borealtc
from classifiers.data import group_split, load_dataset, make_windows
from classifiers.features.motor import MOTOR_CHANNELS

# parameters used on BorealTC (100 Hz, 1.7 s windows): chosen for speed on 2 CPU cores, never on
# test folds. cnn1d trains on 6000 evenly spaced windows (about one every 0.5 s), tcn on 12000
# (as the SVMs); tcn's epochs are chosen per fold on an inner split (BOREALTC_TUNING). lstm and
# transformer are cut down (one 32-unit layer; d_model 32 on 3000 windows) to fit the CPUs.
BOREALTC_METHODS: dict[str, dict] = {
    "bai2019": {"n_fft": 170, "epochs": 30},
    "sarcevic2023": {"hidden_sizes": (10, 20, 40), "restarts": 2, "max_epochs": 100},
    "svm-fft": {"max_train_windows": 12000},
    "rf-tdf": {},
    "tdf-svm": {"max_train_windows": 12000},
    "cnn1d": {"epochs": 15, "max_train_windows": 6000, "n_threads": 1},
    "tcn": {"max_train_windows": 12000, "n_threads": 1},
    "lstm": {"hidden": 32, "n_layers": 1, "epochs": 15, "max_train_windows": 6000,
             "n_threads": 1},
    "transformer": {"d_model": 32, "n_heads": 4, "n_layers": 2, "epochs": 10,
                    "max_train_windows": 3000, "n_threads": 1},
}
CHANNEL_SETS = ("imu", "imu+motor")
#: grids searched per fold on an inner split of the training fold (``evaluate_borealtc(tune=)``)
BOREALTC_TUNING: dict[str, dict[str, list]] = {"tcn": {"epochs": [10, 20]}}


def metrics(y_true: np.ndarray, proba: np.ndarray, classes: Sequence[str],
            n_bins: int = 10) -> dict:
    """Accuracy, per-class accuracy (recall), confusion, macro F1 and expected calibration error.

    ``proba`` is ``[n, k]`` over ``classes``; ECE uses ``n_bins`` equal-width confidence bins.
    """
    classes = list(classes)
    y_true = np.asarray(y_true)
    unknown = set(np.unique(y_true)) - set(classes)
    if unknown:
        raise ValueError(f"labels {sorted(unknown)} are not among the classes {classes}")
    t = np.array([classes.index(c) for c in y_true])
    p = np.argmax(proba, axis=1)
    k = len(classes)
    conf = np.zeros((k, k), dtype=np.int64)
    np.add.at(conf, (t, p), 1)
    support, predicted, tp = conf.sum(axis=1), conf.sum(axis=0), np.diag(conf)
    recall = np.divide(tp, support, out=np.full(k, np.nan), where=support > 0)
    precision = np.divide(tp, predicted, out=np.zeros(k), where=predicted > 0)
    f1 = np.divide(2 * precision * np.nan_to_num(recall), precision + np.nan_to_num(recall),
                   out=np.zeros(k), where=(precision + np.nan_to_num(recall)) > 0)
    conf_top = proba.max(axis=1)
    correct = p == t
    bins = np.minimum((conf_top * n_bins).astype(int), n_bins - 1)
    ece = sum(abs(correct[bins == b].mean() - conf_top[bins == b].mean()) * (bins == b).mean()
              for b in range(n_bins) if np.any(bins == b))
    return {"accuracy": float(correct.mean()), "macro_f1": float(f1[support > 0].mean()),
            "ece": float(ece),
            "per_class_accuracy": dict(zip(classes, recall.tolist(), strict=True)),
            "confusion": conf.tolist(), "classes": classes, "n": int(len(t))}


def latency_per_window(clf, X: np.ndarray, repeats: int = 20) -> float:
    """Median seconds of ``predict_proba`` on one window (what the loop pays per hop)."""
    one = X[:1]
    clf.predict_proba(one)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        clf.predict_proba(one)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _method_params(name: str, params: dict, channels: str) -> dict:
    """``params`` plus ``motor_channels`` for ``imu+motor`` (ValueError if the method has none)."""
    if channels not in CHANNEL_SETS:
        raise ValueError(f"channels must be one of {CHANNEL_SETS}, got {channels!r}")
    params = dict(params)
    if channels == "imu+motor" and "motor_channels" not in params:
        if "motor_channels" not in classifiers.get_class(name)._get_param_names():
            raise ValueError(f"{name} has no motor_channels parameter; use channels='imu'")
        params["motor_channels"] = MOTOR_CHANNELS
    return params


def inner_split(y: np.ndarray, groups: np.ndarray, n_splits: int = 4,
                random_state: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Boolean (train, validation) masks over windows: one fold of a class-stratified split of
    the ``groups`` (runs, or blocks), to choose hyper-parameters inside a training fold."""
    units, first = np.unique(groups, return_index=True)
    tr_units, va_units = next(borealtc._stratified_run_folds(np.asarray(y)[first], n_splits,
                                                             random_state))
    return np.isin(groups, units[tr_units]), np.isin(groups, units[va_units])


def _tune(name: str, base: dict, grid: dict[str, list], Xtr, ytr, gtr, rate, channels,
          random_state: int, inner_seed: int) -> tuple[dict, dict]:
    """The grid point with the best validation accuracy on an inner split of the training fold
    (ties: the first), and every point's score."""
    tr, va = inner_split(ytr, gtr, random_state=inner_seed)
    keys = list(grid)
    best, best_acc, scores = dict(base), -1.0, {}
    for values in np.array(np.meshgrid(*[np.arange(len(grid[k])) for k in keys],
                                       indexing="ij")).reshape(len(keys), -1).T:
        point = {k: grid[k][i] for k, i in zip(keys, values, strict=True)}
        clf = classifiers.make(name, sample_rate_hz=rate, channels=channels,
                               random_state=random_state, **{**base, **point})
        clf.fit(Xtr[tr], ytr[tr])
        acc = float(np.mean(clf.predict(Xtr[va]) == ytr[va]))
        scores[repr(point)] = acc
        if acc > best_acc:
            best, best_acc = {**base, **point}, acc
    return best, scores


def evaluate_borealtc(root, methods: Sequence[str] | dict[str, dict] | None = None,
                      protocol: str = "run", channels: str = "imu",
                      classes: Sequence[str] | None = None,
                      window_s: float = borealtc.PAPER_WINDOW_S,
                      hop_s: float = borealtc.PAPER_HOP_S, n_splits: int = 5,
                      max_runs_per_class: int | None = None, max_folds: int | None = None,
                      random_state: int = 0, fold_seed: int = 21, missing: str = "skip",
                      tune: dict[str, dict[str, list]] | None = None, inner_seed: int = 1,
                      verbose: bool = False) -> list[dict]:
    """One row per method: mean and std over folds of accuracy, macro F1 and ECE, plus timing.

    ``root``: any dataset in BorealTC's layout (:func:`classifiers.borealtc.load_borealtc`;
    ``missing="skip"`` skips incomplete runs with a warning). ``channels``: ``"imu"`` or
    ``"imu+motor"`` (the motor stream held on the IMU clock; every method gets
    ``motor_channels=MOTOR_CHANNELS``). ``tune``: per method, a grid ``{param: [values]}``
    searched in each fold on an inner split (:func:`inner_split`, seed ``inner_seed``) of its
    training runs (run protocol) or blocks (block protocol) - never on the test fold; the chosen
    point is refitted on the whole training fold (``row["chosen"]``). Models are seeded with
    ``random_state``, folds with ``fold_seed``.
    """
    if methods is None:
        methods = BOREALTC_METHODS
    if not isinstance(methods, dict):
        methods = {m: BOREALTC_METHODS.get(m, {}) for m in methods}
    methods = {m: _method_params(m, p, channels) for m, p in methods.items()}
    data = borealtc.load_borealtc(root, classes, with_motor=channels == "imu+motor",
                                  missing=missing, max_runs_per_class=max_runs_per_class)
    group_by = "run" if protocol == "run" else "block"
    splits = list(borealtc.folds(data, protocol, window_s, hop_s, n_splits, fold_seed,
                                 return_groups=group_by))[:max_folds]
    rows = []
    for name, params in methods.items():
        scores, fit_s, lat, chosen = [], 0.0, [], []
        for Xtr, ytr, Xte, yte, gtr, _ in splits:
            t0 = time.perf_counter()
            if tune and name in tune:
                fold_params, grid_scores = _tune(name, params, tune[name], Xtr, ytr, gtr,
                                                 data.sample_rate_hz, data.channels,
                                                 random_state, inner_seed)
                chosen.append({"params": {k: fold_params[k] for k in tune[name]},
                               "inner_accuracy": grid_scores})
            else:
                fold_params = params
            clf = classifiers.make(name, sample_rate_hz=data.sample_rate_hz,
                                   channels=data.channels, random_state=random_state,
                                   **fold_params)
            clf.fit(Xtr, ytr)
            fit_s += time.perf_counter() - t0
            scores.append(metrics(yte, clf.predict_proba(Xte), [str(c) for c in clf.classes_]))
            lat.append(latency_per_window(clf, Xte))
            if verbose:
                print(f"  {name} {protocol} {channels} fold {len(scores)}: "
                      f"{scores[-1]['accuracy']:.4f}", flush=True)
        acc = np.array([s["accuracy"] for s in scores])
        rows.append({"method": name, "protocol": protocol, "channels": channels,
                     "params": params, "accuracy": float(acc.mean()),
                     "accuracy_std": float(acc.std()), "fold_accuracy": acc.tolist(),
                     "macro_f1": float(np.mean([s["macro_f1"] for s in scores])),
                     "ece": float(np.mean([s["ece"] for s in scores])),
                     "fit_s": fit_s / len(scores), "latency_ms": 1e3 * float(np.median(lat)),
                     "folds": len(scores), "random_state": random_state,
                     "fold_seed": fold_seed, "chosen": chosen or None,
                     "classes": list(data.classes), "skipped": data.meta["skipped"]})
    return rows


def train_on_dataset(name: str, dataset_path, window_s: float, params: dict | None = None,
                     hop_s: float = 0.05, rate_hz: float | None = None,
                     channels: Sequence[str] | None = None, test_size: float = 0.25,
                     random_state: int = 0):
    """Train method ``name`` on an HDF5 dataset, test on held-out runs -> ``(clf, report)``."""
    data = load_dataset(dataset_path)
    w = make_windows(data, window_s, hop_s, rate_hz=rate_hz, channels=channels)
    tr, te = group_split(w.groups, test_size, random_state)
    rate = data.sample_rate_hz if rate_hz is None else rate_hz
    names = list(data.channels if channels is None else channels)
    params = dict(params or {})
    params.setdefault("random_state", random_state)
    clf = classifiers.make(name, sample_rate_hz=rate, channels=names, **params)
    t0 = time.perf_counter()
    if clf.multilabel:  # (roughness, slippage, softness, slope) targets, NaN = masked
        from classifiers.models.fusion import masked_label_accuracy

        clf.fit(w.X[tr], w.labels[tr])
        acc = masked_label_accuracy(w.labels[te], clf.predict_proba(w.X[te]))
        report = {"accuracy": acc["mean"], "per_label": acc["per_label"],
                  "metric": "mean label accuracy over unmasked labels"}
    else:
        clf.fit(w.X[tr], w.y[tr])
        report = metrics(w.y[te], clf.predict_proba(w.X[te]), [str(c) for c in clf.classes_])
    report.update(method=name, fit_s=time.perf_counter() - t0, window_s=window_s, hop_s=hop_s,
                  latency_ms=1e3 * latency_per_window(clf, w.X[te]),
                  train_runs=sorted(map(str, set(w.groups[tr]))),
                  test_runs=sorted(map(str, set(w.groups[te]))))
    return clf, report


def format_table(rows: list[dict], paper: bool = True) -> str:
    """Markdown table of :func:`evaluate_borealtc` rows; ``paper`` adds the dataset paper's
    block-protocol figures (``borealtc.PAPER_RESULTS``) beside them."""
    lines = ["| method | protocol | channels | accuracy % (std) | macro F1 | ECE | fit s/fold | "
             "ms/window |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['protocol']} | {r.get('channels', 'imu')} | "
                     f"{100 * r['accuracy']:.2f} ({100 * r['accuracy_std']:.2f}) | "
                     f"{r['macro_f1']:.3f} | {r['ece']:.3f} | {r['fit_s']:.1f} | "
                     f"{r['latency_ms']:.2f} |")
    if paper:
        lines += [f"| *{name}* | block | imu+motor | *{acc:.2f}* | | | | |"
                  for name, acc in borealtc.PAPER_RESULTS.items()]
    return "\n".join(lines)


def paired_difference(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """Mean of ``b - a`` over paired folds and the half-width of its 95 % t interval (nan with
    fewer than two pairs)."""
    from scipy import stats

    d = np.asarray(b, float) - np.asarray(a, float)
    if len(d) < 2:
        return float(d.mean()) if len(d) else float("nan"), float("nan")
    half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
    return float(d.mean()), float(half)


def format_comparison(rows: list[dict], protocol: str) -> str:
    """Markdown table of one protocol's rows: each method's IMU-only and IMU + motor accuracy
    (mean and std over folds) side by side, the difference with its 95 % t interval paired by
    fold (both channel sets use the same folds), and the IMU + motor row's macro F1, ECE, fit
    time and latency."""
    by = {(r["method"], r.get("channels", "imu")): r for r in rows if r["protocol"] == protocol}
    lines = ["| method | IMU % (std) | IMU + motor % (std) | motor - IMU (points, 95 % CI) | "
             "macro F1 | ECE | fit s/fold | ms/window |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for method in dict.fromkeys(m for m, _ in by):
        imu, both = by.get((method, "imu")), by.get((method, "imu+motor"))

        def cell(r: dict | None) -> str:
            return "-" if r is None else \
                f"{100 * r['accuracy']:.2f} ({100 * r['accuracy_std']:.2f})"

        delta = "-"
        if imu is not None and both is not None:
            fa, fb = imu.get("fold_accuracy", []), both.get("fold_accuracy", [])
            if len(fa) == len(fb) and len(fa) >= 2:
                d, half = paired_difference(fa, fb)
                delta = f"{100 * d:+.2f} ± {100 * half:.2f}"
            else:
                delta = f"{100 * (both['accuracy'] - imu['accuracy']):+.2f}"
        last = both or imu
        lines.append(f"| {method} | {cell(imu)} | {cell(both)} | {delta} | "
                     f"{last['macro_f1']:.3f} | {last['ece']:.3f} | {last['fit_s']:.1f} | "
                     f"{last['latency_ms']:.2f} |")
    return "\n".join(lines)


#: protocols of :mod:`classifiers.uncertainty` also named here (``classifiers.evaluate.open_set``)
_UNCERTAINTY = ("open_set", "calibration_eval")


def __getattr__(name: str):
    """``open_set`` and ``calibration_eval`` of :mod:`classifiers.uncertainty`, imported on first
    use (that module reads this one's ``BOREALTC_METHODS`` when it runs, so no import cycle)."""
    if name in _UNCERTAINTY:
        from classifiers import uncertainty

        return getattr(uncertainty, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Evaluate classifiers on BorealTC")
    ap.add_argument("--borealtc", default=str(borealtc.default_root()))
    ap.add_argument("--protocol", nargs="+", default=list(borealtc.PROTOCOLS))
    ap.add_argument("--channels", nargs="+", default=list(CHANNEL_SETS))
    ap.add_argument("--methods", nargs="+", default=list(BOREALTC_METHODS))
    ap.add_argument("--max-folds", type=int, default=None)
    args = ap.parse_args(argv)
    rows = []
    for p in args.protocol:
        for ch in args.channels:
            rows += evaluate_borealtc(args.borealtc, args.methods, p, ch,
                                      max_folds=args.max_folds, verbose=True)
            print(format_table(rows), flush=True)


if __name__ == "__main__":
    main()
