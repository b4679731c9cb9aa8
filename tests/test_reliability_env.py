"""Issue 16, env side: bad arguments are refused at construction with the key named, nothing
crashes the process, sizes are bounded, the episode rules hold, and envs pickle.

Classes: 4 (the process dies), 5 (arguments that fail later), 6 (size guards), 8 (episodes);
class 10 (pickling) is in ``test_reliability_pickle.py``. Both envs wherever the argument exists
on both.
"""

from __future__ import annotations

import copy
import pickle
import subprocess
import sys
import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import terrain_env  # noqa: F401  (registers the ids)
from terrain_env.envs import QuadrupedEnv, RoverEnv
from terrain_env.robots.quadruped.constants import JOINT_NAMES
from terrain_env.robots.quadruped.model import QUADRUPED_XML
from terrain_env.sensors.noise import ChannelNoise
from terrain_env.terrain import layout as layout_mod
from terrain_env.terrain.layout import TerrainLayout
from terrain_env.utils import limits

pytestmark = pytest.mark.reliability

TINY = {"kind": "stripes", "materials": ["concrete"], "length_m": 2.0}
ENVS = {"rover": RoverEnv, "quadruped": QuadrupedEnv}
IDS = {"rover": "terrain_env/Rover-v0", "quadruped": "terrain_env/Quadruped-v0"}
BOTH = sorted(ENVS)


def _make(robot: str, **kw):
    return ENVS[robot](**{"layout": TINY, **kw})


def _action(env) -> np.ndarray:
    return np.full(env.action_space.shape, 0.3, np.float32)


# -- 4: the process dies -----------------------------------------------------------------------
@pytest.mark.parametrize(("spec", "match"), [
    ({"imu_site": None}, "imu_site must be a non-empty string, got None"),
    ({"imu_site": 3}, "imu_site must be a non-empty string"),
    ({"joints": [None] * 12}, r"joints\[0\] must be a non-empty string, got None"),
    ({"joints": [*JOINT_NAMES[:11], 5]}, r"joints\[11\] must be a non-empty string, got 5"),
    ({"joints": JOINT_NAMES[:11]}, "needs 12 joints"),
    ({"joints": "FL_hip_joint"}, "needs 12 joints"),
    ({"joints": ["FL_hip_joint"] * 12}, "joints names must be distinct"),
    ({"foot_sites": ["a", "b", "c", None]}, r"foot_sites\[3\] must be a non-empty string"),
    ({"foot_geoms": ["FL_foot"]}, "foot_geoms needs 4 names"),
    ({"trunk_body": ["trunk"]}, "trunk_body must be a non-empty string"),
    ({"standing_height": -1}, "standing_height must be > 0"),
    ({"standing_height": float("nan")}, "standing_height must be > 0"),
    ("imu", "robot_spec must be a QuadrupedSpec, a dict or None"),
])
def test_robot_spec_names_are_checked_before_mujoco(spec, match) -> None:
    with pytest.raises(ValueError, match=match):
        QuadrupedEnv(layout=TINY, robot_spec=spec)


def test_robot_spec_none_is_an_error_in_a_fresh_process_not_a_segfault() -> None:
    code = ("import gymnasium as gym, terrain_env\n"
            "try:\n gym.make('terrain_env/Quadruped-v0', robot_spec={'imu_site': None})\n"
            "except ValueError as e:\n print('refused:', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and "refused: robot spec imu_site" in out.stdout, out.stderr


@pytest.mark.parametrize("robot", BOTH)
def test_human_render_without_display_is_refused(robot: str, monkeypatch) -> None:
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ValueError, match="render_mode='human' needs a display"):
        _make(robot, render_mode="human")
    with pytest.raises(ValueError, match="use render_mode='rgb_array'"):
        gym.make(IDS[robot], layout=TINY, render_mode="human")
    monkeypatch.setenv("DISPLAY", "")  # set but empty: still no display
    with pytest.raises(ValueError, match="needs a display"):
        gym.make(IDS[robot], layout=TINY, render_mode="human", belief="oracle")
    assert "human" not in _make(robot).metadata["render_modes"]
    monkeypatch.setenv("DISPLAY", ":12345")  # set, but no X server there: GLFW would exit
    with pytest.raises(ValueError, match="GLFW cannot open DISPLAY=':12345'"):
        gym.make(IDS[robot], layout=TINY, render_mode="human")


# -- 5: arguments that fail later or make no sense ---------------------------------------------
@pytest.mark.parametrize("robot", BOTH)
@pytest.mark.parametrize(("kw", "match"), [
    ({"texture_seed": -1}, "texture_seed must be an integer >= 0, got -1"),
    ({"texture_seed": "a"}, "texture_seed must be an integer >= 0, got 'a'"),
    ({"texture_seed": 1.7}, "texture_seed must be an integer >= 0, got 1.7"),
    ({"texture_seed": True}, "texture_seed must be an integer >= 0, got True"),
    ({"width": -1}, "width must be a positive integer, got -1"),
    ({"height": 0}, "height must be a positive integer, got 0"),
    ({"width": 480.0}, "width must be a positive integer"),
    ({"height": "360"}, "height must be a positive integer"),
    ({"frame_skip": True}, "frame_skip must be a positive integer, got True"),
    ({"frame_skip": 8.0}, "frame_skip must be a positive integer, got 8.0"),
    ({"frame_skip": 0}, "frame_skip must be a positive integer, got 0"),
    ({"sensor_noise": "no"}, "sensor_noise must be True or False, got 'no'"),
    ({"sensor_noise": 0}, "sensor_noise must be True or False"),
    ({"noise_overrides": {"acc_q": ChannelNoise()}}, r"unknown channel\(s\) \['acc_q'\]"),
    ({"noise_overrides": {"acc_x": 0.1}}, r"noise_overrides\['acc_x'\] must be a ChannelNoise"),
    ({"noise_overrides": {"acc_x": {"white": 1}}}, r"unknown field\(s\) \['white'\]"),
    ({"noise_overrides": ["acc_x"]}, "noise_overrides must be a dict"),
    ({"noise_overrides": {"acc_x": {"white_std": float("nan")}}}, "white_std must be >= 0"),
    ({"task": "dance"}, "unknown task 'dance'"),
    ({"task": ["traverse"]}, r"unknown task \['traverse'\]"),
    ({"action_mode": None}, "unknown action_mode None"),
    ({"action_mode": ["gait"]}, "unknown action_mode"),
    ({"layout": {**TINY, "shuffle": "no"}}, "layout shuffle must be True or False, got 'no'"),
    ({"layout": {**TINY, "length_m": None}}, "layout length_m must be > 0"),
    ({"layout": {**TINY, "length_m": float("inf")}}, "layout length_m must be > 0"),
    ({"layout": {**TINY, "length_m": [2.0, "3"]}}, "layout length_m has 2 values"),
    ({"layout": {**TINY, "length_m": ["3"]}}, r"layout length_m\[0\] must be > 0"),
    ({"layout": {**TINY, "width_m": "4"}}, "layout width_m must be > 0.*got '4'"),
    ({"layout": {**TINY, "lead_in_m": float("nan")}}, "layout lead_in_m must be >= 0"),
    ({"layout": {**TINY, "lead_in_m": [1.0]}}, "layout lead_in_m must be >= 0"),
    ({"layout": {"kind": "grid", "materials": ["concrete"], "n_x": 8.0}}, "layout n_x must be"),
    ({"layout": {"kind": "grid", "materials": ["concrete"], "n_y": None}}, "layout n_y must be"),
    ({"layout": {"kind": "grid", "materials": ["concrete"], "tile_m": [2]}}, "layout tile_m"),
    ({"layout": {"kind": "patches", "materials": ["sand"], "n_patches": True}}, "n_patches"),
    ({"layout": {"kind": "stripes", "materials": [None]}}, "materials must be names, got None"),
    ({"layout": {"kind": "stripes", "materials": "concrete"}}, "non-empty list `materials`"),
    ({"layout": {"kind": ["grid"], "materials": ["sand"]}}, "unknown layout kind"),
    ({"layout": {**TINY, 3: 4}}, r"unknown key\(s\) \[3\]"),
])
def test_bad_common_arguments_name_the_key(robot: str, kw: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        _make(robot, **kw)


@pytest.mark.parametrize("robot", BOTH)
@pytest.mark.parametrize("layout", [
    {"kind": "grid", "materials": ["concrete"], "n_x": 1, "n_y": 1, "tile_m": 1.0},
    {"kind": "grid", "materials": ["sand", "ice"], "n_x": 1, "n_y": 4, "tile_m": 1.5},
    {"kind": "stripes", "materials": ["concrete"], "length_m": 0.5},
    {"kind": "stripes", "materials": ["concrete", "sand"], "length_m": [0.3, 0.2]},
    {"kind": "patches", "materials": ["sand"], "n_x": 1, "n_y": 4},
])
def test_courses_shorter_than_the_minimum_are_refused(robot: str, layout: dict) -> None:
    with pytest.raises(ValueError, match=r"need at least MIN_COURSE_M = 1.0 m ahead"):
        _make(robot, layout=layout)


@pytest.mark.parametrize("robot", BOTH)
def test_narrow_layout_is_refused(robot: str) -> None:
    with pytest.raises(ValueError, match="wide; at least MIN_WIDTH_M"):
        _make(robot, layout={**TINY, "width_m": 0.4})


@pytest.mark.parametrize(("robot", "key"), [
    ("rover", "time_limit_s"), ("rover", "failure_penalty"), ("rover", "lane_weight"),
    ("quadruped", "time_limit_s"), ("quadruped", "fall_penalty"), ("quadruped", "resample_s"),
    ("quadruped", "tracking_sigma"),
])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), "1.0", None, [1.0, 2.0], True])
def test_task_config_values_are_typed(robot: str, key: str, value) -> None:
    with pytest.raises(ValueError, match=f"config {key} must be"):
        _make(robot, task_config={key: value})


@pytest.mark.parametrize(("cfg", "match"), [
    ({"vx_range": "ab"}, "vx_range must be a .lo, hi. pair"),
    ({"vx_range": (1.0, None)}, r"vx_range\[1\] must be a finite number"),
    ({"yaw_rate_range": (1.0, 0.0)}, "lo <= hi"),
    ({"tracking_sigma": 0.0}, "tracking_sigma must be > 0"),
    ({"max_tilt_deg": -5}, "max_tilt_deg must be >= 0"),
])
def test_velocity_config_ranges(cfg: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        QuadrupedEnv(layout=TINY, task_config=cfg)


@pytest.mark.parametrize(("kw", "match"), [
    ({"robot": "tank"}, "unknown rover 'tank'"),
    ({"robot": None}, "unknown rover None"),
    ({"robot": ["jackal"]}, r"unknown rover \['jackal'\]"),
    ({"lane_assist": "no"}, "lane_assist must be True or False, got 'no'"),
    ({"lane_assist": 1}, "lane_assist must be True or False"),
    ({"task_config": {"lane_wavelength_m": 0.0}}, "lane_wavelength_m must be > 0"),
])
def test_bad_rover_arguments(kw: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RoverEnv(layout=TINY, **kw)


@pytest.mark.parametrize("key", ["kp", "kv"])
@pytest.mark.parametrize("value", [float("nan"), -1.0, float("inf"), "80", True])
def test_bad_gains(key: str, value) -> None:
    with pytest.raises(ValueError, match=f"{key} must be"):
        QuadrupedEnv(layout=TINY, **{key: value})


@pytest.mark.parametrize("timestep", ["0", "-0.001", "nan"])
def test_user_mjcf_timestep_must_be_positive(timestep: str, tmp_path) -> None:
    xml = QUADRUPED_XML.read_text().replace('timestep="0.0025"', f'timestep="{timestep}"')
    path = tmp_path / "robot.xml"
    path.write_text(xml)
    with pytest.raises(ValueError, match=r"timestep> must be a finite number > 0"):
        QuadrupedEnv(layout=TINY, xml_file=path)
    with pytest.raises(ValueError, match="xml_file must be a path"):
        QuadrupedEnv(layout=TINY, xml_file=3)


@pytest.mark.parametrize("lead_in_m", [0.0, 0.2])
def test_quadruped_needs_ground_under_its_rear_feet(lead_in_m: float) -> None:
    with pytest.raises(ValueError, match="rear feet need 0.32 m: give the stripes lead_in_m"):
        QuadrupedEnv(layout={**TINY, "lead_in_m": lead_in_m})
    RoverEnv(layout={**TINY, "lead_in_m": lead_in_m})  # the rover starts 0.5 m in


@pytest.mark.parametrize(("kw", "match"), [
    ({"smoothing": float("nan")}, "smoothing must be in"),
    ({"smoothing": "0.5"}, "smoothing must be in"),
    ({"classes": "concrete"}, "classes must be a list of class names"),
    ({"classes": ["concrete", None]}, r"classes\[1\] must be a non-empty string"),
    ({"classes": ["sand", "sand"]}, "classes must be distinct"),
    ({"torch_threads": 0}, "torch_threads must be a positive integer"),
])
def test_bad_belief_settings(kw: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make(IDS["rover"], layout=TINY, belief="oracle", belief_kwargs=kw)
    with pytest.raises(ValueError, match="belief_kwargs must be a dict"):
        gym.make(IDS["quadruped"], layout=TINY, belief="oracle", belief_kwargs=["hop_s"])


@pytest.mark.parametrize("key", ["window_s", "hop_s"])
@pytest.mark.parametrize("value", [float("nan"), -0.1, 0.0, "0.1"])
def test_bad_online_timing(key: str, value, model_file: str) -> None:
    with pytest.raises(ValueError, match=f"{key} must be > 0"):
        gym.make(IDS["rover"], layout=TINY, belief=model_file, belief_kwargs={key: value})


@pytest.mark.parametrize("noise", [{"white_std": -1.0}, {"bias_walk": float("nan")},
                                   {"lsb": "0.1"}, {"limit": 0.0}, {"limit": float("nan")},
                                   {"hold": 0}, {"hold": 1.5}, {"hold": 10**30},
                                   {"bias_std": None}])
def test_channel_noise_parameters(noise: dict) -> None:
    with pytest.raises(ValueError, match=f"ChannelNoise {next(iter(noise))} (must be|.* limit)"):
        ChannelNoise(**noise)


@pytest.mark.parametrize("robot", BOTH)
def test_numpy_scalars_and_valid_values_still_work(robot: str) -> None:
    env = _make(robot, texture_seed=np.int64(3), width=np.int32(320), frame_skip=np.int64(4),
                sensor_noise=np.bool_(False),
                noise_overrides={"acc_x": {"white_std": 0.1}, "acc_y": ChannelNoise(0.2)},
                layout={**TINY, "length_m": np.float32(2.5), "shuffle": np.bool_(False)})
    assert env.frame_skip == 4 and env.texture_seed == 3 and env.width == 320
    env.reset(seed=0)
    env.step(_action(env))


# -- 6: size guards -----------------------------------------------------------------------------
@pytest.mark.parametrize(("layout", "limit"), [
    ({"kind": "stripes", "materials": ["gravel"], "length_m": 10_000.0}, "MAX_ARENA_M"),
    ({"kind": "grid", "materials": ["concrete"], "n_x": 1000, "n_y": 1000}, "MAX_ARENA_M"),
    ({"kind": "grid", "materials": ["ice"], "n_x": 100, "n_y": 100, "tile_m": 1.0},
     "MAX_TILES"),
    ({"kind": "patches", "materials": ["sand"], "n_patches": 10**9}, "MAX_TILES"),
    ({"kind": "stripes", "materials": ["ice"] * 10**6, "length_m": 1e-3}, "MAX_TILES"),
    ({"kind": "stripes", "materials": ["gravel"], "length_m": 400.0}, "MAX_HFIELD_CELLS"),
    ({"kind": "grid", "materials": ["ice", "gravel"], "n_x": 40, "n_y": 20}, "MAX_HFIELD_CELLS"),
])
def test_layout_size_guards_name_their_limit(layout: dict, limit: str) -> None:
    t = time.perf_counter()
    with pytest.raises(ValueError, match=rf"above the limit .*terrain_env.terrain.layout.{limit}"):
        TerrainLayout.from_spec(layout)
    with pytest.raises(ValueError, match=limit):
        RoverEnv(layout=layout)
    # refused before any work: building such a course takes minutes; 10 s absorbs a loaded CI
    assert time.perf_counter() - t < 10.0


def test_size_limits_can_be_raised(monkeypatch) -> None:
    grid = {"kind": "grid", "materials": ["ice"], "n_x": 3, "n_y": 2}
    monkeypatch.setattr(layout_mod, "MAX_TILES", 4)
    with pytest.raises(ValueError, match="tile count 6 is above the limit 4"):
        RoverEnv(layout=grid)
    monkeypatch.setattr(layout_mod, "MAX_TILES", 6)
    RoverEnv(layout=grid)
    monkeypatch.setattr(limits, "MAX_FRAME_SKIP", 4)
    with pytest.raises(ValueError, match="frame_skip 8 is above the limit 4 .*MAX_FRAME_SKIP"):
        QuadrupedEnv(layout=TINY, frame_skip=8)


@pytest.mark.parametrize("robot", BOTH)
def test_frame_skip_and_render_size_limits(robot: str) -> None:
    with pytest.raises(ValueError, match="frame_skip 1000000 is above the limit 400 .*limits"):
        _make(robot, frame_skip=10**6)
    with pytest.raises(ValueError, match="width 5000 is above the limit 4096 .*MAX_RENDER_SIZE"):
        _make(robot, width=5000)
    env = _make(robot, width=700, height=500, render_mode="rgb_array")  # > the MJCF's buffer
    env.reset(seed=0)
    assert env.render().shape == (500, 700, 3)
    env.close()


# -- 8: episodes --------------------------------------------------------------------------------
@pytest.mark.parametrize("robot", BOTH)
def test_step_before_reset_raises_reset_needed(robot: str) -> None:
    env = _make(robot)
    with pytest.raises(ResetNeeded, match="before reset"):
        env.step(_action(env))
    with pytest.raises(ResetNeeded):
        gym.make(IDS[robot], layout=TINY).step(_action(env))
    copied = copy.deepcopy(env)
    env.reset(seed=0)
    env.step(_action(env))
    with pytest.raises(ResetNeeded):  # a copy has no episode
        pickle.loads(pickle.dumps(env)).step(_action(env))
    with pytest.raises(ResetNeeded):
        copied.step(_action(env))


#: task configs that end the episode at the first step
ENDS = {"rover": {"max_lane_offset_m": 0.0}, "quadruped": {"min_height_frac": 50.0}}


@pytest.mark.parametrize("robot", BOTH)
def test_stepping_after_termination_warns_once_per_episode(robot: str) -> None:
    env = _make(robot, task_config=ENDS[robot])
    a = _action(env)
    for _ in range(2):  # per episode
        env.reset(seed=1)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            terminated = env.step(a)[2]
        assert terminated
        with pytest.warns(UserWarning, match="after the episode terminated; call reset"):
            env.step(a)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for _ in range(3):
                env.step(a)
        assert not [w for w in caught if "terminated" in str(w.message)]


@pytest.mark.parametrize("robot", BOTH)
@pytest.mark.parametrize("action", [
    "complex", "str", "strlist", "bool", "object",
])
def test_non_real_actions_are_refused(robot: str, action: str) -> None:
    env = _make(robot)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    bad = {"complex": np.full(n, 0.1 + 1j), "str": np.full(n, "0.1"),
           "strlist": ["0.1"] * n, "bool": np.ones(n, bool),
           "object": np.full(n, 0.1, dtype=object)}[action]
    with pytest.raises(ValueError, match="action must be an array of real numbers"):
        env.step(bad)
    env.step(np.zeros(n, np.int64))  # integers are real numbers
    env.step([0.1] * n)


# -- a small fitted classifier (the belief tests here and in test_reliability_pickle) --------
def _fitted(name: str, channels: tuple[str, ...], **kw):
    import classifiers

    rng = np.random.default_rng(0)
    clf = classifiers.make(name, sample_rate_hz=400.0, channels=channels, **kw)
    return clf.fit(rng.normal(size=(20, 40, len(channels))), np.repeat(["concrete", "sand"], 10))


@pytest.fixture(scope="module")
def model_file(tmp_path_factory) -> str:
    from classifiers import io

    acc = ("acc_x", "acc_y", "acc_z")
    path = tmp_path_factory.mktemp("rel") / "bai.safetensors"
    io.save(_fitted("bai2019", acc, axes=acc, n_fft=20, hidden=3, epochs=1), path)
    return str(path)
