"""``terrain-env signatures``: the per-material signature table of the rover."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import Outcome, add_command, add_seed, material_names, positive_float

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
    p.add_argument("--speed", type=positive_float, default=1.0, help="drive speed (m/s)")
    add_seed(p, "seed of each drive (textures, sensor noise)")
    p.add_argument("--straight", action="store_true", help="no lane following (no turning)")
    p.add_argument("--out", default=None,
                   help="also write the table to this Markdown file (default: print only)")


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.signatures import markdown_table, measure_all
    from terrain_env.utils.files import write_atomic

    kw = {"speed": args.speed, "seed": args.seed, "lane_assist": not args.straight}
    rows = measure_all(args.materials, **kw) if args.materials else measure_all(**kw)
    table = markdown_table(rows)
    print(table)
    if args.out is None:
        return Outcome({"seed": args.seed})
    out = Path(args.out)
    write_atomic(out, table + "\n")
    return Outcome({"seed": args.seed}, [out], out)
