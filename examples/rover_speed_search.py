"""Grid search of the rover's constant speed per material -> the scheduler's speed table.

Each material is driven alone (a 12 m single-material course, traverse task, lane assist) at
each commanded speed for several seeds; the table stores the mean return per (material, speed),
the best speed per material, and the best single ("blind") speed for each layout preset (the
speed maximising the summed return over the preset's materials, i.e. equal stripe lengths).

Optionally (``--tune-layout sarcevic2023 --tune-seeds N``) the speeds of that preset's
materials, and its blind speed, are then tuned on the mixed course itself (stripes shuffled
per seed, seeds 0..N-1; ``compare`` keeps 10000+ for evaluation): on a course the speed is
rate-limited at every border, so a material's best speed on its own (concrete 2.0 m/s) can
lose on a course (it enters sand at 2 m/s). Coordinate descent over each material's ``--top``
best grid speeds, the oracle scheduler's mean course return deciding; the blind speed is the
best of the grid on the same episodes.

    python examples/rover_speed_search.py --seeds 2 --tune-layout sarcevic2023 --tune-seeds 12
    # -> policies/scripted/rover_speed_table.json
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import Pool

import numpy as np

from terrain_env.envs.rover import RoverEnv
from terrain_env.robots.rover import MAX_SPEED
from terrain_env.terrain.layout import PRESETS
from terrain_env.terrain.materials import MATERIAL_NAMES
from terrain_env.utils.files import write_json

SPEEDS = (0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0)
COURSE_M = 12.0


def episode_return(job: tuple[str, float, int]) -> float:
    material, speed, seed = job
    env = RoverEnv(layout={"kind": "stripes", "materials": [material], "length_m": COURSE_M,
                           "lead_in_m": 0.0})
    env.reset(seed=seed)
    total = 0.0
    for _ in range(5000):
        _, r, term, _, _ = env.step(np.array([speed / MAX_SPEED, 0.0], np.float32))
        total += r
        if term:
            break
    return total


def run_course(job: tuple[dict, dict | None, float, int]) -> float:
    """One course episode: the oracle scheduler (material under the chassis -> its speed,
    as ``compare``'s oracle belief) if ``speeds`` is given, else the constant ``blind``."""
    from terrain_env.registration import time_limit_steps

    layout, speeds, blind, seed = job
    env = RoverEnv(layout=layout)
    _, info = env.reset(seed=seed)
    total = 0.0
    for _ in range(time_limit_steps("terrain_env/Rover-v0")):
        v = blind if speeds is None else speeds.get(info["terrain"], blind)
        _, r, term, _, info = env.step(np.array([v / MAX_SPEED, 0.0], np.float32))
        total += r
        if term:
            break
    return total


def tune_on_course(preset: str, grid: dict[str, list[float]], seeds: int, top: int,
                   workers: int, rounds: int = 2) -> dict:
    """Coordinate descent of ``preset``'s material speeds on its shuffled course (mean return
    over seeds 0..seeds-1), and the best single speed on the same episodes."""
    from terrain_env.experiments.compare import held_out_layout

    layout = held_out_layout(preset)
    materials = list(layout["materials"])
    speeds = {m: SPEEDS[int(np.argmax(grid[m]))] for m in materials}
    cands = {m: [SPEEDS[j] for j in np.argsort(grid[m])[::-1][:top]] for m in materials}
    cache: dict[tuple, float] = {}
    with ProcessPoolExecutor(workers) as pool:

        def score(table: dict | None, blind: float) -> float:
            key = (blind,) if table is None else tuple(sorted(table.items()))
            if key not in cache:
                jobs = [(layout, table, blind, s) for s in range(seeds)]
                cache[key] = float(np.mean(list(pool.map(run_course, jobs))))
            return cache[key]

        blind_scores = {v: score(None, v) for v in SPEEDS}
        blind = max(blind_scores, key=blind_scores.get)
        for _ in range(rounds):
            changed = False
            for m in materials:
                trial = {v: score({**speeds, m: v}, blind) for v in cands[m]}
                v = max(trial, key=trial.get)
                changed |= v != speeds[m]
                speeds[m] = v
            if not changed:
                break
        oracle = score(speeds, blind)
    return {"layout": preset, "materials": materials, "seeds": seeds, "top": top,
            "speeds": speeds, "blind": blind, "oracle_return": oracle,
            "blind_return": blind_scores[blind],
            "blind_returns": {str(v): r for v, r in blind_scores.items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tune-layout", default="",
                    help="tune this preset's material speeds and blind speed on its course")
    ap.add_argument("--tune-seeds", type=int, default=12)
    ap.add_argument("--top", type=int, default=5,
                    help="candidate speeds per material in the course tuning")
    ap.add_argument("--out", default="policies/scripted/rover_speed_table.json")
    args = ap.parse_args()
    t0 = time.time()
    jobs = [(m, v, s) for m in MATERIAL_NAMES for v in SPEEDS for s in range(args.seeds)]
    with Pool(args.workers) as pool:
        rets = pool.map(episode_return, jobs, chunksize=4)
    grid = {m: [float(np.mean([r for (mm, vv, _), r in zip(jobs, rets, strict=True)
                               if mm == m and vv == v])) for v in SPEEDS]
            for m in MATERIAL_NAMES}
    best = {m: SPEEDS[int(np.argmax(row))] for m, row in grid.items()}

    def blind_for(materials) -> float:
        return SPEEDS[int(np.argmax(np.sum([grid[m] for m in materials], axis=0)))]

    rover_presets = {k: v["materials"] for k, v in PRESETS.items()
                     if all(m in grid for m in v["materials"])}
    table = {
        "description": "best constant speed (m/s) per material and best single speed per "
                       "layout; mean traverse return over a 12 m single-material course",
        "command": f"python examples/rover_speed_search.py --seeds {args.seeds}",
        "seeds": args.seeds, "speeds_grid": list(SPEEDS), "returns": grid,
        "speeds": best, "blind": blind_for(MATERIAL_NAMES),
        "blind_by_layout": {k: blind_for(v) for k, v in rover_presets.items()},
    }
    command = table["command"]
    if args.tune_layout:
        tuned = tune_on_course(args.tune_layout, grid, args.tune_seeds, args.top, args.workers)
        table["speeds"] = {**best, **tuned["speeds"]}
        table["tuned_on_course"] = tuned
        command += (f" --tune-layout {args.tune_layout} --tune-seeds {args.tune_seeds}"
                    f" --top {args.top}")
        print(f"tuned on {args.tune_layout} ({args.tune_seeds} seeds): speeds "
              f"{tuned['speeds']}, blind {tuned['blind']}; oracle {tuned['oracle_return']:.3f}"
              f" vs blind {tuned['blind_return']:.3f}")
    table["command"] = command
    table["wall_s"] = round(time.time() - t0, 1)
    write_json(args.out, table)
    for m in MATERIAL_NAMES:
        print(f"{m:16s} best {best[m]:.1f}  " + " ".join(f"{x:6.2f}" for x in grid[m]))
    print("blind:", table["blind"], table["blind_by_layout"], f"({table['wall_s']} s)")


if __name__ == "__main__":
    main()
