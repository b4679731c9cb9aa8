"""Env API: check_env with warnings as errors on every id and action mode (rendering included),
observation fields declared once and tied to their indices, generated docstrings."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import terrain_env  # noqa: F401
from terrain_env.envs import QuadrupedEnv, RoverEnv
from terrain_env.registration import ENV_IDS
from terrain_env.robots import quadruped as quad
from terrain_env.robots import rover

SHORT = {"kind": "stripes", "materials": ["concrete", "gravel"], "length_m": 2.0}
MODES = [(ROVER, m) for ROVER in ["terrain_env/Rover-v0"] for m in rover.ACTION_MODES] + \
    [(QUAD, m) for QUAD in ["terrain_env/Quadruped-v0"] for m in quad.ACTION_MODES]


@pytest.mark.parametrize(("env_id", "mode"), MODES)
def test_check_env_strict_with_rendering(env_id: str, mode: str) -> None:
    env = gym.make(env_id, layout=SHORT, action_mode=mode, render_mode="rgb_array",
                   width=64, height=48, texture_seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)  # rendering checked in rgb_array mode
        sb3_check_env(env.unwrapped, warn=True)
    frame = env.unwrapped.render()
    assert frame.shape == (48, 64, 3)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_strict_with_a_belief(env_id: str) -> None:
    env = gym.make(env_id, layout=SHORT, belief="oracle")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the one warning a wrapped env always gets, whatever it does
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        check_env(env, skip_render_check=True)
    structure = env.get_wrapper_attr("observation_structure")
    assert structure["belief"] == slice(env.unwrapped.observation.size,
                                        env.observation_space.shape[0])
    assert env.get_wrapper_attr("belief_classes") == ("concrete", "gravel")


def _fields(env, obs) -> dict[str, np.ndarray]:
    return {k: obs[s] for k, s in env.observation_structure.items()}


@pytest.mark.parametrize("mode", list(rover.ACTION_MODES))
def test_rover_fields_tie_names_to_indices(mode: str) -> None:
    env = RoverEnv(layout=SHORT, action_mode=mode, texture_seed=0)
    layout = rover.OBSERVATION
    assert env.observation_structure == layout.structure
    assert env.observation_space.shape == (layout.size,)
    assert sum(f.size for f in layout.fields) == layout.size
    env.reset(seed=0)
    a = np.full(env.action_space.shape, 0.5, np.float32)
    for _ in range(5):
        obs, *_, info = env.step(a)
    f, s, ch = _fields(env, obs), info["sensors"].astype(np.float64), env.sensor_channels

    def cols(*names):
        return s[:, [ch.index(n) for n in names]]

    wheels = [f"wheel_vel_{w}" for w in rover.WHEELS]
    np.testing.assert_allclose(f["speed_estimate"],
                               cols(*wheels).mean() * env.robot.wheel_radius, rtol=1e-5)
    assert f["speed_command"][0] == pytest.approx(env.drive.v_cmd, rel=1e-6)
    np.testing.assert_allclose(f["gyro_mean"], cols("gyro_x", "gyro_y", "gyro_z").mean(0),
                               rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(f["acc_mean"], cols("acc_x", "acc_y", "acc_z").mean(0),
                               rtol=1e-5)
    np.testing.assert_allclose(f["acc_std"], cols("acc_x", "acc_y", "acc_z").std(0), rtol=1e-4)
    np.testing.assert_allclose(f["torque_mean"],
                               cols(*[f"torque_{w}" for w in rover.WHEELS]).mean(0),
                               rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(f["lane_offset"][0], env.task.lane[0], rtol=1e-6)
    np.testing.assert_allclose(f["heading_error"][0], env.task.lane[1], rtol=1e-6)
    assert f["progress"][0] == pytest.approx(env.task.course_progress(info["position"][0]),
                                             rel=1e-6)


@pytest.mark.parametrize("mode", list(quad.ACTION_MODES))
def test_quadruped_fields_tie_names_to_indices(mode: str) -> None:
    env = QuadrupedEnv(layout=SHORT, action_mode=mode, texture_seed=0)
    layout = quad.observation_layout(mode)
    assert env.observation_structure == layout.structure
    assert env.observation_space.shape == (layout.size,)
    assert np.all(np.isfinite(env.observation_space.low))
    assert np.all(np.isfinite(env.observation_space.high))
    env.reset(seed=0)
    a = np.full(env.action_space.shape, 0.1, np.float32)
    for _ in range(5):
        obs, *_, info = env.step(a)
    f, s, ch = _fields(env, obs), info["sensors"][-1].astype(np.float64), env.sensor_channels
    sfx = quad.JOINT_SUFFIXES
    np.testing.assert_allclose(f["gyro"], [s[ch.index(f"gyro_{a}")] for a in "xyz"], rtol=1e-6)
    np.testing.assert_allclose(f["joint_pos"],
                               [s[ch.index(f"joint_pos_{j}")] for j in sfx]
                               - env.robot.standing_pose(), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(f["joint_vel"], [s[ch.index(f"joint_vel_{j}")] for j in sfx],
                               rtol=1e-6)
    contact = [s[ch.index(f"foot_force_{leg}")] > env.task_config.contact_force_n
               for leg in quad.LEGS]
    np.testing.assert_array_equal(f["foot_contact"], np.array(contact, np.float32))
    np.testing.assert_allclose(f["command"], info["command"][[0, 1, 5]], rtol=1e-6)
    np.testing.assert_allclose(f["last_action"], a)
    assert np.linalg.norm(f["gravity"]) == pytest.approx(1.0, abs=1e-5)
    assert f["gravity"][2] < -0.9  # upright: gravity points down the trunk's z axis
    assert np.linalg.norm(f["gait_phase"]) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("cls", [RoverEnv, QuadrupedEnv])
def test_docstrings_are_generated_from_the_declarations(cls) -> None:
    doc = cls.__doc__
    for section in ("## Action Space", "## Observation Space", "## Rewards",
                    "## Starting State", "## Episode End", "## Arguments", "## Version History"):
        assert section in doc
    env = cls(layout=SHORT)
    for name in env.observation_structure:
        assert f"`{name}`" in doc
    for term in env.task.terms:
        assert f"`{term}`" in doc


def test_ids_work_from_other_tools() -> None:
    """``module:id`` (what RLlib and config files pass) imports the package itself, and
    gymnasium's own vector constructor builds the envs."""
    import subprocess
    import sys

    code = ("import gymnasium as gym; e = gym.make('terrain_env:terrain_env/Rover-v0', "
            "layout='flat'); print(e.reset(seed=0)[0].shape)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "(20,)"
    venv = gym.make_vec("terrain_env/Quadruped-v0", num_envs=2, vectorization_mode="sync",
                        layout=SHORT)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, quad.observation_layout("gait").size)
    venv.close()
