"""Novelty scores on made-up inputs whose answers are known: a class left out scores higher,
per-class spreads matter, the running mean is causal, and bad names are clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from test_belief_uncertainty import _toy  # one toy vibration set for the uncertainty tests

import classifiers
from classifiers import io, novelty

CHANNELS = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]
RATE = 100.0


def _spreads(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A tight class A at 0, a wide class B at 6, and novel windows just off A (1 unit away
    on every axis: far for A's spread, near for B's)."""
    rng = np.random.default_rng(seed)
    d = 8
    a = 0.2 * rng.standard_normal((600, d))
    b = 6.0 + 2.0 * rng.standard_normal((600, d))
    new = 1.0 + 0.2 * rng.standard_normal((300, d))
    return np.concatenate([a, b]), np.repeat(["A", "B"], 600), new


def test_class_gaussian_sees_a_tight_class_that_one_shared_covariance_blurs() -> None:
    F, y, new = _spreads()
    test_known, _, _ = _spreads(seed=1)
    per_class = novelty.ClassGaussianNovelty().fit(F, y)
    shared = novelty.GaussianNovelty().fit(F, y)
    auc_class = novelty.auroc(per_class.score(test_known), per_class.score(new))
    auc_shared = novelty.auroc(shared.score(test_known), shared.score(new))
    assert auc_class > 0.99 and auc_class > auc_shared + 0.1
    assert novelty.fpr_at_tpr(per_class.score(test_known), per_class.score(new)) < 0.05
    back = novelty.ClassGaussianNovelty.from_state(per_class.state())
    np.testing.assert_array_equal(back.score(new), per_class.score(new))
    assert per_class.class_scores(new).shape == (300, 2)
    with pytest.raises(ValueError, match="class 'C' has 1 window"):
        novelty.ClassGaussianNovelty().fit(np.r_[F, F[:1]], np.r_[y, ["C"]])


def test_a_class_of_two_windows_gets_a_floored_covariance_not_a_crash() -> None:
    # the hold-out can leave a class two windows in 8 dimensions: no shrinkage, singular
    F, y, new = _spreads()
    F2, y2 = np.r_[F, F[:2] + 3.0], np.r_[y, ["C", "C"]]
    g = novelty.ClassGaussianNovelty().fit(F2, y2)
    assert np.all(np.isfinite(g.score(new))) and np.all(np.isfinite(g.class_scores(F2[-2:])))
    # the big classes' Gaussians are the same as without the small one, up to the standardising
    assert g.score(F2[-2:]).max() < g.score(new).min()


def test_the_one_window_scorer_equals_the_batch_score_and_the_loop_uses_it() -> None:
    from classifiers.online import OnlineClassifier, run_offline

    X, y, g = _toy(n_per=24, seed=5)
    clf = classifiers.make("sarcevic2023", sample_rate_hz=RATE, channels=CHANNELS,
                           **classifiers.get_class("sarcevic2023").test_params)
    clf.fit(X, y, calibration="temperature", groups=g)
    assert clf._active_novelty() == "class-gaussian"
    Xs = clf._check_X(X[:12], fitting=False)
    one = clf.window_novelty_scorer(Xs.shape[1])
    np.testing.assert_allclose([one(w) for w in Xs], clf.novelty_score(X[:12]), rtol=1e-9)
    with pytest.raises(ValueError, match="window has 3 samples"):
        one(Xs[0, :3])
    # in the loop: the flags are the batch scores of the same windows against the threshold
    stream = np.concatenate([X[y == "c0"][:3].reshape(-1, 6), X[y == "c1"][:3].reshape(-1, 6)])
    online = OnlineClassifier(clf, RATE, CHANNELS, hop_s=0.05, bayes_switch=0.05, novelty=True)
    assert online._novelty_one is not None
    online.reset()
    flags, ends = [], []
    for i in range(0, len(stream), 5):
        online.update(stream[i:i + 5])
        flags.extend(f for _, _, f in online.raw_events)
        ends.extend(e for e, _, _ in online.raw_events)
    W = clf.window_samples_
    batch = clf.novelty_score(np.stack([stream[e - W + 1:e + 1] for e in ends]))
    np.testing.assert_array_equal(flags, (batch > clf.novelty_threshold_).astype(float))
    assert len(run_offline(online, stream)) == len(ends)
    # a score without a one-window path keeps the batch path
    clf.refit_novelty(X, y, g, novelty="max_softmax")
    assert clf.window_novelty_scorer(W) is None


def test_spectral_features_ignore_channel_offsets_and_scale_by_a_constant() -> None:
    rng = np.random.default_rng(0)
    X = rng.standard_normal((4, 170, 3))  # 1.7 s at 100 Hz: 8 distinct log-spaced bands
    F = novelty.spectral_features(X)
    assert F.shape == (4, 3 * (2 + 8))
    np.testing.assert_allclose(novelty.spectral_features(X + 5.0), F, atol=1e-9)
    # twice the amplitude: every log feature moves by the same constant (log 2, log 4)
    shift = novelty.spectral_features(2.0 * X) - F
    np.testing.assert_allclose(shift[:, :6], np.log(2.0), atol=1e-6)
    np.testing.assert_allclose(shift[:, 6:], np.log(4.0), atol=1e-6)
    with pytest.raises(ValueError, match=r"windows must be \[n, T >= 4, C\]"):
        novelty.spectral_features(X[:, :2])


def test_running_mean_is_causal_and_stays_inside_each_run() -> None:
    s = np.array([1.0, 3.0, 5.0, 10.0, 20.0, 7.0])
    g = np.array(["a", "a", "a", "b", "b", "a"])
    out = novelty.running_mean(s, g, 2)
    np.testing.assert_allclose(out, [1.0, 2.0, 4.0, 10.0, 15.0, 6.0])
    np.testing.assert_array_equal(novelty.running_mean(s, g, 1), s)
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="n must be an integer >= 1"):
            novelty.running_mean(s, g, bad)
    with pytest.raises(ValueError, match="groups has 2 entries for 6 scores"):
        novelty.running_mean(s, g[:2], 2)


@pytest.mark.parametrize("method", ["rf-tdf", "bai2019"])
def test_default_novelty_scores_a_left_out_class_higher_and_saves(method: str, tmp_path) -> None:
    X, y, g = _toy(n_per=120)
    Xt, yt, _ = _toy(n_per=40, seed=5)
    known = y != "c3"
    params = getattr(classifiers.get_class(method), "test_params", {})
    clf = classifiers.make(method, sample_rate_hz=RATE, channels=CHANNELS, **params)
    clf.fit(X[known], y[known], groups=g[known])
    assert clf.novelty_method_ == "class-gaussian" and hasattr(clf, "novelty_whiten_")
    s = clf.novelty_score(Xt)
    assert novelty.auroc(s[yt != "c3"], s[yt == "c3"]) > 0.9
    again = classifiers.make(method, sample_rate_hz=RATE, channels=CHANNELS, **params)
    np.testing.assert_array_equal(again.fit(X[known], y[known], groups=g[known])
                                  .novelty_score(Xt), s)  # deterministic under a seed
    path = tmp_path / "m.safetensors"
    io.save(clf, path)
    back = io.load(path)
    np.testing.assert_array_equal(back.novelty_score(Xt), s)
    np.testing.assert_array_equal(back.predict_open(Xt), clf.predict_open(Xt))


def test_refit_novelty_switches_the_score_and_keeps_the_weights() -> None:
    X, y, g = _toy()
    clf = classifiers.make("rf-tdf", sample_rate_hz=RATE, channels=CHANNELS, n_estimators=10)
    clf.fit(X, y, groups=g)
    proba, first = clf.predict_proba(X[:20]), clf.novelty_score(X[:20])
    clf.refit_novelty(X, y, groups=g, novelty="mahalanobis")
    assert clf.novelty_method_ == "mahalanobis" and not hasattr(clf, "novelty_whiten_")
    assert hasattr(clf, "novelty_precision_")
    np.testing.assert_array_equal(clf.predict_proba(X[:20]), proba)
    assert not np.allclose(clf.novelty_score(X[:20]), first)
    clf.refit_novelty(X, y, groups=g, novelty="max_softmax")
    assert not hasattr(clf, "novelty_centres_")
    np.testing.assert_allclose(clf.novelty_score(X[:20]), 1 - proba.max(axis=1))
    clf.refit_novelty(X, y, groups=g)  # back to the default
    np.testing.assert_array_equal(clf.novelty_score(X[:20]), first)


def test_an_unknown_novelty_method_names_the_allowed_ones() -> None:
    X, y, g = _toy(n_per=12)
    clf = classifiers.make("rf-tdf", sample_rate_hz=RATE, channels=CHANNELS, n_estimators=5)
    allowed = r"allowed: \['class-gaussian', 'mahalanobis', 'max_softmax'\]"
    with pytest.raises(ValueError, match=r"unknown novelty method 'energy'; " + allowed):
        clf.fit(X, y, novelty="energy")
    with pytest.raises(ValueError, match="is not fitted"):
        clf.refit_novelty(X, y)
    clf.fit(X, y)
    with pytest.raises(ValueError, match="unknown novelty method 'knn'"):
        clf.refit_novelty(X, y, novelty="knn")


def test_open_set_compares_scores_on_the_same_fits_and_averages_over_a_horizon() -> None:
    from classifiers.data import Dataset
    from classifiers.uncertainty import format_open_set, open_set, open_set_means

    rng = np.random.default_rng(0)
    t = np.arange(600) / 50.0
    runs = []
    for k, (f, amp) in enumerate([(3.0, 0.3), (9.0, 1.0), (17.0, 2.5)]):
        for r in range(3):
            x = amp * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6.3, 6)) + \
                0.3 * rng.standard_normal((600, 6))
            runs.append({"sensors": x, "terrain": np.full(600, k),
                         "attrs": {"run_id": f"{k}/{r}"}})
    data = Dataset(runs, tuple(CHANNELS), 50.0, ("A", "B", "C"), {})
    rows = open_set(data, ["rf-tdf"], n_splits=3, params={"rf-tdf": {"n_estimators": 5}},
                    window_s=1.0, hop_s=0.5, novelty=["class-gaussian", "mahalanobis"],
                    horizon_s=2.0)
    assert [(r["novelty_method"], r["held_out"]) for r in rows] == \
        [(m, c) for c in "ABC" for m in ("class-gaussian", "mahalanobis")]
    assert all(0 <= r[k] <= 1 for r in rows for k in ("auroc", "auroc_horizon",
                                                      "fpr_at_95tpr_horizon"))
    means = open_set_means(rows)
    assert [m["novelty_method"] for m in means] == ["class-gaussian", "mahalanobis"]
    assert means[0]["auroc"] > 0.8
    table = format_open_set(rows)
    assert "AUROC, 2 s mean" in table and table.count("*mean of 3*") == 2
    with pytest.raises(ValueError, match="horizon_s must be None or at least one hop"):
        open_set(data, ["rf-tdf"], n_splits=3, window_s=1.0, hop_s=0.5, horizon_s=0.1)
    with pytest.raises(ValueError, match="unknown novelty method 'lof'"):
        open_set(data, ["rf-tdf"], n_splits=3, window_s=1.0, hop_s=0.5, novelty=["lof"])


def test_open_set_inputs_scores_without_a_classifier_and_rejects_max_softmax() -> None:
    from classifiers.data import Dataset
    from classifiers.uncertainty import open_set_inputs

    rng = np.random.default_rng(1)
    t = np.arange(500) / 50.0
    runs = []
    for k, (f, amp) in enumerate([(3.0, 0.3), (9.0, 1.0), (17.0, 2.5)]):
        for r in range(3):
            x = amp * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6.3, 6)) + \
                0.3 * rng.standard_normal((500, 6))
            runs.append({"sensors": x, "terrain": np.full(500, k),
                         "attrs": {"run_id": f"{k}/{r}"}})
    data = Dataset(runs, tuple(CHANNELS), 50.0, ("A", "B", "C"), {})
    rows = open_set_inputs(data, n_splits=3, window_s=1.0, hop_s=0.5, horizon_s=2.0)
    assert [(r["method"], r["novelty_method"]) for r in rows[:2]] == \
        [("imu", "class-gaussian"), ("imu", "mahalanobis")]
    assert len(rows) == 2 * 3 * 2 and all(r["folds"] == 3 for r in rows)
    assert np.mean([r["auroc"] for r in rows if r["novelty_method"] == "class-gaussian"]) > 0.8
    assert all(0 <= r["auroc_horizon"] <= 1 for r in rows)
    with pytest.raises(ValueError, match="max_softmax needs a fitted classifier"):
        open_set_inputs(data, novelty=["max_softmax"], n_splits=3, window_s=1.0, hop_s=0.5)
    # several horizons: the windows scored once, a row per horizon, the 2 s rows as above
    many = open_set_inputs(data, n_splits=3, window_s=1.0, hop_s=0.5, horizon_s=[2.0, 4.0])
    assert len(many) == 2 * len(rows)
    assert [r for r in many if r["horizon_s"] == 2.0] == rows
    from classifiers.uncertainty import format_horizons

    table = format_horizons(many)
    assert "| imu | class-gaussian |" in table and "4 s mean" in table
    with pytest.raises(ValueError, match="horizon_s must be None or at least one hop"):
        open_set_inputs(data, n_splits=3, window_s=1.0, hop_s=0.5, horizon_s=[2.0, 0.1])


def test_uncertainty_cli_rejects_bad_horizons(capsys: pytest.CaptureFixture) -> None:
    from classifiers.uncertainty import main

    for bad in ("5,x", "0", "-2,5", ""):
        with pytest.raises(SystemExit):
            main(["--root", "unused", "--novelty-only", f"--horizons={bad}"])
        assert f"expected comma-separated seconds in (0, 600], got {bad!r}" in \
            capsys.readouterr().err
