"""``terrain-env collect``: scripted drives recorded as an HDF5 dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_force,
    add_layout,
    add_robot,
    add_seed,
    check_paths,
    float_upto,
    int_upto,
    positive_floats,
)
from terrain_env.utils.limits import MAX_RUN_S, MAX_RUNS

DESCRIPTION = """\
Drive the robot with its scripted controller over a course, RUNS times per speed, and record
the sensor streams with per-sample ground truth (material, terrain labels, command) to an
HDF5 dataset for 'terrain-env train'. Run k (0, 1, ...) uses seed SEED+k."""

EXAMPLES = (
    "terrain-env collect --robot rover --layout sarcevic2023 --out runs/data/rover.h5",
    "terrain-env collect --robot quadruped --layout fusion2025 --speeds 0.4,0.7,1.0 --runs 4 "
    "--out runs/data/quad.h5",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "collect", run, "scripted drives -> HDF5 dataset", DESCRIPTION,
                    EXAMPLES, parents)
    add_robot(p)
    add_layout(p, "sarcevic2023", "course driven")
    p.add_argument("--speeds", type=positive_floats, default="0.5,1.0", metavar="V,V,...",
                   help="comma-separated commanded speeds (m/s), up to the robot's top speed "
                        "(rover 2, quadruped 1.2)")
    p.add_argument("--runs", type=int_upto(MAX_RUNS), default=2, help="runs per speed")
    p.add_argument("--seconds", type=float_upto(MAX_RUN_S), default=30.0,
                   help="length of each run (s); the first 0.5 s settle and are dropped")
    add_seed(p, "seed of the first run (run k uses SEED+k)")
    p.add_argument("--out", required=True, help="dataset file to write (*.h5)")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.collect import check_collection, collect
    from terrain_env.utils.outputs import Output

    check_collection(args.robot, args.speeds, args.runs, args.seconds, args.seed)
    check_paths(args, [Output(args.out, "hdf5")], record_beside=args.out)
    out = Path(collect(args.robot, args.layout, args.speeds, args.runs, args.seconds, args.out,
                       args.seed, force=args.force))
    runs = len(args.speeds) * args.runs
    return Outcome({"runs": range(args.seed, args.seed + runs)}, [out], out)
