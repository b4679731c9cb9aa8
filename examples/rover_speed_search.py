"""Grid search of the rover's constant speed per material -> the scheduler's speed table.

Each material is driven alone (a 12 m single-material course, traverse task, lane assist) at
each commanded speed for several seeds; the table stores the mean return per (material, speed),
the best speed per material, and the best single ("blind") speed for each layout preset (the
speed maximising the summed return over the preset's materials, i.e. equal stripe lengths).

    python examples/rover_speed_search.py --seeds 2   # -> policies/scripted/rover_speed_table.json
"""

from __future__ import annotations

import argparse
import json
import os
import time
from multiprocessing import Pool

import numpy as np

from terrain_env.envs.rover import RoverEnv
from terrain_env.robots.rover import MAX_SPEED
from terrain_env.terrain.layout import PRESETS
from terrain_env.terrain.materials import MATERIAL_NAMES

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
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
        "wall_s": round(time.time() - t0, 1),
    }
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(table, f, indent=1)
    os.replace(tmp, args.out)
    for m in MATERIAL_NAMES:
        print(f"{m:16s} best {best[m]:.1f}  " + " ".join(f"{x:6.2f}" for x in grid[m]))
    print("blind:", table["blind"], table["blind_by_layout"], f"({table['wall_s']} s)")


if __name__ == "__main__":
    main()
