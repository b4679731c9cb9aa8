"""``terrain-env evaluate``'s uncertainty reports: calibration metrics and the reliability diagram
of a saved model, and the open-set and calibration protocols of named methods on a made-up tree
in BorealTC's layout and on a made-up simulated (HDF5) dataset; bad input is one clear error."""

from __future__ import annotations

import gzip
import inspect
import json
from pathlib import Path

import numpy as np
import pytest

from terrain_env.cli import main

IMU_HEADER = ["time", "wx", "wy", "wz", "ax", "ay", "az"]
RATE = 50.0
#: per class: vibration frequency (Hz) and amplitude, so every class is told apart
SIGNALS = {"ASPHALT": (3.0, 0.3), "GRAVEL": (9.0, 1.0), "SNOW": (17.0, 2.5)}
FAST = '{"rf-tdf": {"n_estimators": 10}, ' \
       '"sarcevic2023": {"hidden_sizes": [5], "restarts": 1, "max_epochs": 10}}'


def _vibration(n: int, rate: float, freq: float, amp: float, rng) -> np.ndarray:
    t = np.arange(n) / rate
    return amp * np.sin(2 * np.pi * freq * t[:, None] + rng.uniform(0, 6.3, 6)) + \
        0.3 * rng.standard_normal((n, 6))


def write_tree(root: Path, classes: dict[str, tuple[float, float]] = SIGNALS,
               runs: int = 3, seconds: float = 8.0) -> Path:
    """``<root>/<CLASS>/imu_NN.csv.gz`` at 50 Hz, one vibration per class."""
    rng = np.random.default_rng(0)
    n = int(seconds * RATE)
    for cls, (freq, amp) in classes.items():
        (root / cls).mkdir(parents=True)
        for r in range(runs):
            rows = np.column_stack([np.arange(n) / RATE, _vibration(n, RATE, freq, amp, rng)])
            with gzip.open(root / cls / f"imu_{r:02d}.csv.gz", "wt") as f:
                f.write(",".join(IMU_HEADER) + "\n")
                np.savetxt(f, rows, delimiter=",", fmt="%.6f")
    return root


def write_h5(path: Path, n_runs: int = 4, rate: float = 400.0, segment_s: float = 3.0) -> Path:
    """A simulated-style dataset: every run crosses the three terrains (``segment_s`` each)."""
    from classifiers.data import write_dataset

    rng = np.random.default_rng(1)
    seg = int(segment_s * rate)
    runs = []
    for i in range(n_runs):
        order = rng.permutation(3)
        x = np.concatenate([_vibration(seg, rate, *list(SIGNALS.values())[k], rng)
                            for k in order])[:, :4]
        runs.append({"sensors": x.astype(np.float32), "terrain": np.repeat(order, seg),
                     "attrs": {"run_id": i, "speed": 1.0, "seed": i, "layout": "stripes",
                               "motion": "straight", "robot": "rover"}})
    write_dataset(path, runs, {"sample_rate_hz": rate, "classes": ["concrete", "grass", "sand"],
                               "channels": ["acc_x", "acc_y", "acc_z", "gyro_z"],
                               "robot": "rover", "software_version": "test"})
    return path


def _error(argv: list[str], capsys) -> str:
    """The one error line of a refused command (status 2)."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if "error:" in ln]
    assert len(lines) == 1, err
    return lines[0]


def _table_rows(text: str, method: str) -> list[list[str]]:
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in text.splitlines()
            if ln.startswith(f"| {method} |")]


def test_open_set_and_calibration_on_a_tree_in_borealtc_layout(tmp_path, capsys) -> None:
    root, out = write_tree(tmp_path / "tree"), tmp_path / "r.json"
    main(["evaluate", "--dataset", "borealtc", "--root", str(root), "--open-set",
          "--calibration", "temperature", "--methods", "rf-tdf", "sarcevic2023",
          "--params", FAST, "--folds", "2", "--hop-s", "0.5", "--out", str(out)])
    text = capsys.readouterr().out
    opened, calibrated = text.split("calibration on held-out test runs")
    for method in ("rf-tdf", "sarcevic2023"):
        rows = _table_rows(opened, method)
        assert [r[1] for r in rows] == [*SIGNALS, "*mean of 3*"]
        assert all(0 <= float(r[3]) <= 1 and 0 <= float(r[4]) <= 1 for r in rows)
        assert len(_table_rows(calibrated, method)) == 1
    rep = json.loads(out.read_text())
    assert [(r["method"], r["held_out"]) for r in rep["open_set"]] == \
        [(m, c) for m in ("rf-tdf", "sarcevic2023") for c in SIGNALS]
    assert all(r["folds"] == 2 and 0 <= r["auroc"] <= 1 for r in rep["open_set"])
    mean = {m["method"]: m["auroc"] for m in rep["open_set_mean"]}
    assert mean["rf-tdf"] > 0.6  # the held-out vibration is told from the known ones
    cal = rep["calibration"]
    assert [r["method"] for r in cal] == ["rf-tdf", "sarcevic2023"]
    assert all(0 <= r["ece_raw"] <= 1 and 0 <= r["ece_calibrated"] <= 1 and r["brier_raw"] >= 0
               and r["nll_calibrated"] >= 0 for r in cal)
    assert rep["params"]["sarcevic2023"]["hidden_sizes"] == [5]
    assert (rep["window_s"], rep["hop_s"], rep["fold_seed"]) == (1.7, 0.5, 21)
    assert (tmp_path / "r.json.run.json").is_file()


def test_open_set_on_a_simulated_dataset_folds_by_run(tmp_path, capsys) -> None:
    from classifiers.data import load_dataset
    from classifiers.uncertainty import run_folds

    data = write_h5(tmp_path / "d.h5")
    splits = run_folds(load_dataset(data), 2, 21, None, window_s=0.25, hop_s=0.25)
    assert len(splits) == 2
    for _, ytr, _, yte, gtr, gte in splits:
        assert not set(gtr) & set(gte) and set(ytr) == set(yte) == {"concrete", "grass", "sand"}
    out = tmp_path / "r.json"
    main(["evaluate", "--dataset", str(data), "--open-set", "--methods", "rf-tdf", "--params",
          '{"rf-tdf": {"n_estimators": 10}}', "--folds", "2", "--window-s", "0.25",
          "--hop-s", "0.25", "--out", str(out)])
    assert len(_table_rows(capsys.readouterr().out, "rf-tdf")) == 4
    rep = json.loads(out.read_text())
    assert [r["held_out"] for r in rep["open_set"]] == ["concrete", "grass", "sand"]
    assert all(0 <= r["auroc"] <= 1 for r in rep["open_set"]) and rep["window_s"] == 0.25


def test_evaluate_a_model_reports_calibration_and_draws_the_diagram(tmp_path, capsys) -> None:
    data, model = write_h5(tmp_path / "d.h5", n_runs=3), tmp_path / "m.safetensors"
    main(["train", "--method", "rf-tdf", "--dataset", str(data), "--window-s", "0.25",
          "--hop-s", "0.25", "--params", '{"n_estimators": 10}', "--out", str(model)])
    out, png = tmp_path / "ev.json", tmp_path / "rel.png"
    capsys.readouterr()
    main(["evaluate", "--model", str(model), "--dataset", str(data), "--hop-s", "0.25",
          "--out", str(out), "--reliability", str(png)])
    printed = capsys.readouterr().out
    assert "(15 bins), Brier " in printed and ", NLL " in printed
    rep = json.loads(out.read_text())
    assert all(0 <= rep[k] <= 1 for k in ("ece", "ece_15")) and rep["brier"] >= 0
    assert rep["nll"] >= 0 and rep["reliability"] == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "ev.json.run.json").is_file()
    main(["evaluate", "--model", str(model), "--dataset", str(data), "--hop-s", "0.25",
          "--reliability", str(png)])  # a PNG it wrote before is replaced
    assert (tmp_path / "rel.png.run.json").is_file()
    for path, match in ((data, "same file as --dataset"), (model, "same file as --model"),
                        (out, "holds a JSON file, not a PNG image")):
        bad = str(path.with_suffix(".png"))
        Path(bad).unlink(missing_ok=True)
        if path != out:
            Path(bad).symlink_to(path)
        else:
            Path(bad).write_text(out.read_text())
        assert match in _error(["evaluate", "--model", str(model), "--dataset", str(data),
                                "--reliability", bad], capsys)
    from terrain_env.experiments.train_classifier import evaluate

    with pytest.raises(ValueError, match="same file as dataset"):
        evaluate(model, data, reliability=data)


BAD = [
    (["--dataset", "D.h5", "--open-set", "--model", "M"],
     "--open-set fits the --methods on --dataset and scores them on held-out runs; a saved "
     "--model ('M') is not used: drop --model"),
    (["--dataset", "TWO", "--open-set"],
     "--open-set needs a dataset with at least 3 classes (one held out, at least 2 known to "
     "train on); --root"),
    (["--dataset", "TREE", "--calibration", "temperature", "--protocol", "block"],
     "--calibration uses the run protocol and IMU channels; got --protocol block"),
    (["--dataset", "D.h5", "--cv", "3"], "--cv 3 cross-fits the calibration map: give "
     "--calibration temperature|temperature-floor|isotonic"),
    (["--dataset", "D.h5", "--open-set", "--folds", "2", "--max-folds", "3"],
     "--max-folds 3 is more than --folds 2"),
    (["--dataset", "D.h5", "--open-set", "--methods", "rf-tdf", "--params",
      '{"rf-tdf": {"depth": 3}}'], "--params: rf-tdf has no parameter ['depth']"),
    (["--dataset", "D.h5", "--open-set", "--params", '{"tcn": {}}', "--methods", "rf-tdf"],
     "--params: ['tcn'] are not among the --methods ['rf-tdf']"),
    (["--dataset", "D.h5", "--open-set", "--reliability", "r.png"], "drop --reliability"),
    (["--dataset", "D.h5", "--open-set", "--root", "TREE"], "--root and --classes are for"),
    (["--dataset", "D.h5", "--model", "M", "--window-s", "1"], "--window-s is for fitted"),
    (["--dataset", "D.h5", "--model", "M", "--reliability", "r.jpg"],
     "argument --reliability: expected a file path ending in .png, got 'r.jpg'"),
    (["--dataset", "D.h5", "--open-set", "--folds", "1"], "argument --folds: expected a whole"),
    (["--dataset", "D.h5", "--calibration", "platt"], "argument --calibration: invalid choice"),
    (["--dataset", "D.h5", "--calibration", "isotonic", "--cv", "101"], "argument --cv"),
    (["--dataset", "D.h5", "--novelty", "mahalanobis"],
     "--novelty sets the open-set protocol's score: give --open-set with it"),
    (["--dataset", "D.h5", "--calibration", "auto", "--novelty-horizon", "5"],
     "--novelty-horizon sets the open-set protocol's score: give --open-set with it"),
    (["--dataset", "D.h5", "--open-set", "--novelty", "energy"],
     "argument --novelty: invalid choice: 'energy'"),
    (["--dataset", "D.h5", "--open-set", "--novelty-horizon", "0"],
     "argument --novelty-horizon"),
]


@pytest.mark.parametrize(("argv", "match"), BAD, ids=[" ".join(a[2:5]) for a, _ in BAD])
def test_bad_input_is_one_clear_error(argv: list[str], match: str, tmp_path, capsys,
                                      monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    write_h5(tmp_path / "D.h5", n_runs=2)
    write_tree(tmp_path / "TREE", runs=2, seconds=4.0)
    write_tree(tmp_path / "TWO", dict(list(SIGNALS.items())[:2]), runs=2, seconds=4.0)
    if "--model" in argv:
        (tmp_path / "M").write_bytes(b"\0")
    if argv[1] in ("TREE", "TWO"):
        argv = ["--dataset", "borealtc", "--root", argv[1], *argv[2:]]
    assert match in _error(["evaluate", *argv], capsys)
    assert not (tmp_path / "r.png").exists()


def test_the_protocols_check_their_arguments_and_are_named_in_evaluate(tmp_path) -> None:
    import classifiers.evaluate as ev
    from classifiers import calibration, novelty, uncertainty
    from classifiers.data import load_dataset
    from terrain_env.cli import evaluate as cli

    assert ev.open_set is uncertainty.open_set
    assert ev.calibration_eval is uncertainty.calibration_eval
    assert cli.UNCERTAINTY_METHODS == uncertainty.FAST_METHODS
    assert cli.CALIBRATIONS == calibration.CALIBRATIONS
    assert cli.NOVELTY_METHODS == novelty.NOVELTY_METHODS
    data = load_dataset(write_h5(tmp_path / "d.h5"))
    two = load_dataset(write_h5(tmp_path / "d2.h5"))
    two.runs = [{**r, "terrain": np.minimum(r["terrain"], 1)} for r in two.runs]
    assert uncertainty.present_classes(two) == ("concrete", "grass")
    with pytest.raises(ValueError, match=r"at least 3 classes .* 2: \['concrete', 'grass'\]"):
        uncertainty.open_set(two, ["rf-tdf"], n_splits=2, window_s=0.25, hop_s=0.25)
    with pytest.raises(ValueError, match=r"max_folds must be None or an integer in \[1, "):
        uncertainty.open_set(data, ["rf-tdf"], n_splits=2, max_folds=3)
    with pytest.raises(ValueError, match="hop_s must be at least one sample"):
        uncertainty.calibration_eval(data, ["rf-tdf"], n_splits=2, hop_s=0.0)
    if "cv" in inspect.signature(ev.classifiers.WindowClassifier.fit).parameters:
        rows = uncertainty.calibration_eval(data, ["rf-tdf"], ["isotonic", "auto"],
                                            n_splits=2, max_folds=1, cv=2, window_s=0.25,
                                            hop_s=0.25, params={"rf-tdf": {"n_estimators": 5}})
        assert rows[0]["cv"] == 2 and rows[0]["folds"] == 1
        assert 0 <= rows[0]["ece_calibrated"] <= 1
        assert rows[0]["chosen"] == ["isotonic"]
        assert len(rows[1]["chosen"]) == 1 and rows[1]["chosen"][0] in \
            calibration.AUTO_CANDIDATES
        assert ": " + rows[1]["chosen"][0] in uncertainty.format_calibration(rows)
