"""Quadruped env.step cost against bare mj_step physics of the same model, both action modes.

Ratio = (time of frame_skip bare ``mj_step`` calls) / (time of one ``env.step``): 1.0 means
the env adds nothing on top of physics. Targets (issue 3): >= 0.6 in gait mode, >= 0.75 in
joints mode. Physics is timed on the env's own model and state, interleaved with the env
steps in short rounds so background load hits both alike.

    python bench/quadruped_step.py [--layout flat] [--steps 2000]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from terrain_env.envs.quadruped import QuadrupedEnv
from terrain_env.robots.quadruped.gait import GaitCommand, action_from_command


def bench(mode: str, layout: str, steps: int, rounds: int = 10) -> dict:
    env = QuadrupedEnv(layout=layout, action_mode=mode, texture_seed=0)
    env.reset(seed=0)
    action = action_from_command(GaitCommand(vx=0.6)) if mode == "gait" else np.zeros(12)
    for _ in range(100):
        env.step(action)
    m, d = env.model, env.data
    shadow = mujoco.MjData(m)
    t_env = t_phys = 0.0
    per = steps // rounds
    for _ in range(rounds):
        # bare physics from the same (walking) state
        mujoco.mj_copyData(shadow, m, d)
        t0 = time.perf_counter()
        for _ in range(per * env.frame_skip):
            mujoco.mj_step(m, shadow)
        t_phys += time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(per):
            _, _, term, _, _ = env.step(action)
            if term:
                env.reset(seed=1)
        t_env += time.perf_counter() - t0
    n = per * rounds
    return {"mode": mode, "env_us": 1e6 * t_env / n, "physics_us": 1e6 * t_phys / n,
            "ratio": t_phys / t_env}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--layout", default="flat")
    p.add_argument("--steps", type=int, default=2000)
    a = p.parse_args()
    print(f"layout {a.layout}, frame_skip 8 (400 Hz physics, 50 Hz control)")
    print("| mode | env.step us | bare physics us | ratio | target |")
    print("| --- | --- | --- | --- | --- |")
    for mode, target in (("gait", 0.6), ("joints", 0.75)):
        r = bench(mode, a.layout, a.steps)
        print(f"| {mode} | {r['env_us']:.0f} | {r['physics_us']:.0f} | {r['ratio']:.2f} |"
              f" {target} |")


if __name__ == "__main__":
    main()
