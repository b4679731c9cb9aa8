"""``terrain_env/Rover-v0``: a Jackal-like skid-steer rover on mixed terrain."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from terrain_env.envs.base import TerrainEnv, check_choice
from terrain_env.envs.rover_kernels import (
    motor_effects,
    observation_stats,
    power_and_slip,
    rolling_resistance,
)
from terrain_env.robots import rover
from terrain_env.sensors.noise import ChannelNoise
from terrain_env.sensors.stream import sensor_columns
from terrain_env.tasks.traverse import (
    TraverseConfig,
    VibrationMeter,
    lane_curvature,
    lane_errors,
    stanley_yaw_rate,
)
from terrain_env.terrain.kernels import material_ids
from terrain_env.terrain.layout import TerrainLayout

TASKS = ("traverse",)
OBS_BOUND = 1000.0
_REWARD_KEYS = {k: f"reward_{k}" for k in
                ("progress", "vibration", "energy", "slip", "lane", "failure")}
ACTION_MODES = ("velocity", "speed", "wheels")

# name -> width, in order: the observation vector (observation_structure gives the slices)
OBS_FIELDS = (
    ("speed_estimate", 1),  # m/s, mean wheel speed x radius
    ("speed_command", 1),  # m/s, the rate-limited speed being commanded
    ("gyro_mean", 3),  # rad/s over the last control step
    ("acc_mean", 3),  # m/s^2 (gravity included)
    ("acc_std", 3),  # m/s^2, vibration over the last control step
    ("roll_pitch", 2),  # rad
    ("lane_offset", 1),  # m
    ("heading_error", 1),  # rad
    ("torque_mean", 4),  # Nm per wheel
    ("progress", 1),  # fraction of the course done
)


class RoverEnv(TerrainEnv):
    """Jackal-like rover (17 kg, 4 driven wheels, skid steer) traversing mixed terrain.

    **Action** (``action_mode="velocity"``, default): Box(-1, 1, (2,)), normalised forward
    speed (x 2 m/s, rate-limited to +1.0 / -1.5 m/s^2) and yaw rate (x 2 rad/s; added to the
    lane-keeping law when ``lane_assist``). ``action_mode="speed"``: Box(-1, 1, (1,)), forward
    speed only, mapped to [0, 2 m/s] ((a + 1) / 2 x 2 m/s, same rate limits); the lane assist
    steers. This is the scripted speed scheduler's problem, for RL agents: a zero action drives
    at 1 m/s, so exploration starts moving, and yaw noise cannot throw the rover off the lane.
    ``action_mode="wheels"``: Box(-1, 1, (2,)), left and right wheel speeds (x 2 m/s), no
    assist. The lane assist and the yaw loop run once per control step: up to ``frame_skip``
    24 (16.7 Hz) they hold the lane (a constant 0.8 m/s on ``sarcevic2023`` returns 12.8 /
    12.7 / 12.5 at 8 / 16 / 24), at 40 (10 Hz) the rover weaves (-34.8).

    **Observation**: float32 vector, fields in ``observation_structure`` (see ``OBS_FIELDS``),
    computed from the noisy sensor stream plus the lane offset/heading from localisation.

    **Reward**: see :mod:`terrain_env.tasks.traverse`; every term is in ``info`` as
    ``reward_<term>`` and they sum to the reward.

    **Info**: ``sensors`` [frame_skip, n_channels] float32 stream (names in
    ``sensor_channels``, rate ``sensor_rate_hz``), ``terrain`` (material under the chassis),
    ``terrain_labels`` (roughness, slippage, softness, slope; NaN masked), ``wheels_terrain``,
    ``wheel_slip`` (m/s, mean |wheel rim speed - ground speed|), ``position``, ``speed``,
    ``termination`` (None, "finished", "lane_lost", "tipped", "off_arena", "physics_error"),
    ``physics_error``.

    **Arguments**: ``layout`` (preset name or dict, see ``TerrainLayout``), ``robot``
    (``"jackal"``: 17 kg, 2 m/s; ``"small"``: 0.6 kg, 65 mm wheels, 0.6 m/s), ``task``,
    ``action_mode``, ``frame_skip`` (physics 400 Hz, control 400/frame_skip Hz),
    ``sensor_noise``, ``lane_assist``, ``task_config`` (``TraverseConfig`` or dict),
    ``texture_seed`` (None: new textures each reset; int: fixed), ``render_mode``.

    Version history: v0 first release.
    """

    stream_sensors = rover.STREAM_SENSORS
    extra_channels = rover.COMMAND_CHANNELS

    def __init__(
        self,
        layout: dict | str | TerrainLayout = "sarcevic2023",
        robot: str = "jackal",
        task: str = "traverse",
        action_mode: str = "velocity",
        frame_skip: int = 8,
        sensor_noise: bool = True,
        lane_assist: bool = True,
        task_config: TraverseConfig | dict | None = None,
        noise_overrides: dict[str, ChannelNoise] | None = None,
        texture_seed: int | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ):
        check_choice("task", task, TASKS)
        check_choice("action_mode", action_mode, ACTION_MODES)
        self.task = task
        self.robot = rover.get_rover(robot)
        self.robot_xml = self.robot.asset
        self.action_mode = action_mode
        if action_mode == "speed" and not lane_assist:
            raise ValueError("action_mode='speed' steers with the lane assist; lane_assist=False "
                             "is allowed with action_mode 'velocity' or 'wheels'")
        self.lane_assist = bool(lane_assist) and action_mode in ("velocity", "speed")
        if isinstance(task_config, dict):
            task_config = TraverseConfig(**task_config)
        self.task_config = task_config or TraverseConfig()
        super().__init__(layout, frame_skip, sensor_noise, noise_overrides, texture_seed,
                         render_mode, width, height)
        n_act = 1 if action_mode == "speed" else 2
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self.observation_structure: dict[str, slice] = {}
        start = 0
        for name, width_ in OBS_FIELDS:
            self.observation_structure[name] = slice(start, start + width_)
            start += width_
        # finite bounds (every field is far inside them; check_env warns on infinite ones)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(start,),
                                            dtype=np.float32)
        self._vib = VibrationMeter(round(self.task_config.vibration_window_s * self.sensor_rate_hz))
        self._v_cmd = 0.0
        self._last_sensors = np.zeros((frame_skip, len(self.sensor_channels)), np.float32)

    # -- model -------------------------------------------------------------------------------
    def _bind(self) -> None:
        m = self.model
        cols = sensor_columns(m)
        self._acc_cols = cols["acc"]
        self._vel_cols = cols["true_vel"]
        self._wvel_cols = slice(cols["wheel_vel_FL"].start, cols["wheel_vel_RR"].stop)
        self._trq_cols = slice(cols["torque_FL"].start, cols["torque_RR"].stop)
        self._wpos_cols = slice(cols["wheel_pos_FL"].start, cols["wheel_pos_RR"].stop)
        ch = self.stream.channels
        self._mag_ch0 = ch.index("mag_x")
        self._acc_z_ch = ch.index("acc_z")
        self._mag_coupling, self._gear_amp = self.robot.motor.matrices(self.robot.torque_scale)
        self._ch = {n: ch.index(n) for n in ("acc_x", "gyro_x", "quat_w", "wheel_vel_FL",
                                              "torque_FL")}
        self._wheel_body = [m.body(f"wheel_{w}").id for w in rover.WHEELS]
        self._chassis = m.body("chassis").id
        self._wheel_dof = np.array([m.joint(f"wheel_{w}").dofadr[0] for w in rover.WHEELS])
        self._rim_weights = np.full(4, self.robot.wheel_radius / 4)
        self._probe_bodies = np.array([*self._wheel_body, self._chassis])
        self._ids_buf = np.zeros(5, np.int64)
        self._tiles = self.arena.tilemap.lookup_arrays()
        # material roll values are lever arms for the 0.098 m reference wheel: the same rolling
        # resistance coefficient (lever / radius) on any wheel
        self._roll_scale = self.robot.wheel_radius / rover.WHEEL_RADIUS
        self._rolling = np.asarray(self.arena.rolling_table, np.float64)
        self._qfrc = self.data.qfrc_applied
        self._wheel_load = float(m.body_subtreemass[self._chassis]) * 9.81 / 4
        self._course_end = float(self.arena.bounds[1]) - self.task_config.finish_margin_m
        self._x_start = float(self.arena.bounds[0])
        self._span = float(self.arena.bounds[1] - self.arena.bounds[0])
        self._obs_buf = np.zeros(sum(w for _, w in OBS_FIELDS), np.float32)

    def _place_robot(self) -> None:
        d = self.data
        x0 = max(0.0, float(self.arena.bounds[0]) + 0.5)  # at 0 on courses with a lead-in
        # above the highest ground under the wheels, so it never starts inside a ramp
        ground = self.arena.height_at(np.array([x0 - 0.2, x0 + 0.2]), np.array([0.0, 0.0]))
        d.qpos[0:3] = [x0, 0.0, self.robot.start_height + float(np.max(ground))]
        yaw = float(self.np_random.uniform(-0.05, 0.05))
        d.qpos[3:7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        d.qpos[1] = float(self.np_random.uniform(-0.05, 0.05))
        mujoco.mj_forward(self.model, d)

    # -- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._reset_arena()
        self._place_robot()
        self.stream.reset(self.np_random)
        self._vib.reset(self.data.sensordata[self._acc_cols])
        self._v_cmd = 0.0
        self._gyro_z, self._yaw_int = 0.0, 0.0
        self._last_sensors = np.zeros_like(self._last_sensors)
        self._raw[:] = self.data.sensordata
        self._apply_rolling_resistance()  # also fills the terrain ids for info
        self._lane = lane_errors(self.task_config, self.data.qpos[0], self.data.qpos[1],
                                 self._yaw())
        obs = self._observation(self._last_sensors, *self._lane)
        info = self._info(self._last_sensors, 0.0, None)
        return obs, info

    def step(self, action):
        a = self._check_action(action)
        d, cfg, dt, rob = self.data, self.task_config, self.dt, self.robot
        x_before = float(d.qpos[0])
        if self.action_mode != "wheels":
            target = float(a[0]) * rob.max_speed
            if self.action_mode == "speed":
                target = 0.5 * (target + rob.max_speed)
            scale = rob.max_speed / rover.MAX_SPEED  # rate limits scale with the robot
            self._v_cmd += min(max(target - self._v_cmd, -rover.DECEL_LIMIT * scale * dt),
                               rover.ACCEL_LIMIT * scale * dt)
            yaw_rate = float(a[1]) * rob.max_yaw_rate if self.action_mode == "velocity" else 0.0
            if self.lane_assist:  # lane errors of the current state, cached by the last step
                yaw_rate += stanley_yaw_rate(*self._lane, self._v_cmd) + self._v_cmd * \
                    lane_curvature(self.task_config, float(d.qpos[0]))
            yaw_rate = min(max(yaw_rate, -rob.max_yaw_rate), rob.max_yaw_rate)
            # yaw-rate loop on the (noisy) gyro: skid steering needs a wheel-speed split that
            # depends on the ground's grip, so feed-forward alone barely turns on concrete
            err = yaw_rate - self._gyro_z
            self._yaw_int = min(max(self._yaw_int + rover.YAW_KI * err * dt, -rover.YAW_INT_MAX),
                                rover.YAW_INT_MAX)
            wheel_target = rob.wheel_speeds(self._v_cmd,
                                            yaw_rate + rover.YAW_KP * err + self._yaw_int)
        else:
            left, right = a * rob.max_speed / rob.wheel_radius
            wheel_target = np.where(rover.LEFT > 0, left, right)
            self._v_cmd = float(a.mean() * rob.max_speed)
            yaw_rate = float((a[1] - a[0]) * rob.max_speed / rob.effective_track)
        d.ctrl[:] = wheel_target
        self._apply_rolling_resistance()
        ok = self._simulate()
        raw = self._raw
        sensors = self.stream.process(raw, (self._v_cmd, yaw_rate), self._motor_effects)
        self._gyro_z = float(sensors[-1, self._ch["gyro_x"] + 2])
        self._last_sensors = sensors

        sub_dt = self.model.opt.timestep
        power, slip = power_and_slip(raw, self._wvel_cols.start, self._trq_cols.start,
                                     self._vel_cols.start, self._rim_weights)
        terms = {
            "progress": float(d.qpos[0]) - x_before if ok else 0.0,
            "vibration": -cfg.vibration_weight * self._vib(raw[:, self._acc_cols], sub_dt),
            "energy": -cfg.energy_weight * (power * sub_dt + cfg.load_power_w * dt),
            "slip": -cfg.slip_weight * slip * sub_dt,
        }
        e_y, e_psi = lane_errors(cfg, d.qpos[0], d.qpos[1], self._yaw()) if ok else (0.0, 0.0)
        self._lane = (e_y, e_psi)
        terms["lane"] = -cfg.lane_weight * e_y**2 * dt
        termination = self._termination(ok, e_y)
        failed = termination not in (None, "finished")
        terms["failure"] = -cfg.failure_penalty if failed else 0.0
        if not ok:
            terms = {k: (v if k == "failure" else 0.0) for k, v in terms.items()}
        reward = float(sum(terms.values()))
        obs = self._observation(sensors, e_y, e_psi) if ok else np.zeros(
            self.observation_space.shape, np.float32)
        info = self._info(sensors, slip / len(raw) if ok else 0.0, termination)
        for k, v in terms.items():
            info[_REWARD_KEYS[k]] = v
        if self.render_mode == "human":
            self.render()
        return obs, reward, termination is not None, False, info

    # -- task pieces -------------------------------------------------------------------------
    def _motor_effects(self, block: np.ndarray) -> None:
        """Add the motors' magnetic field and gear-mesh tone to the stream block's IMU columns
        in place (see ``MotorEffects``); the reward keeps the true, undisturbed signals."""
        motor_effects(self._raw, self._trq_cols.start, self._wpos_cols.start,
                      float(self.robot.motor.gear_teeth), self._mag_coupling, self._gear_amp,
                      block, self._mag_ch0, self._acc_z_ch)

    def _apply_rolling_resistance(self) -> None:
        """Torque opposing each wheel's rotation: material roll coefficient x static load.

        Also caches the material ids under the wheels and the chassis for ``info``.
        """
        ids = self._ids_buf
        material_ids(self.data.xpos, self._probe_bodies, *self._tiles, ids)
        rolling_resistance(ids, self._rolling, self._roll_scale * self._wheel_load, self._qvel,
                           self._wheel_dof, self._qfrc)
        self._ids = ids.tolist()

    def _yaw(self) -> float:
        w, x, y, z = self.data.qpos[3:7].tolist()
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    def _termination(self, ok: bool, e_y: float) -> str | None:
        if not ok:
            return "physics_error"
        d, cfg = self.data, self.task_config
        x0, x1, y0, y1 = self.arena.bounds
        x, y = d.qpos[0], d.qpos[1]
        if x >= self._course_end:
            return "finished"
        if not (x0 <= x <= x1 and y0 <= y <= y1) or d.qpos[2] < -0.5:
            return "off_arena"
        up_z = self.data.xmat[self._chassis][8]  # z component of the body's z axis
        if up_z < np.cos(np.radians(cfg.max_tilt_deg)):
            return "tipped"
        if abs(e_y) > cfg.max_lane_offset_m:
            return "lane_lost"
        return None

    def _observation(self, s: np.ndarray, e_y: float, e_psi: float) -> np.ndarray:
        c, obs = self._ch, self._obs_buf
        observation_stats(s, c["acc_x"], c["gyro_x"], c["quat_w"], c["wheel_vel_FL"],
                          c["torque_FL"], self.robot.wheel_radius, obs)
        obs[1] = self._v_cmd
        obs[13] = e_y
        obs[14] = e_psi
        obs[19] = (self.data.qpos[0] - self._x_start) / self._span
        # every field is physically bounded far inside +-OBS_BOUND (sensor saturation, actuator
        # limits, the lane-offset termination), so no clipping is needed
        return obs.copy()

    def _info(self, sensors: np.ndarray, slip: float, termination: str | None) -> dict[str, Any]:
        d = self.data
        names = self.arena.material_names
        ids = self._ids
        body = int(ids[4])
        return {
            "sensors": sensors,
            "terrain": names[body] if body >= 0 else None,
            "terrain_labels": self.arena.label_table[body].copy(),
            "wheels_terrain": tuple(names[k] if k >= 0 else None for k in ids[:4]),
            "wheel_slip": slip,
            "position": d.qpos[:3].copy(),
            "speed": float(d.sensordata[self._vel_cols.start]),
            "termination": termination,
            "physics_error": termination == "physics_error",
        }
