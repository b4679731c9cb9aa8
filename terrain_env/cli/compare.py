"""``terrain-env compare``: controllers x belief modes on held-out courses, tuned first if asked."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_controller,
    add_env_kwargs,
    add_executor,
    add_force,
    add_robot,
    check_paths,
    float_upto,
    fraction,
    int_upto,
    layout_specs,
    seed_int,
    since,
    written_since,
)
from terrain_env.utils.limits import MAX_RUNS, MAX_WINDOW_S

DESCRIPTION = """\
Run every (controller, belief) pair on the same held-out episodes (shuffled courses, seeds
from the selection block 10000-19999 by default, the report block 20000+ with --final), so
per-episode differences are paired. A pair that makes no sense (a blind controller with a
belief) is skipped with a note. With --tune-trials T every named controller is first tuned
with each of its beliefs by 'terrain-env tune' (T trials, --tune-seeds training seeds), the
constant first. Writes episodes.csv, summary.csv and summary.md (one row per layout,
controller and belief: mean return with a 95 % interval; gap to blind, gain % and share of
the blind-to-oracle gap closed with paired bootstrap intervals) and plots per layout.

Belief modes (--belief, comma-separated): none (blind), uniform, oracle (the true material),
classifier:PATH (a saved classifier, named after the file stem) or classifier:NAME=PATH (named
NAME). The names label the rows and plots; they must be distinct."""

# experiments.compare.SEED_OFFSET (tests/test_cli.py ties them): importing that module to
# read it would load torch and scikit-learn for every 'terrain-env -h'
SEED_OFFSET = 10_000
REPORT_OFFSET = 20_000  # terrain_env.utils.seeds.REPORT

EXAMPLES = (
    "terrain-env compare --seeds 5 --out runs/compare/rover",
    "terrain-env compare --belief none,classifier:A=runs/a.safetensors,"
    "classifier:B=runs/b.safetensors,oracle --out runs/compare/a_vs_b",
    "terrain-env compare --controller constant,reactive,scheduler --belief none,oracle "
    "--layouts mixed --tune-trials 30 --tune-seeds 4 --final --out runs/compare/tuned",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "compare", run, "controller x belief modes x seeds -> tables and plots",
                    DESCRIPTION, EXAMPLES, parents)
    add_robot(p)
    add_controller(p, several=True)
    p.add_argument("--belief", default="none,oracle", metavar="MODE,MODE,...",
                   help="comma-separated belief modes: none, uniform, oracle, classifier:PATH, "
                        "classifier:NAME=PATH")
    p.add_argument("--layouts", type=layout_specs, default="sarcevic2023", metavar="LAYOUT,...",
                   help="comma-separated presets, .json layout files or inline JSON objects "
                        "(stripes are shuffled per seed)")
    p.add_argument("--seeds", type=int_upto(MAX_RUNS), metavar="N", default=20,
                   help="episodes per layout and mode")
    p.add_argument("--episodes-seed-offset", type=seed_int, metavar="SEED", default=None,
                   help="first episode seed (default: 10000, the selection block; 20000 "
                        "with --final); never in the train block 0-9999")
    p.add_argument("--final", action="store_true",
                   help="evaluate on report seeds (20000+): for the figures you report")
    p.add_argument("--tune-trials", type=int_upto(10_000), metavar="T", default=0,
                   help="tune every named controller with each belief first (0: untuned)")
    p.add_argument("--tune-recheck", type=int_upto(10_000), metavar="M", default=0,
                   help="when tuning, re-score the best trial and the blind one on M more "
                        "training seeds; the best replaces blind only if it beats it there")
    p.add_argument("--tune-seeds", type=int_upto(10_000), metavar="N", default=4,
                   help="training seeds per layout and trial when tuning")
    p.add_argument("--stripe-length", type=float_upto(1000.0), metavar="M", default=None,
                   help="stripe length in m (default: the preset's)")
    p.add_argument("--window-s", type=float_upto(MAX_WINDOW_S), metavar="S", default=None,
                   help="classifier window in s; must equal the fitted one (default: the "
                        "model's)")
    p.add_argument("--hop-s", type=float_upto(MAX_WINDOW_S), metavar="S", default=None,
                   help="classifier hop in s (default: 0.05 s)")
    p.add_argument("--smoothing", type=fraction, metavar="W", default=0.0,
                   help="EMA weight of the old belief, in [0, 1)")
    add_env_kwargs(p)
    add_executor(p)
    p.add_argument("--no-plots", action="store_true", help="skip the timeline/trajectory plots")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.compare import compare, compare_paths, parse_beliefs
    from terrain_env.experiments.executor import check_executor

    check_executor(args.executor, args.ray_address)
    first = args.episodes_seed_offset
    if first is None:
        first = REPORT_OFFSET if args.final else SEED_OFFSET
    elif args.final and first < REPORT_OFFSET:
        raise ValueError(f"--final evaluates on report seeds (20000+), but "
                         f"--episodes-seed-offset is {first}")
    modes = parse_beliefs(args.belief, args.window_s, args.hop_s, args.smoothing)
    outputs, inputs = compare_paths(args.out, args.layouts, modes, args.controller,
                                    not args.no_plots, "--out", robot=args.robot)
    check_paths(args, outputs, inputs, record_beside=args.out, folder=True)
    start = since()
    compare(args.robot, args.controller, args.belief, args.layouts, args.seeds,
            args.out, first, args.stripe_length, args.window_s, args.hop_s, args.smoothing,
            args.rover_mode, args.workers, not args.no_plots, force=args.force,
            tune_trials=args.tune_trials, tune_seeds=args.tune_seeds,
            executor=args.executor, ray_address=args.ray_address,
            tune_recheck=args.tune_recheck, env_kwargs=args.env_kwargs)
    print((Path(args.out) / "summary.md").read_text())
    out = Path(args.out)
    return Outcome({"episodes": range(first, first + args.seeds)}, written_since(out, start),
                   out)
