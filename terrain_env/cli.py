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


def _train(args: argparse.Namespace) -> None:
    import json

    from terrain_env.experiments.train_classifier import train

    params = json.loads(args.params) if args.params else {}
    rep = train(args.method, args.dataset, args.out, args.window_s, args.hop_s, params,
                args.rate_hz, seed=args.seed, report=args.report)
    f1 = f", macro F1 {rep['macro_f1']:.3f}" if "macro_f1" in rep else " (mean over labels)"
    print(f"{args.method}: held-out-run accuracy {rep['accuracy']:.4f}{f1}, "
          f"{rep['latency_ms']:.2f} ms/window -> {args.out}")


def _evaluate(args: argparse.Namespace) -> None:
    from terrain_env.experiments.train_classifier import evaluate

    rep = evaluate(args.model, args.dataset, args.hop_s, args.out)
    per = ", ".join(f"{k} {v:.2f}" for k, v in rep["per_class_accuracy"].items())
    print(f"accuracy {rep['accuracy']:.4f} (n={rep['n']}), ECE {rep['ece']:.3f}; {per}")


def _compare(args: argparse.Namespace) -> None:
    from terrain_env.experiments.compare import compare, markdown

    summary = compare(args.robot, args.controller, args.belief, args.layouts.split(","),
                      args.seeds, args.out, args.episodes_seed_offset, args.stripe_length,
                      args.window_s, args.hop_s, args.smoothing, args.rover_mode, args.workers,
                      not args.no_plots)
    print(markdown(summary))


def _train_policy(args: argparse.Namespace) -> None:
    from policies.rl import train

    belief = args.belief
    if belief.startswith("classifier:"):
        belief = belief.split(":", 1)[1]
    path = train(args.robot, belief, args.steps, args.seed, args.out, args.algo, args.n_envs,
                 args.layout, subprocess=args.subprocess, verbose=1,
                 obs_fields=args.obs_fields.split(",") if args.obs_fields else None,
                 env_kwargs={k: v for k, v in (("action_mode", args.action_mode),
                                               ("frame_skip", args.frame_skip)) if v} or None,
                 algo_kwargs={"use_sde": True} if args.use_sde else None)
    print(f"model -> {path}")


def _reproduce(args: argparse.Namespace) -> None:
    from terrain_env.experiments.reproduce import reproduce

    mode = "tiny" if args.tiny else ("quick" if args.quick else "full")
    reproduce(args.paper, mode, args.seed, args.out)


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

    t = sub.add_parser("train", help="train a named classifier on a dataset (split by run)")
    t.add_argument("--method", default="sarcevic2023")
    t.add_argument("--dataset", required=True)
    t.add_argument("--out", required=True, help="model file (*.safetensors)")
    t.add_argument("--window-s", type=float, default=1.0)
    t.add_argument("--hop-s", type=float, default=0.05, help="hop between training windows")
    t.add_argument("--rate-hz", type=float, default=None, help="resample to (default: dataset)")
    t.add_argument("--params", default="", help='JSON, e.g. \'{"hidden_sizes": [10, 20]}\'')
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--report", default=None, help="JSON report (default: OUT with .json)")
    t.set_defaults(func=_train)

    e = sub.add_parser("evaluate", help="score a saved classifier on a dataset (all runs)")
    e.add_argument("--model", required=True)
    e.add_argument("--dataset", required=True)
    e.add_argument("--hop-s", type=float, default=0.05)
    e.add_argument("--out", default=None, help="JSON report")
    e.set_defaults(func=_evaluate)

    m = sub.add_parser("compare", help="controller x belief modes x seeds -> tables and plots")
    m.add_argument("--robot", choices=["rover", "quadruped"], default="rover")
    m.add_argument("--controller", default="scripted", help="scripted or an SB3 model.zip")
    m.add_argument("--belief", default="none,oracle",
                   help="comma-separated: none, uniform, oracle, classifier:MODEL")
    m.add_argument("--layouts", default="sarcevic2023", help="comma-separated presets")
    m.add_argument("--seeds", type=int, default=20)
    m.add_argument("--episodes-seed-offset", type=int, default=10_000,
                   help="first seed (held out from collection/tuning seeds)")
    m.add_argument("--stripe-length", type=float, default=None, help="override (m)")
    m.add_argument("--window-s", type=float, default=None, help="must equal the fitted one")
    m.add_argument("--hop-s", type=float, default=None, help="online hop (default 0.05 s)")
    m.add_argument("--smoothing", type=float, default=0.0, help="EMA weight of old belief")
    m.add_argument("--rover-mode", choices=["argmax", "expected", "cautious"], default="argmax")
    m.add_argument("--workers", type=int, default=1, help="processes over episodes")
    m.add_argument("--no-plots", action="store_true")
    m.add_argument("--out", required=True)
    m.set_defaults(func=_compare)

    r = sub.add_parser("train-policy", help="train an SB3 agent with a belief mode")
    r.add_argument("--robot", choices=["rover", "quadruped"], default="rover")
    r.add_argument("--belief", default="none", help="none, uniform, oracle or a model path")
    r.add_argument("--steps", type=int, default=100_000)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--algo", choices=["ppo", "sac"], default="ppo")
    r.add_argument("--n-envs", type=int, default=4)
    r.add_argument("--layout", default=None)
    r.add_argument("--subprocess", action="store_true", help="SubprocVecEnv workers")
    r.add_argument("--obs-fields", default=None,
                   help="keep only these observation fields (comma-separated names of the "
                        "env's observation_structure); the belief is appended after them")
    r.add_argument("--action-mode", default=None,
                   help="the env's action_mode (rover: velocity, speed, wheels; quadruped: "
                        "gait, joints); default: the env's")
    r.add_argument("--frame-skip", type=int, default=None,
                   help="physics steps per decision (default: the env's; rover 8 = 50 Hz)")
    r.add_argument("--use-sde", action="store_true",
                   help="explore with gSDE (state-dependent noise; PPO and SAC)")
    r.add_argument("--out", required=True)
    r.set_defaults(func=_train_policy)

    rp = sub.add_parser("reproduce", help="a paper's experiments on simulator data -> tables")
    rp.add_argument("paper", choices=["bai2019", "sarcevic2023", "fusion2025"])
    rp.add_argument("--quick", action="store_true", help="fewer repeats and samples (< 3 min)")
    rp.add_argument("--tiny", action="store_true", help="smoke-test size (tests)")
    rp.add_argument("--seed", type=int, default=0)
    rp.add_argument("--out", default=None, help="default runs/reproduce/PAPER")
    rp.set_defaults(func=_reproduce)
    return p


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
