"""Cross-fitted calibration against an ensemble of the cross-fitting models, on BorealTC.

``fit(..., cv=3)`` (the library's way) fits the map on the out-of-fold outputs of three fold
models and applies it to one model fitted on every training run. scikit-learn's
``CalibratedClassifierCV(ensemble=True)`` keeps the fold models instead and averages their
calibrated outputs, so each map is applied to the model it was fitted on. Per run-held-out
test fold (``--folds``, numbered from 1; the 5 folds of ``evaluate --dataset borealtc``), ECE
(15 bins) and NLL of: ``cross`` (the library's), ``ens_own`` (each fold model through the map
fitted on its own held-out runs, averaged) and ``ens_pool`` (each through the map fitted on
every out-of-fold output, averaged).

    python examples/calibration_ensemble.py PATH/TO/borealtc --method svm-fft --folds 3,4
"""

from __future__ import annotations

import argparse

import numpy as np

KINDS = ("none", "temperature", "temperature-floor", "isotonic", "auto")


def main(argv: list[str] | None = None) -> None:
    from sklearn.base import clone

    import classifiers
    from classifiers.base import cv_folds
    from classifiers.calibration import calibration_metrics, fit_calibrator
    from classifiers.uncertainty import method_params, open_data, run_folds

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", help="BorealTC's folder")
    ap.add_argument("--method", default="svm-fft", help="classifier (default svm-fft)")
    ap.add_argument("--folds", default="3,4", help="test folds, from 1 (default 3,4)")
    args = ap.parse_args(argv)

    data = open_data(args.root)
    splits = run_folds(data)  # the 5 folds of evaluate --dataset borealtc
    print("| fold | map | cross ECE / NLL | ens_own ECE / NLL | ens_pool ECE / NLL |")
    print("| --- | --- | --- | --- | --- |")
    for f in (int(k) for k in args.folds.split(",")):
        Xtr, ytr, Xte, yte, gtr, _ = splits[f - 1]
        base = classifiers.make(args.method, sample_rate_hz=data.sample_rate_hz,
                                channels=data.channels, random_state=0,
                                **method_params(args.method))
        classes = np.unique(ytr)
        t_tr, t_te = np.searchsorted(classes, ytr), np.searchsorted(classes, yte)
        oof = np.empty((len(ytr), len(classes)))
        members = []  # (held-out indices, test outputs) of each fold model
        for held in cv_folds(ytr, gtr, 3, False, 0):  # the folds fit(..., cv=3) uses
            m = clone(base).fit(Xtr[np.setdiff1d(np.arange(len(ytr)), held)],
                                ytr[np.setdiff1d(np.arange(len(ytr)), held)])
            oof[held] = m.predict_proba(Xtr[held])
            members.append((held, m.predict_proba(Xte)))
        p_final = clone(base).fit(Xtr, ytr).predict_proba(Xte)
        for kind in KINDS:
            def cal(p_fit, y_fit, g_fit, p, kind=kind):
                return p if kind == "none" else fit_calibrator(kind, p_fit, y_fit, False,
                                                               g_fit)(p)
            outs = {
                "cross": cal(oof, t_tr, gtr, p_final),
                "ens_own": np.mean([cal(oof[h], t_tr[h], gtr[h], p) for h, p in members], 0),
                "ens_pool": np.mean([cal(oof, t_tr, gtr, p) for _, p in members], 0)}
            cells = []
            for p in outs.values():
                m = calibration_metrics(p, t_te, n_bins=15)
                cells.append(f"{m['ece']:.3f} / {m['nll']:.3f}")
            print(f"| {f} | {kind} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
