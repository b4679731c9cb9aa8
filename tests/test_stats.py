"""Paired bootstrap intervals on made-up samples whose answer is known, and the summary's
per-(layout, controller, belief) rows and table built from them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from terrain_env.experiments import summary
from terrain_env.experiments.stats import paired, paired_bootstrap, significant


def test_constant_differences_give_a_point_interval() -> None:
    blind = np.arange(30, dtype=float)  # integers + 0.5: every resampled mean is exact
    p = paired_bootstrap(blind + 0.5, blind)
    assert (p.gap.estimate, p.gap.low, p.gap.high) == (0.5, 0.5, 0.5)
    assert p.gap.significant and p.n == 30 and p.n_resamples == 2000


def test_large_normal_sample_matches_the_t_interval() -> None:
    rng = np.random.default_rng(7)
    blind = rng.normal(10, 3, 2000)
    d = rng.normal(0.3, 1.0, 2000)
    p = paired_bootstrap(blind + d, blind)
    half = sps.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
    assert p.gap.estimate == pytest.approx(d.mean())
    assert p.gap.low == pytest.approx(d.mean() - half, abs=0.15 * half)
    assert p.gap.high == pytest.approx(d.mean() + half, abs=0.15 * half)


def test_seeded_resampling() -> None:
    rng = np.random.default_rng(3)
    blind, ours = rng.normal(5, 1, 40), rng.normal(5.5, 1, 40)
    a, b = paired_bootstrap(ours, blind, seed=4), paired_bootstrap(ours, blind, seed=4)
    c = paired_bootstrap(ours, blind, seed=5)
    assert a == b
    assert (c.gap.low, c.gap.high) != (a.gap.low, a.gap.high)
    assert c.gap.low == pytest.approx(a.gap.low, abs=0.1)
    assert c.gap.high == pytest.approx(a.gap.high, abs=0.1)


def test_share_closed_and_gain_on_one_draw() -> None:
    rng = np.random.default_rng(0)
    blind = rng.normal(-20, 2, 25)
    oracle = blind + rng.normal(4, 1, 25)
    ours = blind + 0.5 * (oracle - blind)
    p = paired_bootstrap(ours, blind, oracle)
    assert p.share_closed.estimate == pytest.approx(0.5)
    assert p.share_closed.low == pytest.approx(0.5) and p.share_closed.high == pytest.approx(0.5)
    assert p.gain_pct.estimate == pytest.approx(100 * p.gap.estimate / abs(blind.mean()))
    assert p.gain_pct.low < p.gain_pct.estimate < p.gain_pct.high


def test_undefined_ratios_are_nan() -> None:
    blind = np.array([1.0, -1.0, 2.0, -2.0])  # mean 0: gain % undefined
    p = paired_bootstrap(blind + 1, blind, blind)  # the oracle closes no gap: share undefined
    assert np.isnan(p.gain_pct.estimate) and np.isnan(p.gain_pct.low)
    assert np.isnan(p.share_closed.estimate) and np.isnan(p.share_closed.high)
    assert p.gap.estimate == 1.0
    noisy = paired_bootstrap(blind + 1, blind, blind + np.array([1.0, -1.0, 1.5, -1.2]))
    assert np.isfinite(noisy.share_closed.estimate) and np.isnan(noisy.share_closed.low)
    one = paired_bootstrap([2.0], [1.0], [3.0])
    assert one.gap.estimate == 1.0 and np.isnan(one.gap.low)
    assert one.share_closed.estimate == 0.5 and np.isnan(one.share_closed.low)


@pytest.mark.parametrize(("kw", "match"), [
    ({"n_resamples": 1999}, "n_resamples must be a whole number >= 2000"),
    ({"n_resamples": 2000.0}, "n_resamples must be a whole number"),
    ({"level": 1.0}, r"level must be in \(0, 1\)"),
])
def test_bad_settings(kw: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        paired_bootstrap([1.0, 2.0], [0.0, 1.0], **kw)
    with pytest.raises(ValueError, match="of one length"):
        paired_bootstrap([1.0, 2.0], [0.0])


def test_significant_and_pairing() -> None:
    assert significant(0.1, 2.0) and significant(-3.0, -0.5)
    assert not significant(-0.2, 1.0) and not significant(0.0, 1.0)
    assert not significant(float("nan"), 1.0)
    keys, (a, b) = paired({("l", 2): 5.0, ("l", 1): 4.0, ("l", 3): 1.0}, {("l", 1): 0.0,
                                                                        ("l", 2): 1.0})
    assert keys == [("l", 1), ("l", 2)] and a.tolist() == [4.0, 5.0] and b.tolist() == [0, 1]


def _rows(layouts=("flat",), controllers=("constant", "reactive"), n=12) -> list[dict]:
    rng = np.random.default_rng(2)
    out = []
    for lay in layouts:
        for s in range(n):
            base = rng.normal(10, 2)
            for c, off in zip(controllers, (0.0, 0.6, 0.3), strict=False):
                for b, g in (("none", 0.0), ("A", 0.8), ("oracle", 1.6)):
                    out.append({"layout": lay, "controller": c, "belief": b, "seed": 100 + s,
                                "return": base + off + g + rng.normal(0, 0.3), "success": 1,
                                "time_s": 1, "vibration": 0, "energy": 0, "falls": 0,
                                "online_accuracy": 0.9 if b == "A" else np.nan,
                                "belief_age_s": np.nan})
    return out


def test_summary_rows_per_layout_controller_belief() -> None:
    rows = _rows(("flat", "mixed"), ("scheduler", "constant", "reactive"))
    s = summary.summarise(rows)
    assert [(x["layout"], x["controller"], x["belief"]) for x in s[:4]] == [
        ("flat", "scheduler", "none"), ("flat", "scheduler", "A"), ("flat", "scheduler", "oracle"),
        ("flat", "constant", "none")]
    assert len(s) == 18 and all(x["n"] == 12 and x["seeds"] == "100-111" for x in s)
    by = {(x["layout"], x["controller"], x["belief"]): x for x in s}
    assert all(x["reference"] == "constant/none" for x in s)  # constant, though not first
    ref = by["flat", "constant", "none"]
    assert ref["gap_to_blind"] == 0 and ref["gap_low"] == ref["gap_high"] == 0
    a = by["flat", "constant", "A"]
    mine = {r["seed"]: r["return"] for r in rows if r["layout"] == "flat" and
            r["controller"] == "constant" and r["belief"] == "A"}
    blind = {r["seed"]: r["return"] for r in rows if r["layout"] == "flat" and
             r["controller"] == "constant" and r["belief"] == "none"}
    assert a["gap_to_blind"] == pytest.approx(np.mean([mine[k] - blind[k] for k in mine]))
    assert a["gap_low"] < a["gap_to_blind"] < a["gap_high"]
    assert a["share_low"] < a["share_closed"] < a["share_high"] and 0.3 < a["share_closed"] < 0.7
    assert np.isnan(by["flat", "constant", "oracle"]["share_closed"])  # oracle rows: no share
    assert np.isnan(by["flat", "reactive", "none"]["gap_to_reactive"])  # not against itself
    assert by["flat", "reactive", "A"]["gap_to_reactive"] == pytest.approx(0.8, abs=0.3)
    again = summary.summarise(rows)
    assert summary.csv_text(again) == summary.csv_text(s)  # seeded: the same table
    other = {(x["layout"], x["controller"], x["belief"]): x
             for x in summary.summarise(rows, reference="scheduler")}
    assert other["flat", "constant", "none"]["reference"] == "scheduler/none"
    assert other["flat", "scheduler", "none"]["gap_to_blind"] == 0
    with pytest.raises(ValueError, match="reference controller 'nope' has no blind row"):
        summary.summarise(rows, reference="nope")
    with pytest.raises(ValueError, match="have seed 100"):
        summary.summarise(rows + rows[:1])


def test_summary_of_rows_without_controller_and_oracle_from_another_controller() -> None:
    rows = [{k: v for k, v in r.items() if k != "controller"}
            for r in _rows(controllers=("constant",))]
    s = summary.summarise(rows)
    assert [x["controller"] for x in s] == ["scripted"] * 3
    assert s[0]["reference"] == "scripted/none" and np.isfinite(s[1]["share_closed"])
    mixed = [r for r in _rows() if not (r["controller"] == "reactive" and
                                        r["belief"] == "oracle")]
    by = {(x["controller"], x["belief"]): x for x in summary.summarise(mixed)}
    # the reactive rows have no oracle of their own: the constant controller's serves
    assert np.isfinite(by["reactive", "A"]["share_closed"])


def test_markdown_table() -> None:
    md = summary.markdown(summary.summarise(_rows()), block="selection")
    lines = md.splitlines()
    assert lines[0] == "Reference (blind): constant/none."
    assert "seeds 100-111: selection block" in lines
    # 10: five gaps to blind (not the reference's own) and five gaps to reactive
    assert any(ln.startswith("10 comparisons in one table; each interval is 95 % on its own "
                             "(not adjusted for multiplicity)") and "99.50 %" in ln
               for ln in lines)
    table = [ln for ln in lines if ln.startswith("| flat |")]
    assert len(table) == 6 and "| reference |" in table[0]
    head = next(ln for ln in lines if ln.startswith("| layout"))
    for col in ("controller", "belief", "return ± CI", "gap to blind [low, high]",
                "gain % [low, high]", "share closed [low, high]", "vs reactive [low, high]",
                "success", "falls", "online acc"):
        assert f"| {col} |" in head
    flat = summary.summarise([r for r in _rows() if r["belief"] != "A"])
    flat[1].update(gap_to_blind=0.41, gap_low=-0.2, gap_high=1.02)
    assert "+0.41 [-0.20, 1.02] not significant" in summary.markdown(flat)
    given = summary.markdown(flat, block="seeds 10000-10019 (selection block)")
    assert "\nseeds 10000-10019 (selection block)\n" in given
    one = summary.markdown(summary.summarise(_rows(controllers=("constant",))[:2]))
    assert "comparisons in one table" not in one  # a single comparison: no warning


def test_paired_t_interval() -> None:
    from terrain_env.experiments.stats import paired_t

    iv = paired_t([1.0, 2.0, 3.0, 4.0])  # mean 2.5, sd 1.291, t(0.975, 3) = 3.1824
    assert iv.estimate == pytest.approx(2.5)
    assert iv.low == pytest.approx(2.5 - 3.182446 * 1.290994 / 2, rel=1e-5)
    assert iv.high == pytest.approx(2.5 + 3.182446 * 1.290994 / 2, rel=1e-5)
    same = paired_t([0.3] * 3)
    assert same.low == pytest.approx(0.3) == same.high  # no spread: a point interval
    assert np.isnan(paired_t([1.0]).low)
    with pytest.raises(ValueError, match="level"):
        paired_t([1.0, 2.0], level=1.5)
