"""Blind vs belief-aware RL agents over training seeds: one table from several rl_compare runs.

An RL gap has two sources of variance, the evaluation episode and the training seed
(``docs/protocol.md``, "RL agents"), so each run folder of ``examples/rl_compare.py`` (one
training seed) gives one paired gap per comparison, and the claim rests on the spread of those
gaps over seeds, not over episodes. Per layout and comparison (oracle - blind, classifier -
blind, the oracle agent deployed with the classifier's belief - blind) it reports:

- per training seed: the paired mean gap over evaluation episodes with its percentile
  bootstrap interval (``terrain_env.experiments.stats.paired_bootstrap``);
- over training seeds: the mean gap with a 95 % t interval and a seeded percentile bootstrap
  interval, both over seeds; how many seeds the belief agent wins (its interval above 0) and
  loses (below 0); the share of the oracle gap closed (the comparison's gap / the oracle
  agent's gap), resampling seeds with one index draw for numerator and denominator, undefined
  where the oracle gap's own interval includes 0.

"n.s." marks an interval that includes 0. Refuses fewer than 2 training seeds of a layout,
evaluation or training seeds outside their blocks (``terrain_env.utils.seeds``), agents of one
training seed evaluated on different episodes (the pairing is broken) and runs whose agents
differ in budget or environment options.

    python examples/rl_aggregate.py runs/rl_seeds/sarcevic2023/seed* --out runs/rl_summary.md \
        --csv runs/rl_summary.csv
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BLIND, ORACLE, CLASSIFIER, DEPLOYED = "blind", "oracle", "classifier", "deployed"
ROLE_NAMES = {BLIND: "blind", ORACLE: "oracle", CLASSIFIER: "classifier",
              DEPLOYED: "oracle agent, classifier belief"}
COMPARISONS = (ORACLE, CLASSIFIER, DEPLOYED)  # each against the blind agent
OVER = "over seeds"
# agent settings that must agree across the runs of one layout (the same budget and options)
SAME_CONFIG = ("robot", "algo", "steps", "n_envs", "normalize", "obs_fields", "env_kwargs")
CSV_FIELDS = ("layout", "comparison", "scope", "seeds", "episodes", "gap", "boot_low",
              "boot_high", "t_low", "t_high", "wins", "losses", "share", "share_low",
              "share_high", "boot_significant", "t_significant")


@dataclass
class Run:
    """One training seed's evaluations on one layout: role -> {eval seed: return}."""

    folder: Path
    train_seed: int
    config: dict
    returns: dict[str, dict[int, float]]
    files: dict[str, Path]


def _role(controller: str, belief: str, path: Path) -> str:
    """The agent/belief pair rl_compare evaluates, from episodes.csv's columns."""
    if controller == "blind" and belief == "none":
        return BLIND
    if controller == "oracle" and belief == "oracle":
        return ORACLE
    if belief not in ("none", "uniform", "oracle"):
        if controller == "classifier":
            return CLASSIFIER
        if controller == "oracle":
            return DEPLOYED
    raise ValueError(f"{path}: agent {controller!r} with belief {belief!r} is none of the "
                     f"pairs rl_compare.py evaluates (blind/none, oracle/oracle, "
                     f"classifier/CLASSIFIER, oracle/CLASSIFIER)")


def _read_episodes(path: Path) -> list[tuple[str, str, int, float]]:
    """``(role, layout, eval seed, return)`` per row of one episodes.csv."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = {"controller", "belief", "layout", "seed", "return"} - set(reader.fieldnames
                                                                              or ())
        if missing:
            raise ValueError(f"{path} lacks the columns {sorted(missing)} (compare() writes "
                             f"them)")
        out = []
        for i, row in enumerate(reader, start=2):
            try:
                seed, ret = int(row["seed"]), float(row["return"])
            except ValueError as e:
                raise ValueError(f"{path}:{i}: seed {row['seed']!r} or return "
                                 f"{row['return']!r} is not a number") from e
            if not math.isfinite(ret):
                raise ValueError(f"{path}:{i}: return {row['return']!r} is not finite")
            out.append((_role(row["controller"], row["belief"], path), row["layout"], seed,
                        ret))
    if not out:
        raise ValueError(f"{path} holds no episode")
    return out


def _train_config(folder: Path) -> dict:
    """The agents' shared ``config.json`` (policies.rl.train's): one training seed per run."""
    configs = {}
    for p in sorted(folder.glob("*/config.json")):
        try:
            configs[p] = json.loads(p.read_text())
        except ValueError as e:
            raise ValueError(f"{p} is not valid JSON: {e}") from e
    if not configs:
        raise ValueError(f"{folder}: no agent config.json (blind/config.json, ...); is it a "
                         f"folder written by examples/rl_compare.py?")
    first_path, first = next(iter(configs.items()))
    for p, c in configs.items():
        for key in ("seed", *SAME_CONFIG):
            if c.get(key) != first.get(key):
                raise ValueError(f"{p} has {key} {c.get(key)!r} but {first_path} has "
                                 f"{first.get(key)!r}: the agents of one run must share it")
    from terrain_env.utils.seeds import BLOCKS

    seed, (lo, hi) = first.get("seed"), BLOCKS["train"]
    if isinstance(seed, bool) or not isinstance(seed, int) or not lo <= seed <= hi:
        raise ValueError(f"{first_path}: training seed {seed!r} is not in the train block "
                         f"(0-9999); evaluation seeds are 10000+, so a training seed there "
                         f"trains on them")
    return {k: first.get(k) for k in ("seed", *SAME_CONFIG)}


def load_runs(folders: Sequence[str | Path]) -> dict[str, list[Run]]:
    """layout -> its runs sorted by training seed, every check done (errors name the file)."""
    from terrain_env.utils.seeds import block_of

    by_layout: dict[str, dict[int, Run]] = {}
    for folder in map(Path, folders):
        if not folder.is_dir():
            raise ValueError(f"run folder {folder} does not exist")
        files = sorted(folder.glob("eval_*/episodes.csv"))
        if not files:
            raise ValueError(f"{folder}: no eval_*/episodes.csv (the evaluations "
                             f"examples/rl_compare.py writes)")
        cfg = _train_config(folder)
        runs: dict[str, Run] = {}
        for path in files:
            for role, layout, seed, ret in _read_episodes(path):
                try:
                    block = block_of(seed)
                except ValueError as e:
                    raise ValueError(f"{path}: {e}") from e
                if block == "train":
                    raise ValueError(f"{path}: evaluation seed {seed} is in the train block "
                                     f"(0-9999); evaluate on selection (10000+) or report "
                                     f"(20000+) seeds")
                run = runs.setdefault(layout, Run(folder, cfg["seed"], cfg, {}, {}))
                if run.files.setdefault(role, path) != path:
                    raise ValueError(f"{path} and {run.files[role]} both hold the "
                                     f"{ROLE_NAMES[role]} agent on {layout}")
                if seed in run.returns.setdefault(role, {}):
                    raise ValueError(f"{path}: evaluation seed {seed} of the "
                                     f"{ROLE_NAMES[role]} agent on {layout} appears twice")
                run.returns[role][seed] = ret
        for layout, run in runs.items():
            _check_pairing(run, layout)
            other = by_layout.setdefault(layout, {}).get(run.train_seed)
            if other is not None:
                raise ValueError(f"training seed {run.train_seed} on {layout} is in both "
                                 f"{other.folder} and {folder}")
            by_layout[layout][run.train_seed] = run
    out = {}
    for layout in sorted(by_layout):
        runs = [by_layout[layout][s] for s in sorted(by_layout[layout])]
        if len(runs) < 2:
            raise ValueError(f"layout {layout}: {len(runs)} training seed "
                             f"({', '.join(str(r.folder) for r in runs)}); the spread over "
                             f"training seeds needs at least 2")
        for r in runs[1:]:
            for key in SAME_CONFIG:
                if r.config.get(key) != runs[0].config.get(key):
                    raise ValueError(f"{r.folder} has {key} {r.config.get(key)!r} but "
                                     f"{runs[0].folder} has {runs[0].config.get(key)!r}: "
                                     f"training seeds of one layout must share it")
        out[layout] = runs
    return out


def _check_pairing(run: Run, layout: str) -> None:
    for role in (BLIND, ORACLE):
        if role not in run.returns:
            raise ValueError(f"{run.folder}: no evaluation of the {ROLE_NAMES[role]} agent on "
                             f"{layout} (rl_compare.py writes eval_{role}/episodes.csv)")
    ref = set(run.returns[BLIND])
    for role, seeds in run.returns.items():
        if set(seeds) != ref:
            diff = sorted(ref ^ set(seeds))
            raise ValueError(f"pairing broken: {run.files[role]} and {run.files[BLIND]} "
                             f"evaluate different seeds on {layout} (differing: "
                             f"{diff[:5]}{' ...' if len(diff) > 5 else ''}); every agent of "
                             f"a training seed must drive the same episodes")


@dataclass(frozen=True)
class Row:
    """One comparison's statistics (per training seed, or over seeds)."""

    layout: str
    comparison: str
    scope: str  # "seed N" or OVER
    seeds: int
    episodes: int
    gap: float
    boot_low: float
    boot_high: float
    t_low: float = float("nan")
    t_high: float = float("nan")
    wins: int | None = None
    losses: int | None = None
    share: float = float("nan")
    share_low: float = float("nan")
    share_high: float = float("nan")

    @property
    def significant(self) -> bool:
        from terrain_env.experiments.stats import significant

        return significant(self.boot_low, self.boot_high)


def aggregate(runs: dict[str, list[Run]], n_resamples: int = 2000, seed: int = 0
              ) -> list[Row]:
    """Per layout and comparison: one row per training seed, then one over seeds."""
    from terrain_env.experiments.stats import paired_bootstrap
    from terrain_env.experiments.summary import ci95

    rows: list[Row] = []
    for layout, rs in runs.items():
        for comp in COMPARISONS:
            have = [r for r in rs if comp in r.returns]
            if not have:
                continue
            per_seed, means = [], []  # means: (ours, blind, oracle) per training seed
            for r in have:
                order = sorted(r.returns[BLIND])
                a, b, o = (np.array([r.returns[k][s] for s in order]) for k in (comp, BLIND,
                                                                                 ORACLE))
                pc = paired_bootstrap(a, b, n_resamples=n_resamples, seed=seed)
                per_seed.append(Row(layout, comp, f"seed {r.train_seed}", 1, len(order),
                                    pc.gap.estimate, pc.gap.low, pc.gap.high))
                means.append((a.mean(), b.mean(), o.mean()))
            rows += per_seed
            ours, blind, oracle = np.array(means).T
            gaps = ours - blind
            half = ci95(gaps)
            pc = paired_bootstrap(ours, blind, None if comp == ORACLE else oracle,
                                  n_resamples=n_resamples, seed=seed)
            share = pc.share_closed
            rows.append(Row(layout, comp, OVER, len(have),
                            sum(r.episodes for r in per_seed), float(gaps.mean()), pc.gap.low,
                            pc.gap.high, float(gaps.mean() - half), float(gaps.mean() + half),
                            sum(r.boot_low > 0 for r in per_seed),
                            sum(r.boot_high < 0 for r in per_seed),
                            share.estimate, share.low, share.high))
    return rows


def _num(x: float, signed: bool = True) -> str:
    return "—" if not math.isfinite(x) else (f"{x:+.2f}" if signed else f"{x:.2f}")


def _interval(est: float, low: float, high: float, signed: bool = True) -> str:
    """``+0.92 [+0.75, +1.09]``, with ``n.s.`` where the interval includes 0."""
    from terrain_env.experiments.stats import significant

    if not math.isfinite(low) or not math.isfinite(high):
        return f"{_num(est, signed)} [—]"
    ns = "" if significant(low, high) else " n.s."
    return f"{_num(est, signed)} [{_num(low, signed)}, {_num(high, signed)}]{ns}"


def _seed_range(seeds: Sequence[int]) -> str:
    from terrain_env.utils.seeds import block_of

    s = sorted(seeds)
    blocks = sorted({block_of(x) for x in s})
    contiguous = s == list(range(s[0], s[-1] + 1))
    text = f"{s[0]}-{s[-1]}" if contiguous else ", ".join(map(str, s))
    return f"{text} ({'/'.join(blocks)} block)"


def markdown(runs: dict[str, list[Run]], rows: list[Row], n_resamples: int, seed: int) -> str:
    lines = ["# RL agents over training seeds", "",
             f"Intervals are 95 %: per training seed a paired percentile bootstrap over "
             f"evaluation episodes; over seeds a t interval and a percentile bootstrap over "
             f"training seeds ({n_resamples} resamples, seed {seed}). n.s.: the interval "
             f"includes 0. Wins / losses: seeds whose own interval lies above / below 0. "
             f"Share closed: the gap / the oracle agent's gap, seeds resampled together "
             f"(— where the oracle gap is not established). With few seeds the bootstrap "
             f"over seeds is narrower than the t interval (no small-sample correction): "
             f"decide with the t interval."]
    for layout, rs in runs.items():
        cfg = rs[0].config
        opts = "".join(f", {k} {v}" for k, v in (cfg.get("env_kwargs") or {}).items())
        if cfg.get("obs_fields"):
            opts += f", observation fields {','.join(cfg['obs_fields'])}"
        eval_seeds = sorted({s for r in rs for s in r.returns[BLIND]})
        per_agent = sorted({len(r.returns[BLIND]) for r in rs})
        roles = [k for k in (BLIND, *COMPARISONS) if any(k in r.returns for r in rs)]
        comps = [k for k in COMPARISONS if k in roles]
        lines += ["", f"## {layout}", "",
                  f"{str(cfg.get('algo')).upper()} {cfg.get('steps')} steps per agent, "
                  f"{cfg.get('n_envs')} envs{opts}; {len(rs)} training seeds, "
                  f"{_seed_range([r.train_seed for r in rs])}; "
                  f"{'/'.join(map(str, per_agent))} evaluation episodes per agent, seeds "
                  f"{_seed_range(eval_seeds)}.", "",
                  "| training seed | " + " | ".join(f"{ROLE_NAMES[k]} return" for k in roles)
                  + " | " + " | ".join(f"{ROLE_NAMES[k]} − blind" for k in comps) + " |",
                  "| --- " * (1 + len(roles) + len(comps)) + "|"]
        by_scope = {(r.comparison, r.scope): r for r in rows if r.layout == layout}
        for run in rs:
            means = [_num(float(np.mean(list(run.returns[k].values()))), False)
                     if k in run.returns else "—" for k in roles]
            gaps = [_interval(g.gap, g.boot_low, g.boot_high)
                    if (g := by_scope.get((k, f"seed {run.train_seed}"))) else "—"
                    for k in comps]
            lines.append(f"| {run.train_seed} | " + " | ".join(means + gaps) + " |")
        lines += ["", "| comparison | seeds | mean gap | 95 % t interval (seeds) | 95 % "
                  "bootstrap (seeds) | wins / losses / n.s. | share of the oracle gap closed |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for k in comps:
            r = by_scope[(k, OVER)]
            t = _interval(r.gap, r.t_low, r.t_high).split(" ", 1)[1]
            b = _interval(r.gap, r.boot_low, r.boot_high).split(" ", 1)[1]
            # undefined, not just unsure, where the oracle agent's own gap is not established
            share = "—" if k == ORACLE else "— (oracle gap n.s.)" if not (
                math.isfinite(r.share_low) and math.isfinite(r.share_high)) else \
                _interval(r.share, r.share_low, r.share_high, False)
            lines.append(f"| {ROLE_NAMES[k]} − blind | {r.seeds} | {_num(r.gap)} | {t} | {b} | "
                         f"{r.wins} / {r.losses} / {r.seeds - r.wins - r.losses} | {share} |")
    return "\n".join(lines) + "\n"


def csv_text(rows: list[Row]) -> str:
    from terrain_env.experiments.stats import significant

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_FIELDS)
    for r in rows:
        w.writerow([r.layout, r.comparison, r.scope, r.seeds, r.episodes,
                    *(repr(float(getattr(r, k))) for k in ("gap", "boot_low", "boot_high",
                                                           "t_low", "t_high")),
                    "" if r.wins is None else r.wins, "" if r.losses is None else r.losses,
                    *(repr(float(getattr(r, k))) for k in ("share", "share_low",
                                                           "share_high")),
                    int(r.significant),
                    "" if r.scope != OVER else int(significant(r.t_low, r.t_high))])
    return buf.getvalue()


def run(folders: Sequence[str | Path], out: str | Path, csv_path: str | Path | None = None,
        n_resamples: int = 2000, seed: int = 0) -> str:
    """Read, check, aggregate, write ``out`` (and ``csv_path``) atomically; the Markdown."""
    from terrain_env.utils.files import write_atomic

    runs = load_runs(folders)
    rows = aggregate(runs, n_resamples, seed)
    text = markdown(runs, rows, n_resamples, seed)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, text)
    if csv_path:
        Path(csv_path).parent.mkdir(parents=True, exist_ok=True)
        write_atomic(csv_path, csv_text(rows))
    return text


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", help="rl_compare.py output folders, one per training seed")
    p.add_argument("--out", required=True, help="Markdown file to write")
    p.add_argument("--csv", default=None, help="also write the rows as CSV")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (>= 2000)")
    p.add_argument("--bootstrap-seed", type=int, default=0, help="seed of the resampling")
    a = p.parse_args(argv)
    try:
        text = run(a.runs, a.out, a.csv, a.resamples, a.bootstrap_seed)
    except ValueError as e:
        print(f"rl_aggregate: {e}", file=sys.stderr)
        return 2
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
