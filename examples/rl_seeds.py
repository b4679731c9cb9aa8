"""Blind vs belief-aware PPO over several training seeds and layouts, then one summary table.

Runs ``examples/rl_compare.py`` once per (layout, training seed) with the hyper-parameters
chosen on selection seeds (``docs/results/2026-12-13-rl-rover.md``: PPO, 100k decisions,
``action_mode="speed"``, ``frame_skip=24``, 4 envs), evaluates every agent on the same report
seeds (20000+), and aggregates with ``examples/rl_aggregate.py`` into ``OUT/rl_summary.md``
(and ``OUT/rl_summary.csv``). One folder per run, ``OUT/LAYOUT/seedS``; a folder whose
``rl_compare.md`` exists and whose agents were trained with these settings is kept, so an
interrupted run resumes where it stopped (a folder trained otherwise is refused, not mixed in).

    python examples/rl_seeds.py --seeds 0,1,2,3,4 --layouts sarcevic2023,mixed \
        --classifier runs/benchmark/rover_sarcevic.safetensors --out runs/rl_seeds
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

HERE = Path(__file__).resolve().parent
# fixed before the report seeds were looked at; --steps and --n-envs exist for smoke runs
ALGO, ACTION_MODE, FRAME_SKIP, LOG_STD_INIT = "ppo", "speed", 24, -1.0


def _load(name: str) -> ModuleType:
    """A sibling example as a module (examples/ is not a package); on ``sys.path``, so the
    spawned processes of ``rl_compare --workers`` import it by name too."""
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    return importlib.import_module(name)


def _ints(text: str) -> list[int]:
    try:
        return [int(s) for s in text.split(",") if s.strip()]
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") \
            from e


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=_ints, default=[0, 1, 2, 3, 4],
                   help="training seeds (train block, 0-9999)")
    p.add_argument("--layouts", default="sarcevic2023,mixed", help="layout presets")
    p.add_argument("--steps", type=int, default=100_000, help="env steps per agent")
    p.add_argument("--n-envs", type=int, default=4, help="parallel envs per agent")
    p.add_argument("--eval-seeds", type=int, default=20, help="evaluation episodes per agent")
    p.add_argument("--eval-seed-offset", type=int, default=20_000,
                   help="first evaluation seed (report block)")
    p.add_argument("--classifier", default="",
                   help="saved classifier: a third agent trained with its belief, and the "
                        "oracle agent deployed with it")
    p.add_argument("--workers", type=int, default=2, help="agents trained in parallel")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples")
    p.add_argument("--out", default="runs/rl_seeds", help="output folder")
    return p.parse_args(argv)


def check(a: argparse.Namespace) -> list[str]:
    """The layouts; a ValueError before any training for a seed outside its block."""
    from terrain_env.experiments.compare import check_seeds
    from terrain_env.terrain.layout import PRESETS
    from terrain_env.utils.seeds import check_block

    if len(set(a.seeds)) != len(a.seeds) or not a.seeds:
        raise ValueError(f"--seeds must name distinct training seeds, got {a.seeds}")
    for s in a.seeds:
        check_block(s, 1, "train", "training seed")
    check_seeds(a.eval_seed_offset, a.eval_seeds)
    layouts = [s.strip() for s in a.layouts.split(",") if s.strip()]
    unknown = [s for s in layouts if s not in PRESETS]
    if unknown or not layouts:
        raise ValueError(f"unknown layout presets {unknown or layouts}; allowed: "
                         f"{sorted(PRESETS)}")
    if a.classifier and not Path(a.classifier).is_file():
        raise ValueError(f"--classifier {a.classifier}: no such file")
    return layouts


def complete(folder: Path, expected: dict, classifier: str) -> bool:
    """Whether ``folder`` holds a finished run with these settings; a ValueError when it holds
    one trained otherwise (resuming must not mix budgets)."""
    if not (folder / "rl_compare.md").is_file():
        return False
    agents = ["blind", "oracle"] + (["classifier"] if classifier else [])
    for name in agents:
        cfg_path = folder / name / "config.json"
        if not cfg_path.is_file():
            return False
        cfg = json.loads(cfg_path.read_text())
        for key, value in expected.items():
            if cfg.get(key) != value:
                raise ValueError(f"{cfg_path} has {key} {cfg.get(key)!r}, this run wants "
                                 f"{value!r}; use another --out or remove {folder}")
    if classifier and json.loads((folder / "classifier" / "config.json").read_text()).get(
            "belief") != classifier:
        raise ValueError(f"{folder}/classifier was trained with another classifier than "
                         f"{classifier}; use another --out or remove {folder}")
    return all((folder / f"eval_{name}" / "episodes.csv").is_file() for name in agents)


def main(argv: Sequence[str] | None = None) -> Path:
    """Train and evaluate what is missing, aggregate; returns the summary's path."""
    a = parse_args(argv)
    layouts = check(a)
    rl_compare, rl_aggregate = _load("rl_compare"), _load("rl_aggregate")
    out = Path(a.out)
    folders = []
    for layout in layouts:
        for seed in a.seeds:
            folder = out / layout / f"seed{seed}"
            folders.append(folder)
            expected = {"seed": seed, "algo": ALGO, "steps": a.steps, "n_envs": a.n_envs,
                        "env_kwargs": {"action_mode": ACTION_MODE, "frame_skip": FRAME_SKIP}}
            if complete(folder, expected, a.classifier):
                print(f"{folder}: complete, kept")
                continue
            print(f"{folder}: training")
            rl_compare.main(rl_compare.Args(
                robot="rover", steps=a.steps, seed=seed, algo=ALGO, n_envs=a.n_envs,
                classifier=a.classifier, layout=layout, eval_seeds=a.eval_seeds,
                eval_seed_offset=a.eval_seed_offset, log_std_init=LOG_STD_INIT,
                action_mode=ACTION_MODE, frame_skip=FRAME_SKIP, workers=a.workers,
                out=str(folder)))
    summary = out / "rl_summary.md"
    rl_aggregate.run(folders, summary, out / "rl_summary.csv", a.resamples)
    print(summary.read_text(), end="")
    return summary


if __name__ == "__main__":
    try:
        main()
    except ValueError as e:
        print(f"rl_seeds: {e}", file=sys.stderr)
        sys.exit(2)
