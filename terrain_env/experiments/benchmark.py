"""``terrain-env benchmark``: does knowing the terrain pay, layout by layout, with every
controller tuned the same way.

For each layout of a suite it runs :func:`terrain_env.experiments.compare.compare` with the
tuned constant controller, the tuned reactive controller and the tuned scheduler with the oracle
and with each classifier that covers the layout's materials: every (controller, belief) pair is
tuned by ``terrain-env tune`` with the same trials and training seeds, then all drive the same
held-out episodes. Suites:

- ``standard``: every preset; stripes of the ``sarcevic2023`` materials at 2, 3, 6, 12 and 24 m;
  the ``mixed`` grid at 2 and 4 m; a patches layout.
- ``quick``: four of them with a small budget, a smoke test of the whole pipeline (minutes).

Writes ``DIR/layouts/<layout>/`` (each comparison's files and its tuning studies),
``DIR/results.csv`` (every summary row, with the layout's patch length), ``DIR/results.md``
(per layout: the gains with paired bootstrap intervals and a plain verdict) and
``DIR/value_vs_patch.png`` (the value of terrain knowledge against patch length, with bands).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from terrain_env.experiments.compare import check_env_kwargs, compare, parse_beliefs
from terrain_env.experiments.summary import csv_text
from terrain_env.terrain.layout import PRESETS, TerrainLayout
from terrain_env.utils.files import write_atomic
from terrain_env.utils.outputs import Output, check_outputs
from terrain_env.utils.seeds import REPORT, SELECTION, block_of

SARCEVIC = list(TerrainLayout.from_spec("sarcevic2023").classes)
MIXED = list(TerrainLayout.from_spec("mixed").classes)
CONTROLLERS = ("constant", "reactive", "scheduler")


@dataclass(frozen=True)
class Suite:
    """Layouts and the budget every (controller, belief) pair gets on each."""

    layouts: Mapping[str, str | dict]
    trials: int  # tuning trials per pair
    tune_seeds: int  # training seeds per trial
    seeds: int  # held-out episodes per pair
    recheck_seeds: int  # fresh training seeds for each pair's finalists and the guard


def _stripes(length_m: float) -> dict:
    return {"kind": "stripes", "materials": SARCEVIC, "length_m": float(length_m)}


def standard_layouts() -> dict[str, str | dict]:
    out: dict[str, str | dict] = {name: name for name in PRESETS}
    for length in (2, 3, 12, 24):  # 6 m is the sarcevic2023 preset itself
        out[f"sarcevic_{length}m"] = _stripes(length)
    out["mixed_4m"] = {"kind": "grid", "materials": MIXED, "tile_m": 4.0, "n_x": 6, "n_y": 2}
    out["patches"] = {"kind": "patches", "materials": MIXED}
    return out


def suites() -> dict[str, Suite]:
    std = standard_layouts()
    quick = {k: std[k] for k in ("sarcevic_3m", "sarcevic_12m", "mixed", "patches")}
    return {"standard": Suite(std, trials=16, tune_seeds=2, seeds=20, recheck_seeds=6),
            "quick": Suite(quick, trials=4, tune_seeds=2, seeds=3, recheck_seeds=2)}


SUITES = ("standard", "quick")


def patch_length(spec: str | dict) -> float:
    """The layout's patch length along the drive, m (stripes: length; grids: tile; nan else)."""
    lay = TerrainLayout.from_spec(spec)
    if lay.kind == "stripes":
        length = lay.params["length_m"]
        return float(np.mean(length)) if isinstance(length, list | tuple) else float(length)
    if lay.kind == "grid":
        return float(lay.params["tile_m"])
    return math.nan


def _covers(classifier_classes: Sequence[str] | None, spec: str | dict) -> bool:
    """A classifier drives a layout whose materials it knows (a multi-label one: any)."""
    return classifier_classes is None or \
        set(TerrainLayout.from_spec(spec).classes) <= set(classifier_classes)


def classifier_modes(classifiers: str | Sequence[str]) -> list:
    """``"A=a.safetensors,B=b.safetensors"`` (or ``classifier:``-prefixed) -> belief modes."""
    items = classifiers.split(",") if isinstance(classifiers, str) else list(classifiers)
    items = [i.strip() for i in items if i.strip()]
    return parse_beliefs([i if i.startswith("classifier:") else f"classifier:{i}"
                          for i in items]) if items else []


def benchmark_paths(out: str | os.PathLike) -> list[Output]:
    out = Path(out)
    return [Output(out, "folder", "--out")] + \
        [Output(out / n, k, "written by benchmark in --out", named=False)
         for n, k in (("results.csv", "text"), ("results.md", "text"),
                      ("value_vs_patch.png", "png"))]


def benchmark(robot: str, suite: str, out: str | os.PathLike, *,
              classifiers: str | Sequence[str] = (), final: bool = False,
              trials: int | None = None, tune_seeds: int | None = None,
              seeds: int | None = None, layouts: Sequence[str] | None = None,
              workers: int = 1, executor: str = "local", ray_address: str | None = None,
              progress: bool = True, force: bool = False,
              max_steps: int | None = None, recheck_seeds: int | None = None,
              env_kwargs: dict | None = None) -> list[dict]:
    """Run the suite; returns every summary row (with ``patch_m``). ``trials``, ``tune_seeds``
    and ``seeds`` override the suite's budget; ``layouts`` picks some of its layouts;
    ``max_steps`` cuts every episode short (smoke tests only: the verdicts need whole
    episodes); ``env_kwargs`` are every env's options (``compare``'s), e.g.
    ``{"material_variation": 1.0}``."""
    from classifiers import io as cio
    from terrain_env.experiments.executor import check_executor, make_executor

    if suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r}; allowed: {list(SUITES)}")
    s = suites()[suite]
    lays = dict(s.layouts)
    if layouts:
        bad = [n for n in layouts if n not in lays]
        if bad:
            raise ValueError(f"layouts {bad} are not in the {suite} suite; it has {list(lays)}")
        lays = {n: lays[n] for n in layouts}
    trials, tune_seeds, seeds = trials or s.trials, tune_seeds or s.tune_seeds, seeds or s.seeds
    recheck_seeds = s.recheck_seeds if recheck_seeds is None else recheck_seeds
    env_kwargs = check_env_kwargs(robot, env_kwargs)
    check_executor(executor, ray_address)
    clfs = classifier_modes(classifiers)
    loaded = {m.label: cio.load(m.source) for m in clfs}
    clf_classes = {k: None if c.multilabel else tuple(c.classes_) for k, c in loaded.items()}
    first = REPORT if final else SELECTION
    check_outputs(benchmark_paths(out), {f"classifier {m.label}": m.source for m in clfs},
                  force, "force=True")
    out = Path(out)
    rows: list[dict] = []
    with make_executor(executor, workers, ray_address) as ex:  # one pool for every layout
        for name, spec in lays.items():
            rows += _layout(robot, name, spec, clfs, clf_classes, seeds, out, first, trials,
                            tune_seeds, ex, progress, force, max_steps, recheck_seeds,
                            env_kwargs)
            write_atomic(out / "results.csv", csv_text(rows))  # partial results survive a stop
    budget = {"trials": trials, "tune_seeds": tune_seeds, "seeds": seeds,
              "first_seed": first, "block": block_of(first), "recheck_seeds": recheck_seeds,
              **({"env_kwargs": env_kwargs} if env_kwargs else {})}
    write_report(out, rows, robot, suite, budget)
    return rows


def write_report(out: Path, rows: Sequence[dict], robot: str, suite: str, budget: dict) -> None:
    """``results.md`` (the verdicts, then the tuning and reaction table) and the plot."""
    text = results_markdown(rows, robot, suite, budget) + "\n\n" + \
        why_markdown(tuning_rows(out, rows, robot))
    write_atomic(out / "results.md", text + "\n")
    plot_value(rows, out / "value_vs_patch.png", f"{robot}, {suite} suite, "
               f"{budget['block']} seeds")


def read_results(path: Path) -> list[dict]:
    """``results.csv`` back as rows with numbers where they were numbers."""
    import csv

    def num(v: str):
        try:
            return float(v) if v not in ("",) else math.nan
        except ValueError:
            return v

    with open(path) as f:
        return [{k: (v if k in ("layout", "controller", "belief", "robot", "seeds",
                                "reference") else num(v)) for k, v in r.items()}
                for r in csv.DictReader(f)]


# -- why: tuning gains and reaction distances ------------------------------------------------
def reaction_distance_m(speeds: Sequence[float]) -> float:
    """Mean distance (m) the rover drives while its commanded speed moves from one tuned class
    speed to another, under the drive's rate limits (``ACCEL_LIMIT`` up, ``DECEL_LIMIT`` down,
    for the default rover): what a patch must be longer than for its own speed to matter."""
    from terrain_env.robots.rover.constants import ACCEL_LIMIT, DECEL_LIMIT

    v = np.asarray(speeds, float)
    d = [(a * a - b * b) / (2 * DECEL_LIMIT) if b < a else (b * b - a * a) / (2 * ACCEL_LIMIT)
         for i, a in enumerate(v) for j, b in enumerate(v) if i != j]
    return float(np.mean(d)) if d else math.nan


def tuning_rows(out: Path, rows: Sequence[dict], robot: str) -> list[dict]:
    """Per layout and tuned pair: the best training score against the blind first trial, and
    for the rover's oracle scheduler the spread of its tuned speeds and their reaction
    distance."""
    import json

    res = []
    for lay in dict.fromkeys(r["layout"] for r in rows):
        folder = out / "layouts" / lay / "tune"
        for doc_path in sorted(folder.glob("*/params.json")) if folder.is_dir() else []:
            doc = json.loads(doc_path.read_text())
            row = {"layout": lay, "pair": doc_path.parent.name,
                   "patch_m": next(r["patch_m"] for r in rows if r["layout"] == lay),
                   "train_score": doc["score"], "first_trial": doc.get("first_trial_score"),
                   "best_trial": doc.get("best_trial"),
                   "guard": (doc.get("recheck") or {}).get("guard")}
            p = doc["params"]
            speeds = [v for k, v in p.items() if k.startswith("speed.")]
            if robot == "rover" and speeds:
                row["speed_min"], row["speed_max"] = min(speeds), max(speeds)
                row["reaction_m"] = reaction_distance_m(speeds)
            res.append(row)
    return res


def why_markdown(tuning: Sequence[dict]) -> str:
    if not tuning:
        return ""
    lines = ["Tuning (training seeds): each pair's best score against its first trial, the "
             "blind solution (a gain of 0: the tuner found nothing better than blind). Rover "
             "schedulers: the range of the tuned speeds and the mean distance driven while the "
             "rate-limited speed moves from one class's speed to another's. Guard: the best "
             "finalist's paired gap over the blind trial on the recheck seeds (95 % t "
             "interval); it replaces blind only when the interval is above 0.", "",
             "| layout | patch m | pair | best trial | training score | blind first trial | "
             "training gain | tuned speeds m/s | reaction m | guard |", "|" + " --- |" * 10]
    for t in tuning:
        first = t.get("first_trial")
        gain = t["train_score"] - first if first is not None and np.isfinite(first) else math.nan
        speeds = f"{t['speed_min']:.2f}-{t['speed_max']:.2f}" if "speed_min" in t else "—"
        react = f"{t['reaction_m']:.2f}" if np.isfinite(t.get("reaction_m", math.nan)) else "—"
        pm = t["patch_m"]
        lines.append(f"| {t['layout']} | {'—' if not np.isfinite(pm) else f'{pm:g}'} | "
                     f"{t['pair']} | {t['best_trial']} | {t['train_score']:.2f} | "
                     f"{'—' if first is None else f'{first:.2f}'} | {gain:+.2f} | {speeds} | "
                     f"{react} | {_guard_text(t.get('guard'))} |")
    return "\n".join(lines)


def _guard_text(g: dict | None) -> str:
    if not g:
        return "—"
    word = "kept" if g["passed"] else "blind kept"
    return f"{word}: trial {g['candidate']} {g['gap']:+.2f} [{g['low']:.2f}, {g['high']:.2f}]"


def _layout(robot: str, name: str, spec: str | dict, clfs: list, clf_classes: dict, seeds: int,
            out: Path, first: int, trials: int, tune_seeds: int, ex, progress: bool,
            force: bool, max_steps: int | None, recheck: int = 0,
            env_kwargs: dict | None = None) -> list[dict]:
    """One layout: tune every pair, compare them; the summary rows with the patch length."""
    modes = ["none", "oracle"] + [m for m in clfs if _covers(clf_classes[m.label], spec)]
    summary = compare(robot, list(CONTROLLERS), modes, {name: spec}, seeds,
                      out / "layouts" / name, seed_offset=first, plots=False,
                      progress=progress, tune_trials=trials, tune_seeds=tune_seeds,
                      executor=ex, force=force, max_steps=max_steps, tune_recheck=recheck,
                      env_kwargs=env_kwargs)
    return [{"robot": robot, "patch_m": patch_length(spec), **r} for r in summary]


# -- the verdict table -------------------------------------------------------------------------
def _row(rows: Sequence[dict], layout: str, controller: str, belief: str) -> dict | None:
    for r in rows:
        if r["layout"] == layout and r["belief"] == belief and \
                str(r["controller"]).split("@")[0] == controller:
            return r
    return None


def _iv(r: dict | None, names: tuple[str, str, str], spec: str = "+.2f") -> str:
    if r is None or not np.isfinite(r.get(names[0], math.nan)):
        return "—"
    est, lo, hi = (float(r[n]) for n in names)
    bare = spec.lstrip("+")
    sig = "" if (lo > 0 or hi < 0) else " n.s."
    return f"{est:{spec}} [{lo:{bare}}, {hi:{bare}}]{sig}"


def verdict(oracle: dict | None, reactive_gap: tuple[float, float, float] | None) -> str:
    """Plain words for the oracle's gap over the tuned constant (and reactive) controller."""
    if oracle is None or not np.isfinite(oracle.get("gap_low", math.nan)):
        return "—"
    lo, hi = oracle["gap_low"], oracle["gap_high"]
    vs_r = "" if reactive_gap is None or not np.isfinite(reactive_gap[1]) else \
        ("; beats reactive" if reactive_gap[1] > 0 else "; below reactive"
         if reactive_gap[2] < 0 else "; not different from reactive")
    if lo > 0:
        return f"knowing pays ({oracle['gain_pct']:+.0f} %){vs_r}"
    if hi < 0:
        return f"knowing hurts: the oracle is below blind{vs_r}"
    return f"no significant value{vs_r}"


def _recheck_text(budget: dict) -> str:
    n = budget.get("recheck_seeds") or 0
    return (f" (the best trial and the blind one re-scored on {n} more; the best replaces "
            f"blind only when its paired 95 % t interval there is above 0)") if n else ""


def results_markdown(rows: Sequence[dict], robot: str, suite: str, budget: dict) -> str:
    layouts = list(dict.fromkeys(r["layout"] for r in rows))
    clfs = list(dict.fromkeys(r["belief"] for r in rows
                              if r["belief"] not in ("none", "oracle")))
    head = (f"Benchmark: {robot}, {suite} suite. Every (controller, belief) pair tuned with "
            f"{budget['trials']} Optuna trials x {budget['tune_seeds']} training seeds per "
            f"layout{_recheck_text(budget)}, then {budget['seeds']} held-out episodes per "
            f"pair, seeds "
            f"{budget['first_seed']}-{budget['first_seed'] + budget['seeds'] - 1} "
            f"({budget['block']} block). Gaps: mean return difference, paired by seed, 95 % "
            f"bootstrap interval; n.s.: the interval includes 0. Several comparisons per "
            f"layout: each interval is 95 % on its own.")
    if budget.get("env_kwargs"):
        head += f" Env options of every episode: {budget['env_kwargs']}."
    cols = ["layout", "patch m", "constant", "reactive - constant", "oracle - constant",
            "oracle - reactive"]
    for c in clfs:
        cols += [f"{c} share closed", f"{c} - reactive"]
    cols.append("verdict")
    lines = [head, "", "| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    for lay in layouts:
        const = _row(rows, lay, "constant", "none")
        react = _row(rows, lay, "reactive", "none")
        orc = _row(rows, lay, "scheduler", "oracle")
        pm = next(r["patch_m"] for r in rows if r["layout"] == lay)
        cells = [lay, "—" if not np.isfinite(pm) else f"{pm:g}",
                 "—" if const is None else f"{const['return_mean']:.2f}",
                 _iv(react, ("gap_to_blind", "gap_low", "gap_high")),
                 _iv(orc, ("gap_to_blind", "gap_low", "gap_high")),
                 _iv(orc, ("gap_to_reactive", "reactive_low", "reactive_high"))]
        for c in clfs:
            r = _row(rows, lay, "scheduler", c)
            cells += [_iv(r, ("share_closed", "share_low", "share_high"), "+.2f"),
                      _iv(r, ("gap_to_reactive", "reactive_low", "reactive_high"))]
        rg = None if orc is None else (orc.get("gap_to_reactive", math.nan),
                                       orc.get("reactive_low", math.nan),
                                       orc.get("reactive_high", math.nan))
        cells.append(verdict(orc, rg))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_value(rows: Sequence[dict], path: Path, title: str) -> None:
    """The gain over the tuned constant against patch length, with the bootstrap band: the
    oracle, each classifier and the reactive controller, for the ``sarcevic2023`` stripes
    (every stripe length) and the ``mixed`` grids (every tile size)."""
    from terrain_env.experiments.plots import _pyplot
    from terrain_env.utils.files import save_figure

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    fams: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        kind = "stripes" if r["layout"].startswith("sarcevic") else \
            "grid" if r["layout"].startswith("mixed") else None
        if kind is None or not np.isfinite(r.get("patch_m", math.nan)) or \
                not np.isfinite(r.get("gap_to_blind", math.nan)):
            continue
        who = "reactive" if r["belief"] == "none" else r["belief"]
        if r["belief"] == "none" and str(r["controller"]) != "reactive":
            continue
        fams.setdefault((kind, who), []).append(r)
    lengths = sorted({r["patch_m"] for rs in fams.values() for r in rs})
    for (kind, who), rs in sorted(fams.items()):
        rs = sorted(rs, key=lambda r: r["patch_m"])
        x = np.array([r["patch_m"] for r in rs])
        y, lo, hi = (np.array([r[k] for r in rs], float)
                     for k in ("gap_to_blind", "gap_low", "gap_high"))
        style = ("o-" if kind == "stripes" else "s--") if who != "reactive" else \
            ("^:" if kind == "stripes" else "v:")
        family = "sarcevic2023 stripes" if kind == "stripes" else "mixed grid"
        (line,) = ax.plot(x, y, style, label=f"{who} ({family})")
        ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xscale("log")
    if lengths:
        ax.set_xticks(lengths, [f"{v:g}" for v in lengths])
        ax.minorticks_off()
    ax.set_xlabel("patch length along the drive, m")
    ax.set_ylabel("return gain over the tuned constant")
    ax.set_title(title, fontsize=9)
    if fams:
        ax.legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)
