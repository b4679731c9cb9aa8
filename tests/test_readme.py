"""README.md's Python snippets run as written.

Every ```python block of the README runs in a fresh namespace, in a temporary working
directory (so files a snippet writes land there). A block preceded by the line
``<!-- skip-test -->`` is skipped: reserved for snippets that must download something or take
minutes.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SKIP_MARK = "<!-- skip-test -->"


def python_blocks(path: Path) -> list[tuple[int, str, bool]]:
    """``(line, code, skipped)`` of every ```python block of a Markdown file (line: 1-based,
    of the opening fence)."""
    lines = path.read_text().splitlines()
    blocks = []
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```python":
            end = i + 1
            while end < len(lines) and lines[end].strip() != "```":
                end += 1
            if end == len(lines):
                raise AssertionError(f"{path.name}:{i + 1}: unclosed ```python block")
            skipped = i > 0 and lines[i - 1].strip() == SKIP_MARK
            blocks.append((i + 1, "\n".join(lines[i + 1:end]) + "\n", skipped))
            i = end
        i += 1
    return blocks


def run_block(code: str, where: str, namespace: dict) -> None:
    exec(compile(code, where, "exec"), namespace)  # noqa: S102 (running the docs is the test)


BLOCKS = python_blocks(README)


def test_readme_has_python_snippets() -> None:
    assert [b for b in BLOCKS if not b[2]], "README.md has no runnable ```python block"


@pytest.mark.parametrize(("line", "code", "skipped"), BLOCKS,
                         ids=[f"README.md:{b[0]}" for b in BLOCKS])
def test_readme_snippet_runs(line: int, code: str, skipped: bool, tmp_path: Path,
                             monkeypatch: pytest.MonkeyPatch) -> None:
    if skipped:
        pytest.skip(f"marked {SKIP_MARK}")
    monkeypatch.chdir(tmp_path)
    run_block(code, f"README.md:{line}", {"__name__": "__readme__"})
