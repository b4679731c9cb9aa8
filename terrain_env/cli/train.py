"""``terrain-env train``: fit a named classifier on a dataset, split by run."""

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
    json_object,
    require_file,
)
from terrain_env.utils.limits import MAX_RATE_HZ, MAX_WINDOW_S

DESCRIPTION = """\
Fit a classifier method on the windows of a dataset, hold out whole runs for the test
(so no window of a test run is seen in training), save the model and a JSON report of the
held-out accuracy, macro F1 and latency."""

EXAMPLES = (
    "terrain-env train --dataset runs/data/rover.h5 --out runs/models/rover.safetensors",
    "terrain-env train --method fusion2025 --dataset runs/data/quad.h5 --window-s 0.5 "
    "--hop-s 0.1 --out runs/models/quad_fusion.safetensors",
    "terrain-env train --dataset runs/data/rover.h5 --params '{\"hidden_sizes\": [10, 20]}' "
    "--out runs/models/rover_10_20.safetensors",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "train", run, "train a named classifier on a dataset (split by run)",
                    DESCRIPTION, EXAMPLES, parents)
    p.add_argument("--method", default="sarcevic2023",
                   help="a method registered in classifiers (classifiers.available(): e.g. "
                        "sarcevic2023, bai2019, fusion2025, cnn1d, cnn1d-ml, rf-tdf)")
    p.add_argument("--dataset", required=True, help="HDF5 dataset from 'terrain-env collect'")
    p.add_argument("--out", required=True, help="model file to write (*.safetensors)")
    p.add_argument("--window-s", type=float_upto(MAX_WINDOW_S), default=1.0,
                   help="window length (s)")
    p.add_argument("--hop-s", type=float_upto(MAX_WINDOW_S), default=0.05,
                   help="hop between training windows (s)")
    p.add_argument("--rate-hz", type=float_upto(MAX_RATE_HZ), default=None,
                   help="resample the streams to this rate (default: the dataset's)")
    p.add_argument("--params", type=json_object, default={}, metavar="JSON",
                   help='method parameters as a JSON object, e.g. \'{"hidden_sizes": [10, 20]}\'')
    add_seed(p, "seed of the run split and the fit")
    p.add_argument("--report", default=None,
                   help="JSON report to write (default: OUT with the suffix .json, replaced "
                        "only if it is an earlier report)")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.train_classifier import report_path, train, train_outputs

    require_file(args.dataset, "--dataset")
    check_paths(args, train_outputs(args.out, args.report, ("--out", "--report")),
                {"--dataset": args.dataset}, record_beside=args.out)
    rep = train(args.method, args.dataset, args.out, args.window_s, args.hop_s, args.params,
                args.rate_hz, seed=args.seed, report=args.report, force=args.force)
    f1 = f", macro F1 {rep['macro_f1']:.3f}" if "macro_f1" in rep else " (mean over labels)"
    print(f"{args.method}: held-out-run accuracy {rep['accuracy']:.4f}{f1}, "
          f"{rep['latency_ms']:.2f} ms/window -> {args.out}")
    out = Path(args.out)
    return Outcome({"seed": args.seed}, [out, report_path(out, args.report)], out)
