"""``terrain-env train-policy``: train an SB3 agent with a belief in its observation."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_robot,
    add_seed,
    layout_name,
    positive_int,
    since,
    written_since,
)

DESCRIPTION = """\
Train a PPO or SAC agent on the robot's env with a belief appended to its observation, and
save OUT/model.zip with config.json (the belief, observation fields and env options, which
'terrain-env compare' reuses) and the observation normalisation."""

EXAMPLES = (
    "terrain-env train-policy --belief oracle --steps 200000 --out runs/ppo_oracle",
    "terrain-env train-policy --belief runs/models/rover.safetensors --action-mode speed "
    "--frame-skip 24 --out runs/ppo_classifier",
    "terrain-env train-policy --robot rover --algo sac --use-sde --steps 50000 --out runs/sac",
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "train-policy", run, "train an SB3 agent with a belief mode",
                    DESCRIPTION, EXAMPLES, parents)
    add_robot(p)
    p.add_argument("--belief", default="none",
                   help="none, uniform, oracle, or a saved classifier (PATH or classifier:PATH)")
    p.add_argument("--steps", type=positive_int, default=100_000, help="env steps in total")
    add_seed(p, "seed of the agent and the envs")
    p.add_argument("--algo", choices=["ppo", "sac"], default="ppo", help="SB3 algorithm")
    p.add_argument("--n-envs", type=positive_int, default=4, help="parallel envs")
    p.add_argument("--layout", type=layout_name, default=None, metavar="PRESET",
                   help="training course preset (default: the env's)")
    p.add_argument("--subprocess", action="store_true",
                   help="run the envs in SubprocVecEnv worker processes")
    p.add_argument("--obs-fields", default=None, metavar="NAME,NAME,...",
                   help="keep only these observation fields (comma-separated names of the "
                        "env's observation_structure); the belief is appended after them "
                        "(default: all)")
    p.add_argument("--action-mode", default=None,
                   help="the env's action_mode (rover: velocity, speed, wheels; quadruped: "
                        "gait, joints); default: the env's")
    p.add_argument("--frame-skip", type=positive_int, default=None,
                   help="physics steps per decision (default: the env's; rover 8 = 50 Hz)")
    p.add_argument("--use-sde", action="store_true",
                   help="explore with gSDE (state-dependent noise; PPO and SAC)")
    p.add_argument("--out", required=True, help="output folder")


def _belief(spec: str) -> str:
    """A source name or a classifier's model path (``classifier:`` prefix optional)."""
    from terrain_env.wrappers.belief import SOURCES

    if spec in SOURCES:
        return spec
    path = spec.split(":", 1)[1] if spec.startswith("classifier:") else spec
    if not Path(path).is_file():
        raise FileNotFoundError(f"--belief must be one of {', '.join(SOURCES)} or a saved "
                                f"classifier's path, got {spec!r} (no such file)")
    return path


def run(args: argparse.Namespace) -> Outcome:
    from policies.rl import train

    belief = _belief(args.belief)
    env_kwargs = {k: v for k, v in (("action_mode", args.action_mode),
                                    ("frame_skip", args.frame_skip)) if v}
    start = since()
    path = train(args.robot, belief, args.steps, args.seed, args.out, args.algo, args.n_envs,
                 args.layout, subprocess=args.subprocess, verbose=1,
                 obs_fields=args.obs_fields.split(",") if args.obs_fields else None,
                 env_kwargs=env_kwargs or None,
                 algo_kwargs={"use_sde": True} if args.use_sde else None)
    print(f"model -> {path}")
    out = Path(args.out)
    return Outcome({"seed": args.seed}, written_since(out, start, [path]), out)
