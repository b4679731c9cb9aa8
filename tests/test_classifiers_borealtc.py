"""BorealTC loader and protocols on the real data (skipped when the data is absent)."""

from pathlib import Path

import numpy as np
import pytest

from classifiers import borealtc
from classifiers.evaluate import evaluate_borealtc, metrics

ROOT = Path(__file__).parents[1].parent / "shared/data/borealtc"
pytestmark = pytest.mark.skipif(not ROOT.is_dir(), reason=f"BorealTC data not found at {ROOT}")


@pytest.fixture(scope="module")
def small():
    with pytest.warns(UserWarning, match="MIXED"):  # pro files without their imu: skipped
        return borealtc.load_borealtc(ROOT, max_runs_per_class=2, missing="skip")


def test_real_tree_names_its_lone_pro_files_and_pairs_the_rest():
    with pytest.raises(ValueError, match=r"FLOORING/pro_04\.csv\.gz has no imu_04"):
        borealtc.load_borealtc(ROOT)
    with pytest.warns(UserWarning):
        data = borealtc.load_borealtc(ROOT, classes=["ICE"], with_motor=True, missing="skip")
    assert data.channels[6:] == ("curL", "curR", "velL", "velR")
    assert data.meta["motor_rate_hz"] == [6.5] and data.sample_rate_hz == 100.0
    cur = np.concatenate([r["sensors"][:, 6:8] for r in data.runs])
    assert cur.min() >= 0 and 3 < cur.max() < 40  # amperes, magnitudes


def test_loader_maps_channels_and_classes(small):
    assert small.channels == ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")
    assert small.classes == borealtc.CLASSES and len(small.runs) == 10
    acc_z = np.concatenate([r["sensors"][:, 5] for r in small.runs])
    assert 9.0 < acc_z.mean() < 10.5  # gravity on acc_z, in m/s^2


def test_run_protocol_never_shares_runs_and_block_protocol_does(small):
    shared = {}
    for p in ("run", "block"):
        shared[p] = [set(f[4]) & set(f[5]) for f in
                     borealtc.folds(small, p, n_splits=2, return_groups=True)]
    assert all(not s for s in shared["run"])
    assert any(s for s in shared["block"])  # the paper's protocol leaks runs across folds
    with pytest.raises(ValueError, match="protocol"):
        next(borealtc.folds(small, "window"))


def test_quick_evaluation_beats_chance(small):
    for channels in ("imu", "imu+motor"):
        rows = evaluate_borealtc(ROOT, {"tdf-svm": {"max_train_windows": 1500}}, "block",
                                 channels=channels, max_runs_per_class=2, max_folds=1, hop_s=0.5)
        assert rows[0]["accuracy"] > 0.5 and rows[0]["channels"] == channels  # chance is 0.2


def test_metrics_by_hand():
    m = metrics(np.array(["a", "a", "b"]), np.array([[0.9, 0.1], [0.4, 0.6], [0.2, 0.8]]),
                ["a", "b"])
    assert m["accuracy"] == pytest.approx(2 / 3)
    assert m["confusion"] == [[1, 1], [0, 1]]
    assert m["per_class_accuracy"] == {"a": 0.5, "b": 1.0}
    assert m["macro_f1"] == pytest.approx((2 / 3 + 2 / 3) / 2)
