"""``terrain-env demo``: the whole story on the rover in one command (a few minutes)."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_force,
    add_layout,
    add_seed,
    check_paths,
    float_upto,
    int_upto,
    since,
    written_since,
)
from terrain_env.robots.rover.constants import MAX_SPEED
from terrain_env.utils.limits import MAX_RUNS

DESCRIPTION = """\
Drive the rover at a constant speed over a course and print each material's signature
(vibration, sinkage, slip); collect a small dataset, train the sarcevic2023 classifier on it
(reused when OUT/sarcevic2023 exists), and compare blind, classifier and oracle beliefs for
the scripted speed scheduler on held-out shuffled courses."""

EXAMPLES = (
    "terrain-env demo",
    "terrain-env demo --out runs/demo2 --seeds 10 --retrain",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "demo", run, "drive the rover, train a classifier, compare beliefs",
                    DESCRIPTION, EXAMPLES, parents)
    p.add_argument("--out", default="runs/demo", help="output folder")
    add_layout(p, "sarcevic2023", "course of the drive and of the comparison")
    p.add_argument("--speed", type=float_upto(MAX_SPEED), default=1.0,
                   help=f"constant speed of the signature drive (m/s), up to {MAX_SPEED:g}")
    add_seed(p, "seed of the drive, the dataset runs (SEED, SEED+1, ...) and the training")
    p.add_argument("--seeds", type=int_upto(MAX_RUNS), default=6,
                   help="held-out comparison episodes per belief mode")
    p.add_argument("--retrain", action="store_true",
                   help="collect and train anew even if OUT/sarcevic2023 exists")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.compare import SEED_OFFSET
    from terrain_env.experiments.demo import demo_outputs, run_demo

    check_paths(args, demo_outputs(args.out, args.retrain, "--out"), record_beside=args.out,
                folder=True)
    start = since()
    run_demo(args.out, args.layout, args.speed, args.seed, seeds=args.seeds,
             retrain=args.retrain, force=args.force)
    out = Path(args.out)
    return Outcome({"seed": args.seed, "episodes": range(SEED_OFFSET, SEED_OFFSET + args.seeds)},
                   written_since(out, start), out)
