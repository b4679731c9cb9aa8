"""The replay helpers of examples/bayes_in_loop.py: filters as the online classifier runs
them, accuracy and border delays on a time grid."""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from classifiers.filters import BayesFilter

PATH = Path(__file__).resolve().parents[1] / "examples" / "bayes_in_loop.py"


@pytest.fixture(scope="module")
def bil() -> Iterator[ModuleType]:
    spec = importlib.util.spec_from_file_location("bayes_in_loop", PATH)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    yield mod
    del sys.modules[spec.name]


def test_filters_match_the_online_update(bil: ModuleType) -> None:
    raw = np.random.default_rng(0).dirichlet(np.ones(4), size=30)
    assert np.array_equal(bil.filtered(raw, "none"), raw)
    ema = bil.filtered(raw, "ema", 0.7)
    assert np.allclose(ema[0], raw[0]) and np.allclose(ema[5], 0.7 * ema[4] + 0.3 * raw[5])
    f = BayesFilter(4, 0.02)
    expected = np.stack([f.update(p).copy() for p in raw])
    assert np.allclose(bil.filtered(raw, "bayes", 0.02), expected)
    with pytest.raises(ValueError, match="unknown filter"):
        bil.filtered(raw, "median")


def test_follow_counts_accuracy_delays_and_missed_borders(bil: ModuleType) -> None:
    truth = np.array([0] * 10 + [1] * 10 + [2] * 10)
    pred = np.array([-1] * 2 + [0] * 11 + [1] * 7 + [0] * 10)
    r = bil.follow(truth, pred, 0.1, settle_s=0.5)
    assert r["n"] == 28 and r["hits"] == 8 + 7
    assert r["delays"] == pytest.approx([0.3]) and r["missed"] == 1  # border to 2 never followed
    # settled: before the first border, and from 5 samples after each border on
    assert r["n_settled"] == 8 + 5 + 5 and r["hits_settled"] == 8 + 5
    p = bil.pooled([r, r])
    assert p["borders"] == 4 and p["missed"] == 2 and p["delay_median_s"] == pytest.approx(0.3)
    assert p["acc"] == pytest.approx(15 / 28)


def test_follow_without_borders(bil: ModuleType) -> None:
    r = bil.follow(np.zeros(5, int), np.array([-1, 0, 0, 1, 0]), 0.1)
    assert (r["n"], r["hits"], r["delays"], r["missed"]) == (4, 3, [], 0)


def test_loop_speeds_are_the_schedulers(bil: ModuleType) -> None:
    rover = {c.name: c for c in bil.CASES}
    assert rover["rover-sarcevic2023"].loop_speeds == (0.4, 0.8, 1.6, 1.8, 2.0)
    assert rover["quadruped-sarcevic2023"].loop_speeds is None


def test_variant_trains_at_the_schedulers_speeds(bil: ModuleType) -> None:
    cases = {c.name: c for c in bil.CASES}
    var = cases["rover-bai2019"].at_loop_speeds()
    assert var.name == "rover-bai2019-loop-speeds"
    assert var.speeds == cases["rover-bai2019"].loop_speeds == (0.4, 0.6, 0.8, 2.0)
    assert var.speed_mps == 0.95 and var.method == "bai2019" and var.runs == 3
    assert cases["quadruped-sarcevic2023"].at_loop_speeds() is None
    # training block, and none of its runs is a run of another recording of the script
    assert bil.VARIANT_TRAIN_SEED + 15 <= 10_000 and bil.VARIANT_TRAIN_SEED >= 15


def test_quadruped_variant_walks_the_schedulers_gaits(bil: ModuleType) -> None:
    cases = {c.name: c for c in bil.CASES}
    quad = cases["quadruped-sarcevic2023"]
    assert cases["rover-bai2019"].loop_gaits is None and quad.gaits is None
    assert [s for s, g in quad.jobs()] == [0.4] * 4 + [0.7] * 4 + [1.0] * 4  # the default trot
    assert all(g is None for _, g in quad.jobs())
    var = quad.at_loop_gaits()
    # fusion2025: flat x1.5, slippery/slope/blind x1.2 4 cm, soft x1.2 7 cm, uneven x0.9
    assert var.gaits == ((0.9, 0.07, 3.5), (1.2, 0.04, 4.0), (1.2, 0.07, 4.0), (1.5, 0.04, 4.0))
    jobs = var.jobs()
    assert len(jobs) == 4 * 3 * 4
    driven = [s * g["speed_factor"] for s, g in jobs]
    assert max(driven) == pytest.approx(1.2) and min(driven) == pytest.approx(0.36)
    assert var.speed_mps == pytest.approx(np.mean(driven))
    seeds = {bil.TRAIN_SEED, bil.VARIANT_TRAIN_SEED, bil.REPORT_SEED, bil.LOOP_SPEEDS_SEED}
    assert bil.GAIT_TRAIN_SEED not in seeds and bil.GAIT_TRAIN_SEED + len(jobs) <= 10_000
    assert bil.GAIT_TRAIN_SEED >= bil.VARIANT_TRAIN_SEED + 15  # past the rover variants' runs
    assert bil.GAIT_TEST_SEED >= bil.LOOP_SPEEDS_SEED + 15 and bil.GAIT_TEST_SEED not in seeds


def test_design_seeds_leave_the_report_block(bil: ModuleType,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("REPORT_SEED", "LOOP_SPEEDS_SEED", "GAIT_TEST_SEED"):
        monkeypatch.setattr(bil, name, getattr(bil, name))  # restored after the test
    bil.use_design_seeds()
    held_out = (bil.REPORT_SEED, bil.LOOP_SPEEDS_SEED, bil.GAIT_TEST_SEED)
    assert held_out == (10_000, 11_000, 12_000)
    assert all(10_000 <= s + 9 < 20_000 for s in held_out)  # the episodes stay in the block
