"""`collect`: scripted drives recorded as a dataset with per-sample ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from classifiers.data import load_dataset
from terrain_env.experiments.collect import collect


def test_rover_collect_writes_labelled_runs(tmp_path):
    out = collect("rover", {"kind": "stripes", "materials": ["concrete", "gravel"],
                            "length_m": 3.0}, [1.0], 2, 6.0, tmp_path / "d.h5", seed=3,
                  progress=False)
    ds = load_dataset(out)
    assert ds.classes == ("concrete", "gravel") and ds.sample_rate_hz == 400.0
    assert len(ds.runs) == 2 and "acc_x" in ds.channels
    for run in ds.runs:
        n = len(run["sensors"])
        assert run["terrain"].shape == (n,) and run["labels"].shape == (n, 4)
        assert run["command"].shape == (n, 6)
        assert set(np.unique(run["terrain"])) <= {0, 1}
        # gravel is rough (label 1), concrete is not
        rough = run["labels"][:, 0]
        assert np.all(rough[run["terrain"] == 1] == 1) and np.all(rough[run["terrain"] == 0] == 0)
    again = load_dataset(collect("rover", {"kind": "stripes", "materials": ["concrete", "gravel"],
                                           "length_m": 3.0}, [1.0], 2, 6.0, tmp_path / "e.h5",
                                 seed=3, progress=False))
    assert np.array_equal(ds.runs[1]["sensors"], again.runs[1]["sensors"])  # deterministic


def test_a_course_that_repeats_materials_has_each_class_once(tmp_path):
    import gymnasium as gym

    from terrain_env.wrappers.belief import find_belief

    course = {"kind": "stripes", "materials": ["concrete", "gravel"] * 2, "length_m": 2.0}
    ds = load_dataset(collect("rover", course, [1.5], 1, 6.0, tmp_path / "d.h5", seed=3,
                              progress=False))
    assert ds.classes == ("concrete", "gravel")
    assert set(np.unique(ds.runs[0]["terrain"])) == {0, 1}  # both stripes of each, one class
    env = gym.make("terrain_env/Quadruped-v0", layout="fusion2025", belief="oracle")
    obs, info = env.reset(seed=0)
    belief = find_belief(env)
    assert belief.belief_classes == tuple(dict.fromkeys(belief.belief_classes))
    assert len(belief.belief_classes) == 8 and info["belief"].sum() == 1.0
    env.close()


def test_collect_bad_input(tmp_path):
    with pytest.raises(ValueError, match="unknown robot 'boat'"):
        collect("boat", "bai2019", [1.0], 1, 1.0, tmp_path / "x.h5")
    with pytest.raises(ValueError, match="unknown motion"):
        collect("rover", "bai2019", [1.0], 1, 1.0, tmp_path / "x.h5", motions=("moonwalk",))


def test_train_on_dataset_handles_multilabel_methods(tmp_path):
    from classifiers.evaluate import train_on_dataset

    path = collect("rover", {"kind": "stripes", "materials": ["concrete", "gravel"],
                             "length_m": 3.0}, [1.0], 4, 6.0, tmp_path / "d.h5", progress=False)
    clf, rep = train_on_dataset("cnn1d-ml", path, 0.5, {"epochs": 2, "n_threads": 1},
                                hop_s=0.25, rate_hz=100.0, test_size=0.5)
    assert clf.multilabel and 0.0 <= rep["accuracy"] <= 1.0
    assert set(rep["per_label"]) == {"roughness", "slippage", "softness", "slope"}


def test_quadruped_gait_setting(tmp_path):
    from policies.scripted.quadruped import GaitSetting
    from terrain_env.experiments.collect import _quadruped_action, check_gait, record_run
    from terrain_env.terrain.layout import TerrainLayout

    # the default setting is the default trot; None keeps the attributes as they were
    for t in (0.0, 4.0):
        a, c = _quadruped_action("mixed", 0.7, t)
        b, d = _quadruped_action("mixed", 0.7, t, check_gait("quadruped", GaitSetting()))
        assert np.array_equal(a, b) and np.array_equal(c, d)
    g = GaitSetting(speed_factor=1.2, step_height=0.04, step_freq=4.0)
    a, c = _quadruped_action("forward", 0.5, 0.0, check_gait("quadruped", g))
    assert np.allclose(a, g.action(np.array([0.5, 0, 0, 0, 0, 0]))) and c[0] == pytest.approx(0.6)
    lay = TerrainLayout.from_spec({"kind": "stripes", "materials": ["concrete", "grass"],
                                   "length_m": 2.0})
    plain = record_run("quadruped", lay, 0.5, 1.0, 4)
    assert "gait" not in plain["attrs"] and plain["attrs"]["speed"] == 0.5
    rec = record_run("quadruped", lay, 0.5, 1.0, 4, gait={"speed_factor": 1.2,
                                                          "step_height": 0.04, "step_freq": 4.0})
    assert rec["attrs"]["speed"] == pytest.approx(0.6) and rec["attrs"]["commanded_speed"] == 0.5
    assert rec["attrs"]["gait"] == {"speed_factor": 1.2, "step_height": 0.04, "step_freq": 4.0}
    assert np.allclose(rec["command"][:, 0], 0.6)
    assert not np.array_equal(rec["sensors"][:50], plain["sensors"][:50])
    with pytest.raises(ValueError, match="gait step_freq must be a number in \\[2, 4\\], got 5"):
        check_gait("quadruped", {"step_freq": 5})
    with pytest.raises(ValueError, match="unknown gait field\\(s\\) \\['stride'\\]"):
        check_gait("quadruped", {"stride": 0.1})
    with pytest.raises(ValueError, match="the rover takes none"):
        collect("rover", "bai2019", [1.0], 1, 1.0, tmp_path / "x.h5", gait=g)
    with pytest.raises(ValueError, match="speeds \\[1.0\\] at gait speed_factor 1.5"):
        collect("quadruped", "bai2019", [0.5, 1.0], 1, 1.0, tmp_path / "x.h5",
                gait={"speed_factor": 1.5})
