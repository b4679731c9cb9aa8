"""Rover env: API conventions, determinism, reward bookkeeping, terrain physics, bad input."""

from __future__ import annotations

import os
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import terrain_env  # noqa: F401
from terrain_env.envs.rover import RoverEnv
from terrain_env.experiments.signatures import measure_material
from terrain_env.terrain.layout import TerrainLayout

SHORT = {"kind": "stripes", "materials": ["concrete", "gravel", "sand"], "length_m": 2.0}


def test_gymnasium_and_sb3_check_env_pass_without_warnings():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(RoverEnv(layout=SHORT), skip_render_check=True)
        sb3_check_env(RoverEnv(layout=SHORT), warn=True)


def test_gym_make_registered_id_and_spaces():
    env = gym.make("terrain_env/Rover-v0", layout=SHORT)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    u = env.unwrapped
    assert u.sensor_rate_hz == pytest.approx(400.0)
    assert info["sensors"].shape == (8, len(u.sensor_channels))
    assert {"acc_x", "gyro_z", "mag_y", "wheel_vel_FL", "torque_RR"} <= set(u.sensor_channels)
    total = sum(s.stop - s.start for s in u.observation_structure.values())
    assert total == env.observation_space.shape[0]


def _rollout(seed: int, n: int = 60):
    env = RoverEnv(layout=SHORT)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(123)
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-0.2, 1, 2).astype(np.float32))
        out += [obs, np.array([r]), info["sensors"]]
        if term:
            break
    return out


def test_same_seed_bit_identical_and_other_seed_differs():
    a, b, c = _rollout(3), _rollout(3), _rollout(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def test_reward_equals_sum_of_terms():
    env = RoverEnv(layout=SHORT)
    env.reset(seed=0)
    for _ in range(50):
        _, r, term, _, info = env.step(np.array([0.8, 0.1], np.float32))
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert len(terms) == 6
        assert r == pytest.approx(sum(terms), abs=1e-12)
        if term:
            break


def test_wheel_contact_friction_equals_material_under_it():
    env = RoverEnv(layout={"kind": "stripes", "materials": ["concrete", "ice", "grass"],
                           "length_m": 1.5})
    env.reset(seed=0)
    wheels = {env.model.geom(f"wheel_{w}").id for w in ("FL", "FR", "RL", "RR")}
    edges = env.arena.tilemap.x_edges
    seen = set()
    for _ in range(250):
        env.step(np.array([0.5, 0.0], np.float32))
        d = env.data
        for c in d.contact[: d.ncon]:
            if c.geom1 in wheels or c.geom2 in wheels:
                tile = c.geom2 if c.geom1 in wheels else c.geom1
                tile_material = env.model.geom(tile).name.split("_", 3)[3]
                expected = env.arena.materials[env.arena.material_names.index(tile_material)]
                # contact friction is (slide, slide, spin, roll, roll)
                assert c.friction[0] == pytest.approx(expected.friction[0], rel=1e-6)
                assert c.friction[2] == pytest.approx(expected.friction[1], rel=1e-6)
                if np.min(np.abs(edges - c.pos[0])) > 0.05:  # the tile is the one under it
                    assert env.arena.material_at(c.pos[0], c.pos[1]) == tile_material
                seen.add(tile_material)
    assert seen == {"concrete", "ice", "grass"}


def test_layout_seams_have_no_height_step():
    env = RoverEnv(layout={"kind": "grid", "materials": ["gravel", "concrete", "uneven_bricks",
                                                          "slope", "grass_stone"],
                           "tile_m": 1.0, "n_x": 4, "n_y": 3})
    env.reset(seed=5)
    arena, m, d = env.arena, env.model, env.data
    ys = np.linspace(-1.4, 1.4, 57)
    gid = np.zeros(1, np.int32)
    for xe in arena.tilemap.x_edges[1:-1]:
        left, right = arena.height_at(xe - 1e-6, ys), arena.height_at(xe + 1e-6, ys)
        assert np.max(np.abs(left - right)) < 1e-4
        for y in ys[::8]:  # the compiled model agrees with the query
            for dx in (-0.01, 0.01):
                dist = mujoco.mj_ray(m, d, np.array([xe + dx, y, 3.0]), np.array([0, 0, -1.0]),
                                     np.array([0, 0, 1, 0, 0, 0], np.uint8), 1, -1, gid)
                assert 3.0 - dist == pytest.approx(arena.height_at(xe + dx, y), abs=2e-3)


def test_material_signatures_differ():
    sig = {m: measure_material(m) for m in ("concrete", "gravel", "sand", "ice",
                                                          "grass", "pebbles")}
    assert sig["gravel"]["vibration_rms"] >= 3 * sig["concrete"]["vibration_rms"]
    assert sig["sand"]["sinkage_mm"] >= 5 * sig["concrete"]["sinkage_mm"]
    assert sig["ice"]["slip_m_s"] == max(s["slip_m_s"] for s in sig.values())


def test_nan_physics_ends_episode_with_flag():
    env = RoverEnv(layout=SHORT)
    env.reset(seed=0)
    env.data.qvel[0] = np.nan
    obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
    assert term and info["physics_error"] and info["termination"] == "physics_error"
    assert np.all(np.isfinite(obs)) and np.isfinite(r)


def test_finishing_the_course_terminates_successfully():
    env = RoverEnv(layout={"kind": "stripes", "materials": ["concrete"], "length_m": 2.0})
    env.reset(seed=0)
    for _ in range(400):
        _, _, term, _, info = env.step(np.array([1.0, 0.0], np.float32))
        if term:
            break
    assert info["termination"] == "finished"


@pytest.mark.parametrize("spec, match", [
    ({"kind": "stripes", "materials": ["lava"]}, "unknown material 'lava'"),
    ({"kind": "spiral", "materials": ["concrete"]}, "unknown layout kind 'spiral'"),
    ({"kind": "stripes", "materials": ["concrete"], "length_m": -2}, "length_m must be > 0"),
    ({"kind": "grid", "materials": ["concrete"], "tile_m": 0}, "tile_m must be > 0"),
    ({"kind": "grid", "materials": ["concrete"], "n_x": 2.5}, "n_x must be a positive integer"),
    ({"kind": "stripes", "materials": ["concrete"], "colour": 1}, "unknown key"),
    ("moon", "unknown layout preset 'moon'"),
])
def test_bad_layouts_raise_clear_errors(spec, match):
    with pytest.raises(ValueError, match=match):
        TerrainLayout.from_spec(spec)


def test_bad_actions_and_arguments_raise_clear_errors():
    env = RoverEnv(layout=SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="unknown task"):
        RoverEnv(layout=SHORT, task="dance")
    with pytest.raises(ValueError, match="unknown action_mode"):
        RoverEnv(layout=SHORT, action_mode="teleport")
    with pytest.raises(ValueError, match="frame_skip"):
        RoverEnv(layout=SHORT, frame_skip=0)


def test_layout_kinds_sample_deterministically():
    for name in ("bai2019", "sarcevic2023", "mixed"):
        lay = TerrainLayout.from_spec(name)
        a, b = lay.sample(np.random.default_rng(0)), lay.sample(np.random.default_rng(0))
        assert a.key() == b.key()
    patches = TerrainLayout.from_spec({"kind": "patches", "materials": ["concrete", "ice"]})
    tm = patches.sample(np.random.default_rng(1))
    assert tm.tile_material.shape == (16, 6)


def test_wheels_mode_and_render_rgb_array():
    os.environ.setdefault("MUJOCO_GL", "egl")
    env = RoverEnv(layout=SHORT, action_mode="wheels", render_mode="rgb_array", width=96,
                   height=64)
    env.reset(seed=0)
    env.step(np.array([0.5, 0.5], np.float32))
    img = env.render()
    assert img.shape == (64, 96, 3) and img.std() > 0
    env.close()


def test_speed_mode_is_velocity_mode_without_yaw():
    """action_mode='speed': a in [-1, 1] -> (a + 1) / 2 x max speed, steering by the lane
    assist only: the same trajectory as velocity mode at that speed with a zero yaw action."""
    a, b = RoverEnv(layout=SHORT, action_mode="speed"), RoverEnv(layout=SHORT)
    assert a.action_space.shape == (1,)
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    for t in range(60):
        u = -0.6 + 0.02 * t
        oa, ra, *_ = a.step(np.array([u], np.float32))
        ob, rb, *_ = b.step(np.array([(u + 1) / 2, 0.0], np.float32))
        assert np.array_equal(oa, ob) and ra == rb
    with pytest.raises(ValueError, match="lane_assist=False"):
        RoverEnv(layout=SHORT, action_mode="speed", lane_assist=False)


def test_small_rover_variant_runs_and_differs():
    env = RoverEnv(layout=SHORT, robot="small", material_variation=0.0)  # no payload
    obs, info = env.reset(seed=0)
    assert env.robot.max_speed == pytest.approx(0.6)
    assert float(env.model.body_subtreemass[env.model.body("chassis").id]) == pytest.approx(0.6)
    for _ in range(100):
        obs, r, term, _, info = env.step(np.array([1.0, 0.0], np.float32))
        assert env.observation_space.contains(obs)
    assert 0.3 < info["speed"] < 0.7
    with pytest.raises(ValueError, match="unknown rover 'tank'"):
        RoverEnv(layout=SHORT, robot="tank")


def test_time_limit_keeps_its_seconds_with_another_frame_skip():
    from policies.rl import make_vec
    from terrain_env.registration import time_limit_steps

    assert time_limit_steps("terrain_env/Rover-v0") == 6000  # 120 s at 50 Hz
    assert time_limit_steps("terrain_env/Rover-v0", 16) == 3000
    assert time_limit_steps("terrain_env/Quadruped-v0", 16) == 750
    with pytest.raises(ValueError, match="frame_skip must be a positive integer, got 0"):
        time_limit_steps("terrain_env/Rover-v0", 0)
    venv = make_vec("rover", env_kwargs={"frame_skip": 16}, layout=SHORT)
    assert venv.envs[0].unwrapped.max_episode_steps == 3000
    venv.close()
    # the env truncates itself after its task's seconds, at any frame_skip, via gym.make too
    env = gym.make("terrain_env/Rover-v0", layout=SHORT, frame_skip=40,
                   task_config={"time_limit_s": 0.5})
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(2))
        steps += 1
    assert steps == 5 and env.unwrapped.metadata["render_fps"] == pytest.approx(10.0)


@pytest.mark.parametrize("seed", [20008, 20009])
def test_starts_above_a_ramp_beside_it_on_a_grid(seed: int) -> None:
    """On these seeds the start straddles a tile border with a ramp tile under one side; the
    start height follows the highest ground under every wheel, so nothing starts inside it."""
    env = gym.make("terrain_env/Rover-v0", layout="mixed")
    _, info = env.reset(seed=seed)
    d = env.unwrapped.data
    assert "slope" in info["wheels_terrain"] and len(set(info["wheels_terrain"])) == 2
    assert min((d.contact[i].dist for i in range(d.ncon)), default=0.0) > -0.01
    for _ in range(10):
        *_, term, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
        assert not term, info.get("termination")
    env.close()
