"""``terrain-env sim2real``: classifiers trained on simulation tested on real recordings, and
back."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_force,
    add_real_data,
    check_paths,
    float_upto,
    int_upto,
    name_list,
    seed_int,
    since,
    written_since,
)

DESCRIPTION = """\
Train each method on simulated drives only and test it on the evaluation half of the real
runs (the half calibrate-sim never fits on); and the reverse: train on the real calibration
half, test on simulated drives. Held-out data of each kind gives the references (real -> real,
sim -> sim).

Drives: each class's material (fitted ones with --materials). --drives lane (the default)
drives along the lane at --speeds quantiles of the calibration half's wheel speeds, --seconds
long: every class driven alike. --drives replay replays the motion of every real run, its
mean wheel speed and the yaw rate of its gyro (0.5 s moving average), in pieces of up to
--seconds: the calibration half's for training, the evaluation half's for the real -> sim
test, so simulated drives turn, stop and speed up as the real ones did (and each class's way
of driving becomes a cue). --runs-per-speed drives per speed or piece (default 2 for lane, 1
for replay). Training drives on train-block seeds (0..), test drives on
report-block seeds (20000..). The simulated stream
is resampled to the real rate (100 Hz); with --channels imu+motor the motor readings are held
at the real motor rate, as the real logs hold them. Windows of 1.7 s every 0.1 s; with
--min-speed (default 0.05 m/s) only those whose mean wheel speed reaches it, real and
simulated: a standing robot feels no ground, and BorealTC's ICE, SANDY_LOAM and SNOW runs
stand for about half their windows while its ASPHALT and FLOORING runs barely stop, so kept,
standing still is a cue for the class (--min-speed 0 keeps them).

Writes DIR/sim2real.md, DIR/sim2real.csv and DIR/sim2real.json (accuracy, balanced accuracy,
macro F1, recall per class, confusions), DIR/confusion_METHOD_DIRECTION.png (sim2real,
real2sim) and DIR/real_METHOD.safetensors: the real-trained models with their class map, to
run in the loop (compare --belief classifier:NAME=PATH).

Default mapping: ASPHALT=asphalt, FLOORING=flooring, ICE=ice, SANDY_LOAM=sandy_loam,
SNOW=deep_snow."""

EXAMPLES = (
    "terrain-env sim2real --robot husky --dataset borealtc --root data/borealtc "
    "--methods svm-fft,rf-tdf,sarcevic2023,bai2019,cnn1d --out runs/sim2real/husky",
    "terrain-env sim2real --root data/borealtc --materials runs/calibrate/husky/materials.json "
    "--methods svm-fft,rf-tdf --out runs/sim2real/fitted",
    "terrain-env sim2real --root data/borealtc --classes ICE,SNOW --channels imu+motor "
    "--seconds 8 --runs-per-speed 1 --methods rf-tdf --out runs/sim2real/small",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "sim2real", run,
                    "train on simulation, test on real recordings, and back (BorealTC)",
                    DESCRIPTION, EXAMPLES, parents)
    add_real_data(p, "classes to compare (default: every mapped class under --root)")
    p.add_argument("--methods", type=name_list, metavar="METHOD,...",
                   default="svm-fft,rf-tdf,sarcevic2023,bai2019,cnn1d",
                   help="classifiers to train and test")
    p.add_argument("--materials", default=None, metavar="materials.json",
                   help="fitted materials from calibrate-sim (default: the catalogue's)")
    p.add_argument("--channels", choices=("imu", "imu+motor"), default="imu",
                   help="the streams the classifiers read")
    p.add_argument("--drives", choices=("lane", "replay"), default="lane",
                   help="drive along the lane at the real runs' speeds, or replay their "
                        "motion")
    p.add_argument("--seconds", type=float_upto(3600.0), default=20.0, metavar="S",
                   help="seconds of each simulated drive (replay: the longest piece), after "
                        "a 0.5 s settle")
    p.add_argument("--speeds", type=int_upto(64), default=4, metavar="K",
                   help="lane drives: speeds per class, quantiles of the calibration runs' "
                        "wheel speeds")
    p.add_argument("--runs-per-speed", type=int_upto(10_000), default=None, metavar="N",
                   help="simulated drives per speed (lane) or per piece of a real run "
                        "(replay), for training and again for testing (default: 2 lane, "
                        "1 replay)")
    p.add_argument("--workers", type=int_upto(256), default=1, metavar="N",
                   help="parallel drives (local processes)")
    p.add_argument("--seed", type=seed_int, default=0, metavar="N",
                   help="the classifiers' random_state")
    p.add_argument("--variation", type=float, default=None, metavar="S",
                   help="the drives' material_variation, run-to-run variability in [0, 3] "
                        "(default: the env's, 1.0; 0: none)")
    p.add_argument("--drive-seed", type=seed_int, default=0, metavar="N",
                   help="the first training drive's seed, in the train block 0-9999 (another "
                        "set of simulated training drives; the test drives stay on 20000..)")
    p.add_argument("--min-speed", type=float, default=None, metavar="M/S",
                   help="keep only windows (real and simulated) whose mean wheel speed is at "
                        "least this (default 0.05: the robot moving; 0: every window)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_force(p)


def _methods(value) -> list[str]:
    return value.split(",") if isinstance(value, str) else list(value)


def _min_speed(args: argparse.Namespace) -> float:
    from terrain_env.experiments.sim2real import MIN_WINDOW_SPEED

    return MIN_WINDOW_SPEED if args.min_speed is None else args.min_speed


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.experiments.sim2real import (
        TEST_SEED0,
        check_sim2real,
        sim2real,
        sim2real_paths,
    )

    methods = _methods(args.methods)
    plan = check_sim2real(args.robot, args.dataset, args.root, methods, args.classes,
                          args.mapping, args.materials, args.channels, args.seconds,
                          args.speeds, args.runs_per_speed, args.workers, args.seed,
                          args.variation, args.drives, _min_speed(args), args.drive_seed)
    check_paths(args, sim2real_paths(args.out, list(plan.methods)),
                {"--root": args.root, "--materials": args.materials}, record_beside=args.out,
                folder=True)
    began = since()
    doc = sim2real(args.robot, args.root, args.out, dataset=args.dataset, methods=methods,
                   classes=args.classes, mapping=args.mapping, materials=args.materials,
                   channels=args.channels, seconds=args.seconds, speeds=args.speeds,
                   runs=args.runs_per_speed, workers=args.workers, seed=args.seed,
                   variation=args.variation, drives=args.drives, min_speed=_min_speed(args),
                   train_seed0=args.drive_seed, force=args.force)
    print((Path(args.out) / "sim2real.md").read_text())
    out = Path(args.out)
    n, m = len(doc["drives"]["train"]), len(doc["drives"]["test"])
    t0 = args.drive_seed
    return Outcome({"seed": args.seed, "train drives": range(t0, t0 + n),
                    "test drives": range(TEST_SEED0, TEST_SEED0 + m)},
                   written_since(out, began), out)
