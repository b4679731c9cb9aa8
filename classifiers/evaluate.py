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

# parameters used on BorealTC (100 Hz, 1.7 s windows): chosen for speed on 2 CPU cores
BOREALTC_METHODS: dict[str, dict] = {
    "bai2019": {"n_fft": 170, "epochs": 30},
    "sarcevic2023": {"hidden_sizes": (10, 20, 40), "restarts": 2, "max_epochs": 100},
    "svm-fft": {"max_train_windows": 12000},
    "rf-tdf": {},
    "tdf-svm": {"max_train_windows": 12000},
}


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


def evaluate_borealtc(root, methods: Sequence[str] | dict[str, dict] | None = None,
                      protocol: str = "run", window_s: float = borealtc.PAPER_WINDOW_S,
                      hop_s: float = borealtc.PAPER_HOP_S, n_splits: int = 5,
                      max_runs_per_class: int | None = None, max_folds: int | None = None,
                      random_state: int = 0, verbose: bool = False) -> list[dict]:
    """One row per method: mean and std over folds of accuracy, macro F1 and ECE, plus timing."""
    if methods is None:
        methods = BOREALTC_METHODS
    if not isinstance(methods, dict):
        methods = {m: BOREALTC_METHODS.get(m, {}) for m in methods}
    data = borealtc.load_borealtc(root, max_runs_per_class)
    splits = list(borealtc.folds(data, protocol, window_s, hop_s, n_splits))[:max_folds]
    rows = []
    for name, params in methods.items():
        scores, fit_s, lat = [], 0.0, []
        for Xtr, ytr, Xte, yte in splits:
            clf = classifiers.make(name, sample_rate_hz=data.sample_rate_hz,
                                   channels=data.channels, random_state=random_state, **params)
            t0 = time.perf_counter()
            clf.fit(Xtr, ytr)
            fit_s += time.perf_counter() - t0
            scores.append(metrics(yte, clf.predict_proba(Xte), [str(c) for c in clf.classes_]))
            lat.append(latency_per_window(clf, Xte))
            if verbose:
                print(f"  {name} {protocol} fold {len(scores)}: {scores[-1]['accuracy']:.4f}",
                      flush=True)
        acc = np.array([s["accuracy"] for s in scores])
        rows.append({"method": name, "protocol": protocol, "params": params,
                     "accuracy": float(acc.mean()), "accuracy_std": float(acc.std()),
                     "macro_f1": float(np.mean([s["macro_f1"] for s in scores])),
                     "ece": float(np.mean([s["ece"] for s in scores])),
                     "fit_s": fit_s / len(scores), "latency_ms": 1e3 * float(np.median(lat)),
                     "folds": len(scores)})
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


def format_table(rows: list[dict]) -> str:
    """Markdown table of :func:`evaluate_borealtc` rows."""
    lines = ["| method | protocol | accuracy % (std) | macro F1 | ECE | fit s/fold | ms/window |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['protocol']} | {100 * r['accuracy']:.2f} "
                     f"({100 * r['accuracy_std']:.2f}) | {r['macro_f1']:.3f} | {r['ece']:.3f} | "
                     f"{r['fit_s']:.1f} | {r['latency_ms']:.2f} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Evaluate classifiers on BorealTC")
    ap.add_argument("--borealtc", default=str(borealtc.default_root()))
    ap.add_argument("--protocol", nargs="+", default=list(borealtc.PROTOCOLS))
    ap.add_argument("--methods", nargs="+", default=list(BOREALTC_METHODS))
    ap.add_argument("--max-folds", type=int, default=None)
    args = ap.parse_args(argv)
    rows = []
    for p in args.protocol:
        rows += evaluate_borealtc(args.borealtc, args.methods, p, max_folds=args.max_folds,
                                  verbose=True)
        print(format_table(rows), flush=True)


if __name__ == "__main__":
    main()
