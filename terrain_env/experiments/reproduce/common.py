"""Shared pieces of the paper reproductions: sessions, caching, tables, findings, output files.

A *session* is one scripted run on a single material (a one-stripe layout wide and long enough
for the whole run), recorded with :func:`terrain_env.experiments.collect.record_run`. Sessions
are cached under ``OUT/data/`` as dataset files keyed by their configuration and a hash of the
simulator's source, so a re-run with the same seed reuses them and any simulator change
invalidates them.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import terrain_env
from classifiers.data import Dataset, load_dataset, write_dataset
from terrain_env.experiments.reproduce import MIN_SEEDS
from terrain_env.terrain.labels import LABEL_NAMES
from terrain_env.terrain.layout import TerrainLayout
from terrain_env.utils.files import write_atomic

_SIM_ROOT = Path(terrain_env.__file__).resolve().parent


def simulator_hash() -> str:
    """Hash of the simulator's sources and assets (not the experiment scripts)."""
    h = hashlib.sha1()
    for p in sorted(_SIM_ROOT.rglob("*")):
        if p.suffix not in (".py", ".xml") or "experiments" in p.parts or not p.is_file():
            continue
        h.update(str(p.relative_to(_SIM_ROOT)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def single_material_layout(material: str, length_m: float, width_m: float = 4.0) -> TerrainLayout:
    return TerrainLayout.from_spec({"kind": "stripes", "materials": [material],
                                    "length_m": float(length_m), "width_m": float(width_m),
                                    "lead_in_m": 1.0})


def record_session(robot: str, material: str, speed: float, seconds: float, seed: int,
                   motion: str = "forward", variant: str | None = None,
                   material_variation: float | None = None) -> dict:
    """One run on a single material; the stripe is long and wide enough for ``seconds``;
    ``material_variation``: the env's run-to-run variability (None: the env's default)."""
    from terrain_env.experiments.collect import SETTLE_S, record_run

    length = max(4.0, abs(speed) * (seconds + SETTLE_S) * 1.3 + 2.0)
    width = 4.0 if motion == "forward" else max(8.0, 0.6 * length)
    lay = single_material_layout(material, length, width)
    rec = record_run(robot, lay, float(speed), seconds + SETTLE_S, seed, motion, variant,
                     material_variation=material_variation)
    rec["terrain"] = np.zeros(len(rec["terrain"]), np.int32)  # index into [material]
    return rec


@dataclass
class SessionSpec:
    material: str
    speed: float
    motion: str
    index: int  # session number within (material, speed, motion)
    seed: int


def collect_sessions(name: str, out: Path, robot: str, classes: Sequence[str],
                     specs: Sequence[SessionSpec], seconds: float, variant: str | None = None,
                     log: Callable[[str], None] = print) -> Dataset:
    """Record (or load from the cache) the sessions; terrain indices refer to ``classes``."""
    key = {"name": name, "robot": robot, "variant": variant, "seconds": seconds,
           "classes": list(classes), "sim": simulator_hash(),
           "specs": [vars(s) for s in specs]}
    digest = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:12]
    path = out / "data" / f"{name}-{digest}.h5"
    if path.exists():
        log(f"  sessions: cached {path}")
        return load_dataset(path)
    t0 = time.perf_counter()
    runs = []
    for k, s in enumerate(specs):
        rec = record_session(robot, s.material, s.speed, seconds, s.seed, s.motion, variant)
        rec["terrain"][:] = list(classes).index(s.material)
        rec["attrs"].update(run_id=k, material=s.material, session=s.index, layout="single")
        runs.append(rec)
    channels, rate = runs[0]["_channels"], runs[0]["_rate"]
    for r in runs:
        del r["_channels"], r["_rate"]
    meta = {"sample_rate_hz": rate, "channels": list(channels), "classes": list(classes),
            "robot": robot, "variant": variant, "seed": specs[0].seed if specs else 0,
            "label_names": list(LABEL_NAMES)}
    path.parent.mkdir(parents=True, exist_ok=True)
    write_dataset(path, runs, meta)
    log(f"  sessions: recorded {len(runs)} x {seconds:g} s in "
        f"{time.perf_counter() - t0:.0f} s -> {path}")
    return Dataset(runs, tuple(channels), float(rate), tuple(classes), meta)


def subset(ds: Dataset, keep: Callable[[dict], bool]) -> Dataset:
    return Dataset([r for r in ds.runs if keep(r["attrs"])], ds.channels, ds.rate, ds.classes,
                   ds.meta)


# -- verdicts -----------------------------------------------------------------------------------
DIRECTIONS = ("above", "below")
VERDICTS = ("reproduced", "not reproduced", "inconclusive")


@dataclass(frozen=True)
class Claim:
    """A finding in testable form, declared in the code next to the finding before any run:
    the mean over seeds of ``quantity`` lies ``above`` or ``below`` ``margin`` (e.g. "the
    cross-speed drop is above 10 points"). Fixing the margin first keeps the verdict from
    being fitted to the numbers it judges."""

    quantity: str  # what one seed measures, with its unit
    direction: str  # "above" | "below"
    margin: float

    def __post_init__(self) -> None:
        if self.direction not in DIRECTIONS:
            raise ValueError(f"claim direction must be one of {DIRECTIONS}, got "
                             f"{self.direction!r}")
        if not np.isfinite(self.margin):
            raise ValueError(f"claim margin must be finite, got {self.margin!r}")

    def __str__(self) -> str:
        return f"{self.quantity} {'>' if self.direction == 'above' else '<'} {self.margin:g}"


@dataclass(frozen=True)
class Verdict:
    """The rule's outcome and the 95 % t interval of the mean it was read from."""

    outcome: str  # one of VERDICTS
    mean: float
    low: float
    high: float
    n: int

    def interval(self) -> str:
        if not (np.isfinite(self.low) and np.isfinite(self.high)):
            return f"{fmt(self.mean)} [undefined]"
        return f"{self.mean:.2f} [{self.low:.2f}, {self.high:.2f}]"


def verdict(values: Sequence[float], claim: Claim, level: float = 0.95) -> Verdict:
    """From one value of the claim's quantity per seed (at least ``MIN_SEEDS``): the t
    interval of the mean; "reproduced" when all of it is on the claimed side of the margin,
    "not reproduced" when all of it is on the other side, else "inconclusive" (also when a
    seed's value is undefined, e.g. a share of errors on a seed without errors)."""
    from scipy import stats

    v = np.asarray(values, float)
    if v.ndim != 1 or len(v) < MIN_SEEDS:
        raise ValueError(f"a verdict needs the quantity from at least {MIN_SEEDS} seeds (one "
                         f"seed's number cannot tell an effect from the seed's luck), got "
                         f"{v.size}: {v.tolist()}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    if not np.isfinite(v).all():
        return Verdict("inconclusive", float("nan"), float("nan"), float("nan"), len(v))
    mean = float(v.mean())
    half = float(stats.t.ppf((1 + level) / 2, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))
    low, high = mean - half, mean + half
    above, below = low > claim.margin, high < claim.margin
    if above or below:
        outcome = "reproduced" if above == (claim.direction == "above") else "not reproduced"
    else:
        outcome = "inconclusive"
    return Verdict(outcome, mean, low, high, len(v))


# -- results ------------------------------------------------------------------------------------
@dataclass
class Finding:
    """One paper finding. A reproduction's run for one seed fills ``ours`` and ``value`` (the
    seed's measure of ``test``); :func:`combine_seeds` then sets ``values``, ``verdict`` and
    ``reproduced`` from all seeds."""

    claim: str  # the paper's qualitative finding
    paper: str  # the paper's evidence (numbers)
    ours: str  # our numbers (the first seed's)
    reproduced: str = ""  # the verdict: one of VERDICTS
    note: str = ""
    test: Claim | None = None  # the testable form, declared before the run
    value: float = float("nan")  # this seed's value of test.quantity
    values: tuple[float, ...] = ()  # one per seed
    verdict: Verdict | None = None


def combine_seeds(per_seed: Sequence[Sequence[Finding]]) -> list[Finding]:
    """The first seed's findings with each claim's verdict over all seeds' values."""
    if len(per_seed) < MIN_SEEDS:
        raise ValueError(f"verdicts need at least {MIN_SEEDS} seeds, got {len(per_seed)}")
    first = per_seed[0]
    if any([f.claim for f in fs] != [f.claim for f in first] for fs in per_seed):
        raise ValueError("the seeds' runs tested different findings; they must share a config")
    out = []
    for i, f in enumerate(first):
        if f.test is None:
            raise ValueError(f"finding {f.claim!r} has no claim to test (quantity, direction, "
                             f"margin)")
        values = tuple(float(fs[i].value) for fs in per_seed)
        v = verdict(values, f.test)
        out.append(Finding(f.claim, f.paper, f.ours, v.outcome, f.note, f.test, f.value, values,
                           v))
    return out


def run_seeds(name: str, one: Callable[[int], Report], seed: int, seeds: int,
              log: Callable[[str], None] = print) -> Report:
    """Run ``one(s)`` for the seeds ``seed .. seed + seeds - 1``: the tables and notes are the
    first seed's, the findings' verdicts come from all of them."""
    if isinstance(seeds, bool) or not isinstance(seeds, (int, np.integer)) or seeds < MIN_SEEDS:
        raise ValueError(f"{name}: seeds must be a whole number >= {MIN_SEEDS} (a verdict "
                         f"needs an interval over seeds), got {seeds!r}")
    t0 = time.perf_counter()
    reports = []
    for k in range(seeds):
        log(f"{name}: seed {seed + k} ({k + 1} of {seeds})")
        reports.append(one(seed + k))
    rep = reports[0]
    rep.findings = combine_seeds([r.findings for r in reports])
    rep.config.update(seed=seed, seeds=list(range(seed, seed + seeds)),
                      wall_s=round(time.perf_counter() - t0, 1))
    rep.notes.insert(0, f"Tables: seed {seed}. Verdicts: seeds {seed}-{seed + seeds - 1}; each "
                        f"finding's claim (quantity, direction, margin) is fixed in the code "
                        f"before the run; reproduced when the whole 95 % t interval of the "
                        f"mean over the seeds is on the claimed side of the margin, not "
                        f"reproduced when it is all on the other side, else inconclusive.")
    return rep


@dataclass
class Report:
    """Tables (title -> header + rows), findings and notes of one reproduction."""

    name: str
    title: str
    config: dict
    tables: list[tuple[str, list[str], list[list]]] = field(default_factory=list)
    findings: list[Finding] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add_table(self, title: str, header: Sequence[str], rows: Sequence[Sequence]) -> None:
        self.tables.append((title, list(header), [list(r) for r in rows]))

    def findings_table(self) -> tuple[list[str], list[list]]:
        rows = [[f.claim, f.paper, f.ours, str(f.test) if f.test else "",
                 ", ".join(fmt(v) for v in f.values), f.verdict.interval() if f.verdict else "",
                 f.reproduced, f.note] for f in self.findings]
        return (["finding (paper)", "paper", "ours (first seed)", "claim tested", "per seed",
                 "mean [95 % CI]", "verdict", "why / note"], rows)

    def markdown(self, timing: bool = True) -> str:
        lines = [f"# {self.title}", ""]
        cfg = {k: v for k, v in self.config.items() if timing or k != "wall_s"}
        lines += ["Configuration: `" + json.dumps(cfg, sort_keys=True, default=str) + "`", ""]
        for title, header, rows in self.tables:
            lines += [f"## {title}", "", md_table(header, rows), ""]
        h, r = self.findings_table()
        lines += ["## Findings", "", md_table(h, r), ""]
        if self.notes:
            lines += ["## Notes", ""] + [f"- {n}" for n in self.notes] + [""]
        return "\n".join(lines)

    def write(self, out: Path) -> list[Path]:
        """``report.md``, ``findings.csv`` and one CSV per table, each written atomically."""
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / "report.md"]
        write_atomic(paths[0], self.markdown())
        for i, (title, header, rows) in enumerate(self.tables):
            p = out / f"table{i + 1:02d}_{slug(title)}.csv"
            write_atomic(p, csv_text(header, rows))
            paths.append(p)
        h, r = self.findings_table()
        write_atomic(out / "findings.csv", csv_text(h, r))
        return paths + [out / "findings.csv"]


def fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        return "-" if not np.isfinite(v) else f"{v:.2f}"
    return str(v)


def md_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(fmt(v) for v in r) + " |" for r in rows]
    return "\n".join(out)


def csv_text(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([[fmt(v) for v in r] for r in rows])
    return buf.getvalue()


def slug(s: str) -> str:
    keep = "".join(c.lower() if c.isalnum() else "_" for c in s)
    return "_".join(p for p in keep.split("_") if p)[:40]


def pct(x: float) -> float:
    return 100.0 * float(x)


def yes_no(ok: bool) -> str:
    return "yes" if ok else "no"
