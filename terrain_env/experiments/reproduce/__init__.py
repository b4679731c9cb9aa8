"""``terrain-env reproduce NAME``: the three papers' experiments on simulator data.

Each module (``bai2019``, ``sarcevic2023``, ``fusion2025``) has ``CONFIGS`` (full / quick /
tiny) and ``run(out, seed, mode) -> Report``; :func:`reproduce` runs one, prints its tables and
writes ``report.md`` plus CSVs under ``out`` (default ``runs/reproduce/NAME``). See
docs/results/ (the reproduce-* pages).
"""

from __future__ import annotations

import importlib
from pathlib import Path

PAPERS = ("bai2019", "sarcevic2023", "fusion2025")
MODES = ("full", "quick", "tiny")


def reproduce(name: str, mode: str = "full", seed: int = 0, out: str | Path | None = None,
              verbose: bool = True, force: bool = False):
    """Run one reproduction; returns its :class:`~.common.Report` (also written to ``out``,
    which is checked first: ``terrain_env.utils.outputs``, ``force`` as there)."""
    from terrain_env.utils.outputs import Output, check_outputs

    if name not in PAPERS:
        raise ValueError(f"unknown paper {name!r}; allowed: {list(PAPERS)}")
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; allowed: {list(MODES)}")
    out = Path(out) if out is not None else Path("runs/reproduce") / name
    check_outputs([Output(out, "folder", "out"),
                   Output(out / "report.md", "text", "the report", named=False)],
                  force=force, hint="force=True")
    mod = importlib.import_module(f"terrain_env.experiments.reproduce.{name}")
    log = print if verbose else (lambda *_a, **_k: None)
    rep = mod.run(out, seed=seed, mode=mode, log=log)
    rep.write(out)
    if verbose:
        print(rep.markdown())
        print(f"-> {out}/report.md")
    return rep
