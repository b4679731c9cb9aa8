"""TerrainBelief: spaces, oracle truth, reset, classifier in the loop == offline, vector envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import terrain_env  # noqa: F401  (registers the ids)
from classifiers import LABEL_NAMES, OnlineClassifier, io, run_offline
from classifiers.evaluate import train_on_dataset
from terrain_env.envs.rover import RoverEnv
from terrain_env.experiments.collect import collect
from terrain_env.wrappers import TerrainBelief, find_belief

SHORT = {"kind": "stripes", "materials": ["concrete", "sand", "grass"], "length_m": 2.0,
         "shuffle": True}


def tiny_model(path_dir) -> str:
    """A tiny sarcevic2023 on a 2-run, 10 s rover dataset (seconds to build)."""
    data = path_dir / "tiny.h5"
    collect("rover", SHORT, [1.0], 2, 10.0, data, seed=0, progress=False)
    clf, _ = train_on_dataset("sarcevic2023", data, 0.5, {"hidden_sizes": (5,), "restarts": 1,
                                                         "max_epochs": 20})
    path = path_dir / "tiny.safetensors"
    io.save(clf, path)
    return str(path)


@pytest.fixture(scope="module")
def model_path(tmp_path_factory) -> str:
    return tiny_model(tmp_path_factory.mktemp("belief"))


def _drive(env, steps: int, seed: int = 0):
    obs, info = env.reset(seed=seed)
    yield obs, info
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(np.array([0.6, 0.0], np.float32))
        yield obs, info
        if term or trunc:
            obs, info = env.reset()
            yield obs, info


@pytest.mark.parametrize("source", ["none", "uniform", "oracle", "labels", "model"])
def test_space_contains_every_obs(source: str, model_path: str) -> None:
    kw = {"belief_kwargs": {"classes": LABEL_NAMES}} if source == "labels" else {}
    src = {"labels": "oracle", "model": model_path}.get(source, source)
    env = gym.make("terrain_env/Rover-v0", layout=SHORT, belief=src, **kw)
    w = find_belief(env)
    n_base = RoverEnv(layout=SHORT).observation_space.shape[0]
    assert env.observation_space.shape[0] == n_base + len(w.belief_classes)
    for obs, info in _drive(env, 150):
        assert env.observation_space.contains(obs)
        if source != "none":
            assert np.array_equal(obs[w.observation_structure["belief"]], info["belief"])
    assert ("belief" in w.observation_structure) == (source != "none")


def test_oracle_equals_truth() -> None:
    env = TerrainBelief(RoverEnv(layout=SHORT), "oracle")
    ml = TerrainBelief(RoverEnv(layout=SHORT), "oracle", classes=LABEL_NAMES)
    assert env.belief_classes == ("concrete", "sand", "grass")
    for (obs, info), (_, info2) in zip(_drive(env, 400), _drive(ml, 400), strict=True):
        b = obs[env.observation_structure["belief"]]
        assert b.sum() == 1 and env.belief_classes[int(np.argmax(b))] == info["terrain"]
        lab = info2["terrain_labels"]
        assert np.array_equal(info2["belief"], np.where(np.isnan(lab), 0.5, lab))
        assert info["belief_correct"] is True and info["belief_age_s"] == 0.0


def test_uniform_and_reset_clear_the_belief(model_path: str) -> None:
    env = TerrainBelief(RoverEnv(layout=SHORT), model_path)
    obs, info = env.reset(seed=0)
    k = len(env.belief_classes)
    assert np.allclose(info["belief"], 1 / k) and info["belief_age_s"] == np.inf
    for _ in range(100):
        obs, *_, info = env.step(np.array([0.6, 0.0]))
    assert not np.allclose(info["belief"], 1 / k) and np.isfinite(info["belief_age_s"])
    obs, info = env.reset(seed=1)
    assert np.allclose(obs[env.observation_structure["belief"]], 1 / k)
    assert info["belief_correct"] is None and env.online.belief is None


def test_classifier_in_loop_equals_offline(model_path: str) -> None:
    """Same windows, same numbers: the loop's beliefs are run_offline on the recorded stream."""
    env = TerrainBelief(RoverEnv(layout=SHORT), model_path, hop_s=0.1)
    env.reset(seed=3)
    stream, beliefs, ends = [], [], []
    for _ in range(200):
        *_, info = env.step(np.array([0.7, 0.0]))
        stream.append(info["sensors"])
        beliefs.append(info["belief"])
        ends.extend(e for e, _ in env.online.events)
    stream = np.concatenate(stream)
    clf = io.load(model_path)
    offline = run_offline(OnlineClassifier(clf, env.rate_hz, env.env_channels, hop_s=0.1,
                                           novelty=env.online.novelty), stream)
    assert [e for e, _ in offline] == ends and len(ends) > 10
    fs = env.unwrapped.frame_skip
    # the belief lists the classes in the oracle's order (the layout's first), by name
    layout = list(env.layout_classes)
    known = [c for c in env.belief_classes if c in layout]
    assert known == [c for c in layout if c in known]
    order = [list(env.online.classes).index(c) for c in env.belief_classes]
    for step, b in enumerate(beliefs):  # the belief after a step = the last event before it
        done = [p for e, p in offline if e < (step + 1) * fs]
        expected = np.asarray(done[-1])[order] if done else np.full(
            len(env.belief_classes), 1 / len(env.belief_classes))
        assert np.array_equal(b, expected.astype(np.float32))


def test_smoothing_and_foreign_classes(model_path: str) -> None:
    env = TerrainBelief(RoverEnv(layout="bai2019"), model_path, smoothing=0.5)  # warns: gravel
    assert env.online.smoothing == 0.5
    env.reset(seed=0)
    for _ in range(100):
        *_, info = env.step(np.array([0.6, 0.0]))
    if info["terrain"] not in env.belief_classes:
        assert info["belief_correct"] is False


@pytest.mark.parametrize(("source", "kw", "match"), [
    ("orakel", {}, "unknown belief source 'orakel'"),
    (42, {}, "unknown belief source 42"),
    ("none", {"hop_s": 0.1}, "window_s/hop_s apply to a classifier"),
    ("oracle", {"smoothing": 1.0}, "smoothing must be in"),
])
def test_bad_sources_fail_at_construction(source, kw, match) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make("terrain_env/Rover-v0", layout=SHORT, belief=source, belief_kwargs=kw)


def test_model_with_missing_channels_fails_at_construction(model_path: str) -> None:
    import classifiers

    rng = np.random.default_rng(0)  # a quadruped model (foot forces) put on the rover
    ch = ("acc_x", "foot_force_FL")
    clf = classifiers.make("bai2019", sample_rate_hz=400.0, channels=ch, axes=ch, n_fft=20,
                           hidden=3, epochs=1)
    clf.fit(rng.normal(size=(20, 40, 2)), np.repeat(["concrete", "sand"], 10))
    with pytest.raises(ValueError, match=r"lacks channels \['foot_force_FL'\]"):
        TerrainBelief(RoverEnv(layout=SHORT), clf)
    with pytest.raises(ValueError, match=r"env lacks channels \[.foot_force_FL.\]"):
        TerrainBelief(RoverEnv(layout=SHORT), _Stub(("acc_x", "foot_force_FL")))
    with pytest.raises(ValueError, match="expects a 100.0 Hz stream"):
        TerrainBelief(RoverEnv(layout=SHORT), _Stub(("acc_x",), rate=100.0))


class _Stub:
    """A minimal OnlineTerrainClassifier."""

    classes = ("concrete", "sand")

    def __init__(self, channels: tuple[str, ...], rate: float = 400.0) -> None:
        self.channels, self.sample_rate_hz = channels, rate

    def reset(self) -> None: ...

    def update(self, samples: np.ndarray) -> np.ndarray | None:
        return np.array([0.5, 0.5])


def _check_vector(venv, n: int) -> None:
    obs, info = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    for _ in range(60):
        obs, r, term, trunc, info = venv.step(np.tile([0.6, 0.0], (n, 1)).astype(np.float32))
        assert venv.observation_space.contains(obs)
    assert info["belief"].shape[0] == n
    venv.close()


def test_gymnasium_vector_envs(model_path: str) -> None:
    fns = [lambda: gym.make("terrain_env/Rover-v0", layout=SHORT, belief=model_path)] * 2
    _check_vector(gym.vector.SyncVectorEnv(fns), 2)
    _check_vector(gym.vector.AsyncVectorEnv(fns), 2)


def test_sb3_subproc_vec_env(model_path: str) -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("terrain_env:terrain_env/Rover-v0", n_envs=2, seed=0,
                        vec_env_cls=SubprocVecEnv,
                        env_kwargs={"layout": SHORT, "belief": model_path})
    obs = venv.reset()
    assert obs.shape == (2, venv.observation_space.shape[0])
    for _ in range(60):
        obs, r, done, infos = venv.step(np.tile([0.6, 0.0], (2, 1)).astype(np.float32))
    assert all("belief" in i for i in infos)
    assert all(o in venv.observation_space for o in obs)
    venv.close()


def test_quadruped_belief_modes() -> None:
    env = gym.make("terrain_env/Quadruped-v0", layout="flat", belief="oracle")
    obs, info = env.reset(seed=0)
    w = find_belief(env)
    assert w.belief_classes == ("concrete", "synthetic_track")
    for _ in range(50):
        obs, *_, info = env.step(np.zeros(6, np.float32))
        assert env.observation_space.contains(obs)
    assert info["belief_correct"] is True


def test_observation_fields_below_the_belief() -> None:
    from terrain_env.wrappers import ObservationFields

    full = gym.make("terrain_env/Rover-v0", belief="oracle")
    part = gym.make("terrain_env/Rover-v0", belief="oracle",
                    obs_fields=["lane_offset", "speed_estimate"])
    o_full, _ = full.reset(seed=4)
    o_part, _ = part.reset(seed=4)
    st = find_belief(full).observation_structure
    for _ in range(5):  # same seed, same actions: the kept fields are the full obs' entries
        a = np.array([0.4, 0.1], np.float32)
        o_full, *_ = full.step(a)
        o_part, *_ = part.step(a)
    expect = np.concatenate([o_full[st["lane_offset"]], o_full[st["speed_estimate"]],
                             o_full[st["belief"]]])
    np.testing.assert_array_equal(o_part, expect)
    assert part.observation_space.contains(o_part)
    assert list(find_belief(part).observation_structure) == ["lane_offset", "speed_estimate",
                                                            "belief"]
    bare = ObservationFields(RoverEnv(), ["progress", "roll_pitch"])  # no belief: 3 values
    o, _ = bare.reset(seed=0)
    assert o.shape == (3,) and bare.observation_space.contains(o)
    with pytest.raises(ValueError, match="unknown: \\['vibration'\\]"):
        gym.make("terrain_env/Rover-v0", obs_fields=["vibration"])
    with pytest.raises(ValueError, match="list of field names"):
        gym.make("terrain_env/Rover-v0", obs_fields="progress")
