"""TerrainEnv: what every robot env shares: arena, ``reset``/``step``, stream and rendering.

``reset`` and ``step`` are written once, here; a robot env supplies the robot and the task:

* class attributes: ``robot_xml`` (set per instance), ``stream_sensors`` (MJCF sensors of the
  stream, in order), ``extra_channels`` (stream channels computed in Python), ``observation``
  (the :class:`~terrain_env.robots.observation.ObservationLayout` declared in the robot's
  constants module);
* hooks: ``_customise_spec`` (edit the robot spec before the arena is added), ``_bind`` (cache
  ids after every build), ``_place_robot``, ``_start_episode`` (per-episode robot state; returns
  the first stream block), ``_apply_action``, ``_read_sensors`` (the noisy stream of the block
  just simulated), ``_observation`` and ``_info``;
* ``self.task``: a :class:`~terrain_env.tasks.base.Task` whose lifecycle methods ``reset`` and
  ``step`` call in composer's order (see that module).

The base builds the MuJoCo model from the robot's MJCF plus the arena of the realised layout,
steps the physics ``frame_skip`` times per control step capturing ``sensordata`` after every
substep, and counts MuJoCo's own resets (bad qpos/qvel/qacc) as physics errors.

Every constructor argument is checked at construction, with errors that name it; ``step``
costs one flag test for the episode rules (see ``TerrainEnv``).
"""

from __future__ import annotations

import copy
import functools
import os
import subprocess
import sys
import zlib

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from terrain_env.envs.kernels import clip_finite, state_ok
from terrain_env.envs.variation import (
    DEFAULT_VARIATION,
    MAX_VARIATION,
    VariationDraw,
    draw_variation,
)
from terrain_env.robots.observation import ObservationLayout
from terrain_env.sensors.noise import ChannelNoise
from terrain_env.sensors.stream import SensorStream, sensor_columns
from terrain_env.tasks.base import Task
from terrain_env.terrain.arena import Arena
from terrain_env.terrain.layout import TerrainLayout, TileMap
from terrain_env.terrain.materials import get_material
from terrain_env.utils import limits
from terrain_env.utils.checks import check_bool, check_choice, check_int, check_real

RENDER_MODES = ("rgb_array", "human")
#: render ``width`` and ``height`` in pixels, at most (the model's offscreen buffer is raised
#: to fit them). Raise it by setting ``terrain_env.envs.base.MAX_RENDER_SIZE``.
MAX_RENDER_SIZE = 4096
# episode states: step() runs on _RUNNING and checks nothing else (one truth test per step)
_RUNNING, _NEEDS_RESET, _ENDED, _WARNED = 0, 1, 2, 3
_BADQPOS, _BADQVEL, _BADQACC = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                mujoco.mjtWarning.mjWARN_BADQACC)


def has_display() -> bool:
    """Whether a display is configured for MuJoCo's viewer (cheap: the environment only)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@functools.lru_cache(maxsize=8)
def _glfw_opens(display: str | None, wayland: str | None) -> bool:
    # in a child process: MuJoCo exits the whole process when GLFW cannot start
    probe = "import sys, glfw; sys.exit(0 if glfw.init() else 1)"
    try:
        return subprocess.run([sys.executable, "-c", probe], capture_output=True,
                              timeout=60).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


def display_works() -> bool:
    """Whether the viewer's GLFW really opens the configured display (a bogus ``DISPLAY``
    passes ``has_display``); probed once per display, for ``render_mode="human"`` only."""
    return has_display() and _glfw_opens(os.environ.get("DISPLAY"),
                                         os.environ.get("WAYLAND_DISPLAY"))


__all__ = ["MAX_RENDER_SIZE", "TerrainEnv", "check_choice", "display_works", "has_display"]


class TerrainEnv(gym.Env):
    """Robot + arena + task. See the robot envs for actions, observations and rewards.

    Episodes: ``step`` before the first ``reset`` raises ``gymnasium.error.ResetNeeded``.
    Stepping on after ``terminated`` without a reset is undefined in Gymnasium; here it warns
    once per episode and keeps simulating (the ending condition usually holds on, so the
    failure penalty is paid again). After ``truncated`` the state is valid and stepping goes
    on without a warning. Actions must be real numbers (complex, string, bool or object
    arrays are refused).

    Pickling and ``copy.deepcopy`` rebuild the env from its constructor arguments, as
    Gymnasium's ``EzPickle`` does (MuJoCo's structures do not pickle): the copy has no episode
    and needs ``reset``; after ``reset(seed=s)`` it behaves bit for bit like the original after
    the same reset. An env copied mid-episode restarts at that reset.
    """

    #: ``render_fps`` is set per instance to 1 / dt (the control rate)
    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 50}
    #: the observation's fields (set by subclasses, from the robot's constants)
    observation: ObservationLayout
    task: Task

    #: path of the robot MJCF (set by subclasses)
    robot_xml: str = ""
    #: MJCF sensors that form the stream, in order
    stream_sensors: tuple[str, ...] = ()
    #: names of stream channels computed in Python, appended after the MJCF ones
    extra_channels: tuple[str, ...] = ()
    #: sensor giving the robot's world position (ground-truth labels per substep)
    position_sensor: str = "true_pos"

    def __init__(
        self,
        layout: dict | str | TerrainLayout,
        frame_skip: int = 8,
        sensor_noise: bool = True,
        noise_overrides: dict[str, ChannelNoise] | None = None,
        texture_seed: int | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        material_variation: float = DEFAULT_VARIATION,
    ):
        self._episode = _NEEDS_RESET
        self.material_variation = check_real("material_variation", material_variation, 0.0,
                                             hi=MAX_VARIATION)
        #: the last reset's variation draws (None with ``material_variation=0``)
        self.variation_draw: VariationDraw | None = None
        # at most limits.MAX_FRAME_SKIP (400: one decision per simulated second at 400 Hz, a
        # few ms of compute per step; 1e6 took 24 s a step), read here at every construction
        self.frame_skip = check_int("frame_skip", frame_skip, 1, limits.MAX_FRAME_SKIP,
                                    "terrain_env.utils.limits.MAX_FRAME_SKIP")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode {render_mode!r} not in {RENDER_MODES} or None")
        if render_mode == "human" and not display_works():
            # MuJoCo's viewer would exit the whole process at the first frame
            why = ("DISPLAY and WAYLAND_DISPLAY are unset" if not has_display() else
                   f"GLFW cannot open DISPLAY={os.environ.get('DISPLAY')!r} / WAYLAND_DISPLAY="
                   f"{os.environ.get('WAYLAND_DISPLAY')!r}")
            raise ValueError(f"render_mode='human' needs a display ({why}); use "
                             "render_mode='rgb_array' to render headless")
        self.width, self.height = (check_int(k, v, 1, MAX_RENDER_SIZE,
                                             "terrain_env.envs.base.MAX_RENDER_SIZE")
                                   for k, v in (("width", width), ("height", height)))
        self.sensor_noise = check_bool("sensor_noise", sensor_noise)
        self.texture_seed = None if texture_seed is None else check_int(
            "texture_seed", texture_seed, 0)
        self.layout = TerrainLayout.from_spec(layout)
        self.noise_overrides = noise_overrides  # checked against the channels by the stream
        self.render_mode = render_mode
        self._renderer = None
        self._arena_key: tuple | None = None
        # A first build defines the spaces; reset() rebuilds when the realised layout changes.
        # With a texture_seed its textures are the ones reset() would build for that layout,
        # so an episode does not depend on whether its layout matched this first one.
        first = self.layout.sample(np.random.default_rng(0))
        self._build(first, np.random.default_rng(0) if self.texture_seed is None
                    else self._texture_rng(first))
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self._dt,
                         "render_modes": [m for m in RENDER_MODES
                                          if m != "human" or has_display()]}
        self.observation_structure: dict[str, slice] = dict(self.observation.structure)
        low, high = self.observation.bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._reward_keys = {k: f"reward_{k}" for k in self.task.terms}
        # the time limit is in seconds, so it holds at any frame_skip (truncation, not an end)
        self.max_episode_steps = max(1, round(self.task.config.time_limit_s / self._dt))
        self._elapsed = 0
        self._zero_obs = np.zeros(self.observation_space.shape, np.float32)

    # -- pickling: rebuilt from the constructor arguments (see the class docstring) ----------
    def __new__(cls, *args, **kwargs):
        self = super().__new__(cls)
        # copied, so later changes to a caller's dict cannot change what a copy rebuilds
        self._init_args = copy.deepcopy((args, kwargs))
        return self

    def __getstate__(self) -> dict:
        return {"init_args": self._init_args, "spec": self.spec}

    def __setstate__(self, state: dict) -> None:
        args, kwargs = state["init_args"]
        self.__dict__.update(type(self)(*args, **kwargs).__dict__)
        if state.get("spec") is not None:  # set by gym.make
            self.spec = state["spec"]

    # -- model building ----------------------------------------------------------------------
    def _customise_spec(self, spec: mujoco.MjSpec) -> None:
        """Hook: change the robot spec before the arena is added (e.g. user options)."""

    def _bind(self) -> None:
        """Hook: cache ids/addresses after every (re)build."""

    def _variation_targets(self) -> tuple[int, int]:
        """Hook: ids of the IMU site and of the body that carries the payload."""
        raise NotImplementedError

    def _build(self, tilemap: TileMap, rng: np.random.Generator,
               materials: tuple | None = None) -> None:
        spec = mujoco.MjSpec.from_file(self.robot_xml)
        self._customise_spec(spec)
        vis = spec.visual.global_  # the offscreen buffer bounds the rgb_array size
        vis.offwidth, vis.offheight = max(vis.offwidth, self.width), max(vis.offheight,
                                                                         self.height)
        self.arena = Arena(tilemap, rng, materials)
        self.arena.add_to(spec)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.stream = SensorStream(self.model, self.stream_sensors, self.extra_channels,
                                   self.sensor_noise, self.noise_overrides)
        self.sensor_channels: tuple[str, ...] = self.stream.channels
        cols = sensor_columns(self.model)
        self._pos_cols = cols[self.position_sensor]
        self._raw = np.zeros((self.frame_skip, self.model.nsensordata))
        # cached views: attribute access on MjData builds a new array object each time
        self._sd, self._qpos, self._qvel = self.data.sensordata, self.data.qpos, self.data.qvel
        self._warnings, self._n_bad = self.data.warning, 0
        self._dt = self.model.opt.timestep * self.frame_skip
        self._arena_key = tilemap.key()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._bind()

    def _texture_rng(self, tilemap: TileMap) -> np.random.Generator:
        """Texture generator of a fixed ``texture_seed``: one texture per realised layout."""
        return np.random.default_rng(zlib.crc32(repr(tilemap.key()).encode())
                                     ^ int(self.texture_seed))

    def _reset_arena(self) -> None:
        tilemap = self.layout.sample(self.np_random)
        if self.material_variation > 0:
            self._reset_varied(tilemap)
        elif self.texture_seed is None:
            tex_rng = np.random.default_rng(self.np_random.integers(2**63))
            self._build(tilemap, tex_rng)
        elif tilemap.key() != self._arena_key:
            self._build(tilemap, self._texture_rng(tilemap))
        mujoco.mj_resetData(self.model, self.data)
        self._n_bad = 0

    def _reset_varied(self, tilemap: TileMap) -> None:
        """One reset's draws (see :mod:`terrain_env.envs.variation`): a fresh build with the
        varied materials (so nothing of the last reset's model is left), then the IMU site
        rotated and the payload added to the model. The biases join the noise in ``reset``."""
        tex_rng = (np.random.default_rng(self.np_random.integers(2**63))
                   if self.texture_seed is None else self._texture_rng(tilemap))
        draw = draw_variation(np.random.default_rng(self.np_random.integers(2**63)),
                              tuple(get_material(n) for n in tilemap.materials),
                              self.material_variation)
        self._build(tilemap, tex_rng, draw.materials)
        self._arena_key = None  # a varied model: the next reset builds anew whatever its layout
        m = self.model
        site, body = self._variation_targets()
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, m.site_quat[site].copy(), draw.imu_quat)
        m.site_quat[site] = quat
        added = draw.payload_fraction * float(m.body_subtreemass[body])
        if added > 0:  # a payload at the body's centre of mass, inertia scaled with its mass
            m.body_inertia[body] *= (m.body_mass[body] + added) / m.body_mass[body]
            m.body_mass[body] += added
        mujoco.mj_setConst(m, self.data)  # subtree masses and the solver's inertia scale
        self._bind()  # the robot's cached loads read the new masses
        self.variation_draw = draw

    # -- properties --------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period in seconds (``timestep * frame_skip``)."""
        return self._dt

    @property
    def sensor_rate_hz(self) -> float:
        """Rate of the sensor stream: one sample per physics substep."""
        return 1.0 / self.model.opt.timestep

    @property
    def raw_block(self) -> np.ndarray:
        """Raw ``sensordata`` after each substep of the last control step [frame_skip, n]."""
        return self._raw

    # -- the episode loop --------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._reset_arena()
        self._place_robot()
        self.stream.reset(self.np_random)
        if self.material_variation > 0:
            self._add_variation_bias()
        self.task.initialize_episode(self, self.np_random)
        self._elapsed = 0
        sensors = self._start_episode()
        self._episode = _RUNNING
        return self._observation(sensors), self._info(sensors, None)

    def _add_variation_bias(self) -> None:
        """Add the reset's IMU biases to the stream's episode biases (none without noise:
        ``sensor_noise=False`` is an ideal sensor)."""
        noise, draw = self.stream.noise, self.variation_draw
        if noise is None or draw is None:
            return
        ch = self.stream.channels
        for prefix, bias in (("acc", draw.acc_bias), ("gyro", draw.gyro_bias)):
            for axis, b in zip("xyz", bias, strict=True):
                name = f"{prefix}_{axis}"
                if name in ch:
                    noise.bias[ch.index(name)] += b

    def step(self, action):
        if self._episode:  # not running: before the first reset, or after a termination
            self._episode_guard()
        a = self._check_action(action)
        task = self.task
        task.before_step(self, a)
        self._apply_action(a)
        ok = self._simulate()
        sensors = self._read_sensors()
        task.after_step(self, ok, self.np_random)
        termination = task.should_terminate(self) if ok else "physics_error"
        terms = task.reward_terms(self, termination not in (None, "finished"))
        if not ok:  # a broken step pays the failure penalty only
            keep = task.failure_term
            terms = {k: (v if k == keep else 0.0) for k, v in terms.items()}
        reward = float(sum(terms.values()))
        obs = self._observation(sensors) if ok else self._zero_obs.copy()
        info = self._info(sensors, termination)
        keys = self._reward_keys
        for k, v in terms.items():
            info[keys[k]] = v
        if self.render_mode == "human":
            self.render()
        self._elapsed += 1
        terminated = termination is not None
        if terminated and not self._episode:
            self._episode = _ENDED
        return obs, reward, terminated, self._elapsed >= self.max_episode_steps, info

    def _episode_guard(self) -> None:
        """The episode rules of the class docstring: raise before a reset, warn once after a
        termination."""
        if self._episode == _NEEDS_RESET:
            raise ResetNeeded(f"{type(self).__name__}.step() called before reset(): call "
                              "reset() first (a copied or unpickled env needs one too)")
        if self._episode == _ENDED:
            gym.logger.warn(f"{type(self).__name__}.step() called after the episode "
                            "terminated; call reset(). Until then the steps are undefined: "
                            "the simulation goes on and the failure penalty may be paid again")
            self._episode = _WARNED

    # -- robot hooks -------------------------------------------------------------------------
    def _place_robot(self) -> None:
        raise NotImplementedError

    def _start_episode(self) -> np.ndarray:
        """Reset the robot's per-episode state; the stream block the first observation uses."""
        raise NotImplementedError

    def _apply_action(self, action: np.ndarray) -> None:
        raise NotImplementedError

    def _read_sensors(self) -> np.ndarray:
        """The noisy stream block [frame_skip, channels] of the substeps just simulated."""
        raise NotImplementedError

    def _observation(self, sensors: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _info(self, sensors: np.ndarray, termination: str | None) -> dict:
        raise NotImplementedError

    # -- stepping ----------------------------------------------------------------------------
    def _check_action(self, action) -> np.ndarray:
        src = action if isinstance(action, np.ndarray) else np.asarray(action)
        if src.dtype.kind not in "fiu":  # complex, str, bool, object: no silent casts
            raise ValueError(f"action must be an array of real numbers, got dtype {src.dtype} "
                             f"({action!r})")
        a = src.astype(np.float64)  # a copy: clipped in place below
        if not hasattr(self, "_act_low"):
            self._act_low = self.action_space.low.astype(np.float64)
            self._act_high = self.action_space.high.astype(np.float64)
        shape = self.action_space.shape
        if a.shape != shape:
            raise ValueError(f"action must have shape {shape}, got {a.shape}")
        if not clip_finite(a, self._act_low, self._act_high):
            raise ValueError(f"action contains NaN or inf: {a.tolist()} (allowed: finite values "
                             f"in [{self.action_space.low.min()}, {self.action_space.high.max()}])")
        return a

    def _simulate(self) -> bool:
        """Step the physics ``frame_skip`` times into ``self._raw``; False if it blew up."""
        m, d, raw, sd, step = self.model, self.data, self._raw, self._sd, mujoco.mj_step
        for k in range(self.frame_skip):
            step(m, d)
            raw[k] = sd
        # MuJoCo resets the data itself on a bad position, velocity or acceleration (with a
        # warning): count that as a blow-up too
        w = self._warnings
        bad = w[_BADQPOS].number + w[_BADQVEL].number + w[_BADQACC].number
        if bad != self._n_bad:
            self._n_bad = bad
            return False
        return state_ok(self._qpos, self._qvel, 1e3)

    def _substep_positions(self) -> np.ndarray:
        """Ground-truth world positions of the robot at each substep of the last block."""
        return self._raw[:, self._pos_cols]

    # -- rendering ---------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        if self.render_mode == "human":
            if self._renderer is None:
                from mujoco import viewer

                self._renderer = viewer.launch_passive(self.model, self.data)
            self._renderer.sync()
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        self._renderer.update_scene(self.data, camera="track")
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
