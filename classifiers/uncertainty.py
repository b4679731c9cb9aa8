"""Protocols for beliefs that know what they don't know, on any dataset in BorealTC's layout
(or an in-memory :class:`~classifiers.data.Dataset`).

* :func:`calibration_eval`: per method, ECE (15 bins), Brier and NLL on run-held-out test folds,
  before and after calibration (fitted on held-out training runs, never on the test fold).
* :func:`open_set`: leave one class out: train without it, then score how well
  ``novelty_score`` tells its test windows from the known classes' test windows (AUROC, FPR at
  95 % TPR), for every held-out class.

``python -m classifiers.uncertainty --root PATH [--methods ...] [--out DIR]`` prints both
tables; results pages quote them with that command.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Sequence

import numpy as np

import classifiers
from classifiers import borealtc
from classifiers.calibration import calibration_metrics
from classifiers.data import Dataset
from classifiers.novelty import auroc, fpr_at_tpr

FAST_METHODS = ("svm-fft", "rf-tdf", "sarcevic2023", "bai2019")


def _data(data: Dataset | str | os.PathLike) -> Dataset:
    return data if isinstance(data, Dataset) else borealtc.load_borealtc(data, missing="skip")


def _params(name: str) -> dict:
    from classifiers.evaluate import BOREALTC_METHODS

    return dict(BOREALTC_METHODS.get(name, {}))


def _splits(data: Dataset, n_splits: int, fold_seed: int, max_folds: int | None):
    return list(borealtc.folds(data, "run", borealtc.PAPER_WINDOW_S, borealtc.PAPER_HOP_S,
                               n_splits, fold_seed, return_groups="run"))[:max_folds]


def calibration_eval(data: Dataset | str | os.PathLike, methods: Sequence[str] = FAST_METHODS,
                     calibration: str = "temperature", n_splits: int = 5,
                     max_folds: int | None = None, random_state: int = 0, fold_seed: int = 21,
                     params: dict[str, dict] | None = None) -> list[dict]:
    """Per method: accuracy and ECE/Brier/NLL before and after ``calibration``, mean over
    run-held-out folds."""
    data = _data(data)
    splits = _splits(data, n_splits, fold_seed, max_folds)
    rows = []
    for name in methods:
        kw = {**_params(name), **(params or {}).get(name, {})}
        before, after, acc_b, acc_a = [], [], [], []
        for Xtr, ytr, Xte, yte, gtr, _ in splits:
            for calib, out, acc in ((None, before, acc_b), (calibration, after, acc_a)):
                clf = classifiers.make(name, sample_rate_hz=data.sample_rate_hz,
                                       channels=data.channels, random_state=random_state, **kw)
                clf.fit(Xtr, ytr, calibration=calib, groups=gtr)
                p = clf.predict_proba(Xte)
                idx = np.searchsorted(clf.classes_, yte)
                out.append(calibration_metrics(p, idx))
                acc.append(float(np.mean(clf.classes_[p.argmax(1)] == yte)))
        row = {"method": name, "calibration": calibration, "folds": len(splits),
               "accuracy_raw": float(np.mean(acc_b)), "accuracy_calibrated": float(np.mean(acc_a))}
        for key in ("ece", "brier", "nll"):
            row[f"{key}_raw"] = float(np.mean([m[key] for m in before]))
            row[f"{key}_calibrated"] = float(np.mean([m[key] for m in after]))
        rows.append(row)
    return rows


def open_set(data: Dataset | str | os.PathLike, methods: Sequence[str] = FAST_METHODS,
             n_splits: int = 5, max_folds: int | None = None, random_state: int = 0,
             fold_seed: int = 21, params: dict[str, dict] | None = None) -> list[dict]:
    """Leave-one-class-out: one row per (method, held-out class) with the AUROC and the FPR at
    95 % TPR of ``novelty_score``, over run-held-out folds (the held-out class's test windows
    against the known classes' test windows)."""
    data = _data(data)
    splits = _splits(data, n_splits, fold_seed, max_folds)
    rows = []
    for name in methods:
        kw = {**_params(name), **(params or {}).get(name, {})}
        for novel in data.classes:
            aucs, fprs = [], []
            for Xtr, ytr, Xte, yte, gtr, _ in splits:
                keep = ytr != novel
                clf = classifiers.make(name, sample_rate_hz=data.sample_rate_hz,
                                       channels=data.channels, random_state=random_state, **kw)
                clf.fit(Xtr[keep], ytr[keep], groups=gtr[keep])
                s = clf.novelty_score(Xte)
                known, new = s[yte != novel], s[yte == novel]
                aucs.append(auroc(known, new))
                fprs.append(fpr_at_tpr(known, new, 0.95))
            rows.append({"method": name, "held_out": str(novel), "folds": len(splits),
                         "auroc": float(np.mean(aucs)), "fpr_at_95tpr": float(np.mean(fprs)),
                         "novelty_method": clf.novelty_method})
    return rows


def _table(rows: list[dict], keys: Sequence[str]) -> str:
    lines = ["| " + " | ".join(keys) + " |", "| " + " | ".join("---" for _ in keys) + " |"]
    for r in rows:
        lines.append("| " + " | ".join(f"{r[k]:.3f}" if isinstance(r[k], float) else str(r[k])
                                       for k in keys) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", required=True, help="a dataset in BorealTC's layout")
    ap.add_argument("--methods", default=",".join(FAST_METHODS), help="comma-separated")
    ap.add_argument("--max-folds", type=int, default=None, help="first folds only (speed)")
    ap.add_argument("--out", default=None, help="folder for calibration.json, open_set.json")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    data = _data(args.root)
    cal = calibration_eval(data, methods, max_folds=args.max_folds)
    print(_table(cal, ["method", "folds", "accuracy_raw", "ece_raw", "ece_calibrated",
                       "brier_raw", "brier_calibrated", "nll_raw", "nll_calibrated"]))
    osr = open_set(data, methods, max_folds=args.max_folds)
    print(_table(osr, ["method", "held_out", "folds", "auroc", "fpr_at_95tpr",
                       "novelty_method"]))
    if args.out:
        from terrain_env.utils.files import write_json

        write_json(os.path.join(args.out, "calibration.json"), cal)
        write_json(os.path.join(args.out, "open_set.json"), osr)
    print(json.dumps({"seeds": {"random_state": 0, "fold_seed": 21}}))


if __name__ == "__main__":
    main()
