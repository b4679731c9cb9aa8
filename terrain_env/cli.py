"""``terrain-env``: command-line entry point (argument parsing only; work is in experiments/)."""

from __future__ import annotations

import argparse
import sys


def _demo(args: argparse.Namespace) -> None:
    from terrain_env.experiments.demo import run_demo

    run_demo(args.out, args.layout, args.speed, args.seed)


def _signatures(args: argparse.Namespace) -> None:
    from terrain_env.experiments.signatures import markdown_table, measure_all

    mats = args.materials.split(",") if args.materials else None
    kw = {"speed": args.speed, "seed": args.seed, "lane_assist": not args.straight}
    rows = measure_all(mats, **kw) if mats else measure_all(**kw)
    print(markdown_table(rows))


def _bench(args: argparse.Namespace) -> None:
    import runpy
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "bench" / "env_step.py"
    if not script.exists():
        sys.exit(f"benchmark script not found at {script} (run from a source checkout)")
    sys.argv = [str(script), *args.rest]
    runpy.run_path(str(script), run_name="__main__")


def _collect(args: argparse.Namespace) -> None:
    from terrain_env.experiments.collect import collect

    speeds = [float(s) for s in args.speeds.split(",")]
    collect(args.robot, args.layout, speeds, args.runs, args.seconds, args.out, args.seed)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="terrain-env", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="drive the rover over a course; print terrain signatures")
    d.add_argument("--out", default="runs/demo")
    d.add_argument("--layout", default="sarcevic2023")
    d.add_argument("--speed", type=float, default=1.0)
    d.add_argument("--seed", type=int, default=0)
    d.set_defaults(func=_demo)

    s = sub.add_parser("signatures", help="per-material signature table (Markdown)")
    s.add_argument("--materials", default="", help="comma-separated; default all")
    s.add_argument("--speed", type=float, default=1.0)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--straight", action="store_true", help="no lane following (no turning)")
    s.set_defaults(func=_signatures)

    b = sub.add_parser("bench", help="env.step vs bare mj_step benchmark (bench/env_step.py)")
    b.add_argument("rest", nargs=argparse.REMAINDER)
    b.set_defaults(func=_bench)

    c = sub.add_parser("collect", help="scripted drives -> HDF5 dataset")
    c.add_argument("--robot", choices=["rover", "quadruped"], default="rover")
    c.add_argument("--layout", default="sarcevic2023")
    c.add_argument("--speeds", default="0.5,1.0")
    c.add_argument("--runs", type=int, default=2, help="runs per speed")
    c.add_argument("--seconds", type=float, default=30.0)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--out", required=True)
    c.set_defaults(func=_collect)
    return p


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
