"""Calibrated fits, novelty and the Bayes filter through real classifiers and the online loop."""

from __future__ import annotations

import numpy as np
import pytest

import classifiers
from classifiers import io
from classifiers.filters import BayesFilter, replay
from classifiers.online import OnlineClassifier, run_offline

CHANNELS = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]
RATE = 100.0


def _toy(n_per: int = 60, freqs=(5.0, 12.0, 20.0, 33.0), seed: int = 0):
    """Windows of noisy vibration, one dominant frequency per class, 6 runs per class."""
    rng = np.random.default_rng(seed)
    t = np.arange(50) / RATE
    X, y, g = [], [], []
    for k, f in enumerate(freqs):
        for i in range(n_per):
            amp = 1.0 + 0.2 * rng.standard_normal(6)
            w = amp * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6.3, 6))
            X.append(w + 0.8 * rng.standard_normal((50, 6)))
            y.append(f"c{k}")
            g.append(f"c{k}/run{i % 6}")
    return np.array(X), np.array(y), np.array(g)


@pytest.mark.parametrize("method", ["svm-fft", "sarcevic2023", "bai2019"])
def test_novelty_is_higher_on_a_class_left_out(method: str) -> None:
    from classifiers.novelty import auroc

    X, y, g = _toy()
    known = y != "c3"
    clf = classifiers.make(method, sample_rate_hz=RATE, channels=CHANNELS,
                           **getattr(classifiers.get_class(method), "test_params", {}))
    clf.fit(X[known], y[known], groups=g[known])
    s_known = clf.novelty_score(X[known][::3])
    s_novel = clf.novelty_score(X[~known])
    assert auroc(s_known, s_novel) > 0.9
    assert clf.novelty_threshold_from_ == "held-out windows"
    opened = clf.predict_open(X[~known])
    assert np.mean(opened == "unknown") > 0.5
    assert set(clf.predict(X[~known])) <= set(clf.classes_)  # predict keeps to classes_


def test_calibrated_fit_saves_loads_and_lowers_held_out_nll(tmp_path) -> None:
    from classifiers.calibration import negative_log_likelihood

    X, y, g = _toy(seed=1)
    Xt, yt, _ = _toy(n_per=30, seed=2)
    params = classifiers.get_class("sarcevic2023").test_params
    raw = classifiers.make("sarcevic2023", sample_rate_hz=RATE, channels=CHANNELS, **params)
    cal = classifiers.make("sarcevic2023", sample_rate_hz=RATE, channels=CHANNELS, **params)
    raw.fit(X, y, groups=g)
    cal.fit(X, y, calibration="temperature", groups=g)
    idx = np.searchsorted(cal.classes_, yt)
    assert cal.calibration_ == "temperature"
    assert negative_log_likelihood(cal.predict_proba(Xt), idx) <= \
        negative_log_likelihood(raw.predict_proba(Xt), idx) + 1e-9
    path = tmp_path / "cal.safetensors"
    io.save(cal, path)
    back = io.load(path)
    np.testing.assert_array_equal(back.predict_proba(Xt), cal.predict_proba(Xt))
    np.testing.assert_array_equal(back.novelty_score(Xt), cal.novelty_score(Xt))


@pytest.mark.parametrize("method", ["sarcevic2023", "cnn1d"])
def test_cross_fitted_calibration_uses_every_window(method: str) -> None:
    from classifiers.base import cv_folds
    from classifiers.calibration import negative_log_likelihood

    X, y, g = _toy(seed=1)
    Xt, yt, _ = _toy(n_per=60, seed=2)  # enough windows to see a 5 % false-alarm rate
    folds = cv_folds(y, g, 3, False, 0)
    assert sorted(np.concatenate(folds).tolist()) == list(range(len(y)))
    for held in folds:  # whole runs held, and every class keeps runs to train on
        assert not set(g[held]) & set(np.delete(g, held))
        assert set(np.delete(y, held)) == set(y)
    params = classifiers.get_class(method).test_params
    raw = classifiers.make(method, sample_rate_hz=RATE, channels=CHANNELS, **params).fit(X, y)
    cal = classifiers.make(method, sample_rate_hz=RATE, channels=CHANNELS, **params)
    cal.fit(X, y, calibration="temperature", groups=g, cv=3)
    assert cal.calibration_ == "temperature" and "3-fold" in cal.novelty_threshold_from_
    # the model itself saw every window: same weights as a plain fit on all of them
    np.testing.assert_array_equal(np.argmax(cal.predict_proba(Xt), 1),
                                  np.argmax(raw.predict_proba(Xt), 1))
    idx = np.searchsorted(cal.classes_, yt)
    assert negative_log_likelihood(cal.predict_proba(Xt), idx) <= \
        negative_log_likelihood(raw.predict_proba(Xt), idx) + 0.02
    assert 0.0 < np.mean(cal.novelty_score(Xt) > cal.novelty_threshold_) < 0.2
    with pytest.raises(ValueError, match=r"cv must be an integer >= 2.*1"):
        cal.fit(X, y, calibration="temperature", groups=g, cv=1)
    one_run = np.where(y == "c0", "c0/only", g)  # a class with one run: split in stretches
    cal.fit(X, y, calibration="temperature", groups=one_run, cv=3)


def test_bad_calibration_and_filter_input() -> None:
    X, y, g = _toy(n_per=12)
    clf = classifiers.make("svm-fft", sample_rate_hz=RATE, channels=CHANNELS)
    with pytest.raises(ValueError, match="unknown calibration 'plat'"):
        clf.fit(X, y, calibration="plat")
    clf.fit(X, y)
    with pytest.raises(ValueError, match=r"class\(es\) \['zz'\] the model lacks"):
        clf.calibrate(X[:4], np.array(["c0", "c1", "zz", "c2"]))
    with pytest.raises(ValueError, match="bayes_switch must be a probability"):
        OnlineClassifier(clf, RATE, CHANNELS, bayes_switch=1.5)


@pytest.mark.parametrize("method", ["svm-fft", "sarcevic2023"])
def test_online_filtered_beliefs_equal_an_offline_replay(method: str) -> None:
    X, y, g = _toy(n_per=24, seed=3)
    clf = classifiers.make(method, sample_rate_hz=RATE, channels=CHANNELS,
                           **getattr(classifiers.get_class(method), "test_params", {}))
    clf.fit(X, y, calibration="temperature", groups=g)
    stream = np.concatenate([X[y == "c0"][:4].reshape(-1, 6), X[y == "c2"][:4].reshape(-1, 6)])
    online = OnlineClassifier(clf, RATE, CHANNELS, hop_s=0.05, bayes_switch=0.05)
    raw = []
    online.reset()
    for i in range(0, len(stream), 7):  # odd chunks: the state carries across updates
        online.update(stream[i:i + 7])
        raw.extend(p for _, p, _ in online.raw_events)
    events = run_offline(online, stream)
    replayed = replay(BayesFilter(len(clf.classes_), 0.05), np.array(raw))
    np.testing.assert_allclose(np.array([b for _, b in events]), replayed, rtol=0, atol=1e-12)
    with_unknown = OnlineClassifier(clf, RATE, CHANNELS, hop_s=0.05, bayes_switch=0.05,
                                    novelty=True)
    assert with_unknown.classes[-1] == "unknown"
    out = run_offline(with_unknown, stream)
    assert all(np.isclose(b.sum(), 1.0) and len(b) == 5 for _, b in out)


def test_bayes_belief_in_the_loop_with_an_unknown_entry() -> None:
    from terrain_env.envs import RoverEnv
    from terrain_env.wrappers import TerrainBelief

    X, y, g = _toy(n_per=24, seed=4)
    clf = classifiers.make("svm-fft", sample_rate_hz=RATE, channels=CHANNELS)
    clf.fit(X, y, calibration="temperature", groups=g)
    layout = {"kind": "stripes", "materials": ["concrete", "sand"], "length_m": 2.0}
    env = TerrainBelief(RoverEnv(layout=layout), clf, filter="bayes", novelty=True)
    assert env.belief_classes[-1] == "unknown" and env.filter == "bayes"
    assert env.observation_structure["belief"].stop == env.observation_space.shape[0]
    env.reset(seed=0)
    for _ in range(40):
        obs, *_, info = env.step(np.array([0.5, 0.0], np.float32))
    assert np.isclose(info["belief"].sum(), 1.0) and 0 <= info["belief_entropy"] <= np.log(5)
    blind_to_novelty = TerrainBelief(RoverEnv(layout=layout), clf, filter="ema", smoothing=0.5)
    assert "unknown" not in blind_to_novelty.belief_classes
    with pytest.raises(ValueError, match="unknown filter 'kalman'"):
        TerrainBelief(RoverEnv(layout=layout), clf, filter="kalman")
    with pytest.raises(ValueError, match="smoothing=0.5 is the EMA's weight"):
        TerrainBelief(RoverEnv(layout=layout), clf, filter="bayes", smoothing=0.5)


def _toy_dataset(n_runs: int = 5, seconds: float = 12.0):
    """BorealTC-like runs at 100 Hz: one vibration frequency per class."""
    from classifiers.data import Dataset

    rng = np.random.default_rng(5)
    t = np.arange(int(seconds * RATE)) / RATE
    runs = []
    for k, f in enumerate((4.0, 11.0, 19.0)):
        for r in range(n_runs):
            x = np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6.3, 6)) + \
                0.7 * rng.standard_normal((len(t), 6))
            runs.append({"sensors": x, "terrain": np.full(len(t), k),
                         "attrs": {"run_id": f"C{k}/imu_{r:02d}"}})
    return Dataset(runs, tuple(CHANNELS), RATE, ("A", "B", "C"))


def test_calibration_and_open_set_protocols_on_a_toy_dataset() -> None:
    from classifiers.uncertainty import calibration_eval, open_set

    data = _toy_dataset()
    cal = calibration_eval(data, ["svm-fft"], max_folds=2)
    assert cal[0]["folds"] == 2 and 0 <= cal[0]["ece_calibrated"] <= 1
    rows = open_set(data, ["svm-fft"], max_folds=2)
    assert [r["held_out"] for r in rows] == ["A", "B", "C"]
    assert min(r["auroc"] for r in rows) > 0.8


def test_one_fit_per_fold_serves_every_calibration_map() -> None:
    from classifiers.calibration import CALIBRATIONS
    from classifiers.uncertainty import calibration_eval

    data = _toy_dataset()
    rows = calibration_eval(data, ["sarcevic2023"], list(CALIBRATIONS), max_folds=2, cv=2,
                            params={"sarcevic2023": {"hidden_sizes": (5,), "restarts": 1,
                                                     "max_epochs": 20}})
    assert [r["calibration"] for r in rows] == list(CALIBRATIONS)
    for r in rows:  # the same uncalibrated model under every map; argmax kept by temperature
        assert r["ece_raw"] == rows[0]["ece_raw"] and r["ece_raw_pooled"] == \
            rows[0]["ece_raw_pooled"]
        assert 0 <= r["ece_calibrated_pooled"] <= 1 and r["cv"] == 2
        lo, hi = r["ece_calibrated_pooled_ci"]
        assert 0 <= lo <= hi <= 1 and r["ece_raw_pooled_ci"] == rows[0]["ece_raw_pooled_ci"]
    assert rows[0]["accuracy_calibrated"] == rows[0]["accuracy_raw"]
    with pytest.raises(ValueError, match="calibration must be one or more of"):
        calibration_eval(data, ["svm-fft"], ["plat"])
    X, y, g = _toy(n_per=12)
    clf = classifiers.make("svm-fft", sample_rate_hz=RATE, channels=CHANNELS).fit(X, y)
    with pytest.raises(ValueError, match="no held-out outputs kept"):
        clf._recalibrate("temperature")


def test_the_ece_interval_resamples_whole_runs() -> None:
    """Windows of one run share its errors: an interval over runs holds the point estimate,
    and is wider than one that treats every window as its own run."""
    from classifiers.calibration import ece_interval, expected_calibration_error

    rng = np.random.default_rng(0)
    runs, per = 12, 200
    groups = np.repeat(np.arange(runs), per)
    conf = np.repeat(rng.uniform(0.55, 0.95, runs), per)  # a confidence per run
    right = rng.uniform(size=len(conf)) < np.repeat(rng.uniform(0.4, 1.0, runs), per)
    y = np.where(right, 0, 1)
    p = np.stack([conf, 1 - conf], axis=1)
    ece = expected_calibration_error(p, y)
    lo, hi = ece_interval(p, y, groups)
    assert lo <= ece <= hi
    w_lo, w_hi = ece_interval(p, y, np.arange(len(y)))
    assert hi - lo > 2 * (w_hi - w_lo)
    assert ece_interval(p, y, groups) == (lo, hi)  # seeded
    with pytest.raises(ValueError, match="groups has 5 entries for 2400 windows"):
        ece_interval(p, y, groups[:5])


def test_the_calibration_ensemble_example_compares_three_ways(fake_borealtc,
                                                             run_example) -> None:
    root = fake_borealtc({"ICE": 0.3, "ASPHALT": 2.0}, runs=5, seconds=6.0)
    out = run_example("calibration_ensemble", [str(root), "--method", "rf-tdf", "--folds", "1"])
    rows = [r for r in out.splitlines() if r.startswith("| 1 |")]
    assert [r.split(" | ")[1] for r in rows] == ["none", "temperature", "temperature-floor",
                                                 "isotonic", "auto"]
    assert all(len(r.split(" | ")) == 5 for r in rows)
