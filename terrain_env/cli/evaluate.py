"""``terrain-env evaluate``: score a saved classifier on every run of a dataset, every method
under the BorealTC protocols on a dataset in BorealTC's layout, or the uncertainty protocols
(open set, calibration) of named methods on either kind of dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_force,
    add_seed,
    check_paths,
    float_upto,
    fold_count,
    int_upto,
    json_object,
    require_file,
)
from terrain_env.utils.limits import MAX_WINDOW_S

DESCRIPTION = """\
Score a saved classifier (--model) on every run of a dataset (all held out: e.g. runs
collected with other seeds or on another course): accuracy, per-class accuracy, confusion
matrix, expected calibration error (ECE, 10 and 15 bins), Brier score and negative
log-likelihood (NLL); --reliability draws its reliability diagram (15 bins, PNG).

With --dataset borealtc: fit and score named methods on real recordings in BorealTC's layout
(--root: <root>/<CLASS>/imu_N.csv[.gz] with pro_N.csv[.gz] beside them), 5 folds, under the
run-held-out protocol (no run in train and test) or the dataset paper's 5 s-block protocol
(leaks between neighbouring blocks), IMU only or IMU + motor (currents and wheel speeds held
on the IMU clock). Prints the table with the paper's figures beside it. Incomplete runs are
skipped with a warning.

--open-set and --calibration run the uncertainty protocols instead of that table, on
--dataset borealtc or on an HDF5 dataset (no --model: they fit the --methods), over
run-held-out folds (BorealTC: IMU only): --open-set leaves each class out in turn (at least 3
classes), trains without it and scores how well novelty_score tells its test windows from the
known classes' (AUROC, FPR at 95 % TPR; one row per method, novelty score and held-out class,
then their mean; --novelty picks the scores, --novelty-horizon S adds the score averaged over
the last S seconds of each run); --calibration KIND [KIND ...] prints ECE (15 bins), Brier and
NLL before and after calibrating with each KIND on held-out training runs (--cv K: cross-fitted
on K folds of them), per fold and over the pooled test windows of every fold (with a 95 %
interval over the test runs). Both options together print both tables."""

DATASET_PROTOCOLS = ("run", "block")  # classifiers.borealtc.PROTOCOLS (no heavy import here)
CHANNEL_SETS = ("imu", "imu+motor")  # classifiers.evaluate.CHANNEL_SETS
CALIBRATIONS = ("temperature", "temperature-floor", "isotonic", "auto")  # classifiers.calibration
NOVELTY_METHODS = ("class-gaussian", "mahalanobis", "max_softmax")  # classifiers.novelty
UNCERTAINTY_METHODS = ("svm-fft", "rf-tdf", "sarcevic2023", "bai2019")  # uncertainty.FAST_METHODS
FOLD_SEED = 21  # the seed of the folds (the BorealTC paper's)
#: default window (s) of the fitted methods on an HDF5 dataset (as ``terrain-env train``)
HDF5_WINDOW_S = 1.0

EXAMPLES = (
    "terrain-env evaluate --model runs/models/rover.safetensors --dataset runs/data/other.h5 "
    "--out runs/models/rover_on_other.json --reliability runs/models/rover_on_other.png",
    "terrain-env evaluate --dataset borealtc --root data/borealtc --protocol block "
    "--channels imu imu+motor --methods svm-fft tcn",
    "terrain-env evaluate --dataset borealtc --root data/borealtc --open-set --calibration "
    "temperature --methods rf-tdf svm-fft --out runs/borealtc_uncertainty.json",
    "# --open-set on a simulated dataset: --dataset runs/data/rover.h5 --open-set --folds 3",
)


def png_path(text: str) -> str:
    if not text.lower().endswith(".png") or text.endswith(("/", "\\")):
        raise argparse.ArgumentTypeError(f"expected a file path ending in .png, got {text!r}")
    return text


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "evaluate", run, "score a saved classifier on a dataset (all runs)",
                    DESCRIPTION, EXAMPLES, parents)
    p.add_argument("--model", default=None,
                   help="model file from 'terrain-env train' (needed unless --dataset borealtc, "
                        "--open-set or --calibration)")
    p.add_argument("--dataset", required=True,
                   help="HDF5 dataset from 'terrain-env collect', or 'borealtc' with --root")
    p.add_argument("--hop-s", type=float_upto(MAX_WINDOW_S), default=None,
                   help="hop between windows (s); default 0.05, or 0.1 (the paper's) for borealtc")
    p.add_argument("--out", default=None, help="JSON report to write (default: print only)")
    p.add_argument("--reliability", type=png_path, default=None, metavar="PATH.png",
                   help="with --model: draw the reliability diagram (15 bins) to this PNG "
                        "(default: none)")
    add_force(p)
    f = p.add_argument_group("fitted methods (--dataset borealtc, --open-set, --calibration)")
    f.add_argument("--methods", nargs="+", default=None,
                   help="registered method names (default: those of "
                        "classifiers.evaluate.BOREALTC_METHODS, with their parameters; with "
                        f"--open-set or --calibration: {' '.join(UNCERTAINTY_METHODS)})")
    f.add_argument("--params", type=json_object, default={}, metavar="JSON",
                   help="per-method parameters over those of BOREALTC_METHODS, e.g. "
                        "'{\"rf-tdf\": {\"n_estimators\": 50}}'")
    f.add_argument("--window-s", type=float_upto(MAX_WINDOW_S), default=None,
                   help=f"window length (s); default 1.7 (the paper's) for borealtc, "
                        f"{HDF5_WINDOW_S} (as terrain-env train) for an HDF5 dataset")
    f.add_argument("--folds", type=fold_count, default=5,
                   help="number of folds (each class needs that many runs, or blocks)")
    f.add_argument("--max-folds", type=int_upto(100), default=None,
                   help="stop after this many folds (default: all)")
    add_seed(f, f"seed of every model (the folds keep the paper's seed {FOLD_SEED})")
    g = p.add_argument_group("borealtc (with --dataset borealtc)")
    g.add_argument("--root", default=None, help="folder in BorealTC's layout")
    g.add_argument("--protocol", nargs="+", choices=DATASET_PROTOCOLS, default=["run"],
                   help="run: folds over runs; block: the paper's 5 s blocks")
    g.add_argument("--channels", nargs="+", choices=CHANNEL_SETS, default=["imu"],
                   help="inputs of every method")
    g.add_argument("--classes", nargs="+", default=None,
                   help="class folders to read (default: every folder)")
    g.add_argument("--no-tune", action="store_true",
                   help="fixed parameters only: skip the per-fold inner-split grids of "
                        "classifiers.evaluate.BOREALTC_TUNING (tcn's epochs)")
    u = p.add_argument_group("uncertainty (--dataset borealtc or an HDF5 dataset, no --model)")
    u.add_argument("--open-set", action="store_true",
                   help="leave one class out: AUROC and FPR at 95 %% TPR of novelty_score per "
                        "method and held-out class (needs 3 or more classes)")
    u.add_argument("--novelty", nargs="+", choices=NOVELTY_METHODS, default=None,
                   metavar="SCORE",
                   help=f"with --open-set: the novelty scores to compare, each fitted on the "
                        f"same classifiers ({', '.join(NOVELTY_METHODS)}; default: each "
                        f"method's own, class-gaussian for the window classifiers)")
    u.add_argument("--novelty-horizon", type=float_upto(600.0), default=None, metavar="S",
                   help="with --open-set: also AUROC and FPR of the score averaged over the "
                        "last S seconds of each test run (what a filter accumulates)")
    u.add_argument("--calibration", nargs="+", choices=CALIBRATIONS, default=None,
                   metavar="KIND",
                   help=f"ECE (15 bins), Brier and NLL before and after these calibrations "
                        f"(one fit per fold serves them all; {', '.join(CALIBRATIONS)})")
    u.add_argument("--cv", type=fold_count, default=None, metavar="K",
                   help="with --calibration: cross-fit the map on K folds of the training runs "
                        "instead of a held-out share (default: held-out share)")


def run(args: argparse.Namespace) -> Outcome:
    for flag, value in (("--novelty", args.novelty), ("--novelty-horizon", args.novelty_horizon)):
        if value is not None and not args.open_set:
            raise ValueError(f"{flag} sets the open-set protocol's score: give --open-set "
                             f"with it")
    if args.cv is not None and args.calibration is None:
        raise ValueError(f"--cv {args.cv} cross-fits the calibration map: give --calibration "
                         f"{'|'.join(CALIBRATIONS)} with it")
    if args.open_set or args.calibration is not None:
        return _run_uncertainty(args)
    if args.reliability is not None and args.model is None:
        raise ValueError("--reliability draws a saved --model's reliability diagram: give "
                         "--model, or drop --reliability")
    if args.dataset == "borealtc":
        return _run_borealtc(args)
    from terrain_env.experiments.train_classifier import evaluate, evaluate_outputs

    if args.model is None:
        raise ValueError("--model is needed to score an HDF5 dataset (or use --dataset "
                         "borealtc --root PATH, --open-set or --calibration)")
    for option, value in (("--window-s", args.window_s), ("--params", args.params or None)):
        if value is not None:
            raise ValueError(f"{option} is for fitted methods; a saved --model keeps its own "
                             f"window and parameters")
    require_file(args.model, "--model")
    require_file(args.dataset, "--dataset")
    outputs = evaluate_outputs(args.out, args.reliability, ("--out", "--reliability"))
    beside = args.out if args.out is not None else args.reliability
    if outputs:
        check_paths(args, outputs, {"--model": args.model, "--dataset": args.dataset},
                    record_beside=beside)
    hop_s = 0.05 if args.hop_s is None else args.hop_s
    rep = evaluate(args.model, args.dataset, hop_s, args.out, force=args.force,
                   reliability=args.reliability)
    per = ", ".join(f"{k} {v:.2f}" for k, v in rep["per_class_accuracy"].items())
    print(f"accuracy {rep['accuracy']:.4f} (n={rep['n']}), ECE {rep['ece']:.3f} (10 bins), "
          f"ECE {rep['ece_15']:.3f} (15 bins), Brier {rep['brier']:.3f}, NLL {rep['nll']:.3f}; "
          f"{per}")
    if not outputs:
        return Outcome({})
    return Outcome({}, [o.path for o in outputs], Path(beside))


def _methods(args: argparse.Namespace, default) -> tuple[list[str], dict[str, dict]]:
    """``--methods`` (known names) and ``--params`` (checked against them) before any work."""
    import classifiers
    from classifiers.evaluate import BOREALTC_METHODS

    methods = list(default) if args.methods is None else args.methods
    unknown = [m for m in methods if m not in classifiers.available()]
    if unknown:
        raise ValueError(f"--methods: unknown {unknown}; available: {classifiers.available()}")
    extra = [m for m in args.params if m not in methods]
    if extra:
        raise ValueError(f"--params: {extra} are not among the --methods {methods}")
    for name, params in args.params.items():
        if not isinstance(params, dict):
            raise ValueError(f"--params: the value of {name!r} must be a JSON object of its "
                             f"parameters, got {params!r}")
        allowed = classifiers.get_class(name)._get_param_names()
        bad = sorted(set(params) - set(allowed))
        if bad:
            raise ValueError(f"--params: {name} has no parameter {bad}; it takes {allowed}")
    return methods, {m: {**BOREALTC_METHODS.get(m, {}), **args.params.get(m, {})}
                     for m in methods}


def _check_folds(args: argparse.Namespace) -> None:
    if args.max_folds is not None and args.max_folds > args.folds:
        raise ValueError(f"--max-folds {args.max_folds} is more than --folds {args.folds}")


def _run_borealtc(args: argparse.Namespace) -> Outcome:
    """Every method x protocol x channel set on the folder ``--root``; the table, the JSON."""
    if args.root is None or not Path(args.root).is_dir():
        raise FileNotFoundError(f"--dataset borealtc needs --root, a folder in BorealTC's "
                                f"layout; got {args.root!r}")
    if args.model is not None:
        raise ValueError("--model scores a saved classifier on an HDF5 dataset; --dataset "
                         "borealtc fits the --methods itself")
    from classifiers.evaluate import (
        BOREALTC_METHODS,
        BOREALTC_TUNING,
        evaluate_borealtc,
        format_comparison,
        format_table,
    )

    _, methods = _methods(args, BOREALTC_METHODS)
    if args.out is not None:
        from terrain_env.utils.outputs import Output

        check_paths(args, [Output(args.out, "json")], {"--root": args.root},
                    record_beside=args.out)
    _check_folds(args)
    hop_s = 0.1 if args.hop_s is None else args.hop_s
    window = {} if args.window_s is None else {"window_s": args.window_s}
    rows = []
    for protocol in args.protocol:
        for channels in args.channels:
            rows += evaluate_borealtc(args.root, methods, protocol, channels, args.classes,
                                      hop_s=hop_s, n_splits=args.folds,
                                      max_folds=args.max_folds, random_state=args.seed,
                                      tune=None if args.no_tune else BOREALTC_TUNING, **window)
    print(format_table(rows))
    if len(args.channels) > 1:
        for protocol in args.protocol:
            print(f"\n{protocol} protocol, IMU against IMU + motor:\n"
                  f"{format_comparison(rows, protocol)}")
    return _written(args, rows)


def _run_uncertainty(args: argparse.Namespace) -> Outcome:
    """``--open-set`` and/or ``--calibration`` of the ``--methods`` on ``--dataset``."""
    on = [o for o, given in (("--open-set", args.open_set),
                             ("--calibration", args.calibration is not None)) if given]
    asked, s = " and ".join(on), "" if len(on) > 1 else "s"
    if args.model is not None:
        raise ValueError(f"{asked} fit{s} the --methods on --dataset and score{s} them on "
                         f"held-out runs; a saved --model ({args.model!r}) is not used: drop "
                         f"--model, or drop {asked} to score the model")
    if args.reliability is not None:
        raise ValueError(f"--reliability draws a saved --model's reliability diagram; {asked} "
                         f"draw{s} none: drop --reliability")
    if args.protocol != ["run"] or args.channels != ["imu"]:
        raise ValueError(f"{asked} use{s} the run protocol and IMU channels; got --protocol "
                         f"{' '.join(args.protocol)} --channels {' '.join(args.channels)}")
    borealtc_root = args.dataset == "borealtc"
    if borealtc_root:
        if args.root is None or not Path(args.root).is_dir():
            raise FileNotFoundError(f"--dataset borealtc needs --root, a folder in BorealTC's "
                                    f"layout; got {args.root!r}")
        inputs, where = {"--root": args.root}, f"--root {args.root!r}"
    else:
        if args.root is not None or args.classes is not None:
            raise ValueError("--root and --classes are for --dataset borealtc; an HDF5 "
                             "--dataset is read whole")
        require_file(args.dataset, "--dataset")
        inputs, where = {"--dataset": args.dataset}, f"--dataset {args.dataset!r}"
    methods, params = _methods(args, UNCERTAINTY_METHODS)
    if args.out is not None:
        from terrain_env.utils.outputs import Output

        check_paths(args, [Output(args.out, "json")], inputs, record_beside=args.out)
    _check_folds(args)
    from classifiers import borealtc, uncertainty
    from classifiers.data import load_dataset

    if borealtc_root:
        data = borealtc.load_borealtc(args.root, args.classes, missing="skip")
        window_s, hop_s = borealtc.PAPER_WINDOW_S, borealtc.PAPER_HOP_S
    else:
        data = load_dataset(args.dataset)
        window_s, hop_s = HDF5_WINDOW_S, 0.05
    window_s = window_s if args.window_s is None else args.window_s
    hop_s = hop_s if args.hop_s is None else args.hop_s
    present = list(uncertainty.present_classes(data))
    need = 3 if args.open_set else 2
    if len(present) < need:
        why = "one held out, at least 2 known to train on" if args.open_set else \
            "a classifier needs 2"
        raise ValueError(f"{'--open-set' if args.open_set else '--calibration'} needs a dataset "
                         f"with at least {need} classes ({why}); {where} has {len(present)}: "
                         f"{present}")
    kw = {"n_splits": args.folds, "max_folds": args.max_folds, "random_state": args.seed,
          "fold_seed": FOLD_SEED, "params": params, "window_s": window_s, "hop_s": hop_s}
    report: dict = {"dataset": args.root if borealtc_root else args.dataset,
                    "classes": present, "methods": methods, "params": params,
                    "window_s": window_s, "hop_s": hop_s, "folds": args.folds,
                    "max_folds": args.max_folds, "seed": args.seed, "fold_seed": FOLD_SEED,
                    "novelty": args.novelty, "novelty_horizon_s": args.novelty_horizon}
    if args.open_set:
        rows = uncertainty.open_set(data, methods, novelty=args.novelty,
                                    horizon_s=args.novelty_horizon, **kw)
        report.update(open_set=rows, open_set_mean=uncertainty.open_set_means(rows))
        print(f"open set (leave one class out; novelty_score of the held-out class's test "
              f"windows against the known classes'):\n{uncertainty.format_open_set(rows)}")
    if args.calibration is not None:
        rows = uncertainty.calibration_eval(data, methods, args.calibration, cv=args.cv, **kw)
        report.update(calibration=rows)
        print(f"{chr(10) if args.open_set else ''}calibration on held-out test runs, "
              f"before -> after:\n{uncertainty.format_calibration(rows)}")
    return _written(args, report)


def _written(args: argparse.Namespace, report) -> Outcome:
    """Write ``report`` to ``--out`` as JSON (if given); the outcome names the seeds."""
    seeds = {"seed": args.seed, "fold seed": FOLD_SEED}
    if args.out is None:
        return Outcome(seeds)
    from terrain_env.utils.files import write_json

    out = Path(args.out)
    write_json(out, report)
    return Outcome(seeds, [out], out)
