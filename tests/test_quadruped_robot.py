"""The quadruped model, its leg kinematics and the trot generator, on a flat plane."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from terrain_env.robots.quadruped import (
    QUADRUPED_SCALED_XML,
    QUADRUPED_XML,
    QuadrupedModel,
    QuadrupedSpec,
)
from terrain_env.robots.quadruped.gait import (
    GaitCommand,
    TrotGenerator,
    action_from_command,
    command_from_action,
)

LEGS = ("FL", "FR", "RL", "RR")
SCALED_SPEC = {
    "joints": [f"big_{leg}_{j}_joint" for leg in LEGS for j in ("hip", "thigh", "calf")],
    "foot_geoms": [f"big_{leg}_foot" for leg in LEGS],
    "foot_sites": [f"big_{leg}_foot_site" for leg in LEGS],
    "imu_site": "big_imu",
}


def _robots() -> list[QuadrupedModel]:
    return [QuadrupedModel.load(), QuadrupedModel.load(QUADRUPED_SCALED_XML, SCALED_SPEC)]


def test_model_matches_paper_robot() -> None:
    robot = QuadrupedModel.load()
    m = robot.model
    assert mujoco.mj_getTotalmass(m) == pytest.approx(10.0, abs=0.2)
    assert m.nu == 12 and m.opt.timestep == pytest.approx(0.0025)
    # standing: trunk top at ~0.355 m
    assert robot.standing_height + m.geom_size[0, 2] == pytest.approx(0.355, abs=0.01)
    limits = m.actuator_forcerange[robot.actuator_ids, 1].reshape(4, 3)
    np.testing.assert_allclose(limits, np.tile([20.0, 25.0, 30.0], (4, 1)))


@pytest.mark.parametrize("robot", _robots(), ids=["ours", "scaled"])
def test_kinematics_match_mujoco(robot: QuadrupedModel) -> None:
    m, d = robot.model, mujoco.MjData(robot.model)
    rng = np.random.default_rng(1)
    q = robot.standing_pose() + rng.uniform(-0.3, 0.3, 12)
    d.qpos[robot.qpos_adr] = q
    d.qpos[3:7] = np.array([0.9, 0.1, -0.2, 0.3]) / np.linalg.norm([0.9, 0.1, -0.2, 0.3])
    mujoco.mj_kinematics(m, d)
    rot = d.xmat[robot.trunk_id].reshape(3, 3)
    feet = (d.site_xpos[robot.foot_site_ids] - d.xpos[robot.trunk_id]) @ rot
    kin = robot.kinematics
    np.testing.assert_allclose(kin.forward(q.reshape(4, 3)), feet, atol=1e-9)
    np.testing.assert_allclose(kin.inverse(feet), q.reshape(4, 3), atol=1e-9)
    # Jacobian against central differences, and foot_velocity = J qdot, over a block [5, 4, 3]
    qb = q.reshape(4, 3) + rng.uniform(-0.1, 0.1, (5, 4, 3))
    jac = kin.jacobian(qb)
    eps = 1e-6
    for k in range(3):
        dq = np.zeros((4, 3))
        dq[:, k] = eps
        num = (kin.forward(qb + dq) - kin.forward(qb - dq)) / (2 * eps)
        np.testing.assert_allclose(jac[..., k], num, atol=1e-7)
    qd = rng.normal(size=(5, 4, 3))
    np.testing.assert_allclose(kin.foot_velocity(qb, qd), np.einsum("...ij,...j->...i", jac, qd),
                               atol=1e-12)


def test_user_model_errors_name_the_missing_part() -> None:
    with pytest.raises(ValueError, match="joint .FL_hip_joint. not found"):
        QuadrupedModel.load(QUADRUPED_SCALED_XML)  # our default names are not in it: FL_hip_joint
    bad = {**SCALED_SPEC, "foot_sites": ["big_FL_foot_site", "nope", "big_RL_foot_site",
                                         "big_RR_foot_site"]}
    with pytest.raises(ValueError, match="foot site 'nope'"):
        QuadrupedModel.load(QUADRUPED_SCALED_XML, bad)
    with pytest.raises(ValueError, match="IMU site 'gps'"):
        QuadrupedModel.load(QUADRUPED_SCALED_XML, {**SCALED_SPEC, "imu_site": "gps"})
    with pytest.raises(ValueError, match="unknown robot spec key"):
        QuadrupedSpec.from_dict({"legs": 4})
    with pytest.raises(ValueError, match="12 joints"):
        QuadrupedModel.load(QUADRUPED_XML, {"joints": ["FL_hip_joint"]})
    with pytest.raises(ValueError, match="does not exist"):
        QuadrupedModel.load("/no/such/robot.xml")


def test_gait_action_roundtrip() -> None:
    cmd = GaitCommand(vx=0.5, vy=0.1, yaw_rate=0.2, step_freq=3.0, step_height=0.07,
                      body_height=0.3)
    back = command_from_action(action_from_command(cmd))
    for name in ("vx", "vy", "yaw_rate", "step_freq", "step_height", "body_height"):
        assert getattr(back, name) == pytest.approx(getattr(cmd, name), abs=1e-6)


def _plane(xml: str) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(xml)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[60, 60, 0.1],
                            friction=[0.9, 0.005, 0.001], priority=1)
    return spec.compile()


def _walk(robot: QuadrupedModel, vx: float, seconds: float) -> tuple[bool, float, float]:
    """Trot on a plane; returns (fell, distance x, heading deg)."""
    m = robot.model
    d = mujoco.MjData(m)
    q0 = robot.standing_pose()
    d.qpos[robot.qpos_adr] = q0
    d.qpos[2] = robot.standing_height + 0.005
    d.ctrl[robot.actuator_ids] = q0
    gen = TrotGenerator(robot)
    cmd = GaitCommand(vx=vx)
    quat_adr = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "quat")]
    for _ in range(int(seconds / (8 * m.opt.timestep))):
        targets = gen.step(cmd, d.sensordata[quat_adr : quat_adr + 4], 8, m.opt.timestep)
        for row in targets:
            d.ctrl[robot.actuator_ids] = row
            mujoco.mj_step(m, d)
        if d.qpos[2] < 0.15 or d.xmat[robot.trunk_id][8] < 0.5:
            return True, float(d.qpos[0]), 0.0
    yaw = np.degrees(2 * np.arctan2(d.qpos[6], d.qpos[3]))
    return False, float(d.qpos[0]), float(yaw)


@pytest.mark.parametrize("vx", [0.2, 1.0])
def test_trot_walks_on_flat_plane(vx: float) -> None:
    robot = QuadrupedModel.from_model(_plane(str(QUADRUPED_XML)), QuadrupedSpec(), "plane")
    fell, x, yaw = _walk(robot, vx, 8.0)
    assert not fell
    assert x == pytest.approx((vx - 0.1) * 8.0, abs=0.25 * 8.0 * vx + 0.3)
    assert abs(yaw) < 10.0


@pytest.mark.slow
@pytest.mark.parametrize("vx", [0.2, 0.4, 0.6, 0.8, 1.0])
def test_trot_walks_30_s(vx: float) -> None:
    robot = QuadrupedModel.from_model(_plane(str(QUADRUPED_XML)), QuadrupedSpec(), "plane")
    fell, x, _ = _walk(robot, vx, 30.0)
    assert not fell and x > 0.5 * vx * 30.0


def test_gait_command_is_smoothed() -> None:
    """A jump in the gait command (terrain switch, RL action) reaches the legs gradually."""
    robot = QuadrupedModel.load()
    level = np.array([1.0, 0.0, 0.0, 0.0])
    jumps = {}
    for tau in (0.0, 0.25):
        gen = TrotGenerator(robot, smoothing_s=tau)
        for _ in range(20):
            q_prev = gen.step_target(GaitCommand(vx=0.3, step_height=0.04), level, 0.02)
        q = gen.step_target(GaitCommand(vx=1.0, step_height=0.12, step_freq=4.0), level, 0.02)
        jumps[tau] = float(np.abs(q - q_prev).max())
    assert jumps[0.25] < 0.5 * jumps[0.0]


def test_compiled_gait_path_matches_vectorised_reference() -> None:
    robot = QuadrupedModel.load()
    gen = TrotGenerator(robot)
    gen.yaw_rate_cmd = 0.3
    cmd = GaitCommand(vx=0.7, vy=0.1, step_height=0.08, stance_width=0.02)
    for phase in np.linspace(0.0, 1.0, 13):
        gen.phase = float(phase)
        ref = robot.kinematics.inverse(gen.foot_targets(cmd, phase, (0.05, -0.03))).ravel()
        ref = np.clip(ref, gen._lo, gen._hi)
        np.testing.assert_allclose(gen._targets(cmd, (0.05, -0.03)), ref, atol=1e-12)
