"""The scripted gait scheduler and its table (written by examples/quadruped_gait_search.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from policies.scripted.quadruped import (
    CONDITIONS,
    GAIT_TABLE,
    GaitScheduler,
    condition_from_labels,
)

NAN = float("nan")


def test_table_shows_knowing_the_terrain_pays() -> None:
    table = json.loads(GAIT_TABLE.read_text())
    keys = ("speed_factor", "step_height", "step_freq")
    best = {c: tuple(table["conditions"][c][k] for k in keys) for c in CONDITIONS}
    assert len(set(best.values())) > 1  # no single setting is best on all conditions
    assert table["oracle_total"] > table["blind_total"]
    for c in CONDITIONS:
        assert table["conditions"][c]["return"] >= table["blind"]["returns"][c] - 1e-9


@pytest.mark.parametrize(("labels", "cond"), [
    ((0, 0, 0, 0), "flat"), ((NAN, 1, NAN, NAN), "slippery"), ((0, 0, 0, 1), "slope"),
    ((1, 0, 0, 0), "uneven"), ((0, 0, 1, 0), "soft"), ((1, 0, 1, 0), "uneven"),
])
def test_condition_from_labels(labels: tuple, cond: str) -> None:
    assert condition_from_labels(np.array(labels, dtype=float)) == cond


def test_scheduler_actions() -> None:
    sched = GaitScheduler()
    cmd = np.array([0.6, 0, 0, 0, 0, 0.0])
    a_flat = sched.action(cmd, np.zeros(4))
    a_brick = sched.action(cmd, np.array([1.0, 0, 0, 0]))
    assert a_flat.shape == (6,) and np.all(np.abs(a_flat) <= 1)
    assert not np.allclose(a_flat, a_brick)
    with pytest.raises(ValueError, match="lacks condition"):
        GaitScheduler({"conditions": {}, "blind": {}})
