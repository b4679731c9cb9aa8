"""``terrain_env/Rover-v0``: a skid-steer rover traversing mixed terrain along a winding lane."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from terrain_env.envs.base import TerrainEnv, check_choice
from terrain_env.envs.docs import env_docstring
from terrain_env.envs.variation import DEFAULT_VARIATION, VARIATION_DOC
from terrain_env.robots import rover
from terrain_env.robots.rover.constants import MOTOR_CHANNELS, WHEEL_NM_PER_AMP
from terrain_env.robots.rover.drive import RoverDrive
from terrain_env.robots.rover.kernels import (
    motor_effects,
    observation_stats,
    power_and_slip,
    rolling_resistance,
    with_motor,
)
from terrain_env.robots.rover.vibration import VibrationState
from terrain_env.sensors.noise import ChannelNoise
from terrain_env.sensors.stream import sensor_columns
from terrain_env.tasks.traverse import (
    TERM_DOCS,
    TERMINATIONS,
    TraverseConfig,
    TraverseTask,
    lane_curvature,
)
from terrain_env.terrain.kernels import material_ids
from terrain_env.terrain.layout import TerrainLayout
from terrain_env.utils.checks import check_bool

TASKS = {TraverseTask.name: TraverseTask}


class RoverEnv(TerrainEnv):
    observation = rover.OBSERVATION
    stream_sensors = rover.STREAM_SENSORS
    extra_channels = rover.COMMAND_CHANNELS

    def __init__(
        self,
        layout: dict | str | TerrainLayout = "sarcevic2023",
        robot: str = rover.DEFAULT_ROVER,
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
        material_variation: float = DEFAULT_VARIATION,
    ):
        check_choice("task", task, TASKS)
        check_choice("action_mode", action_mode, rover.ACTION_MODES)
        self.robot = rover.get_rover(robot)
        self.robot_xml = self.robot.asset
        self.action_mode = action_mode
        check_bool("lane_assist", lane_assist)
        if action_mode == "speed" and not lane_assist:
            raise ValueError("action_mode='speed' steers with the lane assist; lane_assist=False "
                             "is allowed with action_mode 'velocity' or 'wheels'")
        self.lane_assist = bool(lane_assist) and action_mode in ("velocity", "speed")
        self.task = TASKS[task](task_config)
        self.task_config = self.task.config
        self.drive = RoverDrive(self.robot, action_mode)
        if self.robot.imu_noise and (noise_overrides is None or isinstance(noise_overrides,
                                                                           dict)):
            noise_overrides = {**dict(self.robot.imu_noise), **(noise_overrides or {})}
        super().__init__(layout, frame_skip, sensor_noise, noise_overrides, texture_seed,
                         render_mode, width, height, material_variation)
        n_act = rover.ACTION_MODES[action_mode][0]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self._obs_buf = np.zeros(self.observation.size, np.float32)
        self._obs_off = self.observation.offsets(rover.STREAM_FIELDS)
        self._off = {k: self.observation.offset(k) for k in
                     ("speed_command", "lane_offset", "heading_error", "progress")}
        self._zero_block = np.zeros((self.frame_skip, len(self.sensor_channels)), np.float32)
        self.wheel_power_sum = self.wheel_slip_sum = 0.0

    # -- model -------------------------------------------------------------------------------
    def _bind(self) -> None:
        m = self.model
        cols = sensor_columns(m)
        self.acc_cols = cols["acc"]
        self._vel_cols = cols["true_vel"]
        self._wvel_cols = slice(cols["wheel_vel_FL"].start, cols["wheel_vel_RR"].stop)
        self._trq_cols = slice(cols["torque_FL"].start, cols["torque_RR"].stop)
        self._wpos_cols = slice(cols["wheel_pos_FL"].start, cols["wheel_pos_RR"].stop)
        ch = self.stream.channels
        # the motor channels are appended after the noisy stream (``_with_motor``)
        self.sensor_channels = ch + MOTOR_CHANNELS
        self._mag_ch0 = ch.index("mag_x")
        self._acc_z_ch = ch.index("acc_z")
        self._acc_ch0 = ch.index("acc_x")
        self._mag_coupling, self._gear_amp = self.robot.motor.matrices(self.robot.torque_scale)
        vib = self.robot.vibration
        self._vib = None if vib is None else VibrationState(vib, m.opt.timestep,
                                                             self.robot.wheel_radius)
        self._impact = np.array([(mat.impact_excitation, mat.impact_bandwidth_hz)
                                 for mat in self.arena.materials] + [(0.0, 1.0)])
        self._gyro_ch0 = ch.index("gyro_x")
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
        self._ground_probe = np.array([*self.robot.ground_probe, *self._wheel_footprint()],
                                      np.float64)

    def chassis_up_z(self) -> float:
        """z component of the chassis' z axis (1 upright, 0 on its side)."""
        return self.data.xmat[self._chassis][8]

    def _variation_targets(self) -> tuple[int, int]:
        return self.model.site("imu").id, self._chassis

    def _wheel_footprint(self) -> list[tuple[float, float]]:
        """(dx, y) points under every wheel (its centre, front and rear rim, both sides), from
        the model: on a grid the rover may straddle a tile border, and a ramp tile under one
        side would otherwise hold that side's wheels inside it at the start."""
        m, r = self.model, self.robot.wheel_radius
        pts = []
        for b in self._wheel_body:
            x, y = (float(v) for v in m.body_pos[b][:2])
            geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and m.geom_contype[g]]
            half_w = max((float(m.geom_size[g][1]) for g in geoms), default=0.0)
            pts += [(x + dx, y + dy) for dx in (-r, 0.0, r) for dy in (-half_w, 0.0, half_w)]
        return pts

    def _place_robot(self) -> None:
        d = self.data
        x0 = max(0.0, float(self.arena.bounds[0]) + 0.5)  # at 0 on courses with a lead-in
        yaw = float(self.np_random.uniform(-0.05, 0.05))
        y0 = float(self.np_random.uniform(-0.05, 0.05))
        # above the highest ground under the wheels, so it never starts inside a ramp
        probe = self._ground_probe
        ground = self.arena.height_at(x0 + probe[:, 0], y0 + probe[:, 1])
        d.qpos[0:3] = [x0, y0, self.robot.start_height + float(np.max(ground))]
        d.qpos[3:7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        mujoco.mj_forward(self.model, d)

    # -- robot hooks -------------------------------------------------------------------------
    def _start_episode(self) -> np.ndarray:
        self.drive.reset()
        if self._vib is not None:  # only a robot with the model draws (the others unchanged)
            self._vib.reset(int(self.np_random.integers(2**63)))
        self._raw[:] = self.data.sensordata
        self._apply_rolling_resistance()  # also fills the terrain ids for info
        return self._zero_block.copy()

    def _apply_action(self, a: np.ndarray) -> None:
        lane = None
        if self.lane_assist:  # lane errors of the current state, measured by the last step
            e_y, e_psi = self.task.lane
            lane = (e_y, e_psi, lane_curvature(self.task_config, float(self.data.qpos[0])))
        wheel_target, self._yaw_cmd = self.drive.wheel_targets(a, self.dt, lane)
        self.data.ctrl[:] = wheel_target
        self._apply_rolling_resistance()

    def _read_sensors(self) -> np.ndarray:
        raw = self._raw
        sensors = self.stream.process(raw, (self.drive.v_cmd, self._yaw_cmd),
                                      self._motor_effects)
        self.drive.gyro_z = float(sensors[-1, self._ch["gyro_x"] + 2])
        if self._vib is not None:
            # the yaw loop reads the chassis' turn, not the IMU mount's rocking (a controller
            # filters that out; fed back, the 50 Hz loop would chase the mode and scrub)
            self.drive.gyro_z -= float(self._vib.last_gyro[2])
        self.wheel_power_sum, self.wheel_slip_sum = power_and_slip(
            raw, self._wvel_cols.start, self._trq_cols.start, self._vel_cols.start,
            self._rim_weights)
        return self._with_motor(sensors)

    def _with_motor(self, s: np.ndarray) -> np.ndarray:
        """The stream block with ``curL, curR, velL, velR`` appended, computed from its noisy
        torque and wheel-speed columns (left = FL + RL, right = FR + RR) as a motor driver
        reports them; no random draw, so every other channel is as without them."""
        out = np.empty((s.shape[0], s.shape[1] + 4), np.float32)
        with_motor(s, self._ch["torque_FL"], self._ch["wheel_vel_FL"], WHEEL_NM_PER_AMP,
                   float(self.robot.wheel_radius), out)
        return out

    def _motor_effects(self, block: np.ndarray) -> None:
        """Add the motors' magnetic field and gear-mesh tone to the stream block's IMU columns
        in place (see ``MotorEffects``); the reward keeps the true, undisturbed signals."""
        motor_effects(self._raw, self._trq_cols.start, self._wpos_cols.start,
                      float(self.robot.motor.gear_teeth), self._mag_coupling, self._gear_amp,
                      block, self._mag_ch0, self._acc_z_ch)
        if self._vib is not None:  # chassis and IMU-mount vibration (``rover.vibration``)
            self._vib.apply(self._raw, self._wpos_cols.start, self._wvel_cols.start,
                            self._trq_cols.start, self._ids_buf, self._impact, block,
                            self._acc_ch0, self._gyro_ch0)

    def _apply_rolling_resistance(self) -> None:
        """Torque opposing each wheel's rotation: material roll coefficient x static load.

        Also caches the material ids under the wheels and the chassis for ``info``.
        """
        ids = self._ids_buf
        material_ids(self.data.xpos, self._probe_bodies, *self._tiles, ids)
        rolling_resistance(ids, self._rolling, self._roll_scale * self._wheel_load, self._qvel,
                           self._wheel_dof, self._qfrc)
        self._ids = ids.tolist()

    def _observation(self, s: np.ndarray) -> np.ndarray:
        c, obs, off = self._ch, self._obs_buf, self._off
        observation_stats(s, c["acc_x"], c["gyro_x"], c["quat_w"], c["wheel_vel_FL"],
                          c["torque_FL"], self.robot.wheel_radius, self._obs_off, obs)
        e_y, e_psi = self.task.lane
        obs[off["speed_command"]] = self.drive.v_cmd
        obs[off["lane_offset"]] = e_y
        obs[off["heading_error"]] = e_psi
        obs[off["progress"]] = self.task.course_progress(self.data.qpos[0])
        # every field is physically bounded far inside its declared bounds (sensor saturation,
        # actuator limits, the lane-offset termination), so no clipping is needed
        return obs.copy()

    def _info(self, sensors: np.ndarray, termination: str | None) -> dict[str, Any]:
        d = self.data
        names = self.arena.material_names
        ids = self._ids
        body = int(ids[4])
        return {
            "sensors": sensors,
            "terrain": names[body] if body >= 0 else None,
            "terrain_labels": self.arena.label_table[body].copy(),
            "wheels_terrain": tuple(names[k] if k >= 0 else None for k in ids[:4]),
            "wheel_slip": self.task.slip_speed,
            "position": d.qpos[:3].copy(),
            "speed": float(d.sensordata[self._vel_cols.start]),
            "termination": termination,
            "physics_error": termination == "physics_error",
        }


RoverEnv.__doc__ = env_docstring(
    summary="""A skid-steer rover (4 driven wheels) drives a course of terrain patches to its end
along a winding lane, trading speed against vibration, energy, slip and lane keeping. Which
speed is best depends on the ground, so a terrain belief can pay.""",
    action_modes=rover.ACTION_MODES,
    action_note="""Every action is Box(-1, 1). Speed commands are rate-limited (+1.0 / -1.5
m/s^2, scaled with the robot's top speed). The lane assist and the yaw-rate loop run once per
control step, so they need ``frame_skip`` of about 24 or less (16.7 Hz) to hold the lane.""",
    observation=rover.OBSERVATION,
    observation_note="""float32, computed from the noisy sensor stream of the last control step,
plus the lane offset and heading from localisation. ``env.observation_structure`` maps each
field to its slice.""",
    terms=TERM_DOCS,
    reward_note="""Weights are ``TraverseConfig`` fields (``task_config=``); each term is in
``info["reward_<term>"]`` and they sum to the reward.""",
    starting_state="""At the start of the course (x = 0 on courses with a lead-in), lateral
offset and heading drawn uniformly in +-0.05 m and +-0.05 rad, at rest.""",
    episode_end=TERMINATIONS,
    info="""``sensors`` [frame_skip, channels] float32 stream (names ``env.sensor_channels``,
rate ``env.sensor_rate_hz``), ``terrain`` (material under the chassis), ``terrain_labels``
(roughness, slippage, softness, slope; NaN where masked), ``wheels_terrain``, ``wheel_slip``
(m/s, mean |rim speed - ground speed|), ``position``, ``speed``, ``termination``,
``physics_error``, ``reward_<term>``.""",
    arguments="""``layout`` (preset name, dict or ``TerrainLayout``), ``robot`` (``"jackal"``: 17
kg, 2 m/s; ``"small"``: 0.6 kg, 65 mm wheels, 0.6 m/s; ``"husky"``: a Husky A200, 50 kg,
330 mm wheels, 1.0 m/s), ``task`` (``"traverse"``),
``action_mode``, ``frame_skip`` (physics at 400 Hz, control at 400 / frame_skip Hz),
``sensor_noise``, ``lane_assist``, ``task_config`` (``TraverseConfig`` or dict),
``noise_overrides``, ``texture_seed`` (None: new textures each reset; int: fixed),
``render_mode`` (``"rgb_array"`` or ``"human"``), ``width``, ``height``, ``material_variation``.

""" + VARIATION_DOC,
)
