"""``terrain-env calibrate-sim``: the statistics on known signals, the distance, the fixed split,
the parameter bounds, the fitted materials in use, a tiny calibration end to end on a made-up
recording, and bad input refused before any simulation."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from terrain_env.experiments import calibrate as cal
from terrain_env.terrain.materials import ALL_MATERIAL_NAMES, MATERIALS, get_material

BOREALTC = Path(__file__).resolve().parents[2] / "shared" / "data" / "borealtc"
CHANNELS = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z", "curL", "curR", "velL",
            "velR")


def _signal(rate: float, seconds: float = 20.0, extra_hz: float | None = None) -> np.ndarray:
    """acc_x: a 10 Hz sine of amplitude 2 (variance 2); acc_z: gravity; gyro_z: a 40 Hz sine
    of amplitude 0.1 (variance 0.005); motors: 2 and 4 A, both sides -0.3 m/s."""
    t = np.arange(int(seconds * rate)) / rate
    x = np.zeros((len(t), len(CHANNELS)))
    x[:, CHANNELS.index("acc_x")] = 2.0 * np.sin(2 * np.pi * 10 * t)
    if extra_hz is not None:
        x[:, CHANNELS.index("acc_y")] = np.sin(2 * np.pi * extra_hz * t)
    x[:, CHANNELS.index("acc_z")] = 9.81
    x[:, CHANNELS.index("gyro_z")] = 0.1 * np.sin(2 * np.pi * 40 * t)
    x[:, 6:] = (2.0, 4.0, -0.3, -0.3)
    return x


def test_statistics_of_known_signals() -> None:
    s = cal.statistics(_signal(100.0), CHANNELS, 100.0)
    assert tuple(s) == cal.statistic_names(True)
    assert s["var_acc_x"] == pytest.approx(2.0, rel=0.01)
    assert s["var_acc_z"] == pytest.approx(0.0, abs=1e-9)  # a constant: gravity is removed
    assert s["var_gyro_z"] == pytest.approx(0.005, rel=0.05)
    assert s["band_acc_x_6_10"] + s["band_acc_x_10_15"] == pytest.approx(2.0, rel=0.03)
    assert s["band_acc_x_10_15"] > 1.0  # the sine's power in its band (10 Hz, its lower edge)
    assert max(s[f"band_acc_x_{b}"] for b in ("0_3", "15_20", "30_40", "40_50")) < 0.01
    assert max(s[f"band_acc_y_{b}"] for b in ("6_10", "10_15")) < 1e-9  # per axis: y is 0
    assert s["band_gyro_z_40_50"] + s["band_gyro_z_30_40"] == pytest.approx(0.005, rel=0.05)
    assert s["wheel_speed"] == pytest.approx(0.3) and s["motor_current"] == pytest.approx(3.0)
    imu_only = cal.statistics(_signal(100.0)[:, :6], CHANNELS[:6], 100.0)
    assert tuple(imu_only) == cal.statistic_names(False)


def test_a_faster_stream_is_resampled_to_the_real_rate() -> None:
    s = cal.statistics(_signal(400.0, extra_hz=120.0), CHANNELS, 400.0)
    assert s["var_acc_x"] == pytest.approx(2.0, rel=0.03)
    assert s["band_acc_x_6_10"] + s["band_acc_x_10_15"] == pytest.approx(2.0, rel=0.05)
    assert s["var_acc_y"] < 0.01  # 120 Hz lies above the 50 Hz Nyquist: filtered out
    with pytest.raises(ValueError, match="at least 2 s"):
        cal.statistics(_signal(100.0, seconds=1.5), CHANNELS, 100.0)
    with pytest.raises(ValueError, match="missing"):
        cal.statistics(_signal(100.0)[:, 1:], CHANNELS[1:], 100.0)


def test_only_the_stretches_where_the_robot_drives_are_measured() -> None:
    """A run that stands 3 s, drives 4 s, stands 2 s and drives 1 s: its statistics are those
    of the 4 s drive (the 1 s one is too short); a run that never drives has none."""
    rate = 100.0
    x = _signal(rate, seconds=10.0)
    speed = np.zeros(len(x))
    speed[300:700] = 0.3
    speed[900:] = 0.3
    x[:, CHANNELS.index("velL")] = x[:, CHANNELS.index("velR")] = speed
    x[speed == 0, CHANNELS.index("acc_x")] = 0.0  # standing: silent
    parts = cal.moving_stretches(x, CHANNELS, rate)
    assert len(parts) == 1 and abs(parts[0].start - 300) <= 50 and abs(parts[0].stop - 700) <= 50
    s = cal.moving_statistics(x, CHANNELS, rate)
    assert s == pytest.approx(cal.statistics(x[parts[0]], CHANNELS, rate), rel=1e-12)
    # the 1 s average takes a little of the stops at the edges
    assert s["wheel_speed"] == pytest.approx(0.3, rel=0.2) and s["var_acc_x"] > 1.0
    x[:, CHANNELS.index("velL")] = x[:, CHANNELS.index("velR")] = 0.0
    assert cal.moving_statistics(x, CHANNELS, rate) is None


def test_distance_is_zero_for_equal_vectors_and_grows_with_the_ratio() -> None:
    real = {"var_acc_x": 5.0, "var_gyro_x": 1e-4, "band_acc_x_0_3": 1.3, "motor_current": 5.0}
    assert cal.distance(real, real) == 0.0
    d = [cal.distance({k: v * f for k, v in real.items()}, real) for f in (1.5, 2.0, 4.0)]
    assert d[0] < d[1] < d[2] and d[1] == pytest.approx(math.log(2) ** 2)
    assert cal.distance({k: v / 2 for k, v in real.items()}, real) == pytest.approx(d[1])
    one = dict(real, var_acc_x=real["var_acc_x"] * 2)
    assert cal.distance(one, real) == pytest.approx(math.log(2) ** 2 / len(real))
    with pytest.raises(ValueError, match="no statistic in common"):
        cal.distance({"a": 1.0}, {"b": 1.0})


def test_the_split_is_fixed_disjoint_and_half_per_class() -> None:
    runs = {"ICE": [f"ICE/imu_{i:02d}" for i in range(13)],
            "SNOW": [f"SNOW/imu_{i:02d}" for i in range(8)]}
    a = cal.calibration_split(runs)
    b = cal.calibration_split({k: list(reversed(v)) for k, v in runs.items()})
    assert a == b
    for cls, ids in runs.items():
        c, e = a[cls]["calibration"], a[cls]["evaluation"]
        assert len(c) == len(ids) // 2 and not set(c) & set(e) and sorted(c + e) == ids
    assert a["ICE"]["calibration"] != runs["ICE"][:6]  # permuted, not the first half
    with pytest.raises(ValueError, match="at least 2"):
        cal.calibration_split({"ICE": ["ICE/imu_00"]})


def test_parameter_bounds_hold_the_catalogue_and_apply_round_trips() -> None:
    for name in ALL_MATERIAL_NAMES:
        m = get_material(name)
        for p in cal.parameter_space(m):
            assert p.low <= p.start <= p.high and p.low > 0, (name, p)
        fitted = cal.apply_params(m, cal.catalog_params(m))
        if m.surface == "hfield":
            assert (fitted.friction, fitted.solref, fitted.solimp, fitted.roughness_rms_m) == \
                (m.friction, m.solref, m.solimp, m.roughness_rms_m)
    ice = cal.apply_params(get_material("ice"), {"roughness_rms_m": 0.001})
    assert (ice.surface, ice.pattern, ice.roughness_rms_m) == ("hfield", "noise", 0.001)
    with pytest.raises(ValueError, match="unknown parameter"):
        cal.apply_params(get_material("ice"), {"stickiness": 1.0})


def test_a_robot_with_a_vibration_model_also_fits_the_grounds_impact() -> None:
    m = get_material("asphalt")
    assert "impact_excitation" not in cal.catalog_params(m)  # the Jackal: no vibration model
    space = {p.name: p for p in cal.parameter_space(m, impact=True)}
    p = space["impact_excitation"]
    assert (p.low, p.start, p.high, p.log) == pytest.approx(
        (m.impact_excitation / 3, m.impact_excitation, m.impact_excitation * 3, True))
    assert cal.apply_params(m, {"impact_excitation": 2.5}).impact_excitation == 2.5


def test_fitted_materials_replace_catalogue_names_inside_the_block(tmp_path) -> None:
    import gymnasium as gym

    import terrain_env  # noqa: F401

    base = get_material("asphalt")
    rough = cal.apply_params(base, {"roughness_rms_m": 0.004, "slide_friction": 0.5})
    path = tmp_path / "materials.json"
    path.write_text(json.dumps({"format": cal.FORMAT,
                                "materials": {"asphalt": cal.material_to_json(rough)}}))
    loaded = cal.load_calibrated(path)
    assert loaded["asphalt"] == rough
    layout = {"kind": "stripes", "materials": ["asphalt"], "length_m": 4.0}
    with cal.calibrated(path):
        assert get_material("asphalt") == rough
        env = gym.make("terrain_env/Rover-v0", robot="husky", layout=layout,
                       material_variation=0.0)  # varied, it would be drawn around ``rough``
        env.reset(seed=0)
        assert env.unwrapped.arena.materials[0] == rough
        env.close()
    assert get_material("asphalt") is base and MATERIALS["asphalt"] is base
    with pytest.raises(ValueError, match="not in the catalogue"):
        with cal.calibrated({"moon_dust": rough}):
            pass
    (tmp_path / "other.json").write_text("{}")
    with pytest.raises(ValueError, match="not a materials.json"):
        cal.load_calibrated(tmp_path / "other.json")


@pytest.fixture
def made_up_root(fake_borealtc) -> Path:
    return fake_borealtc({"ICE": 1.0, "ASPHALT": 1.0}, runs=3, seconds=6.0)


def test_a_tiny_calibration_writes_both_files_and_resumes(made_up_root, tmp_path, cli) -> None:
    out = tmp_path / "cal"
    base = ["calibrate-sim", "--robot", "husky", "--root", str(made_up_root), "--classes",
            "ICE", "--drives", "2", "--out", str(out)]
    code, stdout, err = cli([*base, "--trials", "2", "--seconds", "2"])
    assert code == 0, err
    doc = json.loads((out / "materials.json").read_text())
    r = doc["classes"]["ICE"]
    assert r["trials"] == 2 and r["speeds"] == [0.3] and r["material"] == "ice"
    assert r["distance_after"] <= r["distance_before"]
    assert len(r["split"]["calibration"]) == 1 and len(r["split"]["evaluation"]) == 2
    assert set(r["real"]) == set(cal.statistic_names(True)) and set(r["bounds"]) == set(
        r["params"])
    assert cal.load_calibrated(out / "materials.json")["ice"].name == "ice"
    md = (out / "calibration.md").read_text()
    assert "| ICE | ice | 1 of 1 / 2 |" in md and "| var_acc_x |" in md
    assert "ICE         ice         distance" in stdout and (out / "run.json").is_file()
    assert (out / "study-ICE.db").is_file()
    code, _, err = cli([*base, "--trials", "3", "--seconds", "2"])
    assert code == 0, err  # resumed: one more trial
    assert json.loads((out / "materials.json").read_text())["classes"]["ICE"]["trials"] == 3
    code, _, err = cli([*base, "--trials", "3", "--seconds", "3"])
    assert code == 2 and "holds a study with other settings (['seconds'" in err


@pytest.mark.parametrize(("change", "match"), [
    ({"root": "/no/such/root"}, "is not a directory"),
    ({"classes": ["MUD"]}, "unknown class 'MUD'"),
    ({"classes": ["SNOW"]}, "class 'SNOW' has no folder"),
    ({"mapping": "ICE=cheese"}, "unknown material 'cheese'"),
    ({"mapping": "ICE"}, "is not CLASS=material"),
    ({"mapping": "ICE=asphalt"}, "mapped from several classes"),
    ({"robot": "quadruped"}, "unknown robot 'quadruped'"),
    ({"dataset": "rugd"}, "unknown dataset 'rugd'"),
    ({"trials": 0}, "trials must be"),
    ({"seconds": 1.0}, "seconds must be in [2"),
])
def test_bad_input_is_refused_before_any_simulation(change, match, made_up_root, tmp_path,
                                                    monkeypatch) -> None:
    def never(*a, **k):
        raise AssertionError("simulated despite bad input")

    monkeypatch.setattr(cal, "simulate", never)
    kw = {"robot": "husky", "root": made_up_root, "dataset": "borealtc", "classes": None,
          "mapping": None, "trials": 2}
    kw.update(change)
    with pytest.raises(ValueError, match=match.replace("(", r"\(").replace("[", r"\[")):
        cal.calibrate(kw.pop("robot"), kw.pop("root"), tmp_path / "out", progress=False, **kw)
    assert not (tmp_path / "out").exists()


def test_bad_input_through_the_command_line(made_up_root, tmp_path, cli) -> None:
    code, _, err = cli(["calibrate-sim", "--root", str(made_up_root), "--mapping",
                         "SNOW=cheese", "--out", str(tmp_path / "o")])
    assert code == 2 and "unknown material 'cheese'" in err and "Traceback" not in err
    code, _, err = cli(["calibrate-sim", "--robot", "small", "--root", str(made_up_root),
                         "--out", str(tmp_path / "o")])
    assert code == 2 and "argument --robot: invalid choice: 'small'" in err


@pytest.mark.skipif(not BOREALTC.is_dir(), reason=f"BorealTC is not at {BOREALTC} (the "
                    "shared data set); the made-up recordings above cover the same code")
def test_borealtc_split_and_targets() -> None:
    from classifiers.borealtc import load_borealtc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        data = load_borealtc(BOREALTC, ["ASPHALT", "ICE"], with_motor=True, missing="skip")
    ids: dict[str, list[str]] = {c: [] for c in data.classes}
    for r in data.runs:
        ids[data.classes[int(r["terrain"][0])]].append(r["attrs"]["run_id"])
    split = cal.calibration_split(ids)
    assert split == cal.calibration_split(ids)
    for cls, v in split.items():
        assert len(v["calibration"]) == len(ids[cls]) // 2
    targets = cal.real_targets(data, split)
    for cls, t in targets.items():
        assert set(t["moving"]) <= set(split[cls]["calibration"]) and t["moving"]
        assert all(cal.MIN_SPEED <= v < 1.0 for v in t["speeds"])
        assert t["median"]["var_acc_x"] > 0.1 and t["median"]["motor_current"] > 1.0
