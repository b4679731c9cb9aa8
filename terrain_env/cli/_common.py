"""What every subcommand shares: the help format, argument types that name the bad value,
common options, and the :class:`Outcome` each command returns for its closing lines and run
record. Imports nothing heavy: ``terrain-env -h`` builds every parser."""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from terrain_env.utils.limits import MAX_SEED

ROBOTS = ("rover", "quadruped")
SCRIPTED = "scripted"
ROVER_MODES = ("argmax", "expected", "cautious")


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Descriptions and example epilogs as written; ``(default: X)`` after each option's help
    unless the help already says what the default is, or the option is required or a flag."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text.lower() or action.nargs == 0 or action.default is argparse.SUPPRESS \
                or action.required or not action.option_strings:
            return text
        return text + " (default: %(default)s)"


def add_command(sub: argparse._SubParsersAction, name: str, run: Callable, summary: str,
                description: str, examples: Sequence[str],
                parents: Sequence[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """A subcommand whose ``-h`` ends with ``examples`` (lines starting ``#`` are comments)."""
    epilog = "examples:\n" + "\n".join(f"  {line}" for line in examples)
    p = sub.add_parser(name, help=summary, description=description, epilog=epilog,
                       formatter_class=HelpFormatter, parents=list(parents))
    p.set_defaults(func=run)
    return p


# -- argument types (argparse prints "argument --x: <message>" and exits 2) --------------------
def _number(text: str, kind: type, low: float, strict: bool, high: float = math.inf) -> Any:
    try:
        value = kind(text)
    except ValueError:
        value = None
    ok = value is not None and math.isfinite(value) and value <= high and \
        (value > low if strict else value >= low)
    if not ok:
        what = "a whole number" if kind is int else "a number"
        if kind is int and math.isfinite(high):
            span = f"in [{low + 1 if strict else low:g}, {high:g}]"
        elif math.isfinite(high):
            span = f"in {'(' if strict else '['}{low:g}, {high:g}]"
        else:
            span = f"{'>' if strict else '>='} {low:g}"
        raise argparse.ArgumentTypeError(f"expected {what} {span}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    return _number(text, int, 0, True)


def fold_count(text: str) -> int:
    """An argparse type: a number of cross-validation folds, 2 to 100."""
    return _number(text, int, 2, False, 100)


def seed_int(text: str) -> int:
    return _number(text, int, 0, False, MAX_SEED)


def positive_float(text: str) -> float:
    return _number(text, float, 0.0, True)


def int_upto(high: int) -> Callable[[str], int]:
    """An argparse type: a whole number in [1, high]."""

    def parse(text: str) -> int:
        return _number(text, int, 0, True, high)

    parse.__name__ = f"int_upto_{high}"
    return parse


def float_upto(high: float) -> Callable[[str], float]:
    """An argparse type: a number in (0, high]."""

    def parse(text: str) -> float:
        return _number(text, float, 0.0, True, high)

    parse.__name__ = f"float_upto_{high:g}"
    return parse


def fraction(text: str) -> float:
    value = _number(text, float, 0.0, False)
    if value >= 1:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1), got {text!r}")
    return value


def positive_floats(text: str) -> list[float]:
    """``"0.5,1.0"`` -> ``[0.5, 1.0]``."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers > 0, got {text!r}")
    try:
        return [positive_float(p) for p in parts]
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers > 0, got {text!r}") \
            from None


def _names(text: str, allowed: Sequence[str], what: str) -> list[str]:
    names = [p.strip() for p in text.split(",") if p.strip()]
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"unknown {what} {bad or text!r}; allowed: "
                                         f"{', '.join(allowed)}")
    return names


def layout_presets() -> list[str]:
    from terrain_env.terrain.layout import PRESETS

    return sorted(PRESETS)


def layout_name(text: str) -> str:
    presets = layout_presets()
    if text not in presets:
        raise argparse.ArgumentTypeError(f"unknown layout preset {text!r}; allowed: "
                                         f"{', '.join(presets)}")
    return text


def layout_names(text: str) -> list[str]:
    return _names(text, layout_presets(), "layout preset(s)")


def _split_top(text: str) -> list[str]:
    """Split at commas outside braces and brackets (inline JSON layouts hold commas)."""
    parts, depth, cur = [], 0, []
    for ch in text:
        if ch in "{[":
            depth += 1
        elif ch in "}]":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts if p.strip()]


def layout_specs(text: str) -> dict[str, str | dict]:
    """An argparse type: comma-separated presets, ``.json`` layout files and inline JSON
    objects -> ``{name: preset or spec}`` (a file is named by its stem, an inline object
    ``customN``). Each spec is checked now, so a bad key is named before any episode runs."""
    from terrain_env.terrain.layout import PRESETS, TerrainLayout

    out: dict[str, str | dict] = {}
    for i, item in enumerate(_split_top(text)):
        if item in PRESETS:
            name, spec = item, item
        elif item.startswith("{"):
            name, spec = f"custom{i}", json_object(item)
        elif item.endswith(".json"):
            try:
                spec = json.loads(Path(item).read_text())
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
                raise argparse.ArgumentTypeError(f"cannot read layout file {item!r}: {e}") \
                    from None
            if not isinstance(spec, dict):
                raise argparse.ArgumentTypeError(f"layout file {item!r} must hold a JSON "
                                                 f"object, got {type(spec).__name__}")
            name = Path(item).stem
        else:
            raise argparse.ArgumentTypeError(
                f"unknown layout {item!r}; give a preset ({', '.join(sorted(PRESETS))}), a "
                f".json layout file or an inline JSON object {{\"kind\": ...}}")
        try:
            TerrainLayout.from_spec(spec)
        except (ValueError, TypeError) as e:
            raise argparse.ArgumentTypeError(f"layout {item!r}: {e}") from None
        if name in out:
            raise argparse.ArgumentTypeError(f"layout {name!r} given twice in {text!r}")
        out[name] = spec
    if not out:
        raise argparse.ArgumentTypeError(f"no layout in {text!r}")
    return out


def material_names(text: str) -> list[str]:
    from terrain_env.terrain.materials import ALL_MATERIAL_NAMES

    return _names(text, ALL_MATERIAL_NAMES, "material(s)")


def json_object(text: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise argparse.ArgumentTypeError(f"not valid JSON ({e.msg} at column {e.colno}): "
                                         f"{text!r}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object {{...}}, got {text!r}")
    return value


# -- options several commands share ------------------------------------------------------------
def add_robot(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", choices=ROBOTS, default="rover", help="which robot drives")


def add_env_kwargs(p: argparse.ArgumentParser) -> None:
    p.add_argument("--env-kwargs", type=json_object, default=None, metavar="JSON",
                   help='options of every episode\'s env, a JSON object (the env\'s '
                        'keyword arguments; tuning uses them too): e.g. \'{"robot": '
                        '"husky"}\', or \'{"material_variation": 0}\' for no run-to-run '
                        'variability')


def add_seed(p: argparse.ArgumentParser, help: str = "random seed") -> None:
    p.add_argument("--seed", type=seed_int, default=0, metavar="N", help=help)


def add_controller(p: argparse.ArgumentParser, several: bool = False) -> None:
    if several:
        p.add_argument("--controller", default=SCRIPTED, metavar="CTRL,CTRL,...",
                       help="comma-separated: 'scripted' (the shipped tables' scheduler), "
                            "constant, reactive, scheduler (untuned, or tuned with "
                            "--tune-trials), a params.json from 'terrain-env tune', or an SB3 "
                            "model.zip")
    else:
        p.add_argument("--controller", default=SCRIPTED, metavar="scripted|MODEL.zip",
                       help="'scripted' (the robot's scheduler) or an SB3 model.zip")
    p.add_argument("--rover-mode", choices=ROVER_MODES, default="argmax",
                   help="how the rover's scheduler turns a belief into a speed")


def add_executor(p: argparse.ArgumentParser) -> None:
    """``--workers``, ``--executor local|ray`` and ``--ray-address`` (tune, compare, benchmark)."""
    p.add_argument("--workers", type=int_upto(256), metavar="N", default=1,
                   help="parallel episodes (processes locally, CPUs of a local Ray)")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="where episodes run: local processes or a Ray cluster (the extra "
                        "terrain-gym[ray])")
    p.add_argument("--ray-address", metavar="ADDR", default=None,
                   help="Ray cluster address (default: start Ray on this machine)")


def name_list(text: str) -> list[str]:
    """An argparse type: comma-separated names (at least one)."""
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def add_real_data(p: argparse.ArgumentParser, classes_help: str) -> None:
    """The options of the commands that drive a simulated rover against real recordings
    (``calibrate-sim``, ``sim2real``): robot, data set, root, classes, class -> material map."""
    p.add_argument("--robot", choices=("husky", "jackal"), default="husky",
                   help="the rover that drives (the recordings' robot is the husky)")
    p.add_argument("--dataset", choices=("borealtc",), default="borealtc",
                   help="layout of the real recordings")
    p.add_argument("--root", required=True, metavar="PATH",
                   help="the data set's folder (<root>/<CLASS>/imu_N.csv.gz, pro_N.csv.gz)")
    p.add_argument("--classes", type=name_list, default=None, metavar="CLASS,...",
                   help=classes_help)
    p.add_argument("--mapping", default="", metavar="CLASS=material,...",
                   help="class -> material pairs over the default mapping (default: none)")


def add_layout(p: argparse.ArgumentParser, default: str | None, help: str) -> None:
    p.add_argument("--layout", type=layout_name, default=default, metavar="PRESET",
                   help=f"{help}; a preset: {', '.join(layout_presets())}")


def require_file(path: str | os.PathLike, option: str) -> None:
    """A missing input file fails before any work, naming the option."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{option}: no such file {os.fspath(path)!r}")


def add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true",
                   help="write over existing files that hold another kind of content, that "
                        "terrain-env did not write or that are read-only (never over an input "
                        "of the command)")


def check_paths(args: argparse.Namespace, outputs: Sequence[Any],
                inputs: dict[str, str | os.PathLike | None] | None = None,
                record_beside: str | os.PathLike | None = None, folder: bool = False) -> None:
    """Before any work: the outputs (``terrain_env.utils.outputs.Output``) and the run record
    beside ``record_beside`` (in it when ``folder``) may be written, and none is an input."""
    from terrain_env.experiments.record import RECORD_KEYS, RECORD_NAME
    from terrain_env.utils.outputs import Output, check_outputs

    outs = list(outputs)
    if record_beside is not None:
        beside = Path(record_beside)
        record = beside / RECORD_NAME if folder else beside.with_name(beside.name + ".run.json")
        outs.append(Output(record, "json", "the run record", named=False, keys=RECORD_KEYS))
    check_outputs(outs, inputs or {}, force=getattr(args, "force", False))


def check_controller(controller: str, option: str = "--controller") -> None:
    if controller != SCRIPTED and not os.path.isfile(controller):
        raise FileNotFoundError(f"{option} must be {SCRIPTED!r} or an SB3 model.zip, got "
                                f"{controller!r} (no such file)")


# -- the end of every command ------------------------------------------------------------------
@dataclass
class Outcome:
    """What a command prints at its end and records: its seeds, the files and folders it
    wrote (empty: results printed only), and the result its run record sits beside (a folder
    gets ``run.json``, a file ``<file>.run.json``; ``None``: nothing written, no record)."""

    seeds: dict[str, Any]
    outputs: list[Path] = field(default_factory=list)
    record_beside: Path | None = None


def since(margin_s: float = 0.1) -> float:
    """A start time for :func:`written_since` (file clocks may lag ``time.time`` a tick)."""
    return time.time() - margin_s


def written_since(folder: str | os.PathLike, start: float,
                  first: Sequence[str | os.PathLike] = ()) -> list[Path]:
    """Files under ``folder`` written since ``start`` (``first`` listed first), so a run into
    a folder of older results lists only its own."""
    folder = Path(folder)
    found = sorted(p for p in folder.rglob("*") if p.is_file() and p.stat().st_mtime >= start) \
        if folder.is_dir() else []
    return list(dict.fromkeys([*(Path(f) for f in first), *found]))


def seed_text(seeds: dict[str, Any]) -> str:
    """``{"seed": 0, "episodes": [10000, ..., 10019]}`` -> ``seed 0, episodes 10000..10019``."""
    parts = []
    for name, value in seeds.items():
        if isinstance(value, (list, tuple, range)):
            v = list(value)
            value = f"{v[0]}..{v[-1]}" if len(v) > 2 and v == list(range(v[0], v[0] + len(v))) \
                else ",".join(map(str, v))
        parts.append(f"{name} {value}")
    return ", ".join(parts) or "none"


def outputs_text(paths: Sequence[Path], shown: int = 8) -> str:
    if not paths:
        return "none (results printed above)"
    names = [os.fspath(p) for p in paths]
    more = f", ... ({len(names) - shown} more, listed in the run record)" \
        if len(names) > shown else ""
    return ", ".join(names[:shown]) + more
