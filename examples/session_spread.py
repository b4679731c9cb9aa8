"""How much two recordings on one ground differ, real against simulated.

For each BorealTC class: the spread over its calibration-half runs (the half calibrate-sim fits
on; moving runs only) of each IMU axis's vibration level (standard deviation after a 1 s
moving average is removed, at 100 Hz), as the standard deviation of its natural log. The
simulated Husky drives the class's material once per real run at that run's wheel speed,
``--seeds`` times (seeds from ``--seed``), with ``material_variation`` 0 and ``--variation``; the
same spread over those drives. A sim spread far below the real one means the simulator's
sessions are more alike than real ones (classifiers find it too easy); a spread from speeds
alone is what variation 0 shows.

    python examples/session_spread.py PATH/TO/borealtc [--seeds 3] [--seconds 8]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

AXES = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")


def log_spread(stats: list[dict[str, float]]) -> list[float]:
    """Per axis, the standard deviation over runs of ln(std), ``std = sqrt(var_axis)``."""
    logs = np.array([[0.5 * math.log(max(s[f"var_{a}"], 1e-12)) for a in AXES] for s in stats])
    return [float(v) for v in logs.std(axis=0, ddof=1)]


def main(argv: list[str] | None = None) -> None:
    from terrain_env.experiments import calibrate as cal
    from terrain_env.experiments.reproduce.common import record_session
    from terrain_env.robots.rover.model import get_rover

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", help="BorealTC's folder (<root>/<CLASS>/imu_N.csv.gz, pro_N.csv.gz)")
    ap.add_argument("--seeds", type=int, default=3, help="sim drives per real run (default 3)")
    ap.add_argument("--seconds", type=float, default=8.0, help="seconds per drive (default 8)")
    ap.add_argument("--variation", type=float, default=1.0,
                    help="material_variation of the varied drives (default 1.0)")
    ap.add_argument("--seed", type=int, default=0,
                    help="first drive seed (default 0, the train block; 20000: report seeds)")
    args = ap.parse_args(argv)

    data, split = cal.load_split(args.root, list(cal.DEFAULT_MAPPING))
    targets = cal.real_targets(data, split)
    top = get_rover("husky").max_speed
    head = " | ".join(AXES)
    print(f"| class | runs | source | {head} |\n| --- | --- | --- |" + " --- |" * len(AXES))
    seed = args.seed
    for cls, t in targets.items():
        material = cal.DEFAULT_MAPPING[cls]
        real = [t["runs"][r] for r in t["moving"]]
        rows = {"real": real}
        drives = [(float(np.clip(v, cal.MIN_SPEED, top)), seed + k)
                  for j, v in enumerate(t["speeds"]) for k in range(j * args.seeds,
                                                                    (j + 1) * args.seeds)]
        seed += len(drives)
        for s in (0.0, args.variation):  # the same speeds and seeds, without and with
            sims = []
            for speed, sd in drives:
                rec = record_session("rover", material, speed, args.seconds, sd,
                                     variant="husky", material_variation=s)
                sims.append(cal.statistics(rec["sensors"], rec["_channels"], rec["_rate"]))
            rows[f"sim, variation {s:g}"] = sims
        for source, stats in rows.items():
            cells = " | ".join(f"{s:.2f}" for s in log_spread(stats))
            print(f"| {cls} | {len(real)} | {source} ({len(stats)}) | {cells} |", flush=True)


if __name__ == "__main__":
    main()
