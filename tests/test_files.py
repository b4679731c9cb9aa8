"""terrain_env.utils.files: atomic writes keep the umask's mode, clean up after themselves and
after killed runs, and JSON takes the values results hold."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from terrain_env.utils.files import (
    atomic_path,
    current_umask,
    json_default,
    save_figure,
    write_atomic,
    write_json,
)


@pytest.fixture
def umask():
    """Set the umask for one test, restoring it afterwards."""
    old = os.umask(0o022)
    os.umask(old)
    yield os.umask
    os.umask(old)


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def _leftovers(folder: Path) -> list[str]:
    return sorted(n for n in os.listdir(folder) if n.endswith(".tmp") or ".tmp." in n)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_mode_follows_umask(tmp_path, umask, mask):
    umask(mask)
    assert current_umask() == mask
    write_atomic(tmp_path / "a.txt", "x")
    write_json(tmp_path / "b.json", {"k": 1})
    with atomic_path(tmp_path / "c.bin") as tmp:
        tmp.write_bytes(b"\0")
    for name in ("a.txt", "b.json", "c.bin"):
        assert _mode(tmp_path / name) == 0o666 & ~mask, name
    # what an ordinary open() gives a new file
    with open(tmp_path / "plain", "w"):
        pass
    assert _mode(tmp_path / "a.txt") == _mode(tmp_path / "plain")


@pytest.mark.parametrize("mask", [0o022, 0o077])
def test_overwrite_keeps_the_files_mode(tmp_path, umask, mask):
    """As an ordinary open() of an existing file: a 0644 file stays 0644 under umask 077, a
    private 0600 file is not widened under umask 022."""
    umask(mask)
    target = tmp_path / "r.csv"
    target.write_text("old")
    for mode in (0o644, 0o600, 0o640):
        os.chmod(target, mode)
        write_atomic(target, "new")
        assert target.read_text() == "new" and _mode(target) == mode
        with open(target, "w") as f:  # what open() leaves
            f.write("x")
        assert _mode(target) == mode


@pytest.mark.reliability
def test_symlink_is_written_through(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("{}")
    os.chmod(real, 0o640)
    link = tmp_path / "link.json"
    link.symlink_to(real)
    write_json(link, {"k": 2})
    assert link.is_symlink() and json.loads(real.read_text()) == {"k": 2}
    assert _mode(real) == 0o640 and _leftovers(tmp_path) == []


@pytest.mark.reliability
def test_fsync_before_rename(tmp_path, monkeypatch):
    from terrain_env.utils import files

    calls: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(files.os, "fsync", lambda fd: (calls.append("fsync"), real_fsync(fd)))
    monkeypatch.setattr(files.os, "replace",
                        lambda a, b: (calls.append("replace"), real_replace(a, b)))
    write_atomic(tmp_path / "f.txt", "x")
    assert calls[:2] == ["fsync", "replace"]


def test_error_removes_temporary_and_keeps_old_file(tmp_path):
    target = tmp_path / "model.safetensors"
    target.write_text("good")
    with pytest.raises(RuntimeError, match="writer failed"), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("writer failed")
    assert target.read_text() == "good"
    assert _leftovers(tmp_path) == []


def test_temporary_is_named_after_target_and_beside_it(tmp_path):
    with atomic_path(tmp_path / "sub" / "f.h5") as tmp:
        assert tmp.parent == tmp_path / "sub"
        assert tmp.name.startswith(f".f.h5.{os.getpid()}-") and tmp.name.endswith(".tmp")
        tmp.write_bytes(b"x")
    with atomic_path(tmp_path / "p.png", suffix=".png") as tmp:
        assert tmp.name.endswith(".tmp.png")
        tmp.write_bytes(b"x")
    assert _leftovers(tmp_path / "sub") == [] and _leftovers(tmp_path) == []


def test_stale_temporaries_of_killed_run_are_removed(tmp_path):
    target = tmp_path / "results.json"
    code = ("import os, sys; from terrain_env.utils.files import atomic_path\n"
            "with atomic_path(sys.argv[1]) as tmp:\n"
            "    tmp.write_text('half'); os._exit(9)\n")
    run = subprocess.run([sys.executable, "-c", code, str(target)], check=False)
    assert run.returncode == 9
    stale = _leftovers(tmp_path)
    assert len(stale) == 1 and stale[0].startswith(".results.json.")
    other = tmp_path / stale[0].replace("results.json", "other.json")
    other.write_text("another target's temporary")  # not ours: must stay
    write_json(target, {"ok": True})
    assert json.loads(target.read_text()) == {"ok": True}
    assert _leftovers(tmp_path) == [other.name]


def test_live_writers_temporary_is_kept(tmp_path):
    target = tmp_path / "t.txt"
    with atomic_path(target) as outer:  # this process is alive: its file stays
        outer.write_text("outer")
        write_atomic(target, "inner")
        assert outer.exists()
    assert target.read_text() == "outer"


def test_atomic_path_binary_writer_zip(tmp_path):
    import zipfile

    target = tmp_path / "bundle.zip"
    with atomic_path(target) as tmp, zipfile.ZipFile(tmp, "w") as z:
        z.writestr("data", "{}")
    with zipfile.ZipFile(target) as z:
        assert z.read("data") == b"{}"


def test_save_figure(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1])
    save_figure(fig, tmp_path / "f.png")
    save_figure(fig, tmp_path / "f.svg")
    plt.close(fig)
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    assert b"<svg" in (tmp_path / "f.svg").read_bytes()[:400]
    assert _leftovers(tmp_path) == []


@dataclasses.dataclass
class _Cfg:
    name: str
    where: Path


def test_json_default_types(tmp_path):
    obj = {"i": np.int64(3), "f": np.float32(0.5), "b": np.bool_(True),
           "a": np.arange(3), "m": np.eye(2, dtype=np.float32), "p": Path("x/y"),
           "s": {3, 1, 2}, "t": (1, 2), "d": _Cfg("c", Path("z"))}
    text = json.dumps(obj, default=json_default)
    assert json.loads(text) == {"i": 3, "f": 0.5, "b": True, "a": [0, 1, 2],
                                "m": [[1.0, 0.0], [0.0, 1.0]], "p": "x/y", "s": [1, 2, 3],
                                "t": [1, 2], "d": {"name": "c", "where": "z"}}
    write_json(tmp_path / "o.json", obj)
    assert json.loads((tmp_path / "o.json").read_text())["a"] == [0, 1, 2]
    with pytest.raises(TypeError, match="cannot write a object"):
        json_default(object())


def test_bad_arguments(tmp_path):
    with pytest.raises(TypeError, match="str or bytes, got dict"):
        write_atomic(tmp_path / "x", {"a": 1})
    with pytest.raises(IsADirectoryError):  # the temporary is beside it, then removed
        write_atomic(tmp_path, "x")
    assert not [n for n in _leftovers(tmp_path.parent) if n.startswith(f".{tmp_path.name}.")]


def test_umask_without_proc(monkeypatch, umask):
    from terrain_env.utils import files

    def no_proc(*a, **k):
        raise OSError("no /proc here")

    monkeypatch.setattr(files, "open", no_proc, raising=False)
    umask(0o027)
    assert files.current_umask() == 0o027 and os.umask(0o027) == 0o027


WRITERS = re.compile(r'open\([^)]*["\'][wax]b?\+?["\']|\.savefig\(|h5py\.File\([^)]*["\'][wax]|'
                     r'save_file\(|(?<!io)\.save\(|write_text\(|write_bytes\(|np\.save|'
                     r'torch\.save\(|to_csv\(|write_frames\(|os\.replace\(|shutil\.(copy|move)')


@pytest.mark.reliability
def test_every_writer_goes_through_a_temporary(tmp_path):
    """Each call that writes a file in the package writes a temporary from atomic_path (its
    line names ``tmp``), or is terrain_env.utils.files itself: nothing is written in place."""
    root = Path(__file__).resolve().parents[1]
    found = []
    for package in ("terrain_env", "classifiers", "policies"):
        for path in sorted((root / package).rglob("*.py")):
            if path == root / "terrain_env" / "utils" / "files.py":
                continue
            for n, line in enumerate(path.read_text().splitlines(), 1):
                code = line.split("#")[0]
                if WRITERS.search(code) and "tmp" not in code:
                    found.append(f"{path.relative_to(root)}:{n}: {line.strip()}")
    assert not found, "\n".join(found)
