"""The 12-DoF quadruped: names, asset path, and the spec that lets users bring their own MJCF.

Our model (``xmls/quadruped.xml``) has the size and mass of the JueYing Lite2 of paper 002:
0.54 x 0.315 m, 0.355 m tall standing, 9.9 kg (trunk 5.6 kg; per leg hip 0.40, thigh 0.55,
shank 0.13 kg; 0.20 m thigh and shank; 2 cm foot spheres), position actuators kp 80 kv 2 with
torque limits 20/25/30 Nm, 400 Hz implicitfast physics.

A user model (e.g. a Go1 from MuJoCo Menagerie) works if its legs have the same structure:
abduction about x, thigh and calf about y, a foot site at the end of each calf, and one
position actuator per joint. ``QuadrupedSpec`` names its joints, feet and IMU site;
``QuadrupedModel.from_spec`` checks every name and says which one is missing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from terrain_env.robots.quadruped.constants import (
    FOOT_GEOMS,
    FOOT_SITES,
    IMU_SITE,
    JOINT_NAMES,
)
from terrain_env.robots.quadruped.kinematics import LegGeometry, LegKinematics
from terrain_env.utils.checks import check_real, check_str

XMLS = Path(__file__).resolve().parent / "xmls"
QUADRUPED_XML = XMLS / "quadruped.xml"
QUADRUPED_SCALED_XML = XMLS / "quadruped_scaled.xml"


@dataclass(frozen=True)
class QuadrupedSpec:
    """Names that tie a quadruped MJCF to the env; the defaults describe our own model.

    ``joints`` lists the 12 hinge joints in the order FL, FR, RL, RR x (hip, thigh, calf);
    actuators are found by the joint they drive, so their names do not matter.
    """

    joints: tuple[str, ...] = JOINT_NAMES
    foot_geoms: tuple[str, ...] = FOOT_GEOMS
    foot_sites: tuple[str, ...] = FOOT_SITES
    imu_site: str = IMU_SITE
    trunk_body: str | None = None  # None: the parent body of the IMU site
    standing_height: float | None = None  # trunk height when standing; None: 0.72 x leg length

    def __post_init__(self) -> None:
        # MuJoCo's name lookups crash the process on a non-string name: check every name first
        for key, n in (("joints", 12), ("foot_geoms", 4), ("foot_sites", 4)):
            names = getattr(self, key)
            if not isinstance(names, tuple | list) or len(names) != n:
                got = len(names) if isinstance(names, tuple | list) else repr(names)
                raise ValueError(f"robot spec {key} needs {_ORDER[key]}, got {got}")
            for i, name in enumerate(names):
                check_str(f"robot spec {key}[{i}]", name)
            if len(set(names)) != n:
                raise ValueError(f"robot spec {key} names must be distinct, got {list(names)}")
            object.__setattr__(self, key, tuple(names))
        check_str("robot spec imu_site", self.imu_site)
        if self.trunk_body is not None:
            check_str("robot spec trunk_body", self.trunk_body)
        if self.standing_height is not None:
            check_real("robot spec standing_height", self.standing_height, 0.0, strict=True)

    @classmethod
    def from_dict(cls, spec: dict | None) -> QuadrupedSpec:
        """Build from a plain dict (e.g. gym.make kwargs), rejecting unknown keys by name."""
        if spec is None:
            return cls()
        if isinstance(spec, cls):
            return spec
        if not isinstance(spec, dict):
            raise ValueError(f"robot_spec must be a QuadrupedSpec, a dict or None, got {spec!r}")
        allowed = set(cls.__dataclass_fields__)
        unknown = sorted(set(spec) - allowed, key=str)
        if unknown:
            raise ValueError(f"unknown robot spec key(s) {unknown}; allowed: {sorted(allowed)}")
        return cls(**spec)


_ORDER = {"joints": "12 joints (FL, FR, RL, RR x hip, thigh, calf)",
          "foot_geoms": "4 names (FL, FR, RL, RR)", "foot_sites": "4 names (FL, FR, RL, RR)"}


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, what: str, xml: str) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise ValueError(f"{what} {name!r} not found in {xml}")
    return idx


@dataclass
class QuadrupedModel:
    """A compiled quadruped with the indices the env needs and its leg kinematics."""

    model: mujoco.MjModel
    spec: QuadrupedSpec
    xml_file: str
    joint_ids: np.ndarray = field(repr=False)  # [12]
    qpos_adr: np.ndarray = field(repr=False)  # [12] indices into qpos
    dof_adr: np.ndarray = field(repr=False)  # [12] indices into qvel
    actuator_ids: np.ndarray = field(repr=False)  # [12] actuator driving each joint
    foot_geom_ids: np.ndarray = field(repr=False)  # [4]
    foot_site_ids: np.ndarray = field(repr=False)  # [4]
    imu_site_id: int = 0
    trunk_id: int = 0
    kinematics: LegKinematics = field(default=None, repr=False)  # type: ignore[assignment]
    standing_height: float = 0.0

    @classmethod
    def load(
        cls, xml_file: str | Path | None = None, spec: QuadrupedSpec | dict | None = None
    ) -> QuadrupedModel:
        """Compile ``xml_file`` (default: our model) and resolve ``spec`` against it."""
        path = Path(xml_file) if xml_file is not None else QUADRUPED_XML
        if not path.is_file():
            raise ValueError(f"quadruped xml_file {str(path)!r} does not exist")
        spec = QuadrupedSpec.from_dict(spec)  # names checked before MuJoCo sees them
        model = mujoco.MjModel.from_xml_path(str(path))
        ts = float(model.opt.timestep)
        if not (math.isfinite(ts) and ts > 0):
            raise ValueError(f"quadruped xml_file {str(path)!r}: <option timestep> must be a "
                             f"finite number > 0 s, got {ts!r}")
        return cls.from_model(model, spec, str(path))

    @classmethod
    def from_model(cls, model: mujoco.MjModel, spec: QuadrupedSpec, xml: str) -> QuadrupedModel:
        """Check every name of ``spec`` in ``model`` and derive the leg geometry."""
        obj = mujoco.mjtObj
        if not isinstance(spec, QuadrupedSpec):  # its names are checked (mj_name2id crashes)
            raise ValueError(f"spec must be a QuadrupedSpec, got {spec!r}")
        jids = np.array([_id(model, obj.mjOBJ_JOINT, n, "joint", xml) for n in spec.joints])
        for n, j in zip(spec.joints, jids, strict=True):
            if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"joint {n!r} in {xml} must be a hinge")
        gids = np.array([_id(model, obj.mjOBJ_GEOM, n, "foot geom", xml) for n in spec.foot_geoms])
        sids = np.array([_id(model, obj.mjOBJ_SITE, n, "foot site", xml) for n in spec.foot_sites])
        imu = _id(model, obj.mjOBJ_SITE, spec.imu_site, "IMU site", xml)
        if spec.trunk_body is None:
            trunk = int(model.site_bodyid[imu])
        else:
            trunk = _id(model, obj.mjOBJ_BODY, spec.trunk_body, "trunk body", xml)
        if model.body_jntnum[trunk] < 1 or model.jnt_type[model.body_jntadr[trunk]] != 0:
            raise ValueError(f"trunk body of {xml} (parent of IMU site {spec.imu_site!r}) "
                             "needs a free joint")
        act_of_joint = {int(model.actuator_trnid[a, 0]): a for a in range(model.nu)
                        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT}
        missing = [n for n, j in zip(spec.joints, jids, strict=True) if int(j) not in act_of_joint]
        if missing:
            raise ValueError(f"no actuator drives joint(s) {missing} in {xml}")
        acts = np.array([act_of_joint[int(j)] for j in jids])
        geom = _leg_geometry(model, jids, sids, trunk, spec, xml)
        kin = LegKinematics(geom)
        _, l1, l2 = geom.lengths
        height = spec.standing_height or float(0.72 * np.mean(l1 + l2)) + float(
            np.mean(model.geom_size[gids, 0]))
        return cls(model=model, spec=spec, xml_file=xml, joint_ids=jids,
                   qpos_adr=model.jnt_qposadr[jids].copy(), dof_adr=model.jnt_dofadr[jids].copy(),
                   actuator_ids=acts, foot_geom_ids=gids, foot_site_ids=sids, imu_site_id=imu,
                   trunk_id=trunk, kinematics=kin, standing_height=height)

    @property
    def joint_range(self) -> np.ndarray:
        """``[12, 2]`` joint limits in rad."""
        return self.model.jnt_range[self.joint_ids].copy()

    def standing_pose(self, height: float | None = None, foot_x: float = -0.05) -> np.ndarray:
        """Joint angles ``[12]`` that stand the trunk level at ``height`` with feet under hips."""
        h = self.standing_height if height is None else height
        feet = self.nominal_feet(h, foot_x)
        return self.kinematics.inverse(feet).reshape(12)

    def nominal_feet(self, height: float, foot_x: float = -0.03, width: float = 0.0) -> np.ndarray:
        """Foot positions ``[4, 3]`` in the trunk frame for a level stance at ``height``."""
        g = self.kinematics.geometry
        radius = float(np.mean(self.model.geom_size[self.foot_geom_ids, 0]))
        feet = g.hip.copy()
        feet[:, 0] += foot_x
        feet[:, 1] += g.thigh[:, 1] + np.sign(g.thigh[:, 1]) * width
        feet[:, 2] = -(height - radius)
        return feet


def _leg_geometry(model: mujoco.MjModel, jids: np.ndarray, sids: np.ndarray, trunk: int,
                  spec: QuadrupedSpec, xml: str) -> LegGeometry:
    """Read the leg offsets from the compiled model (body positions at zero joint angles)."""
    want_axes = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 1.0, 0]])
    rows: dict[str, list] = {"hip": [], "thigh": [], "calf": [], "foot": []}
    for leg in range(4):
        bodies = model.jnt_bodyid[jids[3 * leg : 3 * leg + 3]]
        for k in range(3):
            name = spec.joints[3 * leg + k]
            if not np.allclose(model.jnt_axis[jids[3 * leg + k]], want_axes[k], atol=1e-6):
                raise ValueError(f"joint {name!r} in {xml}: axis must be {want_axes[k]} "
                                 "(abduction about x, thigh and calf about y)")
        parents = (trunk, bodies[0], bodies[1])
        for k, b in enumerate(bodies):
            if model.body_parentid[b] != parents[k]:
                raise ValueError(f"joint {spec.joints[3 * leg + k]!r} in {xml} is not on the "
                                 "expected chain trunk -> hip -> thigh -> calf")
            if not np.allclose(model.body_quat[b], [1, 0, 0, 0], atol=1e-6):
                raise ValueError(f"body of joint {spec.joints[3 * leg + k]!r} in {xml} is "
                                 "rotated; leg bodies must be aligned with the trunk")
        if model.site_bodyid[sids[leg]] != bodies[2]:
            raise ValueError(f"foot site {spec.foot_sites[leg]!r} in {xml} must sit on the calf "
                             f"body of joint {spec.joints[3 * leg + 2]!r}")
        rows["hip"].append(model.body_pos[bodies[0]] + model.jnt_pos[jids[3 * leg]])
        rows["thigh"].append(model.body_pos[bodies[1]])
        rows["calf"].append(model.body_pos[bodies[2]])
        rows["foot"].append(model.site_pos[sids[leg]])
    return LegGeometry(**{k: np.array(v, dtype=float) for k, v in rows.items()})
