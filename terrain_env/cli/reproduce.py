"""``terrain-env reproduce``: a paper's experiments on simulator data -> tables."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_force,
    add_seed,
    check_paths,
    since,
    written_since,
)
from terrain_env.experiments.reproduce import PAPERS

DESCRIPTION = """\
Run one paper's protocol on datasets collected in the simulator and write report.md (its
tables and findings), table*.csv and findings.csv. Collected sessions are cached under
OUT/data and reused by later runs with the same seed."""

EXAMPLES = (
    "terrain-env reproduce bai2019 --quick",
    "terrain-env reproduce fusion2025 --seed 1 --out runs/reproduce/fusion2025_s1",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "reproduce", run, "a paper's experiments on simulator data -> tables",
                    DESCRIPTION, EXAMPLES, parents)
    p.add_argument("paper", choices=PAPERS, help="which paper's protocol")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="fewer repeats and samples (< 3 min)")
    size.add_argument("--tiny", action="store_true", help="smoke-test size (tests)")
    add_seed(p, "seed of the collection and the fits")
    p.add_argument("--out", default=None, help="output folder (default: runs/reproduce/PAPER)")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.reproduce import reproduce

    mode = "tiny" if args.tiny else ("quick" if args.quick else "full")
    from terrain_env.utils.outputs import Output

    out = Path(args.out) if args.out else Path("runs/reproduce") / args.paper
    check_paths(args, [Output(out, "folder", "--out"), Output(out / "report.md", "text",
                                                               "the report", named=False)],
                record_beside=out, folder=True)
    start = since()
    reproduce(args.paper, mode, args.seed, out, force=args.force)
    return Outcome({"seed": args.seed}, written_since(out, start), out)
