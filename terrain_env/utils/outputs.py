"""Output paths checked before a command does any work, so nothing a user has is destroyed and no
result is lost to a bad path at the end of a long run.

:func:`check_outputs` is the one place every subcommand and the Python APIs that write
(``collect``, ``train``, ``evaluate``, ``compare``, ``policies.rl.train``) ask. Its rules:

* never an input: an output that is the same file as an input of the command (by
  ``os.path.samefile``: symlinks, hard links and other spellings of one path count) is refused,
  and no ``force`` lifts it;
* the right type of path: a file output cannot be a folder, a folder output cannot be a file,
  the nearest existing parent must be a folder this process may write in (no ``force``);
* what ``force`` lifts: an existing file holding another kind of content than the command
  writes (told by its first bytes, not its name: HDF5, safetensors, zip, PNG, MP4, pickle,
  JSON, text), a file the user did not name (a default report beside a model, a run record,
  a fixed name inside an output folder) that is not recognisably one this software wrote
  (derived JSON files by their keys), and a read-only file.

Errors are ``OSError`` or ``ValueError`` subclasses naming the option, the path and what is
allowed. Imports nothing heavy (the CLI calls this before it imports the work).
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

#: content kinds, as errors name them
KINDS: dict[str, str] = {
    "hdf5": "an HDF5 file", "safetensors": "a safetensors model", "zip": "a zip archive",
    "png": "a PNG image", "mp4": "an MP4 video", "pickle": "a Python pickle",
    "json": "a JSON file", "text": "a text file", "binary": "a binary file",
    "empty": "an empty file", "folder": "a folder",
}
#: what an output of each kind may replace without ``force`` (an empty file: anything)
_REPLACES: dict[str, frozenset[str]] = {
    "text": frozenset({"text", "json"}),
    "json": frozenset({"json"}),
}
_JSON_READ_LIMIT = 16 << 20  # bytes: a larger file is not parsed to recognise it


@dataclass(frozen=True)
class Output:
    """One path a command writes.

    ``kind``: what it writes there (a key of :data:`KINDS`). ``role``: how errors name it (the
    option, e.g. ``--out``, or what it is, e.g. ``the run record``). ``named``: the user gave
    this path; ``False`` for one derived from another (a default report, a run record, a
    file inside an output folder). ``keys``: for a derived JSON file, keys that every file of
    this role written by this software holds (an existing file without them is someone
    else's).
    """

    path: Path
    kind: str
    role: str = "--out"
    named: bool = True
    keys: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown output kind {self.kind!r}; allowed: {sorted(KINDS)}")
        object.__setattr__(self, "path", Path(self.path))


def file_kind(path: str | os.PathLike) -> str:
    """The kind of content of an existing file, from its first bytes (a key of KINDS)."""
    with open(path, "rb") as f:
        head = f.read(4096)
        size = os.fstat(f.fileno()).st_size
    if not head:
        return "empty"
    if head.startswith(b"\x89HDF\r\n\x1a\n"):
        return "hdf5"
    if head[:4] in (b"PK\x03\x04", b"PK\x05\x06"):
        return "zip"
    if head.startswith(b"\x89PNG\r\n\x1a\n"):
        return "png"
    if head[4:8] == b"ftyp":
        return "mp4"
    if len(head) > 8 and head[8:9] == b"{" and 0 < int.from_bytes(head[:8], "little") <= size - 8:
        return "safetensors"  # 8-byte little-endian header length, then the JSON header
    if len(head) > 1 and head[0] == 0x80 and 2 <= head[1] <= 5:
        return "pickle"
    if b"\0" in head or not _utf8(head):
        return "binary"
    if head.lstrip()[:1] in (b"{", b"[") and size <= _JSON_READ_LIMIT:
        try:
            with open(path, encoding="utf-8") as f:
                json.load(f)
            return "json"
        except (ValueError, UnicodeDecodeError):
            pass
    return "text"


def _utf8(head: bytes) -> bool:
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as e:
        return e.start >= len(head) - 3  # a character cut at the end of the block
    return True


def _json_keys(path: Path) -> set[str] | None:
    """Top-level keys of a JSON object file, or None for anything else."""
    try:
        if path.stat().st_size > _JSON_READ_LIMIT:
            return None
        value = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return set(value) if isinstance(value, dict) else None


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one is missing: compare where the spellings lead
        return Path(os.path.abspath(a)).resolve() == Path(os.path.abspath(b)).resolve()


def _nearest_existing(path: Path) -> Path:
    p = Path(os.path.abspath(path))
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_place(out: Output, where: str) -> None:
    """Type of path and permissions (no force lifts these)."""
    p = out.path
    if out.kind != "folder" and p.name in ("", ".", ".."):
        raise IsADirectoryError(f"{where}: expected a file path, got a folder")
    if p.exists():
        if out.kind == "folder" and not p.is_dir():
            raise NotADirectoryError(f"{where} is a file, not a folder: name a folder (it is "
                                     f"created if missing)")
        if out.kind != "folder" and p.is_dir():
            raise IsADirectoryError(f"{where} is a folder: name a file inside it")
        if out.kind != "folder" and not p.is_file():
            raise FileExistsError(f"{where} exists and is not a regular file")
    parent = p if out.kind == "folder" and p.is_dir() else _nearest_existing(p.parent)
    if not parent.is_dir():
        raise NotADirectoryError(f"{where}: {parent} is a file, so no folder can be made there")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PermissionError(f"{where}: cannot write in the folder {parent}")


def _check_content(out: Output, where: str, hint: str) -> None:
    """What an existing file holds (``force`` lifts these)."""
    p = out.path
    if out.kind == "folder" or not p.is_file():
        return
    if not p.stat().st_mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH):
        raise PermissionError(f"{where} is read-only: refusing to write over it ({hint} does)")
    found = file_kind(p)
    if found != "empty" and found != out.kind and found not in _REPLACES.get(out.kind, ()):
        raise FileExistsError(f"{where} holds {KINDS[found]}, not {KINDS[out.kind]}: refusing "
                              f"to write over it ({hint} does)")
    if not out.named and out.keys and found != "empty":
        keys = _json_keys(p)
        if keys is None or not set(out.keys) <= keys:
            raise FileExistsError(f"{where} exists and was not written by terrain-gym (no "
                                  f"{', '.join(out.keys)} keys): refusing to write over a "
                                  f"file you did not name ({hint} does)")


def check_outputs(outputs: Iterable[Output], inputs: Mapping[str, str | os.PathLike | None] = {},
                  force: bool = False, hint: str = "--force") -> None:
    """Refuse, before any work, outputs that would destroy an input or a file the user may
    still want, or that cannot be written (see the module docstring for the rules).

    ``inputs``: option -> path of every file the command reads (``None`` entries skipped).
    ``hint``: how the message says to override (``--force`` in the CLI, ``force=True`` in
    Python).
    """
    outputs = list(outputs)
    ins = {role: Path(p) for role, p in inputs.items() if p is not None}
    seen: list[Output] = []
    for out in outputs:
        where = f"{out.role} {os.fspath(out.path)!r}" if out.named else \
            f"{os.fspath(out.path)!r} ({out.role})"
        for role, path in ins.items():
            if _same(out.path, path):
                raise ValueError(f"{where} is the same file as {role} {os.fspath(path)!r}: "
                                 f"a command never writes over its input; name another path")
        for other in seen:
            if _same(out.path, other.path):
                raise ValueError(f"{where} and {other.role} {os.fspath(other.path)!r} are the "
                                 f"same file; give them different paths")
        _check_place(out, where)
        if not force:
            _check_content(out, where, hint)
        seen.append(out)
