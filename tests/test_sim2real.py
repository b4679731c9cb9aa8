"""``terrain-env sim2real``: a tiny run of both transfers on a made-up BorealTC-like root writes
every file, the simulated stream looks like the real logs (channel order, 100 Hz, motor held at
the real rate), the real test set is the evaluation half only, and bad input is refused before
any simulation."""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from classifiers import io
from terrain_env.experiments import calibrate as cal
from terrain_env.experiments import sim2real as s2r
from terrain_env.terrain.materials import get_material

BOREALTC = Path(__file__).resolve().parents[2] / "shared" / "data" / "borealtc"


@pytest.fixture
def made_up_root(fake_borealtc) -> Path:
    return fake_borealtc({"ICE": 0.3, "ASPHALT": 2.0}, runs=4, seconds=4.0)


def test_a_tiny_run_writes_every_file_and_the_model_runs_in_the_loop(made_up_root, tmp_path,
                                                                      cli) -> None:
    out = tmp_path / "s2r"
    code, stdout, err = cli(["sim2real", "--robot", "husky", "--root", str(made_up_root),
                             "--methods", "svm-fft,rf-tdf", "--seconds", "2.5", "--speeds", "1",
                             "--runs-per-speed", "1", "--out", str(out)])
    assert code == 0, err
    methods, directions = ("svm-fft", "rf-tdf"), ("sim2real", "real2sim")
    for m in methods:
        for d in directions:
            assert (out / f"confusion_{m}_{d}.png").read_bytes()[:4] == b"\x89PNG"
    doc = json.loads((out / "sim2real.json").read_text())
    assert doc["classes"] == ["ASPHALT", "ICE"] and doc["mapping"] == {"ASPHALT": "asphalt",
                                                                       "ICE": "ice"}
    assert {(r["method"], r["direction"]) for r in doc["rows"]} == \
        {(m, d) for m in methods for d in s2r.DIRECTIONS}
    for r in doc["rows"]:
        assert 0 <= r["balanced_accuracy"] <= 1 and 0 <= r["accuracy"] <= 1
        assert sum(map(sum, r["confusion"])) == r["n_test"]
    # the real test set is the evaluation half, never the calibration half
    for h in doc["split"].values():
        assert len(h["calibration"]) == 2 and not set(h["calibration"]) & set(h["evaluation"])
    assert doc["real_windows"] == {"calibration": 96, "evaluation": 96}  # 4 runs x 24 each
    real_test = [r["n_test"] for r in doc["rows"] if r["direction"] == "sim2real"]
    assert real_test == [doc["real_windows"]["evaluation"]] * 2
    # the selection score reads the calibration half only
    cal_test = [r for r in doc["rows"] if r["direction"] == "sim2cal"]
    assert [r["n_test"] for r in cal_test] == [doc["real_windows"]["calibration"]] * 2
    assert {r["test"] for r in cal_test} == {"real calibration half"}
    assert doc["settings"]["train_seeds"] == [0, 1] and doc["settings"]["test_seeds"] == \
        [20000, 20001]
    assert doc["drive_speeds"] == {"ASPHALT": [0.3], "ICE": [0.3]}
    rows = list(csv.DictReader((out / "sim2real.csv").open()))
    assert len(rows) == 10 and {"balanced_accuracy", "recall_ICE", "recall_ASPHALT"} <= set(rows[0])
    md = (out / "sim2real.md").read_text()
    assert "| svm-fft |" in md and "| rf-tdf |" in md and "sim -> real" in md
    assert "| method | sim -> real | real -> sim |" in stdout and (out / "run.json").is_file()
    # the real-trained model carries its class map into the loop
    clf = io.load(out / "real_rf-tdf.safetensors")
    assert clf.class_map_ == {"ASPHALT": "asphalt", "ICE": "ice"}
    assert clf.sample_rate_hz == 100.0 and clf.window_samples_ == 170
    layout = {"kind": "stripes", "materials": ["ice", "asphalt"], "length_m": 3.0}
    env = gym.make("terrain_env/Rover-v0", robot="husky", layout=layout,
                   belief=str(out / "real_rf-tdf.safetensors"))
    from terrain_env.wrappers import find_belief

    assert find_belief(env).belief_classes == ("ice", "asphalt")
    env.close()


def test_a_simulated_drive_is_held_as_the_real_logs_are() -> None:
    job = ("husky", get_material("asphalt"), 0.3, 1.0, 0, s2r.IMU + s2r.MOTOR, 6.5, None, 1.0)
    res = s2r.drive(job)
    x = res["x"]
    assert x.shape == (100, 10) and x.dtype == np.float32  # 1 s at 100 Hz
    assert abs(float(np.median(x[:, 5])) - 9.81) < 1.0  # acc_z, sixth in the real order
    vel = x[20:, 8]  # velL, after the resampler's start
    steps = np.flatnonzero(np.diff(vel))
    assert len(steps) <= 8 and np.all(np.diff(steps) >= 14)  # held: a new value every ~15 rows
    held = s2r._hold(np.arange(20.0)[:, None], 100.0, 10.0)[:, 0]
    assert held.tolist() == [0.0] * 10 + [10.0] * 10


def test_replayed_drives_move_as_the_real_runs(made_up_root, tmp_path) -> None:
    """Replay: each real run's pieces are driven once, the calibration half's for training
    and the evaluation half's for the real-to-sim test, at the run's speed."""
    doc = s2r.sim2real("husky", made_up_root, tmp_path / "out", methods="rf-tdf",
                       classes=["ICE", "ASPHALT"], seconds=2.5, drives="replay",
                       log=lambda s: None)
    assert doc["settings"]["drives"] == "replay" and doc["settings"]["runs_per_speed"] == 1
    for side in ("train", "test"):  # 2 runs a class and half; 4 s runs: one piece of 2.5 s
        log = doc["drives"][side]
        assert sorted(d["class"] for d in log) == ["ASPHALT"] * 2 + ["ICE"] * 2
        assert all(d["speed"] == pytest.approx(0.3) and d["windows"] > 0 for d in log)
    assert doc["settings"]["train_seeds"] == [0, 3]
    assert doc["settings"]["test_seeds"] == [20000, 20003]
    assert "replayed in pieces of up to 2.5 s" in (tmp_path / "out" / "sim2real.md").read_text()


def test_a_replay_turns_as_logged() -> None:
    """The logged yaw rate is followed through the yaw-rate loop, turning on the spot too,
    on high-friction ground where a wheel-speed replay would barely turn."""
    from terrain_env.experiments.collect import record_replay

    for v, wz in ((0.3, 0.1), (0.0, 0.4)):
        rec = record_replay("asphalt", np.tile([v, wz], (300, 1)), 100.0, 0, "husky",
                            material_variation=0)
        ch, x = rec["_channels"], rec["sensors"][600:]  # after 1.5 s at 400 Hz
        assert float(np.mean(x[:, ch.index("gyro_z")])) == pytest.approx(wz, abs=0.03)
        speed = float(np.mean(x[:, ch.index("velL")] + x[:, ch.index("velR")]) / 2)
        assert speed == pytest.approx(v, abs=0.05)
        assert rec["attrs"]["motion"] == "replay" and rec["attrs"]["termination"] is None
    with pytest.raises(ValueError, match=r"motion must be a finite \[n >= 2, 2\] array"):
        record_replay("asphalt", np.zeros((5, 3)), 100.0, 0, "husky")


def test_methods_and_scores() -> None:
    methods = s2r.parse_methods("svm-fft, cnn1d", "imu")
    assert list(methods) == ["svm-fft", "cnn1d"] and methods["cnn1d"]["epochs"] == 15
    assert "motor_channels" in s2r.parse_methods(["rf-tdf"], "imu+motor")["rf-tdf"]
    y = np.array(["A", "A", "A", "B"])
    p = np.array([[0.1, 0.9], [0.2, 0.8], [0.3, 0.7], [0.4, 0.6]])  # model order B, A
    m = s2r.score(y, p, ["B", "A"], ["A", "B"])
    assert m["accuracy"] == 0.75 and m["balanced_accuracy"] == 0.5
    assert m["confusion"] == [[3, 0], [1, 0]]


def _fitted_materials(path: Path, robot: str = "husky", split: dict | None = None) -> Path:
    doc = {"format": cal.FORMAT, "robot": robot,
           "materials": {"ice": cal.material_to_json(get_material("ice"))},
           "split": {"classes": split or {}}}
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(("change", "match"), [
    ({"robot": "quadruped"}, "unknown robot 'quadruped'"),
    ({"dataset": "rugd"}, "unknown dataset 'rugd'"),
    ({"root": "/no/such/root"}, "is not a directory"),
    ({"root": "EMPTY"}, "no class to compare"),
    ({"root": "NO_PRO"}, "has no pro_N.csv"),
    ({"methods": "svm-fft,cheese"}, r"unknown method\(s\) \['cheese'\]"),
    ({"methods": "cnn1d-ml"}, "multi-label"),
    ({"mapping": "ICE=moon_dust"}, "unknown material 'moon_dust'"),
    ({"mapping": "ICE=asphalt"}, "mapped from several classes"),
    ({"classes": ["ICE"]}, "at least 2 classes"),
    ({"classes": ["ICE", "SNOW"]}, "class 'SNOW' has no folder"),
    ({"channels": "imu+mag"}, "channels must be one of"),
    ({"seconds": 1.0}, "seconds must be in"),
    ({"runs": 0}, "runs per speed must be"),
    ({"drives": "teleport"}, r"drives must be one of \[.lane., .replay.\]"),
    ({"variation": 4.0}, "variation must be"),
    ({"min_speed": -0.1}, "min_speed must be"),
    ({"train_seed0": 9999}, r"training drive seeds 9999..10000 leave the train block"),
    ({"materials": "/no/such.json"}, "no such file"),
    ({"materials": "JACKAL"}, "fitted for the 'jackal'"),
    ({"materials": "OTHER_SPLIT"}, "its calibration split of ICE differs"),
])
def test_bad_input_is_refused_before_any_simulation(change, match, made_up_root, tmp_path,
                                                    monkeypatch) -> None:
    def never(*a, **k):
        raise AssertionError("simulated despite bad input")

    monkeypatch.setattr(s2r, "drive", never)
    (tmp_path / "empty").mkdir()
    no_pro = tmp_path / "no_pro"
    for cls in ("ICE", "ASPHALT"):
        (no_pro / cls).mkdir(parents=True)
        (no_pro / cls / "imu_00.csv").write_text("time,wx,wy,wz,ax,ay,az\n")
    named = {"EMPTY": tmp_path / "empty", "NO_PRO": no_pro,
             "JACKAL": _fitted_materials(tmp_path / "j.json", "jackal"),
             "OTHER_SPLIT": _fitted_materials(tmp_path / "o.json", split={
                 "ICE": {"calibration": ["ICE/imu_09"], "evaluation": ["ICE/imu_08"]}})}
    kw = {"robot": "husky", "root": made_up_root, "dataset": "borealtc", "methods": "rf-tdf",
          "seconds": 2.5, "speeds": 1, "runs": 1}
    kw.update({k: named.get(v, v) if isinstance(v, str) else v for k, v in change.items()})
    with warnings.catch_warnings(), pytest.raises(ValueError, match=match):
        warnings.simplefilter("ignore")
        s2r.sim2real(out=tmp_path / "out", **kw)
    assert not (tmp_path / "out" / "sim2real.md").exists()


def _first_drive(root, tmp_path, monkeypatch, materials, **kw) -> tuple:
    """The job of the first simulated drive of a sim2real with ``materials`` (stopped there)."""
    seen = []

    def stop(job):
        seen.append(job)
        raise RuntimeError("stop after the first drive")

    monkeypatch.setattr(s2r, "drive", stop)
    with pytest.raises(RuntimeError, match="stop after"):
        s2r.sim2real("husky", root, tmp_path / "out", methods="rf-tdf",
                     classes=["ICE", "ASPHALT"], materials=materials, seconds=2.5, speeds=1,
                     runs=1, log=lambda s: None, **kw)
    assert len(seen) == 1
    return seen[0]


def test_fitted_materials_are_the_ones_driven(made_up_root, tmp_path, monkeypatch) -> None:
    rough = cal.apply_params(get_material("ice"), {"roughness_rms_m": 0.002})
    path = tmp_path / "materials.json"
    path.write_text(json.dumps({"format": cal.FORMAT, "robot": "husky",
                                "materials": {"ice": cal.material_to_json(rough)}}))
    assert _first_drive(made_up_root, tmp_path, monkeypatch, path)[1] == rough


def test_a_fitted_vibration_model_is_the_one_driven(made_up_root, tmp_path, monkeypatch) -> None:
    from terrain_env.robots.rover.vibration import ChassisVibration

    vib = ChassisVibration(mount_freq_xy_hz=21.0)
    path = tmp_path / "materials.json"
    path.write_text(json.dumps({"format": cal.FORMAT, "robot": "husky", "materials": {},
                                "vibration": vib.to_dict()}))
    assert _first_drive(made_up_root, tmp_path, monkeypatch, path)[-2] == vib
    path.write_text(json.dumps({"format": cal.FORMAT, "robot": "husky", "materials": {},
                                "vibration": {**vib.to_dict(), "damping_ratio": 9.0}}))
    with pytest.raises(ValueError, match="vibration entry does not load .*damping_ratio"):
        s2r.check_sim2real("husky", "borealtc", made_up_root, "rf-tdf", materials=path)


def test_drives_vary_as_asked(made_up_root, tmp_path, monkeypatch) -> None:
    """The drives get the env's realistic variation unless told otherwise; with it, two seeds
    on one ground differ in their draws, without it they drive the material as it is."""
    assert _first_drive(made_up_root, tmp_path, monkeypatch, None)[-1] == 1.0
    assert _first_drive(made_up_root, tmp_path, monkeypatch, None, variation=0)[-1] == 0.0
    monkeypatch.undo()  # the real drives
    job = ("husky", get_material("ice"), 0.3, 1.0, 0, s2r.IMU, 6.5, None)
    a, b, c = (s2r.drive(job + (v,))["x"] for v in (1.0, 1.0, 0.0))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.skipif(not BOREALTC.is_dir(), reason="BorealTC is not at ../shared/data/borealtc")
def test_on_borealtc_the_split_is_calibrate_sims_and_the_speeds_are_real() -> None:
    plan = s2r.check_sim2real("husky", "borealtc", BOREALTC, "rf-tdf")
    assert plan.classes == list(cal.DEFAULT_MAPPING) and plan.mapping == cal.DEFAULT_MAPPING
    data, split, speeds, top, motor_rate = s2r.load_real(plan)
    assert motor_rate == pytest.approx(6.5, abs=0.1) and top == 1.0
    for c in plan.classes:
        h = split[c]
        assert h == cal.calibration_split({c: h["calibration"] + h["evaluation"]})[c]
        assert not set(h["calibration"]) & set(h["evaluation"])
        assert all(cal.MIN_SPEED <= v < 1.0 for v in speeds[c])


def test_the_motion_only_control_replays_every_class_on_one_ground(made_up_root,
                                                                  run_example) -> None:
    out = run_example("motion_only", [str(made_up_root), "--methods", "rf-tdf", "--seconds",
                                      "2.5"])
    assert "4 replays of the calibration half on asphalt" in out
    assert "4 replays of the evaluation half on asphalt" in out
    assert "| method | direction | balanced | ASPHALT | ICE |" in out
    assert "| rf-tdf | sim -> real |" in out and "| rf-tdf | real -> sim |" in out
    assert "chance: 50.0 %" in out


@pytest.mark.skipif(not BOREALTC.is_dir(), reason="BorealTC is not at ../shared/data/borealtc")
def test_the_standstill_table_reads_real_and_simulated_rest(run_example) -> None:
    out = run_example("standstill_noise", [str(BOREALTC)])
    rows = [line for line in out.splitlines() if line.startswith("| real") or
            line.startswith("| sim")]
    assert len(rows) == 4 and "real stretches standing still" in out
    table = {}
    for r in rows:  # six axes, each "std / median step"
        cells = [c.strip() for c in r.strip("| ").split("|")]
        assert len(cells) == 7
        table[cells[0]] = np.array([[float(v) for v in c.split(" / ")] for c in cells[1:]])
        assert (table[cells[0]][:, 0] > 0).all() and (table[cells[0]][:, 1] >= 0).all()
    real = next(v for k, v in table.items() if k.startswith("real"))
    sim = table["sim, as the env streams it"]
    # the Husky's IMU noise is fitted at rest: each axis's step within 1.5x of the real one
    # (the standing sim without white noise does not step: its quantisation holds it still)
    assert (real > 0).all() and (sim[:, 1] / real[:, 1] < 1.5).all() and (
        sim[:, 1] / real[:, 1] > 1 / 1.5).all()


def test_the_feature_table_of_a_real_trained_forest(made_up_root, run_example) -> None:
    out = run_example("real_model_features", [str(made_up_root), "--top", "3"])
    rows = [r for r in out.splitlines() if r.startswith("| ") and ":" in r.split(" | ")[0]]
    assert len(rows) == 3 and all(len(r.split(" | ")) == 4 for r in rows)
    assert "The model's calls on the simulated drives: ASPHALT:" in out


def test_standing_windows_are_left_out_of_both_sides(made_up_root, tmp_path) -> None:
    """``min_speed``: a real run that stands for its first half gives only its moving
    windows; without wheel speeds that is an error naming them; a simulated drive's windows
    are kept by its own wheel speed."""
    from types import SimpleNamespace

    T, W, H = 400, 170, 10
    x = np.zeros((T, 8), np.float32)
    x[200:, 6:8] = 0.3  # velL, velR: standing, then 0.3 m/s
    data = SimpleNamespace(channels=("a", "b", "c", "d", "e", "f", "velL", "velR"),
                           runs=[{"attrs": {"run_id": "ICE/imu_00"}, "sensors": x}])
    split = {"ICE": {"calibration": ["ICE/imu_00"], "evaluation": []}}
    X_all, _, _ = s2r.real_set(data, split, "calibration", list(range(6)), W, H)
    X_moving, y, used = s2r.real_set(data, split, "calibration", list(range(6)), W, H, 0.05)
    speeds = s2r.window_speeds(np.abs(x[:, 6] + x[:, 7]) / 2, W, H)
    assert len(X_all) == 24 and len(X_moving) == int(np.sum(speeds >= 0.05)) == 18
    assert list(y) == ["ICE"] * 18 and used == ["ICE/imu_00"]
    assert s2r._standing_share(data, split, "calibration", W, H, 0.05, y) == \
        {"ICE": 0.25}  # the 6 windows wholly or mostly standing
    imu_only = SimpleNamespace(channels=data.channels[:6], runs=data.runs)
    with pytest.raises(ValueError, match=r"min_speed=0.05 needs the wheel speeds velL, velR"):
        s2r.real_set(imu_only, split, "calibration", list(range(6)), W, H, 0.05)
    with pytest.raises(ValueError, match="no window of the calibration half's runs moves"):
        s2r.real_set(data, split, "calibration", list(range(6)), W, H, 1.0)
    doc = s2r.sim2real("husky", made_up_root, tmp_path / "out", methods="rf-tdf",
                       classes=["ICE", "ASPHALT"], seconds=2.5, speeds=1, runs=1,
                       min_speed=0.05, log=lambda s: None)
    assert doc["settings"]["min_speed"] == 0.05
    assert doc["real_windows_left_out"] == {"calibration": {"ASPHALT": 0.0, "ICE": 0.0},
                                            "evaluation": {"ASPHALT": 0.0, "ICE": 0.0}}
    assert "Only windows of a moving robot (mean wheel speed >= 0.05 m/s)" in \
        (tmp_path / "out" / "sim2real.md").read_text()
    # simulated: a drive that stops half-way keeps its moving windows, one that never
    # moves is an error naming its class
    plan = SimpleNamespace(mapping={"ICE": "ice", "ASPHALT": "asphalt"}, min_speed=0.05,
                           classes=["ICE", "ASPHALT"])
    jobs = [("husky", get_material(m), 0.3, 4.0, k, s2r.IMU, 6.5, None, 0.0)
            for k, m in enumerate(("ice", "asphalt"))]
    speed = np.r_[np.full(200, 0.3), np.zeros(200)].astype(np.float32)
    res = [{"x": np.zeros((T, 6), np.float32), "speed": s, "termination": None}
           for s in (speed, np.full(T, 0.3, np.float32))]
    Xs, ys, log = s2r._sim_set(jobs, res, plan, W, H)
    assert [d["windows"] for d in log] == [int(np.sum(s2r.window_speeds(speed, W, H) >= 0.05)),
                                           24] and len(Xs) == len(ys) == sum(
        d["windows"] for d in log)
    res[0]["speed"] = np.zeros(T, np.float32)
    with pytest.raises(ValueError, match=r"no simulated drive of \['ICE'\] .* moving at 0.05"):
        s2r._sim_set(jobs, res, plan, W, H)


def test_another_set_of_training_drives(made_up_root, tmp_path, monkeypatch) -> None:
    """``train_seed0`` moves the training drives within the train block; the test drives stay
    on the report block."""
    job = _first_drive(made_up_root, tmp_path, monkeypatch, None, train_seed0=1000)
    assert job[4] == 1000
    assert _first_drive(made_up_root, tmp_path / "b", monkeypatch, None)[4] == 0


def test_the_drive_seed_through_the_command_line(made_up_root, tmp_path, cli) -> None:
    code, _, err = cli(["sim2real", "--robot", "husky", "--root", str(made_up_root),
                        "--methods", "rf-tdf", "--seconds", "2.5", "--speeds", "1",
                        "--runs-per-speed", "1", "--drive-seed", "9999",
                        "--out", str(tmp_path / "o")])
    assert code == 2 and "training drive seeds 9999..10000 leave the train block" in err
    assert not (tmp_path / "o" / "sim2real.md").exists()


@pytest.mark.skipif(not BOREALTC.is_dir(), reason="BorealTC is not at ../shared/data/borealtc")
def test_the_window_level_tables_cover_every_class_and_axis(run_example) -> None:
    out = run_example("husky_window_levels", [str(BOREALTC), "--seconds", "2.5"])
    for title in ("## Levels", "## A real-trained logistic regression",
                  "## Where the band power differs", "## Where the level comes from"):
        assert title in out
    classes = ("ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW")
    diffs = [line for line in out.splitlines() if "| sim - real |" in line]
    assert [line.split("|")[1].strip() for line in diffs] == list(classes)
    for line in diffs:  # six axes, each a finite signed number
        cells = [c.strip() for c in line.strip("| ").split("|")][2:]
        assert len(cells) == 6 and all(np.isfinite(float(c)) for c in cells)
    # one row per class and axis in the band table, four simulations per class after it
    assert sum(line.startswith("| SNOW | gyro_") for line in out.splitlines()) == 3
    assert out.count("| no vibration model |") == len(classes)
