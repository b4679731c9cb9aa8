"""``terrain-env compare``: one controller under several belief modes on held-out courses."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_controller,
    add_force,
    add_robot,
    check_controller,
    check_paths,
    float_upto,
    fraction,
    int_upto,
    layout_names,
    seed_int,
    since,
    written_since,
)
from terrain_env.utils.limits import MAX_PARALLEL, MAX_RUNS, MAX_WINDOW_S

DESCRIPTION = """\
Run one controller with each belief mode on the same held-out episodes (shuffled courses,
seeds from --episodes-seed-offset on), so per-episode differences are paired. Writes
episodes.csv, summary.csv and summary.md (mean return with 95 % intervals, gap to blind,
share of the blind-to-oracle gap closed) and timeline/trajectory plots per layout.

Belief modes (--belief, comma-separated): none (blind), uniform, oracle (the true material),
classifier:PATH (a saved classifier, named after the file stem) or classifier:NAME=PATH (named
NAME). The names label the rows and plots; they must be distinct."""

# experiments.compare.SEED_OFFSET (tests/test_cli.py ties them): importing that module to
# read it would load torch and scikit-learn for every 'terrain-env -h'
SEED_OFFSET = 10_000

EXAMPLES = (
    "terrain-env compare --seeds 5 --out runs/compare/rover",
    "terrain-env compare --belief none,classifier:A=runs/a.safetensors,"
    "classifier:B=runs/b.safetensors,oracle --out runs/compare/a_vs_b",
    "terrain-env compare --robot quadruped --layouts fusion2025 --seeds 10 --workers 2 "
    "--out runs/compare/quad",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "compare", run, "controller x belief modes x seeds -> tables and plots",
                    DESCRIPTION, EXAMPLES, parents)
    add_robot(p)
    add_controller(p)
    p.add_argument("--belief", default="none,oracle", metavar="MODE,MODE,...",
                   help="comma-separated belief modes: none, uniform, oracle, classifier:PATH, "
                        "classifier:NAME=PATH")
    p.add_argument("--layouts", type=layout_names, default="sarcevic2023", metavar="PRESET,...",
                   help="comma-separated layout presets (stripes are shuffled per seed)")
    p.add_argument("--seeds", type=int_upto(MAX_RUNS), metavar="N", default=20,
                   help="episodes per layout and mode")
    p.add_argument("--episodes-seed-offset", type=seed_int, metavar="SEED", default=SEED_OFFSET,
                   help="first episode seed (held out from collection and tuning seeds)")
    p.add_argument("--stripe-length", type=float_upto(1000.0), metavar="M", default=None,
                   help="stripe length in m (default: the preset's)")
    p.add_argument("--window-s", type=float_upto(MAX_WINDOW_S), metavar="S", default=None,
                   help="classifier window in s; must equal the fitted one (default: the "
                        "model's)")
    p.add_argument("--hop-s", type=float_upto(MAX_WINDOW_S), metavar="S", default=None,
                   help="classifier hop in s (default: 0.05 s)")
    p.add_argument("--smoothing", type=fraction, metavar="W", default=0.0,
                   help="EMA weight of the old belief, in [0, 1)")
    p.add_argument("--workers", type=int_upto(MAX_PARALLEL), metavar="N", default=1,
                   help="processes over episodes")
    p.add_argument("--no-plots", action="store_true", help="skip the timeline/trajectory plots")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.compare import compare, compare_paths, markdown, parse_beliefs

    check_controller(args.controller)
    modes = parse_beliefs(args.belief, args.window_s, args.hop_s, args.smoothing)
    outputs, inputs = compare_paths(args.out, args.layouts, modes, args.controller,
                                    not args.no_plots, "--out")
    check_paths(args, outputs, inputs, record_beside=args.out, folder=True)
    start = since()
    summary = compare(args.robot, args.controller, args.belief, args.layouts, args.seeds,
                      args.out, args.episodes_seed_offset, args.stripe_length, args.window_s,
                      args.hop_s, args.smoothing, args.rover_mode, args.workers,
                      not args.no_plots, force=args.force)
    print(markdown(summary))
    out = Path(args.out)
    first = args.episodes_seed_offset
    return Outcome({"episodes": range(first, first + args.seeds)}, written_since(out, start),
                   out)
