"""terrain_env/Quadruped-v0: API conventions, stream, determinism, walking, terrain signatures."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from terrain_env.envs.quadruped import QuadrupedEnv
from terrain_env.robots.quadruped import QUADRUPED_SCALED_XML
from terrain_env.robots.quadruped.gait import GaitCommand, action_from_command

LEGS = ("FL", "FR", "RL", "RR")
CONCRETE = {"kind": "stripes", "materials": ["concrete"], "length_m": 10.0}


def _gait(vx: float, **kw) -> np.ndarray:
    return action_from_command(GaitCommand(vx=vx, **kw))


@pytest.mark.parametrize("mode", ["gait", "joints"])
def test_check_env(mode: str) -> None:
    env = QuadrupedEnv(layout="flat", action_mode=mode, texture_seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # finite observation bounds: no warning left
        gym_check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)


def test_stream_channels_and_info() -> None:
    env = QuadrupedEnv(layout="fusion2025", texture_seed=0)
    _, info = env.reset(seed=0)
    ch = env.sensor_channels
    for name in ("acc_x", "gyro_z", "foot_vel_FL_x", "foot_vel_RR_z", "joint_pos_FL_hip",
                 "joint_vel_RR_calf", "joint_torque_FR_thigh", "foot_force_RL", "cmd_vx",
                 "cmd_wz"):
        assert name in ch
    assert len(ch) == len(set(ch)) == 6 + 12 + 36 + 4 + 6
    _, r, _, _, info = env.step(_gait(0.5))
    assert info["sensors"].shape == (env.frame_skip, len(ch))
    assert info["terrain"] == "concrete" and info["feet_terrain"] == ("concrete",) * 4
    np.testing.assert_array_equal(info["terrain_labels"], [0, 0, 0, 0])
    terms = {k: v for k, v in info.items() if k.startswith("reward_")}
    assert r == pytest.approx(sum(terms.values()), abs=1e-12) and len(terms) == 6
    assert info["termination"] is None


def test_masked_labels_on_snow() -> None:
    env = QuadrupedEnv(layout={"kind": "stripes", "materials": ["snow"]}, texture_seed=0)
    _, info = env.reset(seed=1)
    lab = info["terrain_labels"]
    assert info["terrain"] == "snow" and lab[1] == 1 and np.isnan(lab[[0, 2, 3]]).all()


def test_deterministic() -> None:
    runs = []
    for _ in range(2):
        env = QuadrupedEnv(layout="mixed", action_mode="joints")
        obs, _ = env.reset(seed=123)
        env.action_space.seed(5)
        out = [obs]
        for _ in range(30):
            obs, r, term, _, info = env.step(env.action_space.sample())
            out += [obs, np.array([r]), info["sensors"]]
            if term:
                break
        runs.append(np.concatenate([np.ravel(o) for o in out]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_foot_velocity_matches_finite_difference() -> None:
    """foot_vel_* (J(q) qdot from encoders) vs d/dt of the foot position in the trunk frame."""
    env = QuadrupedEnv(layout="flat", action_mode="gait", frame_skip=1, sensor_noise=False,
                       texture_seed=0)
    env.reset(seed=0)
    d, robot = env.data, env.robot
    cols = [env.sensor_channels.index(f"foot_vel_{leg}_{a}") for leg in LEGS for a in "xyz"]
    pos, vel = [], []
    for _ in range(400):
        _, _, _, _, info = env.step(_gait(0.6))
        rot = d.xmat[robot.trunk_id].reshape(3, 3)
        pos.append(((d.site_xpos[robot.foot_site_ids] - d.xpos[robot.trunk_id]) @ rot).ravel())
        vel.append(info["sensors"][0, cols])
    pos, vel = np.array(pos), np.array(vel)
    dt = env.model.opt.timestep
    fd = (pos[2:] - pos[:-2]) / (2 * dt)  # centred on the state that sample i+2 reports
    err = np.abs(fd[:-1] - vel[2:-1])
    scale = np.sqrt(np.mean(vel**2))
    assert scale > 0.2  # the feet really move
    assert np.median(err) < 0.02 * scale and np.percentile(err, 95) < 0.1 * scale


@pytest.mark.parametrize("seed", range(5))
def test_trot_walks_5_m_on_concrete(seed: int) -> None:
    env = QuadrupedEnv(layout=CONCRETE, task_config={"vx_range": (0.8, 0.8)})
    env.reset(seed=seed)
    for _ in range(500):
        _, _, term, _, info = env.step(_gait(0.9))
        assert not term, info["termination"]
        if info["position"][0] > 5.0:
            break
    assert info["position"][0] > 5.0


def test_bad_input_names_the_value() -> None:
    with pytest.raises(ValueError, match="unknown action_mode 'wheels'.*gait"):
        QuadrupedEnv(action_mode="wheels")
    with pytest.raises(ValueError, match="unknown task 'dance'"):
        QuadrupedEnv(task="dance")
    with pytest.raises(ValueError, match="joint 'FL_hip_joint' not found"):
        QuadrupedEnv(xml_file=QUADRUPED_SCALED_XML)
    with pytest.raises(ValueError, match="unknown velocity config key"):
        QuadrupedEnv(task_config={"speed": 1})
    env = QuadrupedEnv(layout="flat")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(12))


def test_user_model_env() -> None:
    spec = {
        "joints": [f"big_{leg}_{j}_joint" for leg in LEGS for j in ("hip", "thigh", "calf")],
        "foot_geoms": [f"big_{leg}_foot" for leg in LEGS],
        "foot_sites": [f"big_{leg}_foot_site" for leg in LEGS],
        "imu_site": "big_imu",
    }
    env = QuadrupedEnv(layout=CONCRETE, xml_file=QUADRUPED_SCALED_XML, robot_spec=spec)
    env.reset(seed=0)
    assert env.robot.standing_height == pytest.approx(1.2 * 0.308, abs=0.01)
    for _ in range(150):
        _, _, term, _, info = env.step(_gait(0.6))
        assert not term, info["termination"]
    assert info["position"][0] > 1.0


def test_render_rgb_array() -> None:
    env = QuadrupedEnv(layout="flat", render_mode="rgb_array", width=64, height=48,
                       texture_seed=0)
    env.reset(seed=0)
    try:
        img = env.render()
    except Exception as exc:  # no OpenGL on this machine: nothing to test
        pytest.skip(f"no rendering backend: {exc}")
    finally:
        env.close()
    assert img.shape == (48, 64, 3) and img.std() > 0


@pytest.mark.slow
@pytest.mark.parametrize("vx", [0.2, 0.6, 1.0])
def test_trot_30_s_in_env(vx: float) -> None:
    """The issue's walking criterion in the env itself: noisy IMU feedback, hfield concrete."""
    layout = {"kind": "stripes", "materials": ["concrete"], "length_m": 40.0}
    env = QuadrupedEnv(layout=layout, texture_seed=0)
    env.reset(seed=0)
    for _ in range(1500):
        _, _, term, _, info = env.step(_gait(vx))
        assert not term, info["termination"]
    assert info["position"][0] > 0.5 * vx * 30.0


def test_course_end_is_finished_without_penalty() -> None:
    short = {"kind": "stripes", "materials": ["concrete"], "length_m": 1.5, "lead_in_m": 0.5}
    env = QuadrupedEnv(layout=short, texture_seed=0)
    env.reset(seed=0)
    for _ in range(400):
        _, _, term, _, info = env.step(_gait(1.0))
        if term:
            break
    assert info["termination"] == "finished" and info["reward_fall"] == 0.0
