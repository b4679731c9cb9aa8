"""The terrain matters at one fixed trot: slip on ice/snow, sinkage on sand/soft, shaking on bricks.

``python tests/test_quadruped_terrain.py`` prints the table in
docs/results/2026-12-13-quadruped-gait-table.md.
"""

from __future__ import annotations

import numpy as np
import pytest

from terrain_env.envs.quadruped import QuadrupedEnv
from terrain_env.robots.quadruped.gait import GaitCommand, action_from_command

GAIT = GaitCommand(vx=0.6, step_freq=3.0, step_height=0.07)


def measure(material: str, seeds: int = 2, seconds: float = 6.0, vx: float = 0.6) -> dict:
    """Walk one material at the fixed gait: slip (m/s), sinkage (mm), gyro rms, falls."""
    slip, sink, gyro, falls, dist = [], [], [], 0, []
    action = action_from_command(GaitCommand(vx=vx, step_freq=3.0, step_height=0.07))
    for seed in range(seeds):
        env = QuadrupedEnv(layout={"kind": "stripes", "materials": [material], "length_m": 10.0},
                           sensor_noise=False, texture_seed=seed)
        env.reset(seed=seed)
        d, robot = env.data, env.robot
        radius = float(env.model.geom_size[robot.foot_geom_ids[0], 0])
        ff = [env.sensor_channels.index(f"foot_force_{leg}") for leg in ("FL", "FR", "RL", "RR")]
        g = env.sensor_channels.index("gyro_x")
        t = 0.0
        for _ in range(int(seconds / env.dt)):
            _, _, term, _, info = env.step(action)
            t += env.dt
            if t > 1.0:  # skip the start transient
                slip.append(info["foot_slip"] / env.dt)
                gyro.append(info["sensors"][:, g : g + 3])
                feet = d.site_xpos[robot.foot_site_ids]
                down = info["sensors"][-1, ff] > 20.0
                if down.any():
                    ground = env.arena.height_at(feet[down, 0], feet[down, 1])
                    sink.append(np.mean(ground + radius - feet[down, 2]))
            if term:
                falls += info["termination"] in ("tilted", "fell_low")
                break
        dist.append(info["position"][0])
    gyro_all = np.concatenate(gyro)
    return {"slip_m_s": float(np.mean(slip)), "sink_mm": 1e3 * float(np.mean(sink)),
            "gyro_rms": float(np.sqrt(np.mean(gyro_all**2))), "falls": falls / seeds,
            "distance_m": float(np.mean(dist))}


@pytest.fixture(scope="module")
def concrete() -> dict:
    return measure("concrete")


def test_slips_more_on_ice_and_snow(concrete: dict) -> None:
    for mat in ("ice", "snow"):
        m = measure(mat)
        assert m["slip_m_s"] > 2.0 * concrete["slip_m_s"] or m["falls"] > concrete["falls"], mat


def test_sinks_deeper_on_sand_and_soft_ground(concrete: dict) -> None:
    for mat in ("sand", "grass", "carpet"):
        assert measure(mat)["sink_mm"] > concrete["sink_mm"] + 2.0, mat


def test_bricks_shake_the_trunk(concrete: dict) -> None:
    # about 2x on MuJoCo 4.0-4.2 (1.96x on 4.2.0); 1.5x leaves room for the release's solver
    assert measure("uneven_bricks")["gyro_rms"] >= 1.5 * concrete["gyro_rms"]


if __name__ == "__main__":
    print("| material | slip m/s | sinkage mm | trunk gyro rms rad/s | falls | distance m |")
    print("| --- | --- | --- | --- | --- | --- |")
    for mat in ("concrete", "synthetic_track", "ice", "snow", "sand", "grass", "carpet",
                "uneven_bricks", "slope"):
        r = measure(mat, seeds=3)
        print(f"| {mat} | {r['slip_m_s']:.3f} | {r['sink_mm']:.1f} | {r['gyro_rms']:.3f} |"
              f" {r['falls']:.2f} | {r['distance_m']:.2f} |")
