"""HDF5 dataset round trip, windowing, and splits that never share a run."""

import numpy as np
import pytest

from classifiers.data import group_kfold, group_split, load_dataset, make_windows, write_dataset

CHANNELS = ["acc_x", "acc_y", "acc_z", "gyro_z"]
CLASSES = ["concrete", "grass", "sand"]


def runs(n_runs=6, T=400, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n_runs):
        terrain = np.repeat(rng.permutation(3), [T // 2, T // 4, T - T // 2 - T // 4])
        labels = rng.random((T, 4)).astype(np.float32)
        labels[::5, 1] = np.nan
        out.append({"sensors": rng.normal(size=(T, 4)).astype(np.float32), "terrain": terrain,
                    "labels": labels, "command": rng.normal(size=(T, 6)).astype(np.float32),
                    "attrs": {"run_id": f"r{i}", "speed": 0.5 + 0.1 * i, "seed": i,
                              "layout": "stripes", "motion": "straight", "robot": "rover"}})
    return out


META = {"sample_rate_hz": 400.0, "channels": CHANNELS, "classes": CLASSES, "robot": "rover",
        "software_version": "test"}


def test_hdf5_round_trip(tmp_path):
    path = tmp_path / "d.h5"
    rs = runs()
    write_dataset(path, rs, META)
    ds = load_dataset(path)
    assert ds.channels == tuple(CHANNELS) and ds.classes == tuple(CLASSES) and ds.rate == 400.0
    assert ds.meta["robot"] == "rover" and not list(tmp_path.glob("*.tmp"))
    for a, b in zip(rs, ds.runs, strict=True):
        for key in ("sensors", "terrain", "labels", "command"):
            np.testing.assert_array_equal(a[key], b[key])
        assert a["attrs"] == b["attrs"]


def test_bad_runs_and_files_are_clear_errors(tmp_path):
    bad = runs(1)
    bad[0]["terrain"] = bad[0]["terrain"] + 5
    with pytest.raises(ValueError, match="terrain"):
        write_dataset(tmp_path / "x.h5", bad, META)
    with pytest.raises(ValueError, match="meta needs 'classes'"):
        write_dataset(tmp_path / "x.h5", runs(1), {"sample_rate_hz": 1, "channels": CHANNELS})
    (tmp_path / "junk.h5").write_bytes(b"nope")
    with pytest.raises(ValueError, match="not a readable HDF5"):
        load_dataset(tmp_path / "junk.h5")


def test_windows_pure_resampled_and_split_by_run(tmp_path):
    write_dataset(tmp_path / "d.h5", runs(), META)
    ds = load_dataset(tmp_path / "d.h5")
    w = make_windows(ds, window_s=0.1, hop_s=0.05)
    assert w.X.shape[1:] == (40, 4) and len(w.y) == len(w.groups) == len(w.speeds)
    assert set(w.y) <= set(CLASSES) and w.labels.shape == (len(w.y), 4)
    mixed = make_windows(ds, 0.1, 0.05, pure=False)
    assert len(mixed.y) > len(w.y)  # windows across a terrain change are kept
    low = make_windows(ds, 0.1, 0.05, rate_hz=100.0, channels=["acc_z", "gyro_z"])
    assert low.X.shape[1:] == (10, 2)
    tr, te = group_split(w.groups, 0.34, random_state=1)
    assert not set(w.groups[tr]) & set(w.groups[te]) and len(tr) + len(te) == len(w.y)
    seen = []
    for tr, te in group_kfold(w.groups, 3):
        assert not set(w.groups[tr]) & set(w.groups[te])
        seen += list(set(w.groups[te]))
    assert sorted(seen) == sorted(set(w.groups))
    with pytest.raises(ValueError, match="n_splits"):
        next(group_kfold(w.groups, 50))
    with pytest.raises(ValueError, match="not in the dataset"):
        make_windows(ds, 0.1, 0.05, channels=["mag_x"])


def test_train_on_dataset_reports_on_held_out_runs(tmp_path):
    from classifiers.evaluate import train_on_dataset

    rs = runs(6)
    for r in rs:  # make terrain visible: vibration amplitude grows with the class index
        r["sensors"] = r["sensors"] * (1 + r["terrain"][:, None]).astype(np.float32)
    write_dataset(tmp_path / "d.h5", rs, META)
    clf, report = train_on_dataset("rf-tdf", tmp_path / "d.h5", 0.1, {"n_estimators": 20})
    assert not set(report["train_runs"]) & set(report["test_runs"])
    assert report["accuracy"] > 0.6 and len(report["confusion"]) == 3
    assert {"macro_f1", "ece", "per_class_accuracy", "latency_ms"} <= set(report)
