"""``terrain-env evaluate``: score a saved classifier on every run of a dataset, or every
method under the BorealTC protocols on a dataset in BorealTC's layout."""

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
    require_file,
)
from terrain_env.utils.limits import MAX_WINDOW_S

DESCRIPTION = """\
Score a saved classifier on every run of a dataset (all held out: e.g. runs collected with
other seeds or on another course): accuracy, per-class accuracy, confusion matrix and
expected calibration error (ECE).

With --dataset borealtc: fit and score named methods on real recordings in BorealTC's layout
(--root: <root>/<CLASS>/imu_N.csv[.gz] with pro_N.csv[.gz] beside them), 5 folds, under the
run-held-out protocol (no run in train and test) or the dataset paper's 5 s-block protocol
(leaks between neighbouring blocks), IMU only or IMU + motor (currents and wheel speeds held
on the IMU clock). Prints the table with the paper's figures beside it. Incomplete runs are
skipped with a warning."""

DATASET_PROTOCOLS = ("run", "block")  # classifiers.borealtc.PROTOCOLS (no heavy import here)
CHANNEL_SETS = ("imu", "imu+motor")  # classifiers.evaluate.CHANNEL_SETS

EXAMPLES = (
    "terrain-env evaluate --model runs/models/rover.safetensors --dataset runs/data/rover.h5",
    "terrain-env evaluate --model runs/models/rover.safetensors --dataset runs/data/other.h5 "
    "--out runs/models/rover_on_other.json",
    "terrain-env evaluate --dataset borealtc --root data/borealtc --protocol block "
    "--channels imu imu+motor --methods svm-fft tcn",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "evaluate", run, "score a saved classifier on a dataset (all runs)",
                    DESCRIPTION, EXAMPLES, parents)
    p.add_argument("--model", default=None,
                   help="model file from 'terrain-env train' (needed unless --dataset borealtc)")
    p.add_argument("--dataset", required=True,
                   help="HDF5 dataset from 'terrain-env collect', or 'borealtc' with --root")
    p.add_argument("--hop-s", type=float_upto(MAX_WINDOW_S), default=None,
                   help="hop between windows (s); default 0.05, or 0.1 (the paper's) for borealtc")
    p.add_argument("--out", default=None, help="JSON report to write (default: print only)")
    add_force(p)
    g = p.add_argument_group("borealtc (with --dataset borealtc)")
    g.add_argument("--root", default=None, help="folder in BorealTC's layout")
    g.add_argument("--protocol", nargs="+", choices=DATASET_PROTOCOLS, default=["run"],
                   help="run: folds over runs; block: the paper's 5 s blocks")
    g.add_argument("--channels", nargs="+", choices=CHANNEL_SETS, default=["imu"],
                   help="inputs of every method")
    g.add_argument("--methods", nargs="+", default=None,
                   help="registered method names (default: those of "
                        "classifiers.evaluate.BOREALTC_METHODS, with their parameters)")
    g.add_argument("--classes", nargs="+", default=None,
                   help="class folders to read (default: every folder)")
    g.add_argument("--folds", type=fold_count, default=5,
                   help="number of folds (each class needs that many runs, or blocks)")
    g.add_argument("--max-folds", type=int_upto(100), default=None,
                   help="stop after this many folds (default: all)")
    add_seed(g, "seed of every model (the folds keep the paper's seed 21)")
    g.add_argument("--no-tune", action="store_true",
                   help="fixed parameters only: skip the per-fold inner-split grids of "
                        "classifiers.evaluate.BOREALTC_TUNING (tcn's epochs)")


def run(args: argparse.Namespace) -> Outcome:
    if args.dataset == "borealtc":
        return _run_borealtc(args)
    from terrain_env.experiments.train_classifier import evaluate

    if args.model is None:
        raise ValueError("--model is needed to score an HDF5 dataset (or use --dataset "
                         "borealtc --root PATH)")
    require_file(args.model, "--model")
    require_file(args.dataset, "--dataset")
    if args.out is not None:
        from terrain_env.utils.outputs import Output

        check_paths(args, [Output(args.out, "json")],
                    {"--model": args.model, "--dataset": args.dataset}, record_beside=args.out)
    hop_s = 0.05 if args.hop_s is None else args.hop_s
    rep = evaluate(args.model, args.dataset, hop_s, args.out, force=args.force)
    per = ", ".join(f"{k} {v:.2f}" for k, v in rep["per_class_accuracy"].items())
    print(f"accuracy {rep['accuracy']:.4f} (n={rep['n']}), ECE {rep['ece']:.3f}; {per}")
    if args.out is None:
        return Outcome({})
    out = Path(args.out)
    return Outcome({}, [out], out)


def _run_borealtc(args: argparse.Namespace) -> Outcome:
    """Every method x protocol x channel set on the folder ``--root``; the table, the JSON."""
    if args.root is None or not Path(args.root).is_dir():
        raise FileNotFoundError(f"--dataset borealtc needs --root, a folder in BorealTC's "
                                f"layout; got {args.root!r}")
    if args.model is not None:
        raise ValueError("--model scores a saved classifier on an HDF5 dataset; --dataset "
                         "borealtc fits the --methods itself")
    import classifiers
    from classifiers.evaluate import (
        BOREALTC_METHODS,
        BOREALTC_TUNING,
        evaluate_borealtc,
        format_comparison,
        format_table,
    )

    methods = list(BOREALTC_METHODS) if args.methods is None else args.methods
    unknown = [m for m in methods if m not in classifiers.available()]
    if unknown:
        raise ValueError(f"--methods: unknown {unknown}; available: {classifiers.available()}")
    if args.out is not None:
        from terrain_env.utils.outputs import Output

        check_paths(args, [Output(args.out, "json")], {"--root": args.root},
                    record_beside=args.out)
    if args.max_folds is not None and args.max_folds > args.folds:
        raise ValueError(f"--max-folds {args.max_folds} is more than --folds {args.folds}")
    hop_s = 0.1 if args.hop_s is None else args.hop_s
    rows = []
    for protocol in args.protocol:
        for channels in args.channels:
            rows += evaluate_borealtc(args.root, methods, protocol, channels, args.classes,
                                      hop_s=hop_s, n_splits=args.folds,
                                      max_folds=args.max_folds, random_state=args.seed,
                                      tune=None if args.no_tune else BOREALTC_TUNING)
    print(format_table(rows))
    if len(args.channels) > 1:
        for protocol in args.protocol:
            print(f"\n{protocol} protocol, IMU against IMU + motor:\n"
                  f"{format_comparison(rows, protocol)}")
    seeds = {"seed": args.seed, "fold seed": 21}
    if args.out is None:
        return Outcome(seeds)
    from terrain_env.utils.files import write_json

    out = Path(args.out)
    write_json(out, rows)
    return Outcome(seeds, [out], out)
