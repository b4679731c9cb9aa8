"""Atomic file writes and JSON conversion for every file the package produces.

A file is written to a temporary name beside the target, flushed to disk and renamed over it,
so an interrupted run never leaves half a file where a good one was. The temporary file is
``.NAME.PID-XXXXXXXX.tmp`` (the PID of the writer); a later write to the same target removes
the ones whose writer is no longer running. The result gets the mode an ordinary ``open()``
would leave: a new file ``0o666 & ~umask`` (not ``mkstemp``'s 0600, so results stay readable
by whoever the umask allows), a file written over keeps its permission bits (a private 0600
file stays private, a shared 0644 one stays shared whatever the umask). A symlink is written
through, as ``open()`` does: its target is replaced and the link stays. Where a path may be
written at all is :mod:`terrain_env.utils.outputs`' job. Imports neither MuJoCo nor gymnasium.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import os
import re
import stat
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process umask, read without changing it where Linux allows (``/proc``); elsewhere
    set and restored under a lock (``os.umask`` can only be read by setting it)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:
        mask = os.umask(0o077)
        os.umask(mask)
    return mask


def _pid_running(pid: int) -> bool:
    if os.name == "nt":  # os.kill there terminates the process: never probe, never clean
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # another user's process, or cannot tell: keep its file
    return True


def _remove_stale(path: Path) -> None:
    """Delete temporaries of ``path`` left by writers that are no longer running."""
    pattern = re.compile(re.escape(f".{path.name}.") + r"(\d+)-[a-z0-9_]{8}\.tmp(\..+)?")
    try:
        names = os.listdir(path.parent)
    except OSError:
        return
    for name in names:
        m = pattern.fullmatch(name)
        pid = int(m.group(1)) if m else os.getpid()
        if pid != os.getpid() and not _pid_running(pid):
            try:
                os.remove(path.parent / name)
            except OSError:
                pass


def _fsync_dir(folder: Path) -> None:
    """Make the rename itself durable (best effort: not every platform opens folders)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for a writer that needs a filename (h5py,
    safetensors, ``savefig``, SB3 ``model.save``); on success it is flushed and renamed onto
    ``path``, on error removed. ``suffix`` ends the temporary name after ``.tmp`` for writers
    that pick the format from it (``savefig``); parent folders are created."""
    path = Path(path)
    if path.name in ("", ".", ".."):
        raise ValueError(f"atomic_path needs a file path, got {os.fspath(path)!r}")
    if path.is_symlink():  # write through the link, as open() does
        path = Path(os.path.realpath(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(path)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode) & 0o777  # written over: keep its bits
    except FileNotFoundError:
        mode = 0o666 & ~current_umask()
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}-",
                                suffix=".tmp" + (suffix or ""), dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.remove(tmp)
        except FileNotFoundError:
            pass
        raise
    _fsync_dir(path.parent)


def write_atomic(path: str | os.PathLike, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8, newlines kept as given) to ``path`` atomically."""
    if not isinstance(data, (str, bytes)):
        raise TypeError(f"write_atomic writes str or bytes, got {type(data).__name__}")
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(raw)


def json_default(o: Any) -> Any:
    """``json.dumps(default=...)`` for the values results hold: numpy scalars and arrays,
    paths, sets, dataclasses and enums (``json`` writes tuples as lists itself); anything
    else is a TypeError naming it."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, os.PathLike):
        return os.fspath(o)
    if isinstance(o, (set, frozenset)):
        try:
            return sorted(o)
        except TypeError:  # mixed types: any fixed order
            return sorted(o, key=repr)
    if isinstance(o, enum.Enum):
        return o.value
    if dataclasses.is_dataclass(o) and not isinstance(o, type):
        return dataclasses.asdict(o)
    raise TypeError(f"cannot write a {type(o).__name__} to JSON ({o!r:.60}); allowed: numpy "
                    "scalars and arrays, paths, sets, dataclasses, enums")


def write_json(path: str | os.PathLike, obj: Any, indent: int | None = 1) -> None:
    """Write ``obj`` as JSON (with a final newline) to ``path`` atomically."""
    write_atomic(path, json.dumps(obj, indent=indent, default=json_default) + "\n")


def write_results(out: str | os.PathLike, doc: Any, json_name: str,
                  text: str, md_name: str) -> Path:
    """A job's results into folder ``out`` (made if missing): ``doc`` as ``json_name`` and
    its printed report ``text`` as ``md_name``, each atomically; returns the folder."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / json_name, doc)
    write_atomic(out / md_name, text)
    return out


def save_figure(fig: Any, path: str | os.PathLike, dpi: int = 110) -> None:
    """``fig.savefig`` to ``path`` atomically; the format follows the suffix (PNG without)."""
    path = Path(path)
    with atomic_path(path, suffix=path.suffix or ".png") as tmp:
        fig.savefig(tmp, dpi=dpi)
