"""The Husky A200 rover variant and the data-set materials: the data sheet's numbers, the
stream's channel names, driving, and soft ground that a wheel feels."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest

import terrain_env  # noqa: F401
from terrain_env.envs.rover import RoverEnv
from terrain_env.robots.rover import get_rover
from terrain_env.terrain.layout import PRESETS
from terrain_env.terrain.materials import (
    ALL_MATERIAL_NAMES,
    DATASET_MATERIAL_NAMES,
    MATERIAL_NAMES,
    get_material,
)

os.environ.setdefault("MUJOCO_GL", "egl")

NEW = ("asphalt", "flooring", "sandy_loam", "packed_snow", "deep_snow", "dirt_road")


def _flat(material: str, length_m: float = 6.0) -> dict:
    return {"kind": "stripes", "materials": [material], "length_m": length_m}


def _mean_speed(material: str, speed: float, seconds: float, settle_s: float) -> tuple:
    """Mean ground speed after ``settle_s`` of a straight-ahead drive; also the last info."""
    env = RoverEnv(layout=_flat(material), robot="husky")
    env.reset(seed=0)
    a = np.array([speed / env.robot.max_speed, 0.0], np.float32)
    speeds = []
    for i in range(int(seconds / env.dt)):
        _, _, term, _, info = env.step(a)
        assert not info["physics_error"], material
        if i * env.dt >= settle_s:
            speeds.append(info["speed"])
        if term:
            break
    return float(np.mean(speeds)), info


def test_husky_has_the_data_sheet_numbers():
    env = gym.make("terrain_env/Rover-v0", robot="husky", layout="flat", material_variation=0)
    env.reset(seed=0)
    u = env.unwrapped
    m = u.model
    assert float(m.body_mass.sum()) == pytest.approx(50.0, rel=0.05)  # data sheet: 50 kg
    spec = get_rover("husky")
    assert spec.wheel_radius == pytest.approx(0.165, abs=0.001)  # 330 mm (13 in) wheels
    assert spec.track == pytest.approx(0.555)
    assert spec.max_speed == pytest.approx(1.0)
    assert float(m.geom("wheel_FL").size[0]) == pytest.approx(spec.wheel_radius)
    fl, fr, rl = (m.body(f"wheel_{w}").pos for w in ("FL", "FR", "RL"))
    assert fl[1] - fr[1] == pytest.approx(0.555)  # track
    assert fl[0] - rl[0] == pytest.approx(0.512)  # wheelbase
    assert spec.max_wheel_speed * spec.wheel_radius > spec.max_speed  # room to steer at 1 m/s


def test_husky_streams_the_jackals_channels():
    husky = gym.make("terrain_env/Rover-v0", robot="husky", layout="flat").unwrapped
    jackal = gym.make("terrain_env/Rover-v0", layout="flat").unwrapped
    assert husky.sensor_channels == jackal.sensor_channels
    assert husky.sensor_rate_hz == jackal.sensor_rate_hz


def test_husky_drives_at_its_top_speed_on_flat_ground():
    env = gym.make("terrain_env/Rover-v0", robot="husky", layout="flat")
    obs, _ = env.reset(seed=0)
    top = 0.0
    for _ in range(int(2.0 / env.unwrapped.dt)):
        obs, _, term, _, info = env.step(np.array([1.0, 0.0], np.float32))
        assert env.observation_space.contains(obs)
        assert not info["physics_error"]
        assert not term
        top = max(top, info["speed"])
    assert top > 0.7


def test_dataset_materials_are_in_the_catalogue_and_build():
    assert set(NEW) == set(DATASET_MATERIAL_NAMES)
    assert set(ALL_MATERIAL_NAMES) == set(MATERIAL_NAMES) | set(NEW)
    for name in NEW:
        m = get_material(name)
        assert len(m.labels) == 4 and m.description
    # the core catalogue, and the presets built from it, are left as they are
    assert not set(NEW) & set(MATERIAL_NAMES)
    assert PRESETS["mixed"]["materials"] == list(MATERIAL_NAMES)
    env = RoverEnv(layout={"kind": "stripes", "materials": list(NEW), "length_m": 1.5},
                   robot="husky")
    env.reset(seed=0)
    assert set(env.arena.material_names) == set(NEW)
    for _ in range(50):
        _, _, _, _, info = env.step(np.array([0.6, 0.0], np.float32))
        assert not info["physics_error"]


def test_soft_ground_slows_the_husky():
    """Sandy loam and deep snow sink and resist: slower than asphalt at the same command."""
    asphalt, _ = _mean_speed("asphalt", 0.6, 3.0, 1.0)
    loam, _ = _mean_speed("sandy_loam", 0.6, 3.0, 1.0)
    snow, info = _mean_speed("deep_snow", 0.6, 3.0, 1.0)
    assert asphalt > 0.45
    assert loam < 0.8 * asphalt
    assert snow < 0.8 * asphalt
    assert info["terrain"] == "deep_snow"
