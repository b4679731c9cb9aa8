"""Rover speed scheduler: table lookup, belief modes, SB3-style predict, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from policies.scripted.rover import SPEED_TABLE, RoverSpeedScheduler, load_speed_table
from terrain_env.robots.rover import MAX_SPEED

TABLE = {"speeds": {"concrete": 1.4, "gravel": 0.6, "ice": 0.6}, "blind": 0.8}


def test_shipped_table_covers_every_material():
    from terrain_env.terrain.materials import MATERIAL_NAMES

    table = load_speed_table(SPEED_TABLE)
    assert set(table["speeds"]) == set(MATERIAL_NAMES)
    assert len(set(table["speeds"].values())) > 2  # the best speed differs by terrain


def test_modes_pick_speeds_from_the_belief():
    classes = ("concrete", "gravel", "ice")
    obs = np.zeros(5, np.float32)
    obs[2:5] = [0.7, 0.1, 0.2]
    sl = slice(2, 5)
    argmax = RoverSpeedScheduler(classes, sl, TABLE, mode="argmax")
    expected = RoverSpeedScheduler(classes, sl, TABLE, mode="expected")
    cautious = RoverSpeedScheduler(classes, sl, TABLE, mode="cautious", threshold=0.15)
    blind = RoverSpeedScheduler(classes, sl, TABLE, blind=True)
    assert argmax.predict(obs)[0][0] == pytest.approx(1.4 / MAX_SPEED)
    assert expected.speed(obs[sl]) == pytest.approx(0.7 * 1.4 + 0.3 * 0.6)
    assert cautious.speed(obs[sl]) == pytest.approx(0.6)  # ice at 0.2 is plausible
    assert blind.speed(obs[sl]) == pytest.approx(0.8)
    batch, _ = argmax.predict(np.stack([obs, obs]))
    assert batch.shape == (2, 2) and np.all(batch[:, 1] == 0)


def test_bad_input():
    with pytest.raises(ValueError, match="unknown mode 'fast'"):
        RoverSpeedScheduler(("concrete",), slice(0, 1), TABLE, mode="fast")
    with pytest.raises(ValueError, match=r"no speed for \['lava'\]"):
        RoverSpeedScheduler(("lava",), slice(0, 1), TABLE)
    with pytest.raises(ValueError, match="speed table needs"):
        RoverSpeedScheduler(table={"speeds": {}})


def test_blind_speed_is_the_best_single_speed_for_the_course_mix():
    from policies.scripted.rover import blind_speed

    table = {"speeds": {"a": 1.0, "b": 0.5}, "blind": 0.7, "speeds_grid": [0.5, 1.0],
             "returns": {"a": [1.0, 3.0], "b": [2.0, -5.0]}}
    assert blind_speed(table, ["a", "b"]) == 0.5  # 3.0 vs -2.0 summed
    assert blind_speed(table, ["a"]) == 1.0
    assert blind_speed(table) == 0.7
    tuned = {**table, "tuned_on_course": {"materials": ["b", "a"], "blind": 1.0}}
    assert blind_speed(tuned, ["a", "b"]) == 1.0  # tuned on exactly this mix: its blind speed
    assert blind_speed(tuned, ["a"]) == 1.0 and blind_speed(tuned, ["b"]) == 0.5


def test_unknown_ground_and_low_confidence_drive_the_safe_speed() -> None:
    classes = ("concrete", "sand", "unknown")
    s = RoverSpeedScheduler(classes, slice(0, 3), unknown_threshold=0.5, min_confidence=0.6)
    fast = s.speed(np.array([0.9, 0.1, 0.0]))
    assert fast == s._v[0] and fast > s.safe_speed
    assert s.speed(np.array([0.3, 0.1, 0.6])) == s.safe_speed  # unknown holds the belief
    assert s.speed(np.array([0.45, 0.4, 0.15])) == s.safe_speed  # top known class 0.53 < 0.6
    off = RoverSpeedScheduler(classes, slice(0, 3), unknown_threshold=1.0, min_confidence=0.0)
    assert off.speed(np.array([0.3, 0.1, 0.6])) == off._v[0]
    with pytest.raises(ValueError, match="min_confidence must be a probability"):
        RoverSpeedScheduler(classes, slice(0, 3), min_confidence=1.5)
