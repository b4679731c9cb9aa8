"""A classifier trained on real recordings in the loop: its class names mapped to materials
(``belief_class_map=`` or a map stored with the model), the 400 Hz stream resampled to the
model's 100 Hz, bad maps refused with the names that are allowed, and ``compare`` taking such a
model."""

from __future__ import annotations

import copy
import warnings

import gymnasium as gym
import numpy as np
import pytest

import classifiers
import terrain_env  # noqa: F401  (registers the ids)
from classifiers import io
from terrain_env.terrain.materials import ALL_MATERIAL_NAMES
from terrain_env.wrappers import TerrainBelief, find_belief
from terrain_env.wrappers.belief import CLASS_MAP_ATTR, attach_class_map, check_class_map

RATE = 100.0  # BorealTC's IMU rate
CHANNELS = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")  # BorealTC's order
MAP = {"ASPHALT": "asphalt", "ICE": "ice"}
LAYOUT = {"kind": "stripes", "materials": ["ice", "asphalt"], "length_m": 3.0}


@pytest.fixture(scope="module")
def real_like() -> classifiers.WindowClassifier:
    """An svm-fft fitted at 100 Hz on 1.7 s windows named like BorealTC's classes."""
    rng = np.random.default_rng(0)
    t = np.arange(170) / RATE
    X, y = [], []
    for k, cls in enumerate(("ASPHALT", "ICE")):
        for _ in range(20):
            w = 0.3 * rng.standard_normal((170, 6)) + np.sin(2 * np.pi * (4 + 9 * k) * t)[:, None]
            w[:, 5] += 9.81
            X.append(w)
            y.append(cls)
    clf = classifiers.make("svm-fft", sample_rate_hz=RATE, channels=CHANNELS)
    return clf.fit(np.array(X), np.array(y))


def _husky(source, **kw) -> TerrainBelief:
    # no run-to-run variability: the made-up model's outputs on these catalogue grounds are
    # known to move off uniform once its first window is complete
    return gym.make("terrain_env/Rover-v0", robot="husky", layout=LAYOUT, belief=source,
                    belief_kwargs=kw or None, material_variation=0.0)


def _beliefs(env, steps: int = 110) -> np.ndarray:
    env.reset(seed=3)
    out = []
    for _ in range(steps):
        *_, info = env.step(np.array([0.4, 0.0], np.float32))
        out.append(info["belief"])
    return np.array(out)


def test_the_map_renames_the_classes_and_the_stream_is_resampled_to_100_hz(real_like) -> None:
    env = _husky(real_like, belief_class_map=MAP)
    w = find_belief(env)
    assert w.belief_classes == ("ice", "asphalt")  # the layout's order
    assert w.model_classes == ("ASPHALT", "ICE") and w.class_map == MAP
    assert w.rate_hz == 400.0 and w.online.rate == RATE
    assert (w.online.resampler.L, w.online.resampler.M) == (1, 4)
    mapped = _beliefs(env)
    assert np.isfinite(w.belief_age_s) and np.allclose(mapped[-1].sum(), 1.0)
    # 1.7 s of 100 Hz samples (plus the resampler's delay) before the first window: uniform
    assert np.array_equal(mapped[0], [0.5, 0.5]) and not np.array_equal(mapped[-1], [0.5, 0.5])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the raw names are foreign to the layout
        raw_env = _husky(real_like)
    raw_belief = find_belief(raw_env)
    assert raw_belief.belief_classes == ("ASPHALT", "ICE") and raw_belief.class_map is None
    raw = _beliefs(raw_env)
    assert np.array_equal(mapped, raw[:, [1, 0]])  # the same numbers, renamed and reordered
    env.close()
    raw_env.close()


def test_a_map_stored_with_the_model_is_used_and_an_argument_wins(real_like, tmp_path) -> None:
    clf = attach_class_map(copy.deepcopy(real_like), MAP)
    path = tmp_path / "real.safetensors"
    io.save(clf, path)
    assert getattr(io.load(path), CLASS_MAP_ATTR) == MAP
    env = _husky(str(path))
    w = find_belief(env)
    assert w.belief_classes == ("ice", "asphalt") and w.class_map == MAP
    with pytest.warns(UserWarning, match=r"do not cover the layout's materials \['ice'\]"):
        merged = _husky(str(path), belief_class_map={"ASPHALT": "asphalt", "ICE": "asphalt"})
    assert find_belief(merged).belief_classes == ("asphalt",)
    b = _beliefs(merged, 100)
    assert np.allclose(b, 1.0)  # both classes' probabilities summed into one material
    twin = copy.deepcopy(w)
    assert twin.belief_classes == w.belief_classes and twin.class_map == MAP
    env.close()
    merged.close()


def test_a_mapped_material_the_layout_lacks_is_a_foreign_class(real_like) -> None:
    with pytest.warns(UserWarning, match=r"\['ice'\]; belief_correct is False there"):
        env = _husky(real_like, belief_class_map={"ASPHALT": "asphalt", "ICE": "deep_snow"})
    assert find_belief(env).belief_classes == ("asphalt", "deep_snow")
    env.reset(seed=0)
    for _ in range(100):
        *_, info = env.step(np.array([0.4, 0.0], np.float32))
    if info["terrain"] == "ice":
        assert info["belief_correct"] is False
    env.close()


@pytest.mark.parametrize(("class_map", "match"), [
    ({"ASPHALT": "asphalt", "ICE": "moon_dust"}, r"unknown material\(s\) \['moon_dust'\]; "
                                                 r"allowed: \[.*'deep_snow'"),
    ({"ASPHALT": "asphalt"}, r"leaves the model's classes \['ICE'\] unmapped"),
    ({**MAP, "MUD": "sand"}, r"names classes \['MUD'\] that the model does not have"),
    ({}, "must be a non-empty dict"),
    ("ASPHALT=asphalt", "must be a non-empty dict"),
    ({"ASPHALT": "asphalt", "ICE": 3}, "must map class names to material names"),
])
def test_bad_maps_are_refused_at_construction(real_like, class_map, match) -> None:
    with pytest.raises(ValueError, match=match):
        _husky(real_like, belief_class_map=class_map)
    with pytest.raises(ValueError, match=match.replace("belief_class_map", "class_map")):
        attach_class_map(copy.deepcopy(real_like), class_map)


def test_the_map_is_for_classifiers_and_the_check_lists_the_catalogue() -> None:
    with pytest.raises(ValueError, match="belief_class_map renames a classifier's classes"):
        gym.make("terrain_env/Rover-v0", layout=LAYOUT, belief="oracle",
                 belief_kwargs={"belief_class_map": MAP})
    with pytest.raises(ValueError, match="is not fitted"):
        attach_class_map(classifiers.make("svm-fft", channels=CHANNELS), MAP)
    assert check_class_map({"B": "ice", "A": "sand"}, ["A", "B"]) == {"A": "sand", "B": "ice"}
    assert {"asphalt", "deep_snow", "sandy_loam", "flooring", "ice"} <= set(ALL_MATERIAL_NAMES)


def test_compare_runs_a_real_trained_model_by_its_stored_map(real_like, tmp_path) -> None:
    from terrain_env.experiments.compare import parse_beliefs, run_episode

    path = tmp_path / "real.safetensors"
    io.save(attach_class_map(copy.deepcopy(real_like), MAP), path)
    (mode,) = parse_beliefs(f"classifier:real={path}")
    seen = {}

    class Steady:
        def __init__(self, env):
            seen["classes"] = find_belief(env).belief_classes

        def act(self, obs, info):
            return np.array([0.4, 0.0], np.float32)

    row = run_episode("rover", "ice_asphalt", LAYOUT, mode, Steady, 10_000, {}, record=True,
                      max_steps=120)
    assert seen["classes"] == ("ice", "asphalt") and row["belief"] == "real"
    assert 0.0 <= row["online_accuracy"] <= 1.0
    assert set(row["_trace"]["believed"]) - {None} <= {"ice", "asphalt"}
