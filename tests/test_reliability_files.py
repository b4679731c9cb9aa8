"""Issue 16, class 1: no command writes over its input, over a file of another kind or over a
file the user did not name (without --force), and output paths are checked before any work.
The work itself is replaced by functions that fail the test if called, so every refusal here
is shown to come first."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from safetensors.numpy import save_file

from terrain_env.cli import main
from terrain_env.utils.outputs import Output, check_outputs, file_kind

pytestmark = pytest.mark.reliability


def _run(argv: list[str], capsys) -> tuple[int, str]:
    try:
        main([str(a) for a in argv])
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, err


def _refused(argv: list[str], capsys, *match: str) -> str:
    code, err = _run(argv, capsys)
    assert code == 2, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("terrain-env: error:"), err
    for m in match:
        assert m in line, line
    return line


def _never(*_a, **_k):
    raise AssertionError("the work ran before the output paths were checked")


def _model_file(path: Path) -> bytes:
    save_file({"w": np.zeros(3, np.float32)}, str(path), metadata={"x": "y"})
    return path.read_bytes()


def _hdf5_file(path: Path) -> bytes:
    with h5py.File(path, "w") as f:
        f["x"] = np.arange(3)
    return path.read_bytes()


@pytest.fixture
def no_work(monkeypatch):
    """Every long computation the commands start fails the test."""
    from classifiers import evaluate
    from policies import rl
    from terrain_env.experiments import collect, compare, train_classifier

    monkeypatch.setattr(collect, "record_run", _never)
    monkeypatch.setattr(train_classifier, "train_on_dataset", _never)
    monkeypatch.setattr(evaluate, "train_on_dataset", _never)
    monkeypatch.setattr(train_classifier.io, "load", _never)
    monkeypatch.setattr(compare, "run_episode", _never)
    monkeypatch.setattr(compare, "_make_env", _never)
    monkeypatch.setattr(rl, "make_vec", _never)


def test_file_kinds(tmp_path) -> None:
    cases = {"m.safetensors": _model_file, "d.h5": _hdf5_file}
    for name, make in cases.items():
        make(tmp_path / name)
    (tmp_path / "a.json").write_text('{"k": 1}')
    (tmp_path / "a.txt").write_text("| table |\n")
    (tmp_path / "e").write_bytes(b"")
    (tmp_path / "p.pkl").write_bytes(b"\x80\x04K\x01.")
    kinds = {p.name: file_kind(p) for p in tmp_path.iterdir()}
    assert kinds == {"m.safetensors": "safetensors", "d.h5": "hdf5", "a.json": "json",
                     "a.txt": "text", "e": "empty", "p.pkl": "pickle"}


def test_same_file_by_any_spelling_is_refused_even_with_force(tmp_path, monkeypatch) -> None:
    data = tmp_path / "d.h5"
    _hdf5_file(data)
    (tmp_path / "link.h5").symlink_to(data)
    os.link(data, tmp_path / "hard.h5")
    monkeypatch.chdir(tmp_path)
    for spelling in ("d.h5", "./d.h5", str(data), "sub/../d.h5", "link.h5", "hard.h5"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        with pytest.raises(ValueError, match="same file as dataset"):
            check_outputs([Output(Path(spelling), "hdf5")], {"dataset": data}, force=True)


def test_kind_and_derived_files_need_force(tmp_path) -> None:
    model = tmp_path / "m.safetensors"
    before = _model_file(model)
    with pytest.raises(FileExistsError, match="holds a safetensors model, not an HDF5 file.*"
                                              "--force"):
        check_outputs([Output(model, "hdf5")])
    check_outputs([Output(model, "hdf5")], force=True)  # lifted, nothing written
    assert model.read_bytes() == before
    report = tmp_path / "m.json"
    report.write_text('{"mine": true}')
    derived = Output(report, "json", "the default report", named=False, keys=("accuracy",))
    with pytest.raises(FileExistsError, match="not written by terrain-gym"):
        check_outputs([derived])
    check_outputs([Output(report, "json", "--report")])  # named: JSON over JSON is fine
    report.write_text('{"accuracy": 0.9}')
    check_outputs([derived])  # an earlier report: replaced


def test_path_types_and_permissions(tmp_path) -> None:
    (tmp_path / "dir").mkdir()
    (tmp_path / "file").write_text("x")
    with pytest.raises(IsADirectoryError, match="is a folder"):
        check_outputs([Output(tmp_path / "dir", "hdf5")], force=True)
    with pytest.raises(NotADirectoryError, match="is a file, not a folder"):
        check_outputs([Output(tmp_path / "file", "folder")], force=True)
    with pytest.raises(NotADirectoryError, match="is a file, so no folder"):
        check_outputs([Output(tmp_path / "file" / "sub" / "x.h5", "hdf5")], force=True)
    ro = tmp_path / "ro.json"
    ro.write_text("{}")
    os.chmod(ro, 0o444)
    with pytest.raises(PermissionError, match="read-only"):
        check_outputs([Output(ro, "json")])
    with pytest.raises(ValueError, match="are the same file"):
        check_outputs([Output(tmp_path / "a.json", "json", "--out"),
                       Output(tmp_path / "a.json", "json", "--report")])
    check_outputs([Output(tmp_path / "new" / "deeper" / "x.h5", "hdf5")])  # made later


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes anywhere")
def test_unwritable_folder(tmp_path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    os.chmod(locked, 0o555)
    try:
        with pytest.raises(PermissionError, match="cannot write in the folder"):
            check_outputs([Output(locked / "x.h5", "hdf5")], force=True)
    finally:
        os.chmod(locked, 0o755)


def test_train_never_writes_over_its_dataset(tmp_path, capsys, no_work, monkeypatch) -> None:
    data = tmp_path / "d.h5"
    before = _hdf5_file(data)
    (tmp_path / "link.h5").symlink_to(data)
    monkeypatch.chdir(tmp_path)
    for out in ("d.h5", "./d.h5", "link.h5"):
        _refused(["train", "--dataset", data, "--out", out, "--force"], capsys,
                 "is the same file as --dataset")
    _refused(["train", "--dataset", "d.h5", "--out", "m.safetensors", "--report", "d.h5"],
             capsys, "--report 'd.h5' is the same file as --dataset")
    # the default report of a model named like the dataset would be the dataset
    data_json = tmp_path / "d.json"
    data_json.write_text('{"data": 1}')
    _refused(["train", "--dataset", "d.json", "--out", "d.safetensors", "--force"], capsys,
             "same file as --dataset")
    assert data.read_bytes() == before and data_json.read_text() == '{"data": 1}'


def test_train_keeps_an_unrelated_json_and_record(tmp_path, capsys, no_work) -> None:
    data = tmp_path / "d.h5"
    _hdf5_file(data)
    notes = tmp_path / "X.json"
    notes.write_text('{"my": "notes"}')
    line = _refused(["train", "--dataset", data, "--out", tmp_path / "X.safetensors"], capsys,
                    str(notes), "default report", "--force")
    assert "not written by terrain-gym" in line and notes.read_text() == '{"my": "notes"}'
    notes.unlink()
    record = tmp_path / "X.safetensors.run.json"
    record.write_text('{"other": "tool"}')
    _refused(["train", "--dataset", data, "--out", tmp_path / "X.safetensors"], capsys,
             "run record", str(record))
    assert record.read_text() == '{"other": "tool"}'


def test_evaluate_never_writes_over_model_or_dataset(tmp_path, capsys, no_work) -> None:
    model, data = tmp_path / "m.safetensors", tmp_path / "d.h5"
    m, d = _model_file(model), _hdf5_file(data)
    for out, role in ((model, "--model"), (data, "--dataset")):
        _refused(["evaluate", "--model", model, "--dataset", data, "--out", out, "--force"],
                 capsys, f"same file as {role}")
    _refused(["evaluate", "--model", model, "--dataset", data, "--out", tmp_path], capsys,
             "is a folder")
    assert model.read_bytes() == m and data.read_bytes() == d


def test_collect_does_not_replace_a_model(tmp_path, capsys, no_work) -> None:
    model = tmp_path / "model.safetensors"
    before = _model_file(model)
    _refused(["collect", "--out", model, "--seconds", "2"], capsys,
             "holds a safetensors model, not an HDF5 file", "--force")
    assert model.read_bytes() == before
    (tmp_path / "notes.txt").write_text("x")
    _refused(["collect", "--out", tmp_path / "notes.txt" / "d.h5"], capsys, "is a file")
    _refused(["collect", "--out", tmp_path], capsys, "is a folder")


def test_compare_and_train_policy_check_their_folder_first(tmp_path, capsys, no_work) -> None:
    existing = tmp_path / "results.csv"
    existing.write_text("a,b\n")
    _refused(["compare", "--out", existing, "--seeds", "1"], capsys,
             "is a file, not a folder")
    _refused(["train-policy", "--out", existing, "--steps", "64"], capsys,
             "is a file, not a folder")
    folder = tmp_path / "c"
    folder.mkdir()
    _model_file(folder / "summary.csv")  # not what compare writes there
    _refused(["compare", "--out", folder, "--seeds", "1"], capsys, "summary.csv",
             "holds a safetensors model, not a text file")
    (tmp_path / "p").mkdir()
    (tmp_path / "p" / "config.json").write_text('{"someone": "else"}')
    _refused(["train-policy", "--out", tmp_path / "p", "--steps", "64"], capsys,
             "config.json", "not written by terrain-gym")
    assert existing.read_text() == "a,b\n"


def test_compare_into_an_existing_file_runs_no_episode(tmp_path) -> None:
    """Without the check this runs 2 x 20 episodes (minutes) before failing on the path."""
    existing = tmp_path / "episodes.csv"
    existing.write_text("keep me\n")
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    res = subprocess.run([sys.executable, "-m", "terrain_env.cli", "compare", "--out",
                          str(existing)], capture_output=True, text=True, timeout=60, env=env)
    assert res.returncode == 2 and "is a file, not a folder" in res.stderr
    assert existing.read_text() == "keep me\n"


def test_video_and_tables_check_kind(tmp_path, capsys, monkeypatch) -> None:
    from terrain_env.experiments import signatures, video

    monkeypatch.setattr(video, "render_video", _never)
    monkeypatch.setattr(signatures, "measure_all", _never)
    clip = tmp_path / "clip.mp4"
    clip.write_text('{"not": "a video"}')
    _refused(["video", "--out", clip], capsys, "holds a JSON file, not an MP4 video")
    data = tmp_path / "d.h5"
    _hdf5_file(data)
    _refused(["signatures", "--out", data], capsys, "holds an HDF5 file, not a text file")


def test_python_apis_check_before_work(tmp_path, no_work) -> None:
    from policies.rl import train as train_policy
    from terrain_env.experiments.collect import collect
    from terrain_env.experiments.compare import compare
    from terrain_env.experiments.train_classifier import evaluate, train

    model, data = tmp_path / "m.safetensors", tmp_path / "d.h5"
    _model_file(model)
    _hdf5_file(data)
    with pytest.raises(FileExistsError, match="force=True"):
        collect("rover", "flat", [1.0], 1, 2.0, model)
    with pytest.raises(ValueError, match="same file as dataset"):
        train("sarcevic2023", data, data)
    with pytest.raises(ValueError, match="same file as model"):
        evaluate(model, data, out=model)
    with pytest.raises(NotADirectoryError):
        compare("rover", "scripted", "none", ["flat"], 1, data)
    with pytest.raises(NotADirectoryError):
        train_policy("rover", "none", 64, out=data)
    belief = tmp_path / "p" / "model.zip"  # a classifier kept where the agent would go
    belief.parent.mkdir()
    _model_file(belief)
    with pytest.raises(ValueError, match="same file as belief"):
        train_policy("rover", str(belief), 64, out=tmp_path / "p", force=True)


def test_reruns_replace_their_own_files(tmp_path) -> None:
    """What a command wrote before is replaced without --force (same kind, its own keys)."""
    from terrain_env.experiments.record import RECORD_KEYS
    from terrain_env.experiments.train_classifier import train_outputs

    out = tmp_path / "m.safetensors"
    _model_file(out)
    (tmp_path / "m.json").write_text(json.dumps({"method": "x", "accuracy": 1.0,
                                                  "model": str(out), "dataset": "d.h5"}))
    record = {k: None for k in RECORD_KEYS}
    (tmp_path / "m.safetensors.run.json").write_text(json.dumps(record))
    check_outputs([*train_outputs(out),
                   Output(tmp_path / "m.safetensors.run.json", "json", "the run record",
                          named=False, keys=RECORD_KEYS)])
