"""Run records: what a command was asked, with which seeds and software, and what it wrote.

A record sits beside the results it describes (``run.json`` in an output folder,
``<file>.run.json`` beside an output file, see :func:`record_path`), so a folder of results
carries what is needed to run it again: the arguments, the seeds, the versions of the packages
that decide the numbers, the interpreter, the platform, the git revision of the checkout the
package was imported from (absent when it is not a git checkout) and the UTC time.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from collections.abc import Mapping, Sequence
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

from terrain_env.utils.files import json_default, write_atomic

RECORD_NAME = "run.json"
#: keys every run record holds (how a later run knows it may replace one)
RECORD_KEYS = ("command_line", "arguments", "outputs", "versions")
PACKAGES = ("terrain-gym", "numpy", "mujoco", "gymnasium", "torch", "stable-baselines3",
            "scikit-learn")


def record_path(output: str | os.PathLike) -> Path:
    """``output/run.json`` for a folder, ``output.run.json`` beside a file."""
    output = Path(output)
    return output / RECORD_NAME if output.is_dir() else output.with_name(output.name + ".run.json")


def package_versions(names: Sequence[str] = PACKAGES) -> dict[str, str | None]:
    """Installed distribution versions (``None`` for one that is not installed)."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_revision() -> str | None:
    """``HEAD`` of the checkout holding this package, or ``None`` (installed from a wheel, no
    git, or the package sits inside some other repository)."""
    package = Path(__file__).resolve().parents[1]
    try:
        top = subprocess.run(["git", "rev-parse", "--show-toplevel", "HEAD"], cwd=package,
                             capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    lines = top.stdout.split()
    if len(lines) != 2 or Path(lines[0]).resolve() != package.parent:
        return None
    return lines[1]


def _arguments(args: argparse.Namespace | Mapping[str, Any]) -> dict[str, Any]:
    items = vars(args) if isinstance(args, argparse.Namespace) else dict(args)
    return {k: v for k, v in items.items() if not callable(v)}


def _jsonable(o: Any) -> Any:
    """Seed ranges as lists; a value JSON cannot hold as its repr (a finished run's record
    must not fail on an odd argument)."""
    if isinstance(o, range):
        return list(o)
    try:
        return json_default(o)
    except TypeError:
        return repr(o)


def write_run_record(path: str | os.PathLike, args: argparse.Namespace | Mapping[str, Any],
                     seeds: Mapping[str, Any], outputs: Sequence[str | os.PathLike],
                     command_line: Sequence[str] | None = None) -> Path:
    """Write the record of one run to ``path`` (JSON, atomically) and return ``path``.

    ``args``: the parsed arguments (callables such as argparse's ``func`` are left out);
    ``seeds``: named seeds (an int or a list each); ``outputs``: the files and folders written;
    ``command_line``: the words that ran it, to paste back into a shell.
    """
    record = {
        "command_line": list(command_line) if command_line is not None else None,
        "arguments": _arguments(args),
        "seeds": dict(seeds),
        "outputs": [os.fspath(p) for p in outputs],
        "cwd": os.getcwd(),
        "versions": package_versions(),
        "python": platform.python_version(),
        "python_executable": sys.executable,
        "platform": platform.platform(),
        "time_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    revision = git_revision()
    if revision is not None:
        record["git_revision"] = revision
    path = Path(path)
    write_atomic(path, json.dumps(record, indent=1, default=_jsonable) + "\n")
    return path
