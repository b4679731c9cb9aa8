"""One suite for every registered method (``classifiers.available()``), with its ``test_params``.

New methods join automatically; a method sets ``test_params`` (a class attribute) to stay fast.
"""

from __future__ import annotations

import numpy as np
import pytest

import classifiers
from classifiers import io

LEGS = ("FL", "FR", "RL", "RR")
CHANNELS = (
    [f"acc_{a}" for a in "xyz"] + [f"gyro_{a}" for a in "xyz"] + [f"mag_{a}" for a in "xyz"]
    + [f"foot_vel_{leg}_{a}" for leg in LEGS for a in "xyz"]
    + ["cmd_vx", "cmd_vy", "cmd_vz", "cmd_wx", "cmd_wy", "cmd_wz"]
)
METHODS = classifiers.available()
# refitting these takes tens of seconds; tests/test_classifiers_fusion.py checks their determinism
SLOW_FIT = {"fusion2025"}
REFIT = [pytest.param(m, marks=pytest.mark.slow) if m in SLOW_FIT else m for m in METHODS]
N, T = 48, 25


def dataset(seed: int = 0, multilabel: bool = False, t: int = T):
    """Three classes differing in vibration amplitude and frequency on every channel."""
    rng = np.random.default_rng(seed)
    cls = np.arange(N) % 3
    time = np.arange(t) / 50.0
    X = rng.normal(scale=0.3, size=(N, t, len(CHANNELS)))
    freq = (3 + 5 * cls)[:, None, None]
    X += (1 + cls[:, None, None]) * np.sin(2 * np.pi * freq * time[None, :, None])
    X[:, :, 2] += 9.8
    if multilabel:
        y = np.stack([cls == 0, cls == 1, cls == 2, cls == 1], axis=1).astype(np.float32)
        y[::7, 1] = np.nan
        return X, y
    return X, np.array(["concrete", "grass", "sand"])[cls]


def build(name: str, **extra):
    cls = classifiers.get_class(name)
    params = dict(getattr(cls, "test_params", {}))
    params.update(extra)
    return classifiers.make(name, sample_rate_hz=50.0, channels=CHANNELS, **params)


_FITTED: dict = {}


def fitted(name: str):
    if name not in _FITTED:
        clf = build(name)
        X, y = dataset(multilabel=clf.multilabel)
        _FITTED[name] = (clf.fit(X, y), X, y)
    return _FITTED[name]


@pytest.mark.parametrize("name", METHODS)
def test_fit_predict_shapes_and_probabilities(name):
    clf, X, y = fitted(name)
    proba = clf.predict_proba(X[:10])
    assert proba.shape == (10, len(clf.classes_))
    assert np.all(np.isfinite(proba))
    if clf.multilabel:
        assert np.all((proba >= 0) & (proba <= 1))
    else:
        np.testing.assert_allclose(proba.sum(axis=1), 1.0, atol=1e-6)
        assert np.all(proba >= 0)
        assert set(clf.predict(X[:10])) <= set(clf.classes_) | {"unknown"}


@pytest.mark.parametrize("name", REFIT)
def test_same_random_state_same_model(name):
    clf, X, y = fitted(name)
    again = build(name).fit(X, y)
    np.testing.assert_array_equal(clf.predict_proba(X), again.predict_proba(X))


@pytest.mark.parametrize("name", METHODS)
def test_save_load_round_trip(name, tmp_path):
    clf, X, _ = fitted(name)
    path = tmp_path / f"{name}.safetensors"
    io.save(clf, path)
    back = io.load(path)
    assert type(back) is type(clf)
    np.testing.assert_array_equal(back.predict_proba(X), clf.predict_proba(X))
    assert back.get_params() == clf.get_params()


@pytest.mark.parametrize("name", METHODS)
def test_other_window_length_is_a_clear_error(name):
    clf, X, _ = fitted(name)
    with pytest.raises(ValueError, match="samples"):
        clf.predict_proba(X[:, :-3])


@pytest.mark.parametrize("name", METHODS)
def test_missing_channels_is_a_clear_error(name):
    clf = classifiers.make(name, sample_rate_hz=50.0, channels=["wheel_vel_FL", "torque_FL"],
                           **getattr(classifiers.get_class(name), "test_params", {}))
    try:
        clf.required_channels(["wheel_vel_FL", "torque_FL"])
    except ValueError:
        pass
    else:
        pytest.skip(f"{name} reads whatever channels it is given")
    y = np.zeros((6, 4)) if clf.multilabel else np.array(list("ababab"))
    with pytest.raises(ValueError, match="channel"):
        clf.fit(np.zeros((6, T, 2)), y)


@pytest.mark.parametrize("name", METHODS)
def test_channel_count_mismatch_and_unfitted_are_clear_errors(name):
    clf = build(name)
    with pytest.raises(ValueError, match="not fitted"):
        clf.predict_proba(np.zeros((2, T, len(CHANNELS))))
    with pytest.raises(ValueError, match="channels"):
        clf.fit(np.zeros((2, T, 3)), np.array(["a", "b"]))


def test_unknown_method_and_parameter_are_clear_errors():
    with pytest.raises(ValueError, match="unknown classifier 'nope'.*available"):
        classifiers.make("nope")
    with pytest.raises(ValueError, match="unknown parameter.*'epochz'"):
        classifiers.make("bai2019", epochz=3)


def test_corrupt_and_foreign_model_files_are_clear_errors(tmp_path):
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"\x00\x01 not a model at all" * 10)
    with pytest.raises(ValueError, match="not a terrain-gym model"):
        io.load(junk)
    from safetensors.numpy import save_file

    foreign = tmp_path / "foreign.safetensors"
    save_file({"w": np.zeros(3)}, str(foreign), metadata={"framework": "someone else"})
    with pytest.raises(ValueError, match="not a terrain-gym model"):
        io.load(foreign)
    clf, _, _ = fitted("rf-tdf")
    good = tmp_path / "good.safetensors"
    io.save(clf, good)
    cut = tmp_path / "cut.safetensors"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(ValueError, match="not a terrain-gym model"):
        io.load(cut)
    with pytest.raises(ValueError, match="no model file"):
        io.load(tmp_path / "missing.safetensors")
