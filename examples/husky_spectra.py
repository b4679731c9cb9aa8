"""Where each IMU axis's vibration power lies, real Husky against simulated.

For each BorealTC class, the Welch PSD (100 Hz, 2.56 s segments) of each calibration-half run
(the half calibrate-sim fits on) and of simulated drives of the class's material at quantiles
of those runs' wheel speeds; per axis, the share of its power (above 0 Hz) in each of
``calibrate.BANDS_HZ``, from the median PSD over runs or drives, and the sim/real ratio of
the total. A spectral classifier reads these shapes, so a simulator whose power sits in other
bands than the real robot's transfers badly even with the right variances.

    python examples/husky_spectra.py PATH/TO/borealtc [--materials materials.json]
        [--axes acc_x,acc_z,gyro_x] [--variation 1.0]
"""

from __future__ import annotations

import argparse

import numpy as np


def band_shares(x: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """The power of ``x [n, C]`` per band of ``BANDS_HZ`` ([bands, C]), and its total."""
    from terrain_env.experiments import calibrate as cal

    bands = cal.band_powers(x, rate)
    return bands, bands.sum(axis=0)


def main(argv: list[str] | None = None) -> None:
    from terrain_env.experiments import calibrate as cal
    from terrain_env.experiments.reproduce.common import record_session
    from terrain_env.robots.rover.model import get_rover, robot_vibration
    from terrain_env.terrain.materials import get_material

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", help="BorealTC's folder (<root>/<CLASS>/imu_N.csv.gz, pro_N.csv.gz)")
    ap.add_argument("--materials", default=None,
                    help="a calibrate-sim materials.json to drive (default: the catalogue's)")
    ap.add_argument("--axes", default="acc_x,acc_z,gyro_x", help="axes to print")
    ap.add_argument("--variation", type=float, default=1.0, help="the drives' material_variation")
    ap.add_argument("--seconds", type=float, default=10.0, help="seconds per drive")
    ap.add_argument("--seed", type=int, default=100,
                    help="first drive seed (default 100, the train block; 20000: report seeds)")
    args = ap.parse_args(argv)
    axes = args.axes.split(",")
    bad = [a for a in axes if a not in cal.IMU_AXES]
    if bad:
        raise SystemExit(f"--axes: unknown {bad}; allowed: {list(cal.IMU_AXES)}")

    data, split = cal.load_split(args.root, list(cal.DEFAULT_MAPPING))
    targets = cal.real_targets(data, split)
    by_id = {r["attrs"]["run_id"]: r for r in data.runs}
    cols = [list(data.channels).index(a) for a in cal.IMU_AXES]
    rate = float(data.sample_rate_hz)
    fitted = cal.load_calibrated(args.materials) if args.materials else {}
    vib = None
    if args.materials:
        from terrain_env.experiments.calibrate_vibration import load_vibration

        vib = load_vibration(args.materials)
    top = get_rover("husky").max_speed
    bands = [f"{lo:g}-{hi:g}" for lo, hi in cal.BANDS_HZ]
    print(f"| class | axis | source | {' | '.join(bands)} | power sim/real |")
    print("| --- | --- | --- |" + " --- |" * (len(bands) + 1))
    for cls, t in targets.items():
        real = [band_shares(np.asarray(by_id[rid]["sensors"], float)[:, cols], rate)
                for rid in t["moving"]]
        material = fitted.get(cal.DEFAULT_MAPPING[cls], get_material(cal.DEFAULT_MAPPING[cls]))
        sims = []
        with cal.calibrated({material.name: material}), \
                robot_vibration("husky", vib or get_rover("husky").vibration):
            for k, v in enumerate(cal.drive_speeds(t["speeds"], 4, top)):
                rec = record_session("rover", material.name, v, args.seconds, args.seed + k,
                                     variant="husky", material_variation=args.variation)
                names = list(rec["_channels"])
                x = cal.resample(rec["sensors"][:, [names.index(a) for a in cal.IMU_AXES]],
                                 rec["_rate"], rate)
                sims.append(band_shares(x, rate))
        for a in axes:
            j = cal.IMU_AXES.index(a)
            rows = {}
            for source, got in (("real", real), ("sim", sims)):
                b = np.median([g[0][:, j] for g in got], axis=0)
                rows[source] = (100 * b / b.sum(), float(np.median([g[1][j] for g in got])))
            ratio = rows["sim"][1] / rows["real"][1]
            for source, (share, _) in rows.items():
                cells = " | ".join(f"{s:.0f}" for s in share)
                last = f"{ratio:.2f}" if source == "sim" else ""
                print(f"| {cls} | {a} | {source} | {cells} | {last} |", flush=True)


if __name__ == "__main__":
    main()
