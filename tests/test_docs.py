"""The guide and the results pages stay consistent with the repository.

* Every guide page's ```python blocks run, in order, in one namespace per page (a page reads
  like a notebook), in a temporary working directory; ``<!-- skip-test -->`` on the line
  before a block skips it.
* Every repository path a page names in backticks, and every relative link, exists; every
  ``#anchor`` of a link to a page is one of its headings; every backticked dotted name of the
  packages (``classifiers.io.load``) imports.
* The guide has no history prose (sessions, DESIGN.md, issue numbers, commit hashes); the
  results pages name a commit only in a ``git checkout`` command that reproduces them.
* Results pages are dated ``YYYY-MM-DD-topic.md``, say when they were measured, give a
  command, and are listed in ``docs/results/index.md``; every guide page is in
  ``docs/index.md``.
* ``docs/cli.md`` is what ``docs/gen_cli.py`` generates from the current parser.
"""

from __future__ import annotations

import importlib.util
import os
import re
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
RESULTS = DOCS / "results"
README = ROOT / "README.md"
SKIP_MARK = "<!-- skip-test -->"
NO_COMMAND = "No command in the repository reproduces"

GUIDE = sorted(p for p in DOCS.glob("*.md"))
RESULT_PAGES = sorted(p for p in RESULTS.glob("*.md") if p.name != "index.md")
ALL_PAGES = [README, *GUIDE, *sorted(RESULTS.glob("*.md"))]

# backticked tokens that name a file or folder of the repository
REPO_PREFIXES = ("terrain_env/", "classifiers/", "policies/", "examples/", "bench/", "docs/",
                 "tests/")
FILE_SUFFIXES = (".py", ".md", ".sh", ".json", ".xml", ".toml", ".npz")
ENV_ID = re.compile(r"terrain_env/\w+-v\d+")
COMMIT = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")
GUIDE_FORBIDDEN = {
    "session (history prose; say 'recording' for a recorded run)": re.compile(r"\bsessions?\b",
                                                                              re.I),
    "DESIGN (a file the repository does not have)": re.compile(r"\bDESIGN\b"),
    "an issue number": re.compile(r"\bissue\s*#?\d", re.I),
    "../shared (data paths are arguments)": re.compile(r"\.\./shared"),
}
RESULTS_FORBIDDEN = {
    "history prose": re.compile(r"\b(first|second|third|fourth|fifth|this|last|previous|next|"
                                r"earlier) session\b", re.I),
    "DESIGN (a file the repository does not have)": re.compile(r"\bDESIGN\b"),
    "an issue number": re.compile(r"\bissue\s*#?\d", re.I),
    "../shared (data paths are arguments)": re.compile(r"\.\./shared"),
}


def rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def python_blocks(path: Path) -> list[tuple[int, str, bool]]:
    """``(line, code, skipped)`` of every ```python block (line of the opening fence)."""
    lines = path.read_text().splitlines()
    blocks, i = [], 0
    while i < len(lines):
        if lines[i].strip() == "```python":
            end = i + 1
            while end < len(lines) and lines[end].strip() != "```":
                end += 1
            assert end < len(lines), f"{rel(path)}:{i + 1}: unclosed ```python block"
            blocks.append((i + 1, "\n".join(lines[i + 1:end]) + "\n",
                           i > 0 and lines[i - 1].strip() == SKIP_MARK))
            i = end
        i += 1
    return blocks


def prose(path: Path) -> list[tuple[int, str]]:
    """``(line number, text)`` of the lines outside fenced code blocks."""
    out, fenced = [], False
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip().startswith("```"):
            fenced = not fenced
            continue
        if not fenced:
            out.append((n, line))
    return out


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    return {slug(line.lstrip("#")) for _, line in prose(path) if re.match(r"#{1,6} ", line)}


# -- snippets ------------------------------------------------------------------------------------
SNIPPET_PAGES = [p for p in GUIDE if python_blocks(p)]


@pytest.mark.parametrize("page", SNIPPET_PAGES, ids=[p.name for p in SNIPPET_PAGES])
def test_guide_snippets_run(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": f"__docs_{page.stem}__"}
    ran = 0
    for line, code, skipped in python_blocks(page):
        if skipped:
            continue
        exec(compile(code, f"{rel(page)}:{line}", "exec"), namespace)  # noqa: S102
        ran += 1
    assert ran, f"{rel(page)}: every ```python block is skipped"


# -- paths and links -----------------------------------------------------------------------------
def _path_tokens(path: Path):
    for n, line in prose(path):
        for token in re.findall(r"`([^`\s]+)`", line):
            token = token.split("::")[0].rstrip(".,:;)")
            if ENV_ID.fullmatch(token):  # a gym id such as terrain_env/Rover-v0
                continue
            if token.startswith(REPO_PREFIXES) or (
                    "/" in token and token.endswith(FILE_SUFFIXES) and not token.startswith(
                        ("runs/", "OUT/", "ROOT/", "PATH/", "http"))):
                yield n, token


def _links(path: Path):
    for n, line in prose(path):
        for target in re.findall(r"\]\(([^)\s]+)\)", line):
            if not re.match(r"[a-z]+://", target) and not target.startswith("mailto:"):
                yield n, target


@pytest.mark.parametrize("page", ALL_PAGES, ids=[rel(p) for p in ALL_PAGES])
def test_named_paths_exist(page: Path) -> None:
    missing = []
    for n, token in _path_tokens(page):
        if any(ch in token for ch in "*?["):
            found = any(ROOT.glob(token))
        else:
            found = (ROOT / token).exists()
        if not found:
            missing.append(f"{rel(page)}:{n}: `{token}`")
    assert not missing, "paths that do not exist:\n" + "\n".join(missing)


@pytest.mark.parametrize("page", ALL_PAGES, ids=[rel(p) for p in ALL_PAGES])
def test_links_resolve(page: Path) -> None:
    bad = []
    for n, target in _links(page):
        file_part, _, anchor = target.partition("#")
        dest = (page.parent / file_part).resolve() if file_part else page
        if not dest.exists():
            bad.append(f"{rel(page)}:{n}: {target} (no such file)")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{rel(page)}:{n}: {target} (no heading #{anchor} in {dest.name})")
    assert not bad, "broken links:\n" + "\n".join(bad)


PACKAGES = ("terrain_env", "classifiers", "policies")


def _dotted_names(path: Path):
    """Backticked dotted names of the packages' modules and objects (``classifiers.io.load``,
    ``terrain_env.envs.RoverEnv(...)``), outside code blocks."""
    for n, line in prose(path):
        for name in re.findall(r"`([A-Za-z_][\w.]*)(?:\([^`]*\))?`", line):
            if "." in name and name.split(".")[0] in PACKAGES:
                yield n, name


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False
        return True
    return False


@pytest.mark.parametrize("page", ALL_PAGES, ids=[rel(p) for p in ALL_PAGES])
def test_named_python_objects_exist(page: Path) -> None:
    missing = [f"{rel(page)}:{n}: `{name}`" for n, name in _dotted_names(page)
               if not _resolves(name)]
    assert not missing, "names that do not import:\n" + "\n".join(missing)


# -- history prose -------------------------------------------------------------------------------
@pytest.mark.parametrize("page", [README, *GUIDE], ids=[rel(p) for p in [README, *GUIDE]])
def test_guide_has_no_history_prose(page: Path) -> None:
    found = []
    for n, line in prose(page):
        for what, pattern in GUIDE_FORBIDDEN.items():
            if pattern.search(line):
                found.append(f"{rel(page)}:{n}: {what}: {line.strip()}")
        if COMMIT.search(line):
            found.append(f"{rel(page)}:{n}: a commit hash: {line.strip()}")
    assert not found, "\n".join(found)


@pytest.mark.parametrize("page", sorted(RESULTS.glob("*.md")),
                         ids=[p.name for p in sorted(RESULTS.glob("*.md"))])
def test_results_have_no_history_prose(page: Path) -> None:
    found = []
    for n, line in enumerate(page.read_text().splitlines(), 1):
        for what, pattern in RESULTS_FORBIDDEN.items():
            if pattern.search(line):
                found.append(f"{page.name}:{n}: {what}: {line.strip()}")
        if COMMIT.search(line) and "git checkout" not in line:
            found.append(f"{page.name}:{n}: a commit outside a 'git checkout' command: "
                         f"{line.strip()}")
    assert not found, "\n".join(found)


# -- page structure ------------------------------------------------------------------------------
def test_results_pages_are_dated_and_listed() -> None:
    index = (RESULTS / "index.md").read_text()
    assert RESULT_PAGES, "docs/results has no results page"
    problems = []
    for page in RESULT_PAGES:
        m = re.fullmatch(r"(\d{4}-\d{2}-\d{2})-[a-z0-9][a-z0-9-]*\.md", page.name)
        if not m:
            problems.append(f"{page.name}: name is not YYYY-MM-DD-topic.md")
            continue
        text = page.read_text()
        if f"({page.name})" not in index:
            problems.append(f"{page.name}: not listed in docs/results/index.md")
        if not re.search(rf"Measured\s+{m.group(1)}", text):
            problems.append(f"{page.name}: does not say 'Measured {m.group(1)}'")
        if not re.search(r"^```(bash|python)$", text, re.M) and NO_COMMAND not in text:
            problems.append(f"{page.name}: no command (a ```bash or ```python block, or "
                            f"'{NO_COMMAND}' with the reason)")
    assert not problems, "\n".join(problems)


def test_guide_pages_are_in_the_index() -> None:
    index = (DOCS / "index.md").read_text()
    missing = [p.name for p in GUIDE if p.name != "index.md" and f"({p.name})" not in index]
    assert not missing, f"guide pages missing from docs/index.md: {missing}"


# -- CLI reference -------------------------------------------------------------------------------
def test_cli_reference_is_up_to_date() -> None:
    spec = importlib.util.spec_from_file_location("gen_cli", DOCS / "gen_cli.py")
    gen_cli = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen_cli)
    expected = gen_cli.render()
    current = (DOCS / "cli.md").read_text() if (DOCS / "cli.md").is_file() else ""
    assert current == expected, "docs/cli.md is out of date: run python docs/gen_cli.py"


def test_environment_reference_is_up_to_date() -> None:
    spec = importlib.util.spec_from_file_location("gen_envs", DOCS / "gen_envs.py")
    gen_envs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen_envs)
    assert (DOCS / "environments.md").read_text() == gen_envs.render(), \
        "docs/environments.md is out of date: run python docs/gen_envs.py"
