"""``terrain-env signatures``: the per-material signature table of the rover."""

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
    material_names,
)
from terrain_env.robots.rover.constants import MAX_SPEED

DESCRIPTION = """\
Drive the rover at a constant speed over one stripe of each material (6 s after a 1.5 s
settle) and print a Markdown table of vibration RMS, sinkage, slip, speed and motor power."""

EXAMPLES = (
    "terrain-env signatures",
    "terrain-env signatures --materials concrete,sand,grass --speed 1.5 --out runs/sig.md",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "signatures", run, "per-material signature table (Markdown)",
                    DESCRIPTION, EXAMPLES, parents)
    p.add_argument("--materials", type=material_names, default=None, metavar="A,B,...",
                   help="comma-separated material names (default: every material)")
    p.add_argument("--speed", type=float_upto(MAX_SPEED), default=1.0,
                   help=f"drive speed (m/s), up to the rover's {MAX_SPEED:g}")
    add_seed(p, "seed of each drive (textures, sensor noise)")
    p.add_argument("--straight", action="store_true", help="no lane following (no turning)")
    p.add_argument("--out", default=None,
                   help="also write the table to this Markdown file (default: print only)")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.signatures import markdown_table, measure_all
    from terrain_env.utils.files import write_atomic
    from terrain_env.utils.outputs import Output

    if args.out is not None:
        check_paths(args, [Output(args.out, "text")], record_beside=args.out)

    kw = {"speed": args.speed, "seed": args.seed, "lane_assist": not args.straight}
    rows = measure_all(args.materials, **kw) if args.materials else measure_all(**kw)
    table = markdown_table(rows)
    print(table)
    if args.out is None:
        return Outcome({"seed": args.seed})
    out = Path(args.out)
    write_atomic(out, table + "\n")
    return Outcome({"seed": args.seed}, [out], out)
