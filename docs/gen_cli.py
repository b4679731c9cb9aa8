"""Render the ``terrain-env`` command line into ``docs/cli.md``.

    python docs/gen_cli.py            # rewrite docs/cli.md
    python docs/gen_cli.py --check    # exit 1 if docs/cli.md is out of date

The page is built from the parser itself (``terrain_env.cli.build_parser()``): one section per
subcommand with its description, a table of its options (flags, default, help) and its
examples. It does not use argparse's help formatter, whose layout changes between Python
versions, so the page is the same wherever it is generated. ``tests/test_docs.py`` checks that
``docs/cli.md`` equals this script's output.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "cli.md"

HEADER = """\
# Command-line reference

`terrain-env` runs the experiments of terrain-gym: recording datasets, training and scoring
classifiers, comparing belief modes with a controller, training RL agents, rendering videos and
reproducing the papers. `terrain-env -h` and `terrain-env COMMAND -h` print the same help as
this page, which `docs/gen_cli.py` generates from the parser.
"""


def _cell(text: str) -> str:
    """One Markdown table cell: a single line, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _default(action: argparse.Action) -> str:
    d = action.default
    if action.nargs == 0 or d is None or d is argparse.SUPPRESS or action.required:
        return "required" if action.required and action.option_strings else ""
    if isinstance(d, (list, tuple)):
        d = ",".join(str(v) for v in d)
    text = str(d)
    root = str(ROOT)
    if text.startswith(root):  # a path inside the checkout: show it relative
        text = text[len(root):].lstrip("/") or "."
    return f"`{text}`" if text != "" else '`""`'


def _help(action: argparse.Action, prog: str) -> str:
    text = action.help or ""
    if text is argparse.SUPPRESS:
        return ""
    params = dict(vars(action), prog=prog)
    for key, value in list(params.items()):
        if value is argparse.SUPPRESS:
            del params[key]
    if params.get("choices") is not None:
        params["choices"] = ", ".join(str(c) for c in params["choices"])
    try:
        return text % params
    except (KeyError, TypeError, ValueError):
        return text


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        name = action.metavar or action.dest
        return f"`{name}`"
    if action.nargs == 0:
        arg = ""
    elif action.metavar is not None:
        arg = " " + (action.metavar if isinstance(action.metavar, str)
                     else " ".join(action.metavar))
    elif action.choices is not None:
        arg = " {" + ",".join(str(c) for c in action.choices) + "}"
    else:
        arg = " " + action.dest.upper()
    return ", ".join(f"`{flag}{arg}`" for flag in action.option_strings)


def _options_table(parser: argparse.ArgumentParser) -> list[str]:
    rows = []
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if action.help is argparse.SUPPRESS:
            continue
        if action.choices is not None and action.option_strings == [] and \
                isinstance(action.choices, dict):
            continue
        choices = ""
        if action.choices is not None and action.metavar is not None:
            choices = " One of: " + ", ".join(f"`{c}`" for c in action.choices) + "."
        rows.append(f"| {_flags(action)} | {_default(action)} | "
                    f"{_cell(_help(action, parser.prog) + choices)} |")
    if not rows:
        return []
    return ["| option | default | help |", "| --- | --- | --- |", *rows]


def _subcommands(parser: argparse.ArgumentParser) -> tuple[dict[str, str], dict]:
    """(name -> one-line summary, name -> parser) of the subcommands, in registration order."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            summaries = {a.dest: a.help or "" for a in action._choices_actions}
            return summaries, dict(action.choices)
    return {}, {}


def _text_block(text: str) -> list[str]:
    return ["```text", text.rstrip("\n"), "```"]


def render(parser: argparse.ArgumentParser | None = None) -> str:
    """The Markdown reference of ``parser`` (default: ``terrain_env.cli.build_parser()``)."""
    if parser is None:
        from terrain_env.cli import build_parser

        parser = build_parser()
    prog = parser.prog
    lines = [HEADER]
    if parser.description:
        lines += _text_block(parser.description) + [""]
    summaries, commands = _subcommands(parser)
    lines += [f"Usage: `{prog} [OPTIONS] COMMAND [COMMAND OPTIONS]`", ""]
    table = _options_table(parser)
    if table:
        lines += ["Options of `terrain-env` itself:", "", *table, ""]
    lines += ["| command | what it does |", "| --- | --- |"]
    lines += [f"| [`{name}`](#{prog}-{name}) | {_cell(summaries.get(name, ''))} |"
              for name in commands]
    lines.append("")
    if parser.epilog:
        lines += _text_block(parser.epilog) + [""]
    for name, sub in commands.items():
        lines += [f"## {prog} {name}", ""]
        summary = summaries.get(name, "")
        if summary:
            lines += [_cell(summary[:1].upper() + summary[1:]) + ".", ""]
        if sub.description and sub.description != summary:
            lines += _text_block(sub.description) + [""]
        table = _options_table(sub)
        if table:
            lines += [*table, ""]
        if sub.epilog:
            lines += _text_block(sub.epilog) + [""]
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Render the terrain-env CLI into docs/cli.md.")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 if docs/cli.md differs from the generated page")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        if not OUT.is_file() or OUT.read_text() != text:
            print(f"{OUT.relative_to(ROOT)} is out of date: run python docs/gen_cli.py",
                  file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
