"""Benchmark: env.step throughput against bare mj_step physics of the same model.

For each case the env drives the same course; its ctrl/applied-force sequence is replayed on
a fresh MjData with a plain ``mj_step`` loop, so both sides integrate the same trajectory.
Ratio = env physics-steps/s / bare physics-steps/s, both measured in this one process.

    python bench/env_step.py [--steps 1500] [--repeats 3] [--belief NAME=MODEL ...]
"""

from __future__ import annotations

import argparse
import platform
import time

import mujoco
import numpy as np


def bench_env(make, action_fn, steps: int, repeats: int) -> dict:
    env = make()
    best_env, best_bare = np.inf, np.inf
    for r in range(repeats):
        env.reset(seed=r)
        u = env.unwrapped
        m = u.model
        start_state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(m, u.data, start_state, mujoco.mjtState.mjSTATE_INTEGRATION)
        ctrls, forces = [], []
        t0 = time.perf_counter()
        n = 0
        for i in range(steps):
            _, _, term, trunc, _ = env.step(action_fn(i))
            n += 1
            ctrls.append(u.data.ctrl.copy())
            forces.append(u.data.qfrc_applied.copy())
            if term or trunc:
                break
        t_env = time.perf_counter() - t0
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, start_state, mujoco.mjtState.mjSTATE_INTEGRATION)
        t0 = time.perf_counter()
        for c, f in zip(ctrls, forces, strict=True):
            d.ctrl[:] = c
            d.qfrc_applied[:] = f
            for _ in range(u.frame_skip):
                mujoco.mj_step(m, d)
        t_bare = time.perf_counter() - t0
        best_env = min(best_env, t_env / n)
        best_bare = min(best_bare, t_bare / n)
    env.close()
    fs = u.frame_skip
    return {"env_step_us": best_env * 1e6, "bare_us": best_bare * 1e6,
            "env_physics_hz": fs / best_env, "bare_physics_hz": fs / best_bare,
            "ratio": best_bare / best_env}


def cases(models: dict[str, str]):
    import gymnasium as gym

    import terrain_env  # noqa: F401

    out = {
        "rover sarcevic2023 (gym.make, 1 m/s)": (
            lambda: gym.make("terrain_env/Rover-v0", layout="sarcevic2023"),
            lambda i: np.array([0.5, 0.0], np.float32)),
        "rover sarcevic2023 (unwrapped)": (
            lambda: gym.make("terrain_env/Rover-v0", layout="sarcevic2023").unwrapped,
            lambda i: np.array([0.5, 0.0], np.float32)),
        # the Husky A200 with its chassis vibration model (drawn per step, seeded at reset)
        "husky sarcevic2023 (gym.make, half its top speed)": (
            lambda: gym.make("terrain_env/Rover-v0", robot="husky", layout="sarcevic2023"),
            lambda i: np.array([0.5, 0.0], np.float32)),
    }
    for name, path in models.items():  # a classifier in the loop (issue 5's targets)
        robot = "Quadruped" if name == "fusion2025" else "Rover"
        layout = "fusion2025" if robot == "Quadruped" else "sarcevic2023"
        act = (np.array([0.5, 0, 0, 0, 0, 0], np.float32) if robot == "Quadruped"
               else np.array([0.5, 0.0], np.float32))
        out[f"{robot.lower()} {layout} + {name} belief"] = (
            lambda r=robot, lay=layout, p=path: gym.make(f"terrain_env/{r}-v0", layout=lay,
                                                        belief=p),
            lambda i, a=act: a)
    if "terrain_env/Quadruped-v0" in gym.registry:
        rng = np.random.default_rng(0)
        out["quadruped flat (gait mode)"] = (
            lambda: gym.make("terrain_env/Quadruped-v0", layout="flat", action_mode="gait"),
            lambda i: np.array([0.5, 0, 0, 0, 0, 0], np.float32))
        out["quadruped flat (joints mode)"] = (
            lambda: gym.make("terrain_env/Quadruped-v0", layout="flat", action_mode="joints"),
            lambda i: (0.05 * rng.standard_normal(12)).astype(np.float32))
    return out


def _positive_int(text: str) -> int:
    if not (text.strip().isdigit() and int(text) > 0):
        raise argparse.ArgumentTypeError(f"expected a whole number > 0, got {text!r}")
    return int(text)


def _name_model(text: str) -> str:
    name, sep, model = text.partition("=")
    if not (sep and name and model):
        raise argparse.ArgumentTypeError(f"expected NAME=MODEL (e.g. sarcevic2023=runs/m."
                                         f"safetensors), got {text!r}")
    return text


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options, shared with ``terrain-env bench`` (which loads this file)."""
    ap.add_argument("--steps", type=_positive_int, default=1500,
                    help="env steps per repeat (fewer if the episode ends first)")
    ap.add_argument("--repeats", type=_positive_int, default=3,
                    help="repeats per case, reset seeds 0..REPEATS-1; the fastest one counts")
    ap.add_argument("--belief", action="append", default=[], metavar="NAME=MODEL",
                    type=_name_model,
                    help="also time the env with this saved classifier in the loop "
                         "(repeatable; NAME fusion2025 runs on the quadruped)")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_arguments(ap)
    run(ap.parse_args(argv))


def run(args: argparse.Namespace) -> None:
    """Print the table for ``args`` (``steps``, ``repeats``, ``belief``: NAME=MODEL list)."""
    models = dict(b.split("=", 1) for b in args.belief)
    print(f"machine: {platform.processor() or platform.machine()}, python "
          f"{platform.python_version()}, mujoco {mujoco.__version__}")
    print("| case | env.step (us) | bare physics per control step (us) | ratio |")
    print("| --- | --- | --- | --- |")
    for name, (make, act) in cases(models).items():
        r = bench_env(make, act, args.steps, args.repeats)
        print(f"| {name} | {r['env_step_us']:.0f} | {r['bare_us']:.0f} | {r['ratio']:.2f} |")


if __name__ == "__main__":
    main()
