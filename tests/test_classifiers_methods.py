"""Method-specific behaviour of bai2019 and sarcevic2023 beyond the generic suite."""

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
