"""``terrain-env train-policy``: train an SB3 agent with a belief in its observation."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    Outcome,
    add_command,
    add_force,
    add_robot,
    add_seed,
    check_paths,
    int_upto,
    layout_name,
    since,
    written_since,
)
from terrain_env.utils.limits import MAX_FRAME_SKIP, MAX_PARALLEL, MAX_STEPS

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
    p.add_argument("--steps", type=int_upto(MAX_STEPS), default=100_000,
                   help="env steps in total")
    add_seed(p, "seed of the agent and the envs")
    p.add_argument("--algo", choices=["ppo", "sac"], default="ppo", help="SB3 algorithm")
    p.add_argument("--n-envs", type=int_upto(MAX_PARALLEL), default=4, help="parallel envs")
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
    p.add_argument("--frame-skip", type=int_upto(MAX_FRAME_SKIP), default=None,
                   help="physics steps per decision at 400 Hz (default: the env's; rover 8 = "
                        "50 Hz)")
    p.add_argument("--use-sde", action="store_true",
                   help="explore with gSDE (state-dependent noise; PPO and SAC)")
    p.add_argument("--out", required=True, help="output folder")
    add_force(p)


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


def _action_mode(robot: str, mode: str | None) -> str | None:
    if mode is None:
        return None
    if robot == "rover":
        from terrain_env.robots.rover.constants import ACTION_MODES
    else:
        from terrain_env.robots.quadruped.constants import ACTION_MODES
    if mode not in ACTION_MODES:
        raise ValueError(f"--action-mode {mode!r} is not a {robot} action mode; allowed: "
                         f"{', '.join(ACTION_MODES)}")
    return mode


def _obs_fields(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",")]
    if not all(names):
        raise ValueError(f"--obs-fields must be comma-separated field names, got {text!r}")
    return names


def run(args: argparse.Namespace) -> Outcome:
    from policies.rl import policy_paths, train

    belief = _belief(args.belief)
    action_mode = _action_mode(args.robot, args.action_mode)
    obs_fields = _obs_fields(args.obs_fields)
    env_kwargs = {k: v for k, v in (("action_mode", action_mode),
                                    ("frame_skip", args.frame_skip)) if v is not None}
    check_paths(args, *policy_paths(args.out, belief, role="--out"), record_beside=args.out,
                folder=True)
    start = since()
    path = train(args.robot, belief, args.steps, args.seed, args.out, args.algo, args.n_envs,
                 args.layout, subprocess=args.subprocess, verbose=1,
                 obs_fields=obs_fields, env_kwargs=env_kwargs or None,
                 algo_kwargs={"use_sde": True} if args.use_sde else None, force=args.force)
    print(f"model -> {path}")
    out = Path(args.out)
    return Outcome({"seed": args.seed}, written_since(out, start, [path]), out)
