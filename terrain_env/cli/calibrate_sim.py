"""``terrain-env calibrate-sim``: fit the data-set materials to real recordings' statistics."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    _number,
    add_command,
    add_force,
    add_real_data,
    check_paths,
    float_upto,
    int_upto,
    seed_int,
    since,
    written_since,
)

DESCRIPTION = """\
Fit each real class's material (texture rms and wavelength, softness, friction, rolling
resistance) with Optuna, so that the simulated robot driving that material at the real runs'
wheel speeds matches the real runs' statistics: per-axis IMU variance after a 1 s moving
average and Welch power in eight bands from 0 to 50 Hz, mean wheel speed and motor current,
all at 100 Hz. Distance: the mean squared log-ratio over the statistics.

Only a fixed half of each class's runs is used (the calibration split, seeded; the rest is
kept for evaluation). Drives use train-block seeds; the fit is checked on other train seeds.
A study per class (DIR/study-CLASS.db) is resumed when run again. Writes DIR/materials.json
(the fitted materials, the split, trials, scores, versions; use it with
terrain_env.experiments.calibrate.calibrated) and DIR/calibration.md (before/after tables).

With --vibration, the robot's chassis vibration model (IMU-mount resonance and damping,
drivetrain tone, rocking lever arms) and each class material's impact_excitation are fitted
instead, by CMA-ES on drives recorded once without the model (the model only post-processes
the IMU columns), and checked on drives simulated with it; --trials counts trials in all
(0: measure the start only). The search starts from the priors, or with --start current
from the robot's present model and the materials' present impact fields. Writes
DIR/materials.json (with a "vibration" entry that sim2real --materials reads) and
DIR/vibration.md (per-axis tables before and after).

With --rest, the robot's IMU white noise is fitted per axis instead, on the real runs'
stretches standing still (both wheel speeds under 1 mm/s for 3 s or more; calibration half,
the evaluation half's stretches the check): per axis at 100 Hz the std after a 1 s moving
average and the median absolute step, against the robot told to stand still on asphalt
(--drives seeds of --seconds each; --trials fixed-point iterations, default 8, 0: measure
only). Writes DIR/rest.json (the fitted imu_noise) and DIR/rest.md.

Default mapping: ASPHALT=asphalt, FLOORING=flooring, ICE=ice, SANDY_LOAM=sandy_loam,
SNOW=deep_snow."""

EXAMPLES = (
    "terrain-env calibrate-sim --robot husky --dataset borealtc --root data/borealtc "
    "--out runs/calibrate/husky",
    "terrain-env calibrate-sim --robot husky --root data/borealtc --vibration --trials 600 "
    "--seconds 8 --out runs/calibrate/husky-vibration",
    "terrain-env calibrate-sim --robot husky --root data/borealtc --rest --seconds 6 "
    "--out runs/calibrate/husky-rest",
)


def _trials(text: str) -> int:
    """A whole number in [0, 20000] (0: --vibration measures only; the materials need 1)."""
    return _number(text, int, 0, False, 20_000)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "calibrate-sim", run,
                    "fit materials to real recordings' statistics (BorealTC)", DESCRIPTION,
                    EXAMPLES, parents)
    add_real_data(p, "classes to calibrate (default: every mapped class under --root)")
    p.add_argument("--trials", type=_trials, default=None, metavar="T",
                   help="trials per class (a resumed study runs the rest; default 30); with "
                        "--vibration trials in all (default 600, 0: measure only)")
    p.add_argument("--seconds", type=float_upto(3600.0), default=4.0, metavar="S",
                   help="seconds of each simulated drive, after a 0.5 s settle (at least 2)")
    p.add_argument("--drives", type=int_upto(64), default=4, metavar="K",
                   help="drives per trial, at quantiles of the calibration runs' wheel speeds")
    p.add_argument("--sampler", choices=("cmaes", "tpe", "random"), default="cmaes",
                   help="Optuna sampler (CMA-ES starts from the catalogue material)")
    p.add_argument("--vibration", action="store_true",
                   help="fit the robot's chassis vibration model and the materials' "
                        "impact_excitation (trials in all; 0: measure only)")
    p.add_argument("--start", choices=("prior", "current"), default="prior",
                   help="--vibration: start the search from the priors or from the robot's "
                        "present model and the materials' present impact fields")
    p.add_argument("--rest", action="store_true",
                   help="fit the robot's per-axis IMU white noise to the real runs' stretches "
                        "standing still (--trials iterations, default 8; 0: measure only)")
    p.add_argument("--workers", type=int_upto(256), default=1, metavar="N",
                   help="parallel drives (local processes)")
    p.add_argument("--seed", type=seed_int, default=0, metavar="N", help="sampler seed")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    if args.vibration and args.rest:
        raise ValueError("--vibration and --rest are two fits; give one")
    if args.vibration:
        return _run_vibration(args)
    if args.rest:
        return _run_rest(args)
    from terrain_env.experiments.calibrate import (
        calibrate,
        calibrate_paths,
        check_calibration,
    )

    trials = 30 if args.trials is None else args.trials
    check_calibration(args.robot, args.dataset, args.root, args.classes, args.mapping,
                      trials, args.seconds, args.drives, args.workers, args.seed,
                      args.sampler)
    check_paths(args, calibrate_paths(args.out), {"--root": args.root}, record_beside=args.out,
                folder=True)
    began = since()
    doc = calibrate(args.robot, args.root, args.out, dataset=args.dataset, classes=args.classes,
                    mapping=args.mapping, trials=trials, seconds=args.seconds,
                    drives=args.drives, workers=args.workers, seed=args.seed,
                    sampler=args.sampler, force=args.force)
    for cls, r in doc["classes"].items():
        print(f"{cls:<11} {r['material']:<11} distance {r['distance_before']:.3f} -> "
              f"{r['distance_after']:.3f} (check seeds {r['check_before']:.3f} -> "
              f"{r['check_after']:.3f})")
    return _outcome(args, doc, began)


def _run_vibration(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.calibrate_vibration import fit_vibration, vibration_paths

    check_paths(args, vibration_paths(args.out), {"--root": args.root},
                record_beside=args.out, folder=True)
    began = since()
    doc = fit_vibration(args.robot, args.root, args.out, dataset=args.dataset,
                        classes=args.classes, mapping=args.mapping,
                        trials=600 if args.trials is None else args.trials,
                        seconds=args.seconds, drives=args.drives, workers=args.workers,
                        seed=args.seed, start=args.start, force=args.force)
    for cls, r in doc["classes"].items():
        print(f"{cls:<11} {r['material']:<11} impact {r['impact_excitation']:<6.3g} "
              f"{r['impact_bandwidth_hz']:<5.3g} Hz, distance "
              f"{r['distance_before']:.3f} -> {r['distance_after']:.3f} (check seeds "
              f"{r['check_distance_before']:.3f} -> {r['check_distance_after']:.3f})")
    return _outcome(args, doc, began)


def _run_rest(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.calibrate import CHECK_SEED0, DRIVE_SEED0
    from terrain_env.experiments.calibrate_rest import fit_rest, rest_paths

    check_paths(args, rest_paths(args.out), {"--root": args.root}, record_beside=args.out,
                folder=True)
    began = since()
    doc = fit_rest(args.robot, args.root, args.out, dataset=args.dataset,
                   classes=args.classes, mapping=args.mapping,
                   iterations=8 if args.trials is None else args.trials,
                   seconds=args.seconds, seeds=args.drives, force=args.force)
    print(f"distance {doc['distance_before']:.3f} -> {doc['distance_after']:.3f}"
          + (f" (check {doc['check_distance_before']:.3f} -> "
             f"{doc['check_distance_after']:.3f})" if doc["real_check"] else ""))
    for a, n in doc["imu_noise"].items():
        print(f"{a:<7} white_std {doc['imu_noise_before'][a]['white_std']:.4g} -> "
              f"{n['white_std']:.4g}")
    out = Path(args.out)
    return Outcome({"seed": args.seed, "drives": range(DRIVE_SEED0, DRIVE_SEED0 + args.drives),
                    "check": range(CHECK_SEED0, CHECK_SEED0 + args.drives)},
                   written_since(out, began), out)


def _outcome(args: argparse.Namespace, doc: dict, began: float) -> Outcome:
    """The run record of either fit: its seed, drive and check seeds, the files written."""
    from terrain_env.experiments.calibrate import CHECK_SEED0, DRIVE_SEED0

    out = Path(args.out)
    n = max(len(r["speeds"]) for r in doc["classes"].values())
    return Outcome({"seed": args.seed, "drives": range(DRIVE_SEED0, DRIVE_SEED0 + n),
                    "check": range(CHECK_SEED0, CHECK_SEED0 + n)},
                   written_since(out, began), out)
