"""Calibration, novelty and the Bayes filter on made-up inputs whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from classifiers import calibration as cal
from classifiers import filters, novelty


def _overconfident(n: int = 4000, k: int = 4, seed: int = 0):
    """A model right 70 % of the time that always says 0.97 for its pick."""
    rng = np.random.default_rng(seed)
    y = rng.integers(0, k, n)
    pick = np.where(rng.random(n) < 0.7, y, rng.integers(0, k, n))
    p = np.full((n, k), 0.03 / (k - 1))
    p[np.arange(n), pick] = 0.97
    return p, y


@pytest.mark.parametrize("kind", cal.CALIBRATIONS)
def test_calibration_lowers_nll_and_ece_of_an_overconfident_model(kind: str) -> None:
    p, y = _overconfident()
    c = cal.fit_calibrator(kind, p[:2000], y[:2000])
    before, after = cal.calibration_metrics(p[2000:], y[2000:]), \
        cal.calibration_metrics(c(p[2000:]), y[2000:])
    assert after["nll"] < before["nll"] - 0.2
    assert before["ece"] > 0.15 and after["ece"] < 0.05
    assert after["brier"] < before["brier"]
    if kind == "temperature":  # one T keeps every argmax
        assert c.temperature[0] > 1
        np.testing.assert_array_equal(c(p).argmax(1), p.argmax(1))
    back = cal.Calibrator.from_state(c.state())
    np.testing.assert_array_equal(back(p), c(p))


def test_floor_absorbs_confident_errors_that_flatten_plain_temperature() -> None:
    """Right 85 % of the time at 0.9; the rest confidently wrong (true class at 1e-6)."""
    rng = np.random.default_rng(3)
    n, k = 6000, 5
    y = rng.integers(0, k, n)
    pick = np.where(rng.random(n) < 0.85, y, (y + 1) % k)
    p = np.full((n, k), 0.1 / (k - 1))
    p[np.arange(n), pick] = 0.9
    wrong = pick != y
    p[wrong] = np.where(np.arange(k) == pick[wrong, None], 1 - 1e-6 * (k - 1), 1e-6)
    fit, test = slice(0, 3000), slice(3000, None)
    plain = cal.fit_calibrator("temperature", p[fit], y[fit])
    floor = cal.fit_calibrator("temperature-floor", p[fit], y[fit])
    m_plain = cal.calibration_metrics(plain(p[test]), y[test])
    m_floor = cal.calibration_metrics(floor(p[test]), y[test])
    assert plain.temperature[0] > 2  # the tail drives T up and flattens every window
    assert 0.05 < floor.floor[0] < 0.4
    assert m_floor["nll"] < m_plain["nll"] and m_floor["ece"] < m_plain["ece"]
    assert (floor(p).min() > 0.01) and np.array_equal(floor(p).argmax(1), p.argmax(1))
    with pytest.raises(ValueError, match="temperature-floor is for class probabilities"):
        cal.fit_calibrator("temperature-floor", p[:, :2], np.zeros((n, 2)), multilabel=True)


def test_metrics_by_hand() -> None:
    p = np.array([[0.8, 0.2], [0.6, 0.4], [0.3, 0.7]])
    y = np.array([0, 1, 1])
    assert cal.brier_score(p, y) == pytest.approx((0.08 + 0.72 + 0.18) / 3)
    assert cal.negative_log_likelihood(p, y) == pytest.approx(
        -(np.log(0.8) + np.log(0.4) + np.log(0.7)) / 3)
    # bins of width 0.25: (0.6 wrong, 0.7 right) and (0.8 right)
    assert cal.expected_calibration_error(p, y, n_bins=4) == pytest.approx(
        2 / 3 * abs(0.5 - 0.65) + 1 / 3 * abs(1 - 0.8))


def test_multilabel_temperature_skips_masked_labels() -> None:
    rng = np.random.default_rng(1)
    t = (rng.random((3000, 2)) < 0.5).astype(float)
    right = rng.random((3000, 2)) < 0.75
    p = np.where(right == (t > 0.5), 0.99, 0.01)
    t[:, 1] = np.nan  # a label masked everywhere keeps T = 1
    c = cal.fit_calibrator("temperature", p, t, multilabel=True)
    assert c.temperature[0] > 1.5 and c.temperature[1] == 1.0


def test_bad_calibration_input() -> None:
    p, y = _overconfident(20)
    with pytest.raises(ValueError, match="unknown calibration 'platt'"):
        cal.fit_calibrator("platt", p, y)
    with pytest.raises(ValueError, match="class indices in"):
        cal.fit_calibrator("temperature", p, y + 4)  # a class the model lacks


def test_gaussian_novelty_is_higher_on_a_left_out_class() -> None:
    rng = np.random.default_rng(2)
    centres = rng.normal(0, 4, (4, 6))
    y = rng.integers(0, 4, 800)
    F = centres[y] + rng.normal(size=(800, 6))
    known = y < 3
    g = novelty.GaussianNovelty().fit(F[known][:400], y[known][:400])
    s_known, s_novel = g.score(F[known][400:]), g.score(F[~known])
    assert novelty.auroc(s_known, s_novel) > 0.95
    thr = novelty.threshold_at_fpr(s_known, 0.05)
    assert np.mean(s_known > thr) == pytest.approx(0.05, abs=0.02)
    assert novelty.fpr_at_tpr(s_known, s_novel, 0.95) < 0.2
    back = novelty.GaussianNovelty.from_state(g.state())
    np.testing.assert_array_equal(back.score(F), g.score(F))


def test_window_features_shape() -> None:
    X = np.random.default_rng(3).normal(size=(5, 64, 3))
    assert novelty.window_features(X).shape == (5, 3 * 3 + 4 * 3)


def test_bayes_filter_converges_to_the_likelihood_argmax() -> None:
    f = filters.BayesFilter(4, switch=0.01)
    for _ in range(30):
        post = f.update(np.array([0.2, 0.35, 0.25, 0.2]))  # weak, constant evidence
    assert post.argmax() == 1 and post[1] > 0.95
    assert f.entropy() < 0.3


@pytest.mark.parametrize(("switch", "ratio"), [(0.02, 3.0), (0.1, 2.0), (0.005, 9.0)])
def test_a_border_is_tracked_within_the_delay_its_prior_implies(switch, ratio) -> None:
    k = 5
    f = filters.BayesFilter(k, switch=switch)
    old = np.full(k, 1.0)
    old[0] = ratio
    new = np.full(k, 1.0)
    new[3] = ratio
    for _ in range(200):
        f.update(old / old.sum())
    bound = filters.border_delay_windows(switch, ratio, k)
    n = 0
    while f.posterior.argmax() != 3 and n <= bound:
        f.update(new / new.sum())
        n += 1
    assert f.posterior.argmax() == 3 and n <= bound
    assert n >= bound - 2  # the bound is tight, not a loose ceiling


def test_switch_probability_and_replay() -> None:
    s = filters.switch_probability(hop_s=0.05, patch_m=6.0, speed_mps=1.0)
    assert s == pytest.approx(1 - np.exp(-0.05 / 6))
    with pytest.raises(ValueError, match="patch_m must be"):
        filters.switch_probability(0.05, 0.0, 1.0)
    probas = np.random.default_rng(4).dirichlet(np.ones(3), 20)
    f = filters.BayesFilter(3, s)
    online = [f.update(p).copy() for p in probas]
    np.testing.assert_array_equal(filters.replay(filters.BayesFilter(3, s), probas), online)


def test_auto_keeps_a_calibrated_model_and_maps_an_overconfident_one() -> None:
    rng = np.random.default_rng(4)
    n, k = 3000, 4
    y = rng.integers(0, k, n)
    groups = np.repeat(np.arange(30), n // 30)
    logits = 2.0 * np.eye(k)[y] + rng.standard_normal((n, k))
    calibrated = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
    # truth drawn from the probabilities themselves: calibrated by construction
    y_cal = np.array([rng.choice(k, p=row) for row in calibrated])
    kind, nll = cal.choose_calibration(calibrated, y_cal, groups)
    assert kind == "identity" and set(nll) == set(cal.AUTO_CANDIDATES)
    c = cal.fit_calibrator("auto", calibrated, y_cal, groups=groups)
    np.testing.assert_array_equal(c(calibrated), calibrated)
    p, y_over = _overconfident()
    c = cal.fit_calibrator("auto", p[:2000], y_over[:2000], groups=np.arange(2000) // 50)
    assert c.kind in ("temperature", "temperature-floor", "isotonic")
    assert cal.negative_log_likelihood(c(p[2000:]), y_over[2000:]) < \
        cal.negative_log_likelihood(p[2000:], y_over[2000:]) - 0.2
    back = cal.Calibrator.from_state(c.state())
    np.testing.assert_array_equal(back(p), c(p))


def test_auto_and_its_chooser_reject_bad_input_by_name() -> None:
    p, y = _overconfident(n=200)
    with pytest.raises(ValueError, match="auto is for class probabilities"):
        cal.fit_calibrator("auto", p[:, :2], np.zeros((200, 2)), multilabel=True)
    with pytest.raises(ValueError, match=r"unknown calibration 'platt'; allowed: \['temperature', "
                                         r"'temperature-floor', 'isotonic', 'auto'\]"):
        cal.fit_calibrator("platt", p, y)
    with pytest.raises(ValueError, match="n_splits must be an integer >= 2, got 1"):
        cal.choose_calibration(p, y, n_splits=1)
    with pytest.raises(ValueError, match="groups has 3 entries for 200 windows"):
        cal.choose_calibration(p, y, groups=np.array([0, 1, 2]))
