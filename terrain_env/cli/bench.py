"""``terrain-env bench``: ``bench/env_step.py`` (env.step against bare ``mj_step``) from the CLI.

The options are the script's own (its ``add_arguments``), so the two cannot drift apart; the
script stays runnable alone. It ships with a source checkout, not with an installed wheel.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib.util
import io
import os
import sys
from pathlib import Path
from types import ModuleType

from terrain_env.cli._common import Outcome, add_command, add_force, check_paths, require_file

SCRIPT = Path(__file__).resolve().parents[2] / "bench" / "env_step.py"

DESCRIPTION = """\
Time env.step for each case (rover through gym.make and unwrapped, quadruped in gait and
joints modes, and each --belief classifier in the loop) against bare mj_step physics
replaying the same controls, in this one process, and print a Markdown table with the
ratio. Runs bench/env_step.py from the source checkout."""

EXAMPLES = (
    "terrain-env bench --steps 500",
    "terrain-env bench --repeats 5 --out runs/bench/env_step.md",
    "terrain-env bench --steps 500 --belief sarcevic2023=runs/demo/sarcevic2023",
)


@functools.cache
def script() -> ModuleType | None:
    """The benchmark script as a module, or ``None`` outside a source checkout."""
    if not SCRIPT.is_file():
        return None
    spec = importlib.util.spec_from_file_location("terrain_env_bench_env_step", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "bench", run, "env.step vs bare mj_step benchmark (bench/env_step.py)",
                    DESCRIPTION, EXAMPLES, parents)
    if script() is not None:
        script().add_arguments(p)
    p.add_argument("--out", default=None,
                   help="also write the table to this Markdown file (default: print only)")
    add_force(p)


class _Tee(io.TextIOBase):
    """Print as it comes and keep a copy (the benchmark prints its rows one by one)."""

    def __init__(self, stream) -> None:
        self.stream, self.copy = stream, io.StringIO()

    def write(self, text: str) -> int:
        self.copy.write(text)
        return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()


def run(args: argparse.Namespace) -> Outcome:
    if script() is None:
        raise FileNotFoundError(f"the benchmark script {os.fspath(SCRIPT)!r} is not here: "
                                f"'terrain-env bench' runs from a source checkout")
    for entry in args.belief:
        require_file(entry.split("=", 1)[1], f"--belief {entry}")
    if args.out is not None:
        from terrain_env.utils.outputs import Output

        check_paths(args, [Output(args.out, "text")],
                    {f"--belief {e}": e.split("=", 1)[1] for e in args.belief},
                    record_beside=args.out)
    seeds = {"reset": range(args.repeats)}
    if args.out is None:
        script().run(args)
        return Outcome(seeds)
    tee = _Tee(sys.stdout)
    with contextlib.redirect_stdout(tee):
        script().run(args)
    from terrain_env.utils.files import write_atomic

    out = Path(args.out)
    write_atomic(out, tee.copy.getvalue())
    return Outcome(seeds, [out], out)
