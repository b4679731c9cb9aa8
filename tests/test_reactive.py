"""Reactive blind controllers: spaces, the exact constant solution, reaction to the ground."""

from __future__ import annotations

import numpy as np
import pytest

from policies.scripted.quadruped import ConstantGait
from policies.scripted.reactive import QuadrupedReactive, RoverReactive
from policies.scripted.registry import ControllerSpec, get_controller
from policies.scripted.rover import ConstantSpeed
from terrain_env.experiments.reproduce.common import single_material_layout
from terrain_env.registration import make_quadruped, make_rover
from terrain_env.terrain.layout import TerrainLayout

SARCEVIC = TerrainLayout.from_spec("sarcevic2023").classes


def _make(robot: str, layout):
    # the catalogue's materials: the response to each ground, not to one session's draw
    return (make_rover if robot == "rover" else make_quadruped)(layout=layout, belief=None,
                                                                material_variation=0.0)


def _drive(robot: str, layout, ctrl_of, steps: int, seed: int = 0):
    """Actions, return and controller of one short episode."""
    env = _make(robot, layout)
    ctrl = ctrl_of(env)
    obs, info = env.reset(seed=seed)
    actions, ret = [], 0.0
    for _ in range(steps):
        a = ctrl.act(obs, info)
        actions.append(a)
        obs, r, term, trunc, info = env.step(a)
        ret += r
        if term or trunc:
            break
    env.close()
    return np.array(actions), ret, ctrl


def test_registry_names_them():
    assert get_controller("rover", "reactive") is RoverReactive
    assert get_controller("quadruped", "reactive") is QuadrupedReactive
    for cls in (RoverReactive, QuadrupedReactive):
        assert cls.name == "reactive" and not cls.uses_belief


@pytest.mark.parametrize("materials", [None, SARCEVIC, ("gravel",), ("ice", "concrete")])
def test_spaces_validate_their_defaults(materials):
    space = RoverReactive.space()
    d = space.validate(RoverReactive.default_params((), materials))
    assert d["v_min"] <= d["v_max"] and d["k_rough"] > 0 and d["k_load"] > 0
    QuadrupedReactive.space().validate(QuadrupedReactive.default_params((), materials))
    assert len(space) == 6 and len(QuadrupedReactive.space()) == 9


@pytest.mark.parametrize("speed", [0.2, 0.8, 2.0])
def test_rover_blind_params_are_the_constant_point(speed):
    p = RoverReactive.space().validate(RoverReactive.blind_params({"speed": speed}))
    assert p["v_max"] == speed and p["k_vib"] == p["k_rough"] == p["k_load"] == 0.0


def test_rover_blind_params_drive_exactly_like_constant_speed():
    const = ConstantSpeed.default_params((), SARCEVIC)
    blind = RoverReactive.blind_params(const)
    a0, r0, _ = _drive("rover", "sarcevic2023", ControllerSpec("rover", "constant", const), 200)
    a1, r1, _ = _drive("rover", "sarcevic2023", ControllerSpec("rover", "reactive", blind), 200)
    assert len(a0) == 200 and np.array_equal(a0, a1) and a0.dtype == a1.dtype
    assert r0 == r1


def test_quadruped_blind_params_drive_exactly_like_constant_gait():
    const = ConstantGait.default_params()
    blind = QuadrupedReactive.blind_params(const)
    QuadrupedReactive.space().validate(blind)
    spec = ("quadruped", "sarcevic2023")
    a0, r0, _ = _drive(*spec, ControllerSpec("quadruped", "constant", const), 200)
    a1, r1, _ = _drive(*spec, ControllerSpec("quadruped", "reactive", blind), 200)
    assert len(a0) == 200 and np.array_equal(a0, a1)
    assert r0 == r1


def _mean_speed(material: str) -> float:
    """Mean target speed (default gains) from 2 to 6 s on a single-material course."""
    env = _make("rover", single_material_layout(material, 12.0))
    ctrl = ControllerSpec("rover", "reactive", RoverReactive.default_params())(env)
    obs, info = env.reset(seed=0)
    speeds = []
    for i in range(300):
        obs, _, term, trunc, info = env.step(ctrl.act(obs, info))
        if i >= 100:
            speeds.append(ctrl.speed)
        assert not (term or trunc)
    env.close()
    return float(np.mean(speeds))


def test_rover_slows_on_rough_and_soft_ground():
    concrete, gravel, sand = (_mean_speed(m) for m in ("concrete", "gravel", "sand"))
    assert concrete > 1.5
    assert gravel < concrete - 0.6 and sand < concrete - 0.6


def test_quadruped_lifts_its_feet_on_bricks():
    def height(material: str) -> float:
        _, _, ctrl = _drive("quadruped", single_material_layout(material, 12.0),
                            ControllerSpec("quadruped", "reactive"), 150)
        return ctrl.setting.step_height

    base = QuadrupedReactive.default_params()["step_height"]
    assert height("uneven_bricks") > height("concrete") + 0.01 > base


@pytest.mark.parametrize("robot", ["rover", "quadruped"])
def test_deterministic_per_seed(robot):
    spec = ControllerSpec(robot, "reactive")
    a0, r0, _ = _drive(robot, "sarcevic2023", spec, 100, seed=3)
    a1, r1, _ = _drive(robot, "sarcevic2023", spec, 100, seed=3)
    assert np.array_equal(a0, a1) and r0 == r1


def test_spec_builds_defaults_for_the_course():
    env = make_rover(layout="sarcevic2023", belief=None)
    ctrl = ControllerSpec("rover", "reactive")(env)
    assert isinstance(ctrl, RoverReactive)
    d = RoverReactive.default_params((), SARCEVIC)
    assert (ctrl.v_max, ctrl.v_min) == (d["v_max"], d["v_min"])
    env.close()
    env = make_quadruped(layout="fusion2025", belief=None)
    assert isinstance(ControllerSpec("quadruped", "reactive")(env), QuadrupedReactive)
    env.close()


def test_bad_values_are_refused():
    with pytest.raises(ValueError, match="k_rough"):
        RoverReactive.space().validate({**RoverReactive.default_params(), "k_rough": -1.0})
    with pytest.raises(ValueError, match="lift"):
        QuadrupedReactive.space().validate({**QuadrupedReactive.default_params(), "lift": 1.0})


@pytest.mark.parametrize("robot", ["rover", "quadruped"])
def test_a_nan_block_leaves_the_filter_and_action_finite(robot):
    env = _make(robot, "sarcevic2023")
    ctrl = ControllerSpec(robot, "reactive")(env)
    obs, info = env.reset(seed=0)
    for _ in range(20):
        obs, _, _, _, info = env.step(ctrl.act(obs, info))
    before = list(ctrl.state)
    bad = dict(info, sensors=np.full_like(info["sensors"], np.nan))
    a = ctrl.act(obs, bad)
    assert np.isfinite(a).all() and ctrl.state == before
    env.close()
