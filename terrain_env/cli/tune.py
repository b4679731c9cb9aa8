"""``terrain-env tune``: one controller with one belief, tuned by Optuna on training seeds."""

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
    layout_specs,
    seed_int,
    since,
    written_since,
)

DESCRIPTION = """\
Tune one scripted controller with one belief by seeded black-box optimisation (Optuna CMA-ES
from the blind solution, or TPE, or random search) on training seeds (0-9999) only. The score
is the mean episode return over the layouts and seeds; every controller gets the same trials
and episodes per trial, and the first trial is the blind solution (the constant controller's
values in this controller's space). A study already in --out is resumed from its SQLite file.
Writes params.json (read by 'terrain-env compare --controller DIR/params.json'), trials.csv
and study.db.

Controllers: constant (one speed or gait, blind), reactive (blind, from its own vibration,
slip and effort signals), scheduler (a setting per believed class; needs --belief oracle or
classifier:MODEL)."""

EXAMPLES = (
    "terrain-env tune --controller constant --belief none --trials 30 --out runs/tune/const",
    "terrain-env tune --controller scheduler --belief oracle --layouts mixed --train-seeds 6 "
    "--trials 60 --start runs/tune/const/params.json --out runs/tune/oracle",
    "terrain-env tune --robot quadruped --controller reactive --layouts fusion2025 "
    "--trials 40 --workers 2 --out runs/tune/quad_reactive",
)
CONTROLLERS = ("constant", "reactive", "scheduler")  # policies.scripted.registry (tests tie them)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "tune", run, "tune a scripted controller with Optuna on training seeds",
                    DESCRIPTION, EXAMPLES, parents)
    add_robot(p)
    p.add_argument("--controller", choices=CONTROLLERS, required=True,
                   help="which controller to tune")
    p.add_argument("--belief", default="none", metavar="MODE",
                   help="none (blind controllers), oracle, classifier:PATH or "
                        "classifier:NAME=PATH")
    p.add_argument("--layouts", type=layout_specs, default="sarcevic2023",
                   metavar="LAYOUT,...",
                   help="comma-separated presets, .json layout files or inline JSON objects")
    p.add_argument("--train-seeds", type=int_upto(10_000), default=4, metavar="N",
                   help="episodes per layout and trial, seeds from --train-seed-offset")
    p.add_argument("--train-seed-offset", type=seed_int, default=0, metavar="SEED",
                   help="first training seed (the train block is 0-9999)")
    p.add_argument("--trials", type=int_upto(10_000), default=30, metavar="T",
                   help="total trials (a resumed study runs the rest)")
    p.add_argument("--sampler", choices=("cmaes", "tpe", "random"), default="cmaes",
                   help="Optuna sampler (CMA-ES starts from the blind first trial)")
    p.add_argument("--seed", type=seed_int, default=0, metavar="N", help="sampler seed")
    p.add_argument("--start", metavar="PARAMS.json", default=None,
                   help="the constant controller's params.json: the blind first trial "
                        "(default: its untuned values)")
    p.add_argument("--recheck-seeds", type=int_upto(10_000), default=0, metavar="M",
                   help="re-score the best trial and the blind one on M more training "
                        "seeds and keep the best over all their episodes, if it beats the "
                        "blind trial there (paired 95 %% t interval above 0; 0: the best trial)")
    p.add_argument("--max-steps", type=int_upto(10**7), default=None, metavar="N",
                   help="episode step limit (default: the env's)")
    add_env_kwargs(p)
    add_executor(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.tune import tune, tune_paths

    start = None
    if args.start is not None:
        from policies.scripted.registry import load_params

        spec = load_params(args.start, args.robot)
        if spec.name != "constant":
            raise ValueError(f"--start must be a constant controller's params.json, "
                             f"{args.start!r} is a {spec.name}'s")
        start = dict(spec.params)
    inputs = {"--start": args.start} if args.start else {}
    check_paths(args, tune_paths(args.out), inputs, record_beside=args.out, folder=True)
    began = since()
    doc = tune(args.robot, args.controller, args.belief, args.layouts, args.train_seeds,
               args.trials, args.out, seed=args.seed, seed_offset=args.train_seed_offset,
               sampler=args.sampler, constant=start, workers=args.workers,
               executor=args.executor, ray_address=args.ray_address,
               max_steps=args.max_steps, force=args.force,
               recheck_seeds=args.recheck_seeds, env_kwargs=args.env_kwargs)
    print(f"best score {doc['score']:.3f} (trial {doc['best_trial']}; blind first trial "
          f"{doc['first_trial_score']:.3f})")
    for k, v in doc["params"].items():
        print(f"  {k} = {v:.4g}")
    out = Path(args.out)
    first = args.train_seed_offset
    return Outcome({"seed": args.seed, "train": range(first, first + args.train_seeds)},
                   written_since(out, began), out)
