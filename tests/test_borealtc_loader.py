"""``classifiers.borealtc`` on made-up trees in BorealTC's layout (no real data needed)."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from classifiers import borealtc
from classifiers.features.motor import MOTOR_BASE

IMU_HEADER = ["time", "wx", "wy", "wz", "ax", "ay", "az"]
PRO_HEADER = ["time", "curL", "curR", "velL", "velR"]


def write_csv(path: Path, header: list[str], rows: np.ndarray, order: list[int] | None = None):
    """One CSV (gzip if the name ends in .gz), columns in ``order`` (default: as given)."""
    order = list(range(len(header))) if order is None else order
    opener = gzip.open if path.name.endswith(".gz") else open
    with opener(path, "wt") as f:
        f.write(",".join(header[i] for i in order) + "\n")
        np.savetxt(f, rows[:, order], delimiter=",", fmt="%.6f")


def imu_rows(n: int, rate: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([np.arange(n) / rate, rng.normal(size=(n, 6))])


def pro_rows(duration_s: float, rate: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration_s * rate) + 1) / rate
    return np.column_stack([t, rng.uniform(0, 10, size=(len(t), 2)), rng.normal(size=(len(t), 2))])


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """Two classes at 50 Hz IMU / 10 Hz motor, shuffled columns, one run missing its pro file."""
    rng = np.random.default_rng(0)
    for c, cls in enumerate(("GRAVEL", "MUD")):
        (tmp_path / cls).mkdir()
        for run in range(3):
            imu = imu_rows(400, 50.0, 10 * c + run)
            write_csv(tmp_path / cls / f"imu_{run:02d}.csv.gz", IMU_HEADER, imu,
                      list(rng.permutation(7)))
            if (cls, run) != ("MUD", 2):
                pro = pro_rows(8.0, 10.0, 100 + 10 * c + run)
                write_csv(tmp_path / cls / f"pro_{run:02d}.csv", PRO_HEADER, pro,
                          list(rng.permutation(5)))
    (tmp_path / "README.md").write_text("not a class")
    return tmp_path


def test_shuffled_columns_other_rates_and_a_missing_pro_file(tree: Path):
    imu_only = borealtc.load_borealtc(tree)
    assert imu_only.classes == ("GRAVEL", "MUD") and imu_only.sample_rate_hz == 50.0
    assert imu_only.channels == borealtc.CHANNELS and len(imu_only.runs) == 6
    # columns by name: the loaded gyro_x is the written wx, whatever its position in the file
    np.testing.assert_allclose(imu_only.runs[0]["sensors"][:, 0], imu_rows(400, 50.0, 0)[:, 1],
                               atol=1e-6)
    with pytest.raises(ValueError, match=r"MUD/imu_02\.csv\.gz has no pro_02"):
        borealtc.load_borealtc(tree, with_motor=True)
    with pytest.warns(UserWarning, match="imu_02"):
        data = borealtc.load_borealtc(tree, with_motor=True, missing="skip")
    assert data.channels == borealtc.CHANNELS + MOTOR_BASE and len(data.runs) == 5
    assert data.meta["motor_rate_hz"] == [10.0] and len(data.meta["skipped"]) == 1
    assert [r["attrs"]["run_id"] for r in data.runs][-1] == "MUD/imu_01"
    only = borealtc.load_borealtc(tree, classes=["MUD"])
    assert only.classes == ("MUD",) and len(only.runs) == 3


def test_motor_readings_are_held_on_the_imu_clock(tree: Path):
    data = borealtc.load_borealtc(tree, classes=["GRAVEL"], with_motor=True)
    pro = pro_rows(8.0, 10.0, 100)
    x = data.runs[0]["sensors"]
    t = np.arange(len(x)) / 50.0
    j = np.searchsorted(pro[:, 0], t + 1e-9, side="right") - 1  # latest reading at or before t
    np.testing.assert_allclose(x[:, 6:], pro[j, 1:], atol=1e-5)


def test_a_step_lands_in_the_same_window_of_both_streams(tmp_path: Path):
    """A step at a motor reading's time (20 / 6.5 s) in the IMU (100 Hz) and in the motor stream
    (6.5 Hz) shows up in the same windows, at the same sample: the windows cover the same
    seconds of both streams."""
    t_step = 20 / 6.5
    for cls in ("A", "B"):
        (tmp_path / cls).mkdir()
        for run in range(2):
            imu = imu_rows(1000, 100.0, run)
            imu[:, 1:] = 0.0
            imu[imu[:, 0] >= t_step, 1] = 1.0  # wx
            pro = pro_rows(10.0, 6.5, run)
            pro[:, 1:] = 0.0
            pro[20:, 1] = 5.0  # curL from the reading at t_step on
            write_csv(tmp_path / cls / f"imu_{run}.csv", IMU_HEADER, imu)
            write_csv(tmp_path / cls / f"pro_{run}.csv", PRO_HEADER, pro)
    data = borealtc.load_borealtc(tmp_path, with_motor=True)
    X = next(borealtc.folds(data, "run", window_s=1.0, hop_s=0.1, n_splits=2))[0]
    imu_jump = np.diff(X[:, :, 0], axis=1) > 0.5
    motor_jump = np.diff(X[:, :, 6], axis=1) > 2.5
    assert 5 <= imu_jump.any(axis=1).sum()  # several windows hold the step
    np.testing.assert_array_equal(imu_jump, motor_jump)  # same windows, same sample


def test_bad_headers_rates_and_folders_name_the_file(tmp_path: Path):
    (tmp_path / "A").mkdir()
    write_csv(tmp_path / "A" / "imu_0.csv", ["time", "wx", "wy", "wz", "ax", "ay", "accz"],
              imu_rows(50, 100.0, 0))
    with pytest.raises(ValueError, match=r"imu_0\.csv.*no column for \['acc_z'\]"):
        borealtc.load_borealtc(tmp_path)
    irregular = imu_rows(50, 100.0, 0)
    irregular[20:, 0] += 0.5  # a half-second jump
    write_csv(tmp_path / "A" / "imu_0.csv", IMU_HEADER, irregular)
    with pytest.raises(ValueError, match=r"imu_0\.csv: irregular sampling"):
        borealtc.load_borealtc(tmp_path)
    backwards = imu_rows(50, 100.0, 0)
    backwards[10, 0] = backwards[9, 0]
    write_csv(tmp_path / "A" / "imu_0.csv", IMU_HEADER, backwards)
    with pytest.raises(ValueError, match=r"imu_0\.csv: time does not increase"):
        borealtc.load_borealtc(tmp_path)
    write_csv(tmp_path / "A" / "imu_0.csv", IMU_HEADER, imu_rows(2, 100.0, 0))
    with pytest.raises(ValueError, match=r"imu_0\.csv: cannot infer a rate"):
        borealtc.load_borealtc(tmp_path)
    write_csv(tmp_path / "A" / "imu_0.csv", IMU_HEADER, imu_rows(50, 100.0, 0))
    write_csv(tmp_path / "A" / "pro_0.csv", ["time", "curL", "curR", "velL", "speedR"],
              pro_rows(0.5, 10.0, 0))
    with pytest.raises(ValueError, match=r"pro_0\.csv.*no column for \['velR'\]"):
        borealtc.load_borealtc(tmp_path, with_motor=True)
    (tmp_path / "EMPTY").mkdir()
    with pytest.raises(ValueError, match=r"EMPTY has no runs"):
        borealtc.load_borealtc(tmp_path)
    with pytest.raises(ValueError, match=r"classes \['SNOW'\] have no folder"):
        borealtc.load_borealtc(tmp_path, classes=["SNOW"])


def test_misaligned_streams_and_two_imu_rates_are_named(tmp_path: Path):
    (tmp_path / "A").mkdir()
    write_csv(tmp_path / "A" / "imu_0.csv", IMU_HEADER, imu_rows(1000, 100.0, 0))
    write_csv(tmp_path / "A" / "pro_0.csv", PRO_HEADER, pro_rows(5.0, 10.0, 0))  # 5 s of 10
    with pytest.raises(ValueError, match=r"imu_0\.csv spans .* pro_0\.csv .*align_tol_s"):
        borealtc.load_borealtc(tmp_path, with_motor=True)
    with pytest.warns(UserWarning, match="skipping"):
        with pytest.raises(ValueError, match="no complete run"):
            borealtc.load_borealtc(tmp_path, with_motor=True, missing="skip")
    write_csv(tmp_path / "A" / "imu_1.csv", IMU_HEADER, imu_rows(1000, 200.0, 0))
    with pytest.raises(ValueError, match=r"imu_1\.csv: IMU at 200.0 Hz but .*imu_0\.csv at 100"):
        borealtc.load_borealtc(tmp_path)
    with pytest.raises(ValueError, match="missing must be one of"):
        borealtc.load_borealtc(tmp_path, missing="ignore")


def test_cli_evaluates_a_tree_in_the_layout(tree: Path, tmp_path: Path, capsys):
    from classifiers import evaluate
    from terrain_env.cli import evaluate as cli_evaluate
    from terrain_env.cli import main

    assert cli_evaluate.DATASET_PROTOCOLS == borealtc.PROTOCOLS
    assert cli_evaluate.CHANNEL_SETS == evaluate.CHANNEL_SETS
    out = tmp_path / "rows.json"
    with pytest.warns(UserWarning, match="imu_02"):
        main(["evaluate", "--dataset", "borealtc", "--root", str(tree), "--protocol", "run",
              "--channels", "imu", "imu+motor", "--methods", "rf-tdf", "--hop-s", "0.5",
              "--folds", "2", "--out", str(out)])
    table = capsys.readouterr().out
    assert "| rf-tdf | run | imu |" in table and "| rf-tdf | run | imu+motor |" in table
    assert "93.96" in table  # the paper's figure beside
    assert "| rf-tdf | " in table.split("IMU against IMU + motor")[1]
    import json

    rows = json.loads(out.read_text())
    assert [r["channels"] for r in rows] == ["imu", "imu+motor"]
    assert rows[1]["skipped"] and 0 <= rows[1]["accuracy"] <= 1
    data = borealtc.load_borealtc(tree)
    with pytest.raises(ValueError, match=r"5 folds need at least 5 runs .*'GRAVEL': 3"):
        next(borealtc.folds(data, "run"))


def test_fold_counts_are_bounded(tree: Path, capsys):
    from terrain_env.cli import main

    data = borealtc.load_borealtc(tree)
    for bad in (1, 0, 2.5, True):
        with pytest.raises(ValueError, match=rf"n_splits must be an integer >= 2.*{bad!r}"):
            next(borealtc.folds(data, "run", n_splits=bad))
    for flag, value in (("--folds", "1"), ("--max-folds", "0"), ("--folds", "101")):
        with pytest.raises(SystemExit):
            main(["evaluate", "--dataset", "borealtc", "--root", str(tree), flag, value])
        assert f"argument {flag}" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--dataset", "borealtc", "--root", str(tree), "--folds", "2",
              "--max-folds", "3"])
    assert "--max-folds 3 is more than --folds 2" in capsys.readouterr().err
