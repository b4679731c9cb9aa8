"""``terrain-env benchmark``: the layout suite, every controller tuned alike, one verdict per
layout on whether knowing the terrain pays."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_env_kwargs,
    add_executor,
    add_force,
    add_robot,
    check_paths,
    int_upto,
    since,
    written_since,
)

DESCRIPTION = """\
For each layout of a suite: tune the constant controller, the reactive controller and the
scheduler with the oracle and with each classifier that covers the layout's materials (the same
Optuna trials and training seeds for every pair), then drive them all on the same held-out
episodes (selection seeds 10000+, or report seeds 20000+ with --final). Writes results.csv,
results.md (per layout: reactive vs constant, oracle vs constant and vs reactive, each
classifier's share of the gap closed, paired bootstrap intervals, a verdict) and
value_vs_patch.png, plus each layout's comparison and tuning studies under layouts/.

Suites: standard (every preset; sarcevic2023 stripes at 2, 3, 6, 12, 24 m; the mixed grid at 2
and 4 m; a patches layout; 16 trials x 2 training seeds, the best and the blind trial re-scored on 6
more, 20 episodes per pair) and quick (4 layouts, 4 trials x 2 seeds, recheck on 2, 3
episodes: minutes). A tuned setting replaces the blind one only when it beats it on the recheck
seeds (paired 95 % t interval above 0)."""

EXAMPLES = (
    "terrain-env benchmark --suite quick --workers 2 --out runs/bench/quick",
    "terrain-env benchmark --robot quadruped --suite standard --final --workers 2 "
    "--out runs/bench/quadruped",
    "terrain-env benchmark --suite standard --layouts sarcevic_2m,sarcevic_24m "
    "--classifiers sarcevic=runs/sarcevic.safetensors --final --out runs/bench/stripes",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "benchmark", run, "the layout suite: tuned blind, reactive, "
                    "classifier and oracle controllers", DESCRIPTION, EXAMPLES, parents)
    add_robot(p)
    p.add_argument("--suite", choices=("standard", "quick"), default="quick",
                   help="which layouts and budget")
    p.add_argument("--layouts", default=None, metavar="NAME,...",
                   help="run only these layouts of the suite (default: all)")
    p.add_argument("--classifiers", default="", metavar="NAME=PATH,...",
                   help="classifiers to drive the scheduler, each on the layouts whose "
                        "materials it knows")
    p.add_argument("--final", action="store_true",
                   help="evaluate on report seeds (20000+): for the figures you report")
    p.add_argument("--trials", type=int_upto(10_000), default=None, metavar="T",
                   help="tuning trials per pair (default: the suite's)")
    p.add_argument("--tune-seeds", type=int_upto(10_000), default=None, metavar="N",
                   help="training seeds per trial (default: the suite's)")
    p.add_argument("--recheck-seeds", type=int_upto(10_000), default=None, metavar="M",
                   help="re-score each pair's best trial and the blind one on M more "
                        "training seeds; the best replaces blind only if it beats it there "
                        "(default: the suite's; 0: keep the best trial)")
    p.add_argument("--seeds", type=int_upto(10_000), default=None, metavar="N",
                   help="held-out episodes per pair (default: the suite's)")
    add_env_kwargs(p)
    add_executor(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.benchmark import (
        benchmark,
        benchmark_paths,
        classifier_modes,
        suites,
    )
    from terrain_env.utils.seeds import REPORT, SELECTION

    layouts = [x.strip() for x in args.layouts.split(",") if x.strip()] if args.layouts \
        else None
    suite = suites()[args.suite]
    if layouts:
        bad = [n for n in layouts if n not in suite.layouts]
        if bad:
            raise ValueError(f"--layouts {bad} are not in the {args.suite} suite; it has "
                             f"{list(suite.layouts)}")
    clfs = classifier_modes(args.classifiers)
    check_paths(args, benchmark_paths(args.out), {f"classifier {m.label}": m.source
                                                  for m in clfs},
                record_beside=args.out, folder=True)
    began = since()
    benchmark(args.robot, args.suite, args.out, classifiers=args.classifiers, final=args.final,
              trials=args.trials, tune_seeds=args.tune_seeds, seeds=args.seeds,
              layouts=layouts, workers=args.workers, executor=args.executor,
              ray_address=args.ray_address, force=args.force,
              recheck_seeds=args.recheck_seeds, env_kwargs=args.env_kwargs)
    out = Path(args.out)
    print((out / "results.md").read_text())
    first = REPORT if args.final else SELECTION
    n = args.seeds or suite.seeds
    return Outcome({"episodes": range(first, first + n)}, written_since(out, began), out)
