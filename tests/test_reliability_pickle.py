"""Issue 16, class 10: envs, wrapped envs, beliefs and loaded classifiers round-trip through
``pickle`` and ``copy.deepcopy``; after ``reset(seed)`` a copy behaves bit for bit like the
original, for both envs.
"""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from test_reliability_env import BOTH, ENVS, IDS, TINY, _action, _fitted, model_file

import terrain_env  # noqa: F401  (registers the ids)
from terrain_env.envs import RoverEnv

pytestmark = pytest.mark.reliability
__all__ = ["model_file"]  # the fixture, shared with test_reliability_env


def _trace(env, seed: int = 7, steps: int = 12) -> bytes:
    """Every output of ``steps`` steps after ``reset(seed)``, as bytes."""
    obs, info = env.reset(seed=seed)
    parts = [np.asarray(obs).tobytes(), np.asarray(info["sensors"]).tobytes()]
    a = _action(env)
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(a)
        parts += [np.asarray(obs).tobytes(), np.float64(r).tobytes(), bytes([term, trunc]),
                  np.asarray(info["sensors"]).tobytes(), str(info["termination"]).encode()]
        if info.get("belief") is not None:
            parts.append(np.asarray(info["belief"]).tobytes())
    return b"".join(parts)


def _round_trips(env) -> None:
    """Mid-episode copies by pickle and deepcopy behave bit for bit like the original."""
    env.reset(seed=3)
    for _ in range(5):
        env.step(_action(env))
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env), copy.copy(env),
              pickle.loads(pickle.dumps(env, protocol=0))]
    want = _trace(env)
    for c in copies:
        assert _trace(c) == want
        assert type(c.unwrapped) is type(env.unwrapped)


@pytest.mark.parametrize("robot", BOTH)
@pytest.mark.parametrize("how", ["raw", "make", "oracle", "fields"])
def test_envs_round_trip_through_pickle_and_deepcopy(robot: str, how: str) -> None:
    kw = {"layout": {**TINY, "materials": ["concrete", "sand"], "shuffle": True}}
    if how == "raw":
        env = ENVS[robot](**kw, texture_seed=5)
    elif how == "make":
        env = gym.make(IDS[robot], **kw, frame_skip=4)
    elif how == "oracle":
        env = gym.make(IDS[robot], **kw, belief="oracle")
    else:
        env = gym.make(IDS[robot], **kw, belief="oracle", obs_fields=["gyro", "command"]
                       if robot == "quadruped" else ["gyro_mean", "progress"])
    _round_trips(env)
    if how != "raw":
        assert pickle.loads(pickle.dumps(env)).spec.id == IDS[robot]


def test_copy_does_not_follow_later_changes_to_the_arguments() -> None:
    layout = {**TINY}
    env = RoverEnv(layout=layout)
    layout["length_m"] = 5.0
    assert pickle.loads(pickle.dumps(env)).layout.length_m == env.layout.length_m


def test_loaded_classifiers_round_trip(model_file: str, one_torch_thread) -> None:
    from classifiers import io

    rng = np.random.default_rng(1)
    ch = RoverEnv(layout=TINY).sensor_channels
    for clf in (io.load(model_file), _fitted("rf-tdf", ch, n_estimators=5),
                _fitted("cnn1d", ch, epochs=1, widths=(4,))):
        X = rng.normal(size=(4, 40, len(clf.channels)))
        for c in (pickle.loads(pickle.dumps(clf)), copy.deepcopy(clf)):
            assert np.array_equal(c.predict_proba(X), clf.predict_proba(X))


@pytest.mark.parametrize("robot", BOTH)
def test_classifier_beliefs_round_trip(robot: str, model_file: str) -> None:
    from classifiers import io

    kw = {"layout": {**TINY, "materials": ["concrete", "sand"]}}
    _round_trips(gym.make(IDS[robot], **kw, belief=model_file))  # a path source
    _round_trips(gym.make(IDS[robot], **kw, belief=io.load(model_file),
                          belief_kwargs={"hop_s": 0.02, "smoothing": 0.5}))


class _Online:
    """A minimal OnlineTerrainClassifier (module level, so pickle finds it)."""

    classes = ("concrete", "sand")
    channels = ("acc_x",)
    sample_rate_hz = 400.0

    def reset(self) -> None:
        self.n = 0

    def update(self, samples: np.ndarray) -> np.ndarray:
        self.n += len(samples)
        return np.array([0.5 + 0.5 * np.tanh(self.n / 100), 0.5 - 0.5 * np.tanh(self.n / 100)])


@pytest.mark.parametrize("robot", BOTH)
def test_online_classifier_beliefs_round_trip(robot: str, model_file: str) -> None:
    from classifiers import OnlineClassifier, io

    kw = {"layout": {**TINY, "materials": ["concrete", "sand"]}}
    env = ENVS[robot](**kw)
    online = OnlineClassifier(io.load(model_file), env.sensor_rate_hz, env.sensor_channels,
                              hop_s=0.02, smoothing=0.3)
    for c in (pickle.loads(pickle.dumps(online)), copy.deepcopy(online)):
        assert (c.hop, c.smoothing, c.channels) == (online.hop, online.smoothing, online.channels)
    _round_trips(gym.make(IDS[robot], **kw, belief=online))
    _round_trips(gym.make(IDS[robot], **kw, belief=_Online()))
