"""``terrain_env/Quadruped-v0``: a 12-DoF, 10 kg quadruped (paper 002's size) on mixed terrain."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from terrain_env.envs.base import TerrainEnv, check_choice
from terrain_env.envs.quadruped_kernels import (
    joint_targets,
    lowest_z,
    observation,
    slip_and_work,
)
from terrain_env.robots.gait import GAIT_ACTION_FIELDS, TrotGenerator, command_from_action
from terrain_env.robots.quadruped import (
    LEG_JOINTS,
    LEGS,
    QUADRUPED_XML,
    QuadrupedModel,
    QuadrupedSpec,
)
from terrain_env.sensors.noise import ChannelNoise
from terrain_env.sensors.stream import sensor_columns
from terrain_env.tasks.velocity import TERMS, VelocityConfig, VelocityTask
from terrain_env.terrain.kernels import material_ids
from terrain_env.terrain.layout import TerrainLayout

TASKS = ("velocity",)
ACTION_MODES = ("gait", "joints")
JOINT_SUFFIXES = tuple(f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS)
STREAM_SENSORS = ("acc", "gyro", *(f"joint_pos_{s}" for s in JOINT_SUFFIXES),
                  *(f"joint_vel_{s}" for s in JOINT_SUFFIXES),
                  *(f"joint_torque_{s}" for s in JOINT_SUFFIXES),
                  *(f"foot_force_{leg}" for leg in LEGS))
FOOT_VEL_CHANNELS = tuple(f"foot_vel_{leg}_{a}" for leg in LEGS for a in "xyz")
CMD_CHANNELS = ("cmd_vx", "cmd_vy", "cmd_vz", "cmd_wx", "cmd_wy", "cmd_wz")
FINISH_MARGIN_M = 0.3  # the course counts as done this close to the arena's far end
_REWARD_KEYS = {k: f"reward_{k}" for k in TERMS}
JOINT_ACTION_SCALE = np.tile([0.3, 0.6, 0.6], 4)  # rad per unit action around the stance pose


class QuadrupedEnv(TerrainEnv):
    """12-DoF quadruped tracking a velocity command over a terrain layout.

    **Action** ``action_mode="gait"`` (default): Box(-1, 1, (6,)), normalised (vx, vy, yaw
    rate, step frequency, step height, body height) for the built-in trot generator (ranges in
    ``terrain_env.robots.gait.GAIT_RANGES``). ``"joints"``: Box(-1, 1, (12,)), joint target
    offsets around the standing pose (x 0.3 rad hip, 0.6 rad thigh and calf), order FL, FR,
    RL, RR x (hip, thigh, calf), fed to MuJoCo position actuators (kp, kv arguments).

    **Observation**: float32 vector, fields in ``observation_structure``: gravity in the trunk
    frame, gyro, joint positions (minus standing pose), joint velocities, foot contacts, the
    command (vx, vy, yaw rate), gait phase (sin, cos), last action. From the noisy stream.

    **Reward**: see :mod:`terrain_env.tasks.velocity`; terms in ``info["reward_<term>"]``.

    **Info**: ``sensors`` [frame_skip, channels] (names ``sensor_channels``, 400 Hz; foot
    velocities from the noisy joint encoders via the leg Jacobian), ``terrain``,
    ``terrain_labels`` (roughness, slippage, softness, slope; NaN masked), ``feet_terrain``,
    ``command`` (the task's target velocity; the stream's ``cmd_*`` columns hold the gait
    command the controller executes in gait mode, the target in joints mode), ``position``,
    ``velocity``, ``foot_slip`` (m over the step), ``termination``
    (None, "finished" (reached the far end: no penalty), "tilted", "fell_low", "off_arena",
    "physics_error"), ``physics_error``.

    **Arguments**: ``layout``, ``task``, ``action_mode``, ``frame_skip``, ``sensor_noise``,
    ``task_config`` (``VelocityConfig`` or dict), ``xml_file`` + ``robot_spec`` (a user MJCF:
    see ``QuadrupedSpec``), ``kp``/``kv`` (actuator gains, None = the model's), ``texture_seed``,
    ``render_mode``. Version history: v0 first release.
    """

    extra_channels = FOOT_VEL_CHANNELS + CMD_CHANNELS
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
    ):
        check_choice("task", task, TASKS)
        check_choice("action_mode", action_mode, ACTION_MODES)
        self.task = task
        self.action_mode = action_mode
        self.task_config = VelocityConfig.from_any(task_config)
        self.robot_spec = QuadrupedSpec.from_dict(robot_spec)
        self.robot_xml = str(xml_file) if xml_file is not None else str(QUADRUPED_XML)
        # validate the user model before anything else, with errors naming the missing part
        self._template = QuadrupedModel.load(self.robot_xml, self.robot_spec)
        self.kp, self.kv = kp, kv
        self._task = VelocityTask(self.task_config)
        super().__init__(layout, frame_skip, sensor_noise, noise_overrides, texture_seed,
                         render_mode, width, height)
        n_act = 6 if action_mode == "gait" else 12
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        fields_ = (("gravity", 3), ("gyro", 3), ("joint_pos", 12), ("joint_vel", 12),
                   ("foot_contact", 4), ("command", 3), ("gait_phase", 2), ("last_action", n_act))
        self.observation_structure: dict[str, slice] = {}
        start = 0
        for name, w in fields_:
            self.observation_structure[name] = slice(start, start + w)
            start += w
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float32)
        self._last_action = np.zeros(n_act)
        self._obs_buf = np.zeros(start, np.float32)
        self._contact_n = self.task_config.contact_force_n
        self._time = 0.0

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
        self._bounds = tuple(float(b) for b in self.arena.bounds)
        self._tiles = self.arena.tilemap.lookup_arrays()
        self._ids_buf = np.zeros(5, np.int64)
        self._foot_sites = np.asarray(self.robot.foot_site_ids, np.int64)
        self._trunk_row = np.array([tid], np.int64)

    def _place_robot(self) -> None:
        d = self.data
        x0, y0 = 0.0, float(self.np_random.uniform(-0.05, 0.05))
        yaw = float(self.np_random.uniform(-0.05, 0.05))
        ground = float(np.max(self.arena.height_at(np.array([-0.2, 0.0, 0.2]), y0)))
        free = self._free
        d.qpos[free : free + 3] = [x0, y0, self.robot.standing_height + ground + 0.01]
        d.qpos[free + 3 : free + 7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        q = self._stance + self.np_random.uniform(-0.02, 0.02, 12)
        d.qpos[self.robot.qpos_adr] = q
        d.ctrl[self._acts] = self._stance
        mujoco.mj_forward(self.model, d)
        self._gait.reset(yaw)

    # -- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._reset_arena()
        self._place_robot()
        self.stream.reset(self.np_random)
        self._task.reset(self.np_random)
        self._time = 0.0
        self._last_action = np.zeros(self.action_space.shape)
        ncmd = len(FOOT_VEL_CHANNELS)
        self._extra[:, ncmd:] = 0.0 if self.action_mode == "gait" else self._task.command
        self._raw[:] = self.data.sensordata
        sensors = self._sensors(self._raw)
        return self._observation(sensors), self._info(sensors, 0.0, None)

    def step(self, action):
        a = self._check_action(action)
        d, dt = self.data, self.dt
        cmd = self._task.command
        ncmd = len(FOOT_VEL_CHANNELS)
        if self.action_mode == "gait":
            gc = command_from_action(a, self._scale)
            d.ctrl[self._acts] = self._gait.step_target(gc, self._v_quat, dt)
            # the stream's command is what the locomotion controller executes (paper 002)
            self._extra[:, ncmd:] = (gc.vx, gc.vy, 0.0, 0.0, 0.0, gc.yaw_rate)
        else:
            joint_targets(self._stance, a, JOINT_ACTION_SCALE, self._q_lo, self._q_hi,
                          self._acts, self._ctrl)
            self._gait.phase = (self._gait.phase + 3.0 * dt) % 1.0
            self._extra[:, ncmd:] = cmd  # no gait command: the task's target velocity
        self._last_action = a
        ok = self._simulate()
        raw = self._raw
        sensors = self._sensors(raw)
        self._time += dt
        sub_dt = self.model.opt.timestep
        slip, power = slip_and_work(raw, self._ff.start, self._fv.start, self._tq.start,
                                    self._jv.start, self.task_config.contact_force_n)
        slip = slip * sub_dt if ok else 0.0
        energy = power * sub_dt
        termination = self._termination(ok)
        fell = termination not in (None, "finished")  # a failure: fall, left the arena, NaN
        if ok:
            # gyro: trunk angular velocity in the trunk frame (noise-free, for the reward)
            reward, terms = self._task.reward(self._heading_velocity(), self._v_gyro, slip, energy,
                                              fell, dt)
        else:
            reward, terms = self._task.reward(np.zeros(2), np.zeros(3), 0.0, 0.0, True, dt)
            terms = {k: (v if k == "fall" else 0.0) for k, v in terms.items()}
            reward = float(sum(terms.values()))
        self._task.update_command(self._time, self.np_random)
        obs = self._observation(sensors) if ok else np.zeros(self.observation_space.shape,
                                                             np.float32)
        info = self._info(sensors, slip, termination)
        keys = _REWARD_KEYS
        for k, v in terms.items():
            info[keys[k]] = v
        if self.render_mode == "human":
            self.render()
        return obs, reward, termination is not None, False, info

    # -- pieces ------------------------------------------------------------------------------
    def _sensors(self, raw: np.ndarray) -> np.ndarray:
        """Noisy stream; foot velocities from the (noisy) encoder columns, as on a robot."""
        s = self.stream.process(raw, self._extra)
        self.robot.kinematics.foot_velocity_block(s, self._ch["joint_pos_FL_hip"],
                                                  self._ch["foot_vel_FL_x"])
        return s

    def _heading_velocity(self) -> np.ndarray:
        """Trunk velocity (x, y) in the yaw-only heading frame."""
        w, x, y, z = self._v_quat.tolist()
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        vx, vy, _ = self._v_vel.tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([c * vx + s * vy, -s * vx + c * vy])

    def _termination(self, ok: bool) -> str | None:
        if not ok:
            return "physics_error"
        x, y, z = self._v_trunk_pos.tolist()
        x0, x1, y0, y1 = self._bounds
        if x >= x1 - FINISH_MARGIN_M and y0 <= y <= y1:
            return "finished"
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return "off_arena"
        feet_z = lowest_z(self._v_site_xpos, self._foot_sites)
        up_z = float(self._v_trunk_mat[8])
        return self._task.fallen(float(z), feet_z, up_z, self.robot.standing_height)

    def _observation(self, s: np.ndarray) -> np.ndarray:
        c, o = self._ch, self._obs_buf
        observation(s, self._v_quat, c["gyro_x"], c["joint_pos_FL_hip"], c["foot_force_FL"],
                    self._stance, self._contact_n, self._task.command, self._gait.phase,
                    self._last_action, o)
        return o.copy()

    def _info(self, sensors: np.ndarray, slip: float, termination: str | None) -> dict[str, Any]:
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
            "command": self._task.command.copy(),
            "position": np.array([x, y, z]),
            "velocity": self._v_vel.copy(),
            "foot_slip": slip,
            "termination": termination,
            "physics_error": termination == "physics_error",
        }

    @property
    def gait_fields(self) -> tuple[str, ...]:
        """Names of the gait-mode action components, in order."""
        return GAIT_ACTION_FIELDS
