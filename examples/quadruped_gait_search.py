"""Grid search of trot settings per terrain condition -> policies/scripted/gait_table.json.

For each of paper 002's conditions (the materials of layout presets flat, slippery, slope,
uneven, soft; see ``CONDITION_LAYOUTS``) and each setting (speed factor x step height x step
frequency), run the velocity task with a constant setting and average the episode return over
seeds. The table keeps the best setting
per condition and the best single setting over all conditions (the blind controller), so it
shows whether knowing the terrain pays.

Optionally (``--tune-seeds N``) both are then tuned on the mixed ``fusion2025`` course itself
(30 s episodes, seeds 0..N-1; ``compare`` uses 10000+): the blind setting among the ``--top``
best overall, and each condition's setting among its ``--top`` best, by coordinate descent
from the search's choice. A per-condition optimum ignores that on a course the seconds spent
on one stripe are not spent on the next: walking the bricks slowly earns more per second there
but less per episode.

    python examples/quadruped_gait_search.py --seeds 8 --seconds 15 --workers 2 \
        --tune-seeds 24 --top 5 --course-seeds 20   # policies/scripted/gait_table.json
"""

from __future__ import annotations

import argparse
import itertools
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from policies.scripted.quadruped import CONDITIONS, GAIT_TABLE, GaitScheduler, GaitSetting
from terrain_env.envs.quadruped import QuadrupedEnv
from terrain_env.utils.files import write_json

# Per condition: the materials of its layout preset, in stripes long enough that no setting
# reaches the end within an episode (finishing early would cut a fast gait's return short);
# shuffled per seed so both materials of a condition come first in some runs.
CONDITION_LAYOUTS: dict[str, dict] = {
    "flat": {"kind": "stripes", "materials": ["concrete", "synthetic_track"], "length_m": 6.0,
             "shuffle": True},
    "slippery": {"kind": "stripes", "materials": ["snow", "sand"], "length_m": 6.0,
                 "shuffle": True},
    "slope": {"kind": "stripes", "materials": ["slope", "slope"], "length_m": 6.0},
    "uneven": {"kind": "stripes", "materials": ["uneven_bricks"], "length_m": 12.0},
    "soft": {"kind": "stripes", "materials": ["grass", "carpet"], "length_m": 6.0,
             "shuffle": True},
}
# the default grid keeps every optimum inside it (a 3 x 3 x 3 grid up to 1.2 x and 3.5 Hz had
# them on its edge); the trot's limits are terrain_env.robots.quadruped.gait.GAIT_RANGES
# (vx <= 1.2 m/s)
SPEED_FACTORS = (0.6, 0.9, 1.2, 1.5)
STEP_HEIGHTS = (0.04, 0.07, 0.10)
STEP_FREQS = (2.5, 3.0, 3.5, 4.0)


def _floats(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}") from None
    return vals


def run_episode(args: tuple[dict, GaitSetting, int, int]) -> dict:
    """One episode of a constant setting; return, fall and distance."""
    layout, setting, seed, steps = args
    env = QuadrupedEnv(layout=layout, texture_seed=seed)
    _, info = env.reset(seed=seed)
    total, fell = 0.0, False
    for _ in range(steps):
        _, r, term, trunc, info = env.step(setting.action(info["command"]))
        total += r
        if term:
            fell = info["termination"] in ("tilted", "fell_low", "physics_error")
            break
    return {"return": total, "fell": fell, "x": float(info["position"][0])}


def run_course(args: tuple[dict, bool, int, int]) -> dict:
    """One episode of the gait scheduler (oracle labels, or blind) on a course layout."""
    table, blind, seed, steps = args
    sched = GaitScheduler(table, blind=blind)
    env = QuadrupedEnv(layout="fusion2025", texture_seed=seed)
    _, info = env.reset(seed=seed)
    total, fell = 0.0, False
    for _ in range(steps):
        _, r, term, _, info = env.step(sched.action(info["command"], info["terrain_labels"]))
        total += r
        if term:
            fell = info["termination"] in ("tilted", "fell_low", "physics_error")
            break
    return {"return": total, "fell": fell, "x": float(info["position"][0])}


def _table(grid: list[GaitSetting], assign: dict[str, int], blind: int) -> dict:
    """A gait table (as GaitScheduler reads it) from grid indices."""
    return {"conditions": {c: dict(grid[i].__dict__) for c, i in assign.items()},
            "blind": dict(grid[blind].__dict__)}


def tune_on_course(grid: list[GaitSetting], mean: np.ndarray, blind: int, seeds: int,
                   top: int, workers: int, rounds: int = 2) -> tuple[dict, int, dict]:
    """Coordinate descent of the condition settings (and a search of the blind one) on the
    fusion2025 course: mean 30 s return over seeds 0..seeds-1 decides. Returns (condition ->
    grid index, blind grid index, scores)."""
    assign = {c: int(np.argmax(mean[i])) for i, c in enumerate(CONDITIONS)}
    cands = {c: [int(j) for j in np.argsort(-mean[i])[:top]] for i, c in enumerate(CONDITIONS)}
    cache: dict[tuple, float] = {}
    with ProcessPoolExecutor(workers) as pool:

        def score(assign: dict[str, int], blind_i: int, blind_mode: bool) -> float:
            key = (blind_mode, blind_i) if blind_mode else (False, *assign.values())
            if key not in cache:
                table = _table(grid, assign, blind_i)
                jobs = [(table, blind_mode, seed, 1500) for seed in range(seeds)]
                cache[key] = float(np.mean([r["return"] for r in pool.map(run_course, jobs)]))
            return cache[key]

        blind_cands = [int(j) for j in np.argsort(-mean.sum(axis=0))[:top]]
        blind_scores = {j: score(assign, j, True) for j in blind_cands}
        best_blind = max(blind_scores, key=blind_scores.get)
        for _ in range(rounds):
            changed = False
            for c in CONDITIONS:
                trial = {j: score({**assign, c: j}, best_blind, False) for j in cands[c]}
                j = max(trial, key=trial.get)
                changed |= j != assign[c]
                assign[c] = j
            if not changed:
                break
        oracle = score(assign, best_blind, False)
    scores = {"blind": blind_scores[best_blind], "oracle": oracle,
              "blind_candidates": {str(grid[j]): v for j, v in blind_scores.items()}}
    return assign, best_blind, scores


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=GAIT_TABLE)
    p.add_argument("--speed-factors", type=_floats, default=SPEED_FACTORS)
    p.add_argument("--step-heights", type=_floats, default=STEP_HEIGHTS)
    p.add_argument("--step-freqs", type=_floats, default=STEP_FREQS)
    p.add_argument("--tune-seeds", type=int, default=0,
                   help="tune blind and condition settings on the fusion2025 course with this "
                        "many 30 s episodes per candidate (0: keep the per-condition optima)")
    p.add_argument("--top", type=int, default=5, help="candidates per condition when tuning")
    p.add_argument("--course-seeds", type=int, default=6,
                   help="episodes of 30 s on the fusion2025 course (seeds 1000+), oracle vs "
                        "blind (0: skip)")
    a = p.parse_args()
    steps = int(round(a.seconds / 0.02))
    grid = [GaitSetting(*s) for s in itertools.product(a.speed_factors, a.step_heights,
                                                        a.step_freqs)]
    jobs = [(CONDITION_LAYOUTS[c], s, seed, steps) for c in CONDITIONS for s in grid
            for seed in range(a.seeds)]
    with ProcessPoolExecutor(a.workers) as pool:
        res = list(pool.map(run_episode, jobs, chunksize=4))
    ret = np.array([r["return"] for r in res]).reshape(len(CONDITIONS), len(grid), a.seeds)
    falls = np.array([r["fell"] for r in res]).reshape(ret.shape).mean(axis=2)
    mean = ret.mean(axis=2)  # [condition, setting]
    blind = int(np.argmax(mean.sum(axis=0)))
    table = {"grid": {"speed_factor": a.speed_factors, "step_height": a.step_heights,
                      "step_freq": a.step_freqs},
             "episode_s": a.seconds, "seeds": a.seeds, "conditions": {},
             "blind": {**grid[blind].__dict__, "returns": {}}}
    print("| condition | best speed factor | step height m | step freq Hz | return | falls |"
          " blind return | blind falls |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for i, c in enumerate(CONDITIONS):
        b = int(np.argmax(mean[i]))
        table["conditions"][c] = {**grid[b].__dict__, "return": float(mean[i, b]),
                                  "fall_rate": float(falls[i, b])}
        table["blind"]["returns"][c] = float(mean[i, blind])
        s = grid[b]
        print(f"| {c} | {s.speed_factor} | {s.step_height} | {s.step_freq} | {mean[i, b]:.2f} |"
              f" {falls[i, b]:.0%} | {mean[i, blind]:.2f} | {falls[i, blind]:.0%} |")
    oracle, blind_total = mean.max(axis=1).sum(), mean[:, blind].sum()
    table["oracle_total"], table["blind_total"] = float(oracle), float(blind_total)
    print(f"blind setting {grid[blind]}: total {blind_total:.2f}; oracle total {oracle:.2f} "
          f"(+{oracle - blind_total:.2f})")
    if a.tune_seeds:
        assign, tb, scores = tune_on_course(grid, mean, blind, a.tune_seeds, a.top, a.workers)
        for i, c in enumerate(CONDITIONS):
            j = assign[c]
            table["conditions"][c] = {**grid[j].__dict__, "return": float(mean[i, j]),
                                      "fall_rate": float(falls[i, j]),
                                      "search_best": table["conditions"][c]}
        table["blind"] = {**grid[tb].__dict__,
                          "returns": {c: float(mean[i, tb]) for i, c in enumerate(CONDITIONS)},
                          "search_best": table["blind"]}
        table["tuned_on_course"] = {"seeds": a.tune_seeds, "top": a.top, **scores}
        print(f"tuned on the course ({a.tune_seeds} seeds x 30 s): blind {grid[tb]} "
              f"{scores['blind']:.2f}; oracle {scores['oracle']:.2f}")
        for c in CONDITIONS:
            print(f"  {c}: {grid[assign[c]]}")
    if a.course_seeds:
        # seeds 1000+: neither the search's, the tuning's (0..) nor compare's (10000+)
        jobs = [(table, blind, 1000 + seed, 1500) for blind in (False, True)
                for seed in range(a.course_seeds)]
        with ProcessPoolExecutor(a.workers) as pool:
            res = list(pool.map(run_course, jobs))
        course = {}
        for k, name in enumerate(("oracle", "blind")):
            part = res[k * a.course_seeds : (k + 1) * a.course_seeds]
            course[name] = {"return": float(np.mean([r["return"] for r in part])),
                            "return_std": float(np.std([r["return"] for r in part])),
                            "fall_rate": float(np.mean([r["fell"] for r in part])),
                            "distance_m": float(np.mean([r["x"] for r in part]))}
            print(f"fusion2025 course, 30 s x {a.course_seeds} seeds (1000+), {name}: "
                  f"return {course[name]['return']:.2f} +- {course[name]['return_std']:.2f}, "
                  f"falls {course[name]['fall_rate']:.0%}, x {course[name]['distance_m']:.1f} m")
        table["course_fusion2025"] = course
    write_json(a.out, table)


if __name__ == "__main__":
    main()
