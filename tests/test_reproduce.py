"""``terrain-env reproduce``: each paper's protocol runs, writes its tables, and is deterministic.

The default suite runs the ``tiny`` configurations (seconds each); the ``--quick`` runs (the
documented < 3 min mode) are marked slow: ``pytest -m slow tests/test_reproduce.py``.
"""

from __future__ import annotations

import csv

import pytest

from terrain_env.cli import main
from terrain_env.experiments.reproduce import PAPERS, reproduce
from terrain_env.experiments.reproduce.common import Finding, Report, md_table
from terrain_env.utils.files import write_atomic


def _check(rep, out):
    assert rep.tables and rep.findings
    for _, header, rows in rep.tables:
        assert rows and all(len(r) == len(header) for r in rows)
    assert all(f.reproduced in ("yes", "no", "partly") for f in rep.findings)
    md = (out / "report.md").read_text()
    assert "## Findings" in md and rep.tables[0][0] in md
    csvs = sorted(out.glob("table*.csv"))
    assert len(csvs) == len(rep.tables)
    with open(csvs[0]) as f:
        assert next(csv.reader(f)) == rep.tables[0][1]
    assert (out / "findings.csv").exists()
    assert not list(out.glob("*.tmp"))


@pytest.mark.parametrize("paper", PAPERS)
def test_tiny_runs_and_writes(paper, tmp_path):
    rep = reproduce(paper, "tiny", seed=0, out=tmp_path, verbose=False)
    _check(rep, tmp_path)


def test_same_seed_same_tables(tmp_path):
    a = reproduce("bai2019", "tiny", seed=3, out=tmp_path / "a", verbose=False)
    main(["reproduce", "bai2019", "--tiny", "--seed", "3", "--out", str(tmp_path / "b")])
    b_md = (tmp_path / "b" / "report.md").read_text()
    assert a.markdown() != ""
    strip = [ln for ln in b_md.splitlines() if not ln.startswith("Configuration")]
    assert [ln for ln in a.markdown().splitlines() if not ln.startswith("Configuration")] == strip
    for t in sorted((tmp_path / "a").glob("table*.csv")):
        assert t.read_text() == (tmp_path / "b" / t.name).read_text()
    files = sorted((tmp_path / "b" / "data").glob("*.h5"))  # sessions cached and reused
    assert len(files) == 1
    stamp = files[0].stat().st_mtime_ns
    c = reproduce("bai2019", "tiny", seed=3, out=tmp_path / "b", verbose=False)
    assert files[0].stat().st_mtime_ns == stamp and c.tables == a.tables


def test_bad_names():
    with pytest.raises(ValueError, match="unknown paper"):
        reproduce("nope", "tiny")
    with pytest.raises(ValueError, match="unknown mode"):
        reproduce("bai2019", "huge")


def test_report_helpers(tmp_path):
    rep = Report("x", "X", {"a": 1})
    rep.add_table("T one", ["a", "b"], [[1, 0.5], ["s", float("nan")]])
    rep.findings.append(Finding("c", "p", "o", "yes"))
    paths = rep.write(tmp_path)
    assert all(p.exists() for p in paths)
    assert "| s | - |" in md_table(["a", "b"], [["s", float("nan")]])
    write_atomic(tmp_path / "f.txt", "hello")
    assert (tmp_path / "f.txt").read_text() == "hello"


@pytest.mark.slow
@pytest.mark.parametrize("paper", PAPERS)
def test_quick(paper, tmp_path):
    rep = reproduce(paper, "quick", seed=0, out=tmp_path, verbose=False)
    _check(rep, tmp_path)
