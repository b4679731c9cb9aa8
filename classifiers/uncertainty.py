"""Protocols for beliefs that know what they don't know, on any dataset in BorealTC's layout
or any :class:`~classifiers.data.Dataset` (a simulated one from ``classifiers.data.load_dataset``:
runs that cross terrains are cut into windows on one terrain and folded by run).

* :func:`calibration_eval`: per method, ECE (15 bins), Brier and NLL on run-held-out test folds,
  before and after calibration (fitted on held-out training runs, never on the test fold).
* :func:`open_set`: leave one class out: train without it, then score how well
  ``novelty_score`` tells its test windows from the known classes' test windows (AUROC, FPR at
  95 % TPR), for every held-out class, per window and, with ``horizon_s``, averaged over the
  last ``horizon_s`` seconds of each run (``classifiers.novelty.running_mean``).

``terrain-env evaluate --open-set`` / ``--calibration KIND`` prints them
(:func:`format_open_set`, :func:`format_calibration`);
``python -m classifiers.uncertainty --root PATH [--methods ...] [--out DIR]`` prints both
tables as the results pages quote them.
"""

from __future__ import annotations

import argparse
import json
import math
import numbers
import os
from collections.abc import Sequence

import numpy as np

import classifiers
from classifiers import borealtc
from classifiers.calibration import calibration_metrics, ece_interval
from classifiers.data import Dataset, group_kfold, load_dataset, make_windows
from classifiers.novelty import auroc, check_novelty_method, fpr_at_tpr, running_mean

FAST_METHODS = ("svm-fft", "rf-tdf", "sarcevic2023", "bai2019")


def open_data(data: Dataset | str | os.PathLike) -> Dataset:
    """A Dataset as it is; a file: ``load_dataset`` (HDF5); a folder: BorealTC's layout."""
    if isinstance(data, Dataset):
        return data
    if os.path.isfile(data):
        return load_dataset(data)
    return borealtc.load_borealtc(data, missing="skip")


def method_params(name: str) -> dict:
    """The parameters the BorealTC protocols give method ``name`` (``BOREALTC_METHODS``)."""
    from classifiers.evaluate import BOREALTC_METHODS

    return dict(BOREALTC_METHODS.get(name, {}))


def present_classes(data: Dataset) -> tuple[str, ...]:
    """The classes that label at least one sample of ``data``, in ``data.classes`` order."""
    seen = set(np.unique(np.concatenate([np.asarray(r["terrain"]).ravel()
                                         for r in data.runs])).tolist())
    return tuple(c for k, c in enumerate(data.classes) if k in seen)


def run_folds(data: Dataset, n_splits: int = 5, fold_seed: int = 21,
              max_folds: int | None = None, window_s: float = borealtc.PAPER_WINDOW_S,
              hop_s: float = borealtc.PAPER_HOP_S) -> list[tuple]:
    """Run-held-out folds ``(X_train, y_train, X_test, y_test, g_train, g_test)``.

    Runs on one terrain each (BorealTC's layout): ``borealtc.folds`` (each class's runs dealt
    round the folds). Runs that cross terrains (a simulated course): windows lying on one
    terrain (``make_windows``), runs shuffled into ``n_splits`` folds (``group_kfold``).
    """
    if isinstance(max_folds, bool) or not (max_folds is None or (
            isinstance(max_folds, int | np.integer) and 1 <= max_folds <= n_splits)):
        raise ValueError(f"max_folds must be None or an integer in [1, n_splits={n_splits}], "
                         f"got {max_folds!r}")
    rate = data.sample_rate_hz
    for name, value in (("window_s", window_s), ("hop_s", hop_s)):
        if isinstance(value, bool) or not (isinstance(value, numbers.Real) and
                                           math.isfinite(value) and
                round(value * rate) >= 1):
            raise ValueError(f"{name} must be at least one sample ({1 / rate:g} s at "
                             f"{rate:g} Hz), got {value!r}")
    if all(len(np.unique(r["terrain"])) == 1 for r in data.runs):
        return list(borealtc.folds(data, "run", window_s, hop_s, n_splits, fold_seed,
                                   return_groups="run"))[:max_folds]
    w = make_windows(data, window_s, hop_s)
    return [(w.X[tr], w.y[tr], w.X[te], w.y[te], w.groups[tr], w.groups[te])
            for tr, te in group_kfold(w.groups, n_splits, fold_seed)][:max_folds]


def _window_classes(data: Dataset, splits: list[tuple]) -> list[str]:
    """The classes of the windows (every window is in the first fold's train or test)."""
    Xtr, ytr, Xte, yte, *_ = splits[0]
    seen = set(np.unique(np.concatenate([ytr, yte])).tolist())
    return [c for c in data.classes if c in seen]


def _fit_kwargs(cv: int | None) -> dict:
    return {} if cv is None else {"cv": cv}


def calibration_eval(data: Dataset | str | os.PathLike, methods: Sequence[str] = FAST_METHODS,
                     calibration: str | Sequence[str] = "temperature", n_splits: int = 5,
                     max_folds: int | None = None, random_state: int = 0, fold_seed: int = 21,
                     params: dict[str, dict] | None = None, cv: int | None = None,
                     window_s: float = borealtc.PAPER_WINDOW_S,
                     hop_s: float = borealtc.PAPER_HOP_S) -> list[dict]:
    """Per method and calibration map: accuracy and ECE (15 bins), Brier and NLL before and
    after calibration on run-held-out test folds of ``window_s``-second windows every
    ``hop_s`` seconds: the mean over folds (``ece_raw``, ``ece_calibrated``, ...) and over the
    pooled test windows of every fold (``..._pooled``).

    The map is fitted on a held-out share of the training runs (the model on the rest), or
    with ``cv=k`` cross-fitted on k folds of them (the model on every training window). One
    fit per fold serves every map in ``calibration`` (a name or a list): the uncalibrated
    model is the same fitted model without its map.
    """
    from classifiers.calibration import CALIBRATIONS

    kinds = [calibration] if isinstance(calibration, str) else list(calibration)
    bad = [k for k in kinds if k not in CALIBRATIONS]
    if bad or not kinds:
        raise ValueError(f"calibration must be one or more of {list(CALIBRATIONS)}, got "
                         f"{calibration!r}")
    data = open_data(data)
    splits = run_folds(data, n_splits, fold_seed, max_folds, window_s, hop_s)
    for f, (_, ytr, _, yte, _, _) in enumerate(splits):
        unseen = sorted(set(np.unique(yte).tolist()) - set(np.unique(ytr).tolist()))
        if unseen or len(np.unique(ytr)) < 2:
            raise ValueError(f"fold {f + 1} of {n_splits}: the training runs must hold at least 2 "
                             f"classes and every test class (test classes without training "
                             f"windows: {unseen}); use fewer folds or more runs")
    rows = []
    for name in methods:
        kw = {**method_params(name), **(params or {}).get(name, {})}
        per_fold: dict = {k: [] for k in [None, *kinds]}
        pooled: dict = {k: [] for k in [None, *kinds]}
        chosen: dict = {k: [] for k in kinds}  # the map each fold's fit ended with
        truth, runs = [], []
        for Xtr, ytr, Xte, yte, gtr, gte in splits:
            clf = classifiers.make(name, sample_rate_hz=data.sample_rate_hz,
                                   channels=data.channels, random_state=random_state, **kw)
            clf.fit(Xtr, ytr, calibration=kinds[0], groups=gtr, **_fit_kwargs(cv))
            idx = np.searchsorted(clf.classes_, yte)
            truth.append(idx)
            runs.append(np.asarray(gte))
            for kind in [None, *kinds]:
                p = clf._recalibrate(kind).predict_proba(Xte)
                if kind is not None:
                    chosen[kind].append(clf.calibration_)
                m = calibration_metrics(p, idx, n_bins=15)
                m["accuracy"] = float(np.mean(p.argmax(1) == idx))
                per_fold[kind].append(m)
                pooled[kind].append(p)
        y_all, g_all = np.concatenate(truth), np.concatenate(runs)
        raw_pool = calibration_metrics(np.concatenate(pooled[None]), y_all, n_bins=15)
        raw_ci = ece_interval(np.concatenate(pooled[None]), y_all, g_all, seed=random_state)
        for kind in kinds:
            row = {"method": name, "calibration": kind, "cv": cv, "folds": len(splits),
                   "chosen": chosen[kind]}
            cal_pool = calibration_metrics(np.concatenate(pooled[kind]), y_all, n_bins=15)
            for key in ("accuracy", "ece", "brier", "nll"):
                row[f"{key}_raw"] = float(np.mean([m[key] for m in per_fold[None]]))
                row[f"{key}_calibrated"] = float(np.mean([m[key] for m in per_fold[kind]]))
            for key in ("ece", "brier", "nll"):
                row[f"{key}_raw_pooled"] = float(raw_pool[key])
                row[f"{key}_calibrated_pooled"] = float(cal_pool[key])
            row["ece_raw_pooled_ci"] = list(raw_ci)
            row["ece_calibrated_pooled_ci"] = list(ece_interval(
                np.concatenate(pooled[kind]), y_all, g_all, seed=random_state))
            rows.append(row)
    return rows


def open_set(data: Dataset | str | os.PathLike, methods: Sequence[str] = FAST_METHODS,
             n_splits: int = 5, max_folds: int | None = None, random_state: int = 0,
             fold_seed: int = 21, params: dict[str, dict] | None = None,
             window_s: float = borealtc.PAPER_WINDOW_S,
             hop_s: float = borealtc.PAPER_HOP_S,
             novelty: str | Sequence[str] | None = None,
             horizon_s: float | None = None) -> list[dict]:
    """Leave-one-class-out: one row per (method, held-out class) with the AUROC and the FPR at
    95 % TPR of ``novelty_score``, over run-held-out folds (the held-out class's test windows
    against the known classes' test windows).

    ``novelty``: the score(s) every method fits (``classifiers.novelty.NOVELTY_METHODS``, one
    name or a list: one row each, from the same fitted classifier; None: each method's
    default). ``horizon_s``: also the AUROC and FPR of the score averaged over
    the windows of the last ``horizon_s`` seconds of each test run (``auroc_horizon``,
    ``fpr_at_95tpr_horizon``), the evidence a filter accumulates before it decides.

    Needs at least 3 classes (2 known ones to train on). A fold whose test runs lack the
    held-out class or every known class does not count for that class (``row["folds"]``);
    a class with no such fold is a ValueError, raised before any fit.
    """
    scores = [None] if novelty is None else \
        [check_novelty_method(n) for n in ([novelty] if isinstance(novelty, str) else novelty)]
    if not scores:
        raise ValueError("novelty must be None, a name or a non-empty list of names")
    n_avg = 1
    if horizon_s is not None:
        _check_horizon(horizon_s, hop_s)
        n_avg = int(round(horizon_s / hop_s))
    data = open_data(data)
    splits = run_folds(data, n_splits, fold_seed, max_folds, window_s, hop_s)
    classes = _window_classes(data, splits)
    if len(classes) < 3:
        raise ValueError(f"the open-set protocol needs at least 3 classes (one held out, at "
                         f"least 2 known to train on); the windows have {len(classes)}: "
                         f"{classes}")
    usable = {}
    for novel in classes:
        usable[novel] = [s for s in splits if np.any(s[3] == novel) and np.any(s[3] != novel)
                         and len(np.unique(s[1][s[1] != novel])) >= 2]
        if not usable[novel]:
            raise ValueError(f"held-out class {novel!r}: no fold has test windows of it and of "
                             f"a known class with 2 known classes to train on; use fewer folds "
                             f"or more runs")
    rows = []
    for name in methods:
        kw = {**method_params(name), **(params or {}).get(name, {})}
        for novel in classes:
            got: dict = {}  # novelty method -> [(auroc, fpr, auroc over horizon, fpr), ...]
            for Xtr, ytr, Xte, yte, gtr, gte in usable[novel]:
                keep = ytr != novel
                clf = classifiers.make(name, sample_rate_hz=data.sample_rate_hz,
                                       channels=data.channels, random_state=random_state, **kw)
                clf.fit(Xtr[keep], ytr[keep], groups=gtr[keep], novelty=scores[0])
                for k, method in enumerate(scores):
                    if k:  # the same classifier, another score
                        clf.refit_novelty(Xtr[keep], ytr[keep], groups=gtr[keep],
                                          novelty=method)
                    s = clf.novelty_score(Xte)
                    new = yte == novel
                    m = [auroc(s[~new], s[new]), fpr_at_tpr(s[~new], s[new], 0.95)]
                    if horizon_s is not None:
                        sh = running_mean(s, gte, n_avg)
                        m += [auroc(sh[~new], sh[new]), fpr_at_tpr(sh[~new], sh[new], 0.95)]
                    got.setdefault(clf.novelty_method_, []).append(m)
            for method, per_fold in got.items():
                rows.append(_open_set_row(name, novel, method, per_fold, horizon_s))
    return rows


#: input channels of the methods' feature-space novelty (``open_set_inputs``): the IMU ones of
#: rf-tdf, tdf-svm, svm-fft and sarcevic2023, and bai2019's acceleration axes
NOVELTY_INPUTS: dict[str, tuple[str, ...] | None] = {
    "imu": None, "acc": ("acc_x", "acc_y", "acc_z")}


def open_set_inputs(data: Dataset | str | os.PathLike,
                    novelty: Sequence[str] = ("class-gaussian", "mahalanobis"),
                    inputs: dict[str, Sequence[str] | None] | None = None, n_splits: int = 5,
                    max_folds: int | None = None, fold_seed: int = 21,
                    window_s: float = borealtc.PAPER_WINDOW_S,
                    hop_s: float = borealtc.PAPER_HOP_S,
                    horizon_s: float | Sequence[float] | None = None) -> list[dict]:
    """:func:`open_set` for the feature-space scores alone, without fitting a classifier: they
    read the windows of the method's input channels, never its weights, so one feature pass
    per channel set serves every fold and held-out class. One row per (``inputs`` name,
    novelty, held-out class, horizon); the novelty model is fitted on every training window
    of the known classes (``open_set`` holds a quarter of the runs out for the threshold, so
    its AUROC can differ a little). ``mahalanobis`` scores the generic ``window_features``
    (what every method but ``sarcevic2023`` feeds it). ``horizon_s``: one horizon or several
    (the windows scored once, a row per horizon)."""
    from classifiers.novelty import NOVELTY_MODELS, spectral_features, window_features

    scores = [check_novelty_method(n) for n in novelty]
    if not scores or "max_softmax" in scores:
        raise ValueError(f"novelty must name feature-space scores {sorted(NOVELTY_MODELS)}; "
                         f"max_softmax needs a fitted classifier (open_set), got {novelty!r}")
    horizons = [None] if horizon_s is None else \
        [horizon_s] if isinstance(horizon_s, numbers.Real) else list(horizon_s)
    for h in horizons:
        _check_horizon(h, hop_s)
    if not horizons:
        raise ValueError("horizon_s must be None, a number of seconds or a non-empty list of them")
    data = open_data(data)
    splits = run_folds(data, n_splits, fold_seed, max_folds, window_s, hop_s)
    rows = []
    for where, channels in (NOVELTY_INPUTS if inputs is None else inputs).items():
        cols = list(range(len(data.channels))) if channels is None else \
            [list(data.channels).index(c) for c in channels]
        feats = {"class-gaussian": spectral_features, "mahalanobis": window_features}
        per_fold = [({k: feats[k](Xtr[..., cols]) for k in scores}, ytr,
                     {k: feats[k](Xte[..., cols]) for k in scores}, yte, gte)
                    for Xtr, ytr, Xte, yte, _, gte in splits]
        for novel in _window_classes(data, splits):
            for method in scores:
                got: list[list[list[float]]] = [[] for _ in horizons]
                for Ftr, ytr, Fte, yte, gte in per_fold:
                    if not np.any(yte == novel) or np.all(yte == novel):
                        continue
                    keep = ytr != novel
                    s = NOVELTY_MODELS[method]().fit(Ftr[method][keep], ytr[keep]) \
                        .score(Fte[method])
                    new = yte == novel
                    one = [auroc(s[~new], s[new]), fpr_at_tpr(s[~new], s[new], 0.95)]
                    for k, h in enumerate(horizons):
                        sh = running_mean(s, gte, 1 if h is None else
                                          max(1, int(round(h / hop_s))))
                        got[k].append(one + [auroc(sh[~new], sh[new]),
                                             fpr_at_tpr(sh[~new], sh[new], 0.95)])
                rows += [_open_set_row(where, novel, method, g, h)
                         for g, h in zip(got, horizons, strict=True)]
    return rows


def _check_horizon(horizon_s, hop_s: float) -> None:
    if horizon_s is not None and (isinstance(horizon_s, bool) or not (
            isinstance(horizon_s, numbers.Real) and math.isfinite(horizon_s) and
            horizon_s >= hop_s)):
        raise ValueError(f"horizon_s must be None or at least one hop ({hop_s:g} s), got "
                         f"{horizon_s!r}")


def _open_set_row(method: str, novel, novelty_method: str, per_fold: list,
                  horizon_s: float | None) -> dict:
    """One open-set row: fold means of [AUROC, FPR@95%TPR (, the same over the horizon)]."""
    mean = np.mean(per_fold, axis=0)
    row = {"method": method, "held_out": str(novel), "folds": len(per_fold),
           "auroc": float(mean[0]), "fpr_at_95tpr": float(mean[1]),
           "novelty_method": novelty_method}
    if horizon_s is not None:
        row.update(horizon_s=float(horizon_s), auroc_horizon=float(mean[2]),
                   fpr_at_95tpr_horizon=float(mean[3]))
    return row


def open_set_means(rows: list[dict]) -> list[dict]:
    """Per method and novelty score, the mean over held-out classes of :func:`open_set`'s
    AUROC and FPR."""
    out = []
    for method, score in dict.fromkeys((r["method"], r["novelty_method"]) for r in rows):
        mine = [r for r in rows if r["method"] == method and r["novelty_method"] == score]
        keys = ["auroc", "fpr_at_95tpr"] + (["auroc_horizon", "fpr_at_95tpr_horizon"]
                                            if all("auroc_horizon" in r for r in mine) else [])
        out.append({"method": method, "novelty_method": score, "classes": len(mine),
                    **{k: float(np.mean([r[k] for r in mine])) for k in keys}})
    return out


def format_open_set(rows: list[dict]) -> str:
    """Markdown table of :func:`open_set` rows, each method's rows followed by their mean (with
    the ``horizon_s`` columns when every row has them)."""
    horizon = bool(rows) and all("auroc_horizon" in r for r in rows)
    extra = f" AUROC, {rows[0]['horizon_s']:g} s mean | FPR, {rows[0]['horizon_s']:g} s mean |" \
        if horizon else ""
    lines = ["| method | held out | folds | AUROC | FPR at 95 % TPR |" + extra +
             " novelty score |", "| --- " * (6 + 2 * horizon) + "|"]

    def cells(r: dict) -> str:
        out = f"{r['auroc']:.3f} | {r['fpr_at_95tpr']:.3f} |"
        if horizon:
            out += f" {r['auroc_horizon']:.3f} | {r['fpr_at_95tpr_horizon']:.3f} |"
        return out

    for mean in open_set_means(rows):
        method, score = mean["method"], mean["novelty_method"]
        for r in (r for r in rows if r["method"] == method and r["novelty_method"] == score):
            lines.append(f"| {method} | {r['held_out']} | {r['folds']} | {cells(r)} "
                         f"{score} |")
        lines.append(f"| {method} | *mean of {mean['classes']}* | | {cells(mean)} {score} |")
    return "\n".join(lines)


def format_calibration(rows: list[dict]) -> str:
    """Markdown table of :func:`calibration_eval` rows: each metric before -> after (``auto``:
    with the map each fold chose)."""
    lines = ["| method | calibration | folds | accuracy | ECE (15 bins) | ECE, pooled folds "
             "[95 % over runs] | Brier | NLL |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        how = r["calibration"] + (f" ({r['cv']}-fold cross-fit)" if r.get("cv") else "")
        if r["calibration"] == "auto" and r.get("chosen"):
            how += ": " + ", ".join(r["chosen"])
        cells = [f"{r[f'{k}_raw']:.3f} -> {r[f'{k}_calibrated']:.3f}"
                 for k in ("accuracy", "ece")]
        if "ece_raw_pooled" in r:
            ci = (f" [{r['ece_calibrated_pooled_ci'][0]:.3f}, "
                  f"{r['ece_calibrated_pooled_ci'][1]:.3f}]" if "ece_calibrated_pooled_ci" in r
                  else "")
            cells.append(f"{r['ece_raw_pooled']:.3f} -> {r['ece_calibrated_pooled']:.3f}{ci}")
        else:
            cells.append("-")
        cells += [f"{r[f'{k}_raw']:.3f} -> {r[f'{k}_calibrated']:.3f}" for k in ("brier", "nll")]
        lines.append(f"| {r['method']} | {how} | {r['folds']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def format_horizons(rows: list[dict]) -> str:
    """Markdown table of :func:`open_set_inputs` rows over several horizons: per inputs and
    novelty score, the mean over held-out classes of AUROC / FPR at 95 % TPR, per window and
    per horizon."""
    hs = sorted({r["horizon_s"] for r in rows})
    lines = ["| inputs | novelty score | per window | " +
             " | ".join(f"{h:g} s mean" for h in hs) + " |", "| --- " * (3 + len(hs)) + "|"]
    for where, score in dict.fromkeys((r["method"], r["novelty_method"]) for r in rows):
        mine = [r for r in rows if r["method"] == where and r["novelty_method"] == score]
        first = [r for r in mine if r["horizon_s"] == hs[0]]
        cells = [f"{np.mean([r['auroc'] for r in first]):.3f} / "
                 f"{np.mean([r['fpr_at_95tpr'] for r in first]):.3f}"]
        for h in hs:
            at = [r for r in mine if r["horizon_s"] == h]
            cells.append(f"{np.mean([r['auroc_horizon'] for r in at]):.3f} / "
                         f"{np.mean([r['fpr_at_95tpr_horizon'] for r in at]):.3f}")
        lines.append(f"| {where} | {score} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _horizons(text: str) -> tuple[float, ...]:
    try:
        out = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        out = ()
    if not out or not all(math.isfinite(h) and 0 < h <= 600 for h in out):
        raise argparse.ArgumentTypeError(f"expected comma-separated seconds in (0, 600], got "
                                         f"{text!r}")
    return out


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
    ap.add_argument("--novelty-only", action="store_true",
                    help="only the feature-space open-set table (open_set_inputs, no "
                         "classifier fitted), with the score averaged over each --horizons")
    ap.add_argument("--horizons", type=_horizons, default=(5.0,), metavar="S,S,...",
                    help="--novelty-only: seconds of evidence averaged (default 5); several "
                         "print one table each and a table of the means by horizon")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    data = open_data(args.root)
    if args.novelty_only:
        rows = open_set_inputs(data, max_folds=args.max_folds, horizon_s=args.horizons)
        for h in args.horizons:
            print(format_open_set([r for r in rows if r["horizon_s"] == h]) + "\n")
        if len(args.horizons) > 1:
            print(format_horizons(rows))
        if args.out:
            from terrain_env.utils.files import write_json

            write_json(os.path.join(args.out, "open_set_inputs.json"), rows)
        return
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
