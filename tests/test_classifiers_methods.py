"""Method-specific behaviour of bai2019, sarcevic2023 and the SVMs beyond the generic suite."""

import numpy as np
import pytest

import classifiers

IMU = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z", "mag_x", "mag_y", "mag_z"]


def data(n=60, t=32, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, t, len(IMU)))
    X[: n // 2] *= 2.0
    return X, np.repeat(["grass", "sand"], [n // 2, n - n // 2])


FAST = {"hidden_sizes": (3,), "restarts": 1, "max_epochs": 3}


@pytest.mark.parametrize(("sensors", "features", "n_features"), [
    (None, "tdf", 5 * 3 + 9 * 3 + 5 * 3),  # acc and mag drop MAV, RMS, MAX, MIN
    (("gyro",), "tdf", 9 * 3),
    (("acc", "gyro"), "fdf", 7 * 6),
    (("acc",), "tdf+fdf", (5 + 7) * 3),
])
def test_sarcevic_feature_sets(sensors, features, n_features):
    X, y = data()
    clf = classifiers.make("sarcevic2023", sample_rate_hz=100.0, channels=IMU, sensors=sensors,
                           features=features, **FAST).fit(X, y)
    assert clf.mean_.shape == (n_features,) and len(clf.feature_names()) == n_features


def test_sarcevic_bad_options_and_rejection():
    X, y = data()
    with pytest.raises(ValueError, match="features must be one of"):
        classifiers.make("sarcevic2023", channels=IMU, features="wavelet").fit(X, y)
    with pytest.raises(ValueError, match="sensors must be"):
        classifiers.make("sarcevic2023", channels=IMU, sensors=("lidar",)).fit(X, y)
    with pytest.raises(ValueError, match=r"needs \['mag'\]"):
        classifiers.make("sarcevic2023", channels=IMU[:6], sensors=("mag",)).fit(X[:, :, :6], y)
    clf = classifiers.make("sarcevic2023", channels=IMU, reject_threshold=1.01, **FAST).fit(X, y)
    assert set(clf.predict(X)) == {"unknown"}
    assert set(clf.validation_scores_) == {"3"} and clf.hidden_ == 3


def test_bai_loss_curve_and_momentum():
    X, y = data(t=100)
    kw = {"sample_rate_hz": 100.0, "channels": IMU, "epochs": 6, "hidden": 5}
    with_m = classifiers.make("bai2019", **kw).fit(X, y)
    without = classifiers.make("bai2019", alpha=0.0, **kw).fit(X, y)
    assert with_m.loss_curve_.shape == (6,) and with_m.W1_.shape == (5, 300)
    assert not np.array_equal(with_m.loss_curve_, without.loss_curve_)
    batch = classifiers.make("bai2019", update="batch", **kw).fit(X, y)
    assert batch.loss_curve_[-1] < batch.loss_curve_[0]
    with pytest.raises(ValueError, match="update must be"):
        classifiers.make("bai2019", update="sgd", **kw).fit(X, y)
    with pytest.raises(ValueError, match=r"needs channels \['acc_q'\]"):
        classifiers.make("bai2019", axes=("acc_q",), channels=IMU).fit(X, y)


@pytest.mark.parametrize("method", ["svm-fft", "tdf-svm"])
def test_svm_loads_without_refitting_and_refits_when_it_cannot_trust_the_saved_svc(
        method, tmp_path, monkeypatch):
    from sklearn.svm import SVC

    from classifiers import io

    X, y = data(n=80)
    clf = classifiers.make(method, sample_rate_hz=100.0, channels=IMU).fit(X, y)
    want = clf.predict_proba(X)
    path = tmp_path / "svm.safetensors"
    io.save(clf, path)
    fit = SVC.fit

    def no_fit(*a, **k):
        raise AssertionError("refitted on load")

    monkeypatch.setattr(SVC, "fit", no_fit)
    np.testing.assert_array_equal(io.load(path).predict_proba(X), want)
    # another scikit-learn version saved it, or its probe no longer predicts alike: refit
    monkeypatch.setattr(SVC, "fit", fit)
    for change in ({"sklearn": "0.0"}, {"probe": (np.asarray(clf.svc_meta_["probe"]) + 0.1)
                                        .tolist()}):
        other = io.load(path)
        other.svc_meta_ = {**other.svc_meta_, **change}
        calls: list[int] = []
        monkeypatch.setattr(SVC, "fit", lambda self, *a, calls=calls, **k: calls.append(1) or
                            fit(self, *a, **k))
        other._after_load()
        assert calls == [1]
        np.testing.assert_array_equal(other.predict_proba(X), want)
        monkeypatch.setattr(SVC, "fit", fit)
