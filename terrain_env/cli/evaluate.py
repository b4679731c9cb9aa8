"""``terrain-env evaluate``: score a saved classifier on every run of a dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_force,
    check_paths,
    float_upto,
    require_file,
)
from terrain_env.utils.limits import MAX_WINDOW_S

DESCRIPTION = """\
Score a saved classifier on every run of a dataset (all held out: e.g. runs collected with
other seeds or on another course): accuracy, per-class accuracy, confusion matrix and
expected calibration error (ECE)."""

EXAMPLES = (
    "terrain-env evaluate --model runs/models/rover.safetensors --dataset runs/data/rover.h5",
    "terrain-env evaluate --model runs/models/rover.safetensors --dataset runs/data/other.h5 "
    "--out runs/models/rover_on_other.json",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "evaluate", run, "score a saved classifier on a dataset (all runs)",
                    DESCRIPTION, EXAMPLES, parents)
    p.add_argument("--model", required=True, help="model file from 'terrain-env train'")
    p.add_argument("--dataset", required=True, help="HDF5 dataset from 'terrain-env collect'")
    p.add_argument("--hop-s", type=float_upto(MAX_WINDOW_S), default=0.05,
                   help="hop between windows (s)")
    p.add_argument("--out", default=None, help="JSON report to write (default: print only)")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.train_classifier import evaluate

    require_file(args.model, "--model")
    require_file(args.dataset, "--dataset")
    if args.out is not None:
        from terrain_env.utils.outputs import Output

        check_paths(args, [Output(args.out, "json")],
                    {"--model": args.model, "--dataset": args.dataset}, record_beside=args.out)
    rep = evaluate(args.model, args.dataset, args.hop_s, args.out, force=args.force)
    per = ", ".join(f"{k} {v:.2f}" for k, v in rep["per_class_accuracy"].items())
    print(f"accuracy {rep['accuracy']:.4f} (n={rep['n']}), ECE {rep['ece']:.3f}; {per}")
    if args.out is None:
        return Outcome({})
    out = Path(args.out)
    return Outcome({}, [out], out)
