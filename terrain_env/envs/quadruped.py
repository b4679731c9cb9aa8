"""``terrain_env/Quadruped-v0``: a 12-DoF, 10 kg quadruped tracking a velocity command."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from terrain_env.envs.base import TerrainEnv, check_choice
from terrain_env.envs.docs import env_docstring
from terrain_env.envs.variation import DEFAULT_VARIATION, VARIATION_DOC
from terrain_env.robots import quadruped as quad
from terrain_env.robots.quadruped.constants import (
    COMMAND_CHANNELS,
    FOOT_VEL_CHANNELS,
    JOINT_ACTION_SCALE,
    JOINT_SUFFIXES,
    KERNEL_FIELDS,
    LEGS,
    STREAM_SENSORS,
)
from terrain_env.robots.quadruped.gait import TrotGenerator, command_from_action
from terrain_env.robots.quadruped.kernels import (
    joint_targets,
    lowest_z,
    observation,
    slip_and_work,
)
from terrain_env.robots.quadruped.model import QUADRUPED_XML, QuadrupedModel, QuadrupedSpec
from terrain_env.sensors.noise import ChannelNoise
from terrain_env.sensors.stream import sensor_columns
from terrain_env.tasks.velocity import TERM_DOCS, TERMINATIONS, VelocityConfig, VelocityTask
from terrain_env.terrain.kernels import material_ids
from terrain_env.terrain.layout import TerrainLayout
from terrain_env.utils.checks import check_real
from terrain_env.utils.quaternion import yaw_of

TASKS = {VelocityTask.name: VelocityTask}


class QuadrupedEnv(TerrainEnv):
    extra_channels = FOOT_VEL_CHANNELS + COMMAND_CHANNELS
    stream_sensors = STREAM_SENSORS

    def __init__(
        self,
        layout: dict | str | TerrainLayout = "fusion2025",
        task: str = "velocity",
        action_mode: str = "gait",
        frame_skip: int = 8,
        sensor_noise: bool = True,
        task_config: VelocityConfig | dict | None = None,
        xml_file: str | Path | None = None,
        robot_spec: QuadrupedSpec | dict | None = None,
        kp: float | None = None,
        kv: float | None = None,
        noise_overrides: dict[str, ChannelNoise] | None = None,
        texture_seed: int | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        material_variation: float = DEFAULT_VARIATION,
    ):
        check_choice("task", task, TASKS)
        check_choice("action_mode", action_mode, quad.ACTION_MODES)
        self.action_mode = action_mode
        self.observation = quad.observation_layout(action_mode)
        self.task = TASKS[task](task_config)
        self.task_config = self.task.config
        self.robot_spec = QuadrupedSpec.from_dict(robot_spec)
        if xml_file is not None and not isinstance(xml_file, str | os.PathLike):
            raise ValueError(f"xml_file must be a path or None, got {xml_file!r}")
        self.robot_xml = str(xml_file) if xml_file is not None else str(QUADRUPED_XML)
        # validate the user model before anything else, with errors naming the missing part
        self._template = QuadrupedModel.load(self.robot_xml, self.robot_spec)
        # None keeps the model's gains; NaN or negative gains would go into the actuators
        self.kp = None if kp is None else check_real("kp", kp, 0.0, strict=True)
        self.kv = None if kv is None else check_real("kv", kv, 0.0)
        super().__init__(layout, frame_skip, sensor_noise, noise_overrides, texture_seed,
                         render_mode, width, height, material_variation)
        # it starts at x = 0 (the rover moves up to 0.5 m in instead): its rear feet need ground
        need = 0.1 - float(np.min(self.robot.nominal_feet(self.robot.standing_height)[:, 0]))
        behind = 0.0 - float(self.arena.bounds[0])
        if behind < need:
            raise ValueError(f"layout has {behind:g} m of ground behind the start (x = 0) but "
                             f"the quadruped's rear feet need {need:.2f} m: give the stripes "
                             f"lead_in_m >= {need:.2f}")
        n_act = quad.ACTION_MODES[action_mode][0]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self._last_action = np.zeros(n_act)
        self._obs_buf = np.zeros(self.observation.size, np.float32)
        self._obs_off = self.observation.offsets(KERNEL_FIELDS)
        self._contact_n = self.task_config.contact_force_n
        self.foot_slip_sum = self.joint_power_sum = 0.0

    # -- model -------------------------------------------------------------------------------
    def _customise_spec(self, spec: mujoco.MjSpec) -> None:
        """Replace the model's sensors with the stream's (same names for any user model)."""
        rs = self.robot_spec
        for s in list(spec.sensors):
            spec.delete(s)
        st, obj = mujoco.mjtSensor, mujoco.mjtObj
        trunk = self._template.model.body(self._template.trunk_id).name

        def add(name: str, typ: mujoco.mjtSensor, objtype: mujoco.mjtObj, objname: str) -> None:
            spec.add_sensor(name=name, type=typ, objtype=objtype, objname=objname)

        add("acc", st.mjSENS_ACCELEROMETER, obj.mjOBJ_SITE, rs.imu_site)
        add("gyro", st.mjSENS_GYRO, obj.mjOBJ_SITE, rs.imu_site)
        for suffix, joint in zip(JOINT_SUFFIXES, rs.joints, strict=True):
            add(f"joint_pos_{suffix}", st.mjSENS_JOINTPOS, obj.mjOBJ_JOINT, joint)
        for suffix, joint in zip(JOINT_SUFFIXES, rs.joints, strict=True):
            add(f"joint_vel_{suffix}", st.mjSENS_JOINTVEL, obj.mjOBJ_JOINT, joint)
        act_names = [self._template.model.actuator(a).name for a in self._template.actuator_ids]
        for suffix, act in zip(JOINT_SUFFIXES, act_names, strict=True):
            add(f"joint_torque_{suffix}", st.mjSENS_ACTUATORFRC, obj.mjOBJ_ACTUATOR, act)
        for leg, site in zip(LEGS, rs.foot_sites, strict=True):
            add(f"foot_force_{leg}", st.mjSENS_TOUCH, obj.mjOBJ_SITE, site)
        add("true_pos", st.mjSENS_FRAMEPOS, obj.mjOBJ_XBODY, trunk)
        add("true_vel", st.mjSENS_FRAMELINVEL, obj.mjOBJ_XBODY, trunk)
        add("true_quat", st.mjSENS_FRAMEQUAT, obj.mjOBJ_XBODY, trunk)
        for leg, site in zip(LEGS, rs.foot_sites, strict=True):
            add(f"true_foot_vel_{leg}", st.mjSENS_FRAMELINVEL, obj.mjOBJ_SITE, site)
        body = spec.body(trunk)
        if not any(c.name == "track" for c in spec.cameras):
            body.add_camera(name="track", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                            pos=[-1.2, -1.2, 0.8], xyaxes=[0.707, -0.707, 0, 0.3, 0.3, 0.9])

    def _bind(self) -> None:
        m = self.model
        self.robot = QuadrupedModel.from_model(m, self.robot_spec, self.robot_xml)
        acts = self.robot.actuator_ids
        if self.kp is not None:
            m.actuator_gainprm[acts, 0] = self.kp
            m.actuator_biasprm[acts, 1] = -self.kp
        if self.kv is not None:
            m.actuator_biasprm[acts, 2] = -self.kv
        self._acts = np.asarray(acts, np.int64)
        self._ctrl = self.data.ctrl
        self._stance = self.robot.standing_pose()
        rng = self.robot.joint_range
        self._q_lo, self._q_hi = rng[:, 0], rng[:, 1]
        self._gait = TrotGenerator(self.robot)
        _, l1, l2 = self.robot.kinematics.geometry.lengths
        self._scale = float(np.mean(l1 + l2)) / 0.4
        cols = sensor_columns(m)
        self._cols = {k: cols[k] for k in ("true_pos", "true_vel", "true_quat", "gyro")}
        self._free = int(m.jnt_qposadr[m.body_jntadr[self.robot.trunk_id]])
        self._jp = slice(cols["joint_pos_FL_hip"].start, cols["joint_pos_RR_calf"].stop)
        self._jv = slice(cols["joint_vel_FL_hip"].start, cols["joint_vel_RR_calf"].stop)
        self._tq = slice(cols["joint_torque_FL_hip"].start, cols["joint_torque_RR_calf"].stop)
        self._ff = slice(cols["foot_force_FL"].start, cols["foot_force_RR"].stop)
        self._fv = slice(cols["true_foot_vel_FL"].start, cols["true_foot_vel_RR"].stop)
        ch = self.stream.channels
        if ch.index("joint_vel_FL_hip") != ch.index("joint_pos_FL_hip") + 12:
            raise RuntimeError("stream must hold joint_pos_* then joint_vel_* contiguously")
        self._ch = {n: ch.index(n) for n in ("gyro_x", "joint_pos_FL_hip", "joint_vel_FL_hip",
                                              "foot_force_FL", "foot_vel_FL_x")}
        self._extra = np.zeros((self.frame_skip, len(self.extra_channels)))
        # views into MjData, valid until the next rebuild (which calls _bind again)
        d, tid = self.data, self.robot.trunk_id
        self._sensordata = sd = d.sensordata
        self._v_quat, self._v_vel = sd[self._cols["true_quat"]], sd[self._cols["true_vel"]]
        self._v_gyro = sd[self._cols["gyro"]]
        self._v_trunk_pos, self._v_trunk_mat = d.xpos[tid], d.xmat[tid]
        self._v_site_xpos = d.site_xpos
        self.arena_bounds = tuple(float(b) for b in self.arena.bounds)
        self._tiles = self.arena.tilemap.lookup_arrays()
        self._ids_buf = np.zeros(5, np.int64)
        self._foot_sites = np.asarray(self.robot.foot_site_ids, np.int64)
        self._trunk_row = np.array([tid], np.int64)

    def _variation_targets(self) -> tuple[int, int]:
        return self.robot.imu_site_id, self.robot.trunk_id

    def _place_robot(self) -> None:
        d = self.data
        x0, y0 = 0.0, float(self.np_random.uniform(-0.05, 0.05))
        yaw = float(self.np_random.uniform(-0.05, 0.05))
        # the highest ground under the feet's stance footprint (a grid's tile border may run
        # between the left and right feet, a ramp under one side)
        px, py = np.meshgrid([-0.25, 0.0, 0.25], [-0.15, 0.0, 0.15])
        ground = float(np.max(self.arena.height_at(px.ravel(), y0 + py.ravel())))
        free = self._free
        d.qpos[free : free + 3] = [x0, y0, self.robot.standing_height + ground + 0.01]
        d.qpos[free + 3 : free + 7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        q = self._stance + self.np_random.uniform(-0.02, 0.02, 12)
        d.qpos[self.robot.qpos_adr] = q
        d.ctrl[self._acts] = self._stance
        mujoco.mj_forward(self.model, d)
        self._gait.reset(yaw)

    # -- robot hooks -------------------------------------------------------------------------
    def _start_episode(self) -> np.ndarray:
        self._last_action = np.zeros(self.action_space.shape)
        ncmd = len(FOOT_VEL_CHANNELS)
        self._extra[:, ncmd:] = 0.0 if self.action_mode == "gait" else self.task.command
        self._raw[:] = self.data.sensordata
        return self._sensors(self._raw)

    def _apply_action(self, a: np.ndarray) -> None:
        d, dt = self.data, self.dt
        ncmd = len(FOOT_VEL_CHANNELS)
        if self.action_mode == "gait":
            gc = command_from_action(a, self._scale)
            d.ctrl[self._acts] = self._gait.step_target(gc, self._v_quat, dt)
            # the stream's command is what the locomotion controller executes (as in the
            # quadruped paper)
            self._extra[:, ncmd:] = (gc.vx, gc.vy, 0.0, 0.0, 0.0, gc.yaw_rate)
        else:
            joint_targets(self._stance, a, JOINT_ACTION_SCALE, self._q_lo, self._q_hi,
                          self._acts, self._ctrl)
            self._gait.phase = (self._gait.phase + 3.0 * dt) % 1.0
            self._extra[:, ncmd:] = self.task.command  # no gait command: the task's target
        self._last_action = a

    def _read_sensors(self) -> np.ndarray:
        raw = self._raw
        sensors = self._sensors(raw)
        self.foot_slip_sum, self.joint_power_sum = slip_and_work(
            raw, self._ff.start, self._fv.start, self._tq.start, self._jv.start,
            self._contact_n)
        return sensors

    def _sensors(self, raw: np.ndarray) -> np.ndarray:
        """Noisy stream; foot velocities from the (noisy) encoder columns, as on a robot."""
        s = self.stream.process(raw, self._extra)
        self.robot.kinematics.foot_velocity_block(s, self._ch["joint_pos_FL_hip"],
                                                  self._ch["foot_vel_FL_x"])
        return s

    # -- measurements the task reads ---------------------------------------------------------
    @property
    def trunk_ang_vel(self) -> np.ndarray:
        """Trunk angular velocity in the trunk frame (noise-free gyro site reading)."""
        return self._v_gyro

    def trunk_position(self) -> tuple[float, float, float]:
        x, y, z = self._v_trunk_pos.tolist()
        return x, y, z

    def trunk_up_z(self) -> float:
        """z component of the trunk's z axis (1 upright)."""
        return float(self._v_trunk_mat[8])

    def lowest_foot_z(self) -> float:
        return lowest_z(self._v_site_xpos, self._foot_sites)

    def heading_velocity(self) -> np.ndarray:
        """Trunk velocity (x, y) in the yaw-only heading frame."""
        w, x, y, z = self._v_quat.tolist()
        yaw = yaw_of(w, x, y, z)
        vx, vy, _ = self._v_vel.tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([c * vx + s * vy, -s * vx + c * vy])

    def _observation(self, s: np.ndarray) -> np.ndarray:
        c, o = self._ch, self._obs_buf
        observation(s, self._v_quat, c["gyro_x"], c["joint_pos_FL_hip"], c["foot_force_FL"],
                    self._stance, self._contact_n, self.task.command, self._gait.phase,
                    self._last_action, self._obs_off, o)
        return o.copy()

    def _info(self, sensors: np.ndarray, termination: str | None) -> dict[str, Any]:
        x, y, z = self._v_trunk_pos.tolist()
        ids = self._ids_buf
        material_ids(self._v_site_xpos, self._foot_sites, *self._tiles, ids)
        material_ids(self.data.xpos, self._trunk_row, *self._tiles, ids[4:])
        ids = ids.tolist()
        names = self.arena.material_names
        return {
            "sensors": sensors,
            "terrain": names[ids[4]] if ids[4] >= 0 else None,
            "terrain_labels": self.arena.label_table[ids[4]].copy(),
            "feet_terrain": tuple(names[k] if k >= 0 else None for k in ids[:4]),
            "command": self.task.command.copy(),
            "position": np.array([x, y, z]),
            "velocity": self._v_vel.copy(),
            "foot_slip": self.task.slip_m,
            "termination": termination,
            "physics_error": termination == "physics_error",
        }


QuadrupedEnv.__doc__ = env_docstring(
    summary="""A 12-DoF quadruped (0.54 x 0.315 m, 9.9 kg, the size of the quadruped paper's
JueYing Lite2) tracks a commanded trunk velocity across a terrain layout without falling. Which gait
(speed, step frequency and height) is best depends on the ground, so a terrain belief can
pay. A user MJCF with the same leg structure works through ``xml_file`` + ``robot_spec``.""",
    action_modes=quad.ACTION_MODES,
    action_note="""Every action is Box(-1, 1). Joint targets go to MuJoCo position actuators
(gains ``kp``, ``kv``; None keeps the model's).""",
    observation=quad.observation_layout("gait"),
    observation_note="""float32, from the noisy stream's last sample (in ``joints`` mode the
last action has 12 entries). ``env.observation_structure`` maps each field to its slice.""",
    terms=TERM_DOCS,
    reward_note="""Weights are ``VelocityConfig`` fields (``task_config=``); each term is in
``info["reward_<term>"]`` and they sum to the reward. The command is resampled every
``resample_s`` seconds from ``vx_range``, ``vy_range`` and ``yaw_rate_range``.""",
    starting_state="""Standing at x = 0 on the highest ground under the feet, lateral offset
and heading uniform in +-0.05 (m, rad), joint angles within +-0.02 rad of the stance.""",
    episode_end=TERMINATIONS,
    info="""``sensors`` [frame_skip, channels] float32 stream at 400 Hz (names
``env.sensor_channels``; foot velocities from the noisy encoders via the leg Jacobian; the
``cmd_*`` columns hold the gait command executed in gait mode, the target in joints mode),
``terrain``, ``terrain_labels`` (roughness, slippage, softness, slope; NaN where masked),
``feet_terrain``, ``command`` (the task's target velocity), ``position``, ``velocity``,
``foot_slip`` (m over the step), ``termination``, ``physics_error``, ``reward_<term>``.""",
    arguments="""``layout``, ``task`` (``"velocity"``), ``action_mode``, ``frame_skip``,
``sensor_noise``, ``task_config`` (``VelocityConfig`` or dict), ``xml_file`` +
``robot_spec`` (a user MJCF: see ``QuadrupedSpec``), ``kp``/``kv``, ``noise_overrides``,
``texture_seed``, ``render_mode``, ``width``, ``height``, ``material_variation``.

""" + VARIATION_DOC,
)
