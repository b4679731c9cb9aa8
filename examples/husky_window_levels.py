"""How loud each IMU axis is in the windows a classifier reads, real Husky against simulated,
and which part of the simulation makes it so.

Three tables, all on 1.7 s windows every 0.1 s at 100 Hz (the BorealTC classifiers' input):

1. **Levels.** Per BorealTC class and axis, the median over windows of ``ln(window std)``:
   the calibration half's windows of a moving robot (mean wheel speed >= 0.05 m/s, as
   ``sim2real`` keeps them; the half calibrate-sim fits on) against simulated drives of the
   class's material, 2 drives at each of 2 quantiles of its moving runs' wheel speeds.
2. **Which statistic carries the transfer.** A logistic regression trained on the real
   windows' statistics of one kind (the per-axis means, ``ln std``, ``ln`` RMS of the first
   difference, or ``ln`` power in six log-spaced bands) labels the simulated windows: balanced
   accuracy and the share of windows given each class.
3. **Where the band power differs.** Per class and axis, the median ln power of the simulated
   windows minus the real ones' in six log-spaced bands (the ones of table 2).
4. **Where the level comes from.** One drive per material at the class's median real speed,
   ``material_variation=0``, with the Husky's chassis-vibration model whole, with its lug
   impacts only, with its drivetrain ripple only, and without it (the rigid-body simulation
   and the IMU noise alone).

Simulated drives use design seeds (10000+ by default): this is a diagnosis, not a report.

    python examples/husky_window_levels.py PATH/TO/borealtc [--variation 1.0] [--seed 10000]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

WINDOW_S, HOP_S = 1.7, 0.1
N_BANDS = 6  # log-spaced bands of the window statistics


def windows(x: np.ndarray, rate: float) -> np.ndarray:
    """``[n, W, C]`` windows of ``WINDOW_S`` every ``HOP_S`` of ``x [T, C]``."""
    from terrain_env.experiments.sim2real import cut_windows

    return cut_windows(x, int(round(WINDOW_S * rate)), int(round(HOP_S * rate)))


def band_edges_hz(n: int, rate: float) -> list[tuple[float, float]]:
    """The six bands of :func:`window_stats` for windows of ``n`` samples (Hz)."""
    from classifiers.novelty import spectral_band_edges

    e = spectral_band_edges(n, N_BANDS)
    return [(a * rate / n, b * rate / n) for a, b in zip(e[:-1], e[1:], strict=True)]


def window_stats(X: np.ndarray) -> dict[str, np.ndarray]:
    """Per window and axis: mean, then ``classifiers.novelty.spectral_features``' ln std,
    ln RMS of the first difference and ln power in :data:`N_BANDS` log-spaced bands."""
    from classifiers.novelty import spectral_features

    X = np.asarray(X, np.float64)
    C = X.shape[2]
    F = spectral_features(X, N_BANDS)
    return {"mean": X.mean(axis=1), "ln std": F[:, :C], "ln diff": F[:, C:2 * C],
            "ln bands": F[:, 2 * C:]}


def drive_imu(material, speed: float, seconds: float, seed: int, variation: float,
              vibration, rate: float) -> np.ndarray:
    """One simulated lane drive's six IMU axes at ``rate``."""
    from terrain_env.experiments import calibrate as cal
    from terrain_env.experiments.reproduce.common import record_session
    from terrain_env.robots.rover.model import robot_vibration

    with cal.calibrated({material.name: material}), robot_vibration("husky", vibration):
        rec = record_session("rover", material.name, speed, seconds, seed, variant="husky",
                             material_variation=variation)
    names = list(rec["_channels"])
    return cal.resample(rec["sensors"][:, [names.index(a) for a in cal.IMU_AXES]],
                        rec["_rate"], rate)


def row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def main(argv: list[str] | None = None) -> None:
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    from terrain_env.experiments import calibrate as cal
    from terrain_env.experiments import sim2real as s2r
    from terrain_env.robots.rover.model import get_rover
    from terrain_env.terrain.materials import get_material

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", help="BorealTC's folder (<root>/<CLASS>/imu_N.csv.gz, pro_N.csv.gz)")
    ap.add_argument("--variation", type=float, default=1.0,
                    help="the level drives' material_variation (default 1, the env's default)")
    ap.add_argument("--seconds", type=float, default=12.0, help="seconds per drive")
    ap.add_argument("--seed", type=int, default=10_000,
                    help="first drive seed (default 10000, the design block)")
    args = ap.parse_args(argv)

    data, split = cal.load_split(args.root, list(cal.DEFAULT_MAPPING))
    targets = cal.real_targets(data, split)
    cols = [list(data.channels).index(a) for a in cal.IMU_AXES]
    rate = float(data.sample_rate_hz)
    top = get_rover("husky").max_speed
    vib = get_rover("husky").vibration
    classes = list(targets)
    W, H = int(round(WINDOW_S * rate)), int(round(HOP_S * rate))
    X, y, _ = s2r.real_set(data, split, "calibration", cols, W, H, s2r.MIN_WINDOW_SPEED)
    real_X, real_y, sim_X, sim_y = [X], list(y), [], []
    for cls, t in targets.items():
        material = get_material(cal.DEFAULT_MAPPING[cls])
        k = 0
        for v in cal.drive_speeds(t["speeds"], 2, top):
            for _ in range(2):
                w = windows(drive_imu(material, v, args.seconds, args.seed + k, args.variation,
                                      vib, rate), rate)
                k += 1
                sim_X.append(w)
                sim_y += [cls] * len(w)
    real = window_stats(np.concatenate(real_X))
    sim = window_stats(np.concatenate(sim_X))
    ry, sy = np.array(real_y), np.array(sim_y)

    print(f"## Levels: median ln(window std), {WINDOW_S:g} s windows at {rate:g} Hz "
          f"(sim: material_variation {args.variation:g}, seeds {args.seed}+)\n")
    print(row(["class", "source", *cal.IMU_AXES]))
    print(row(["---"] * (2 + len(cal.IMU_AXES))))
    for cls in classes:
        r, s = np.median(real["ln std"][ry == cls], 0), np.median(sim["ln std"][sy == cls], 0)
        print(row([cls, "real", *(f"{v:.2f}" for v in r)]))
        print(row([cls, "sim", *(f"{v:.2f}" for v in s)]))
        print(row([cls, "sim - real", *(f"{v:+.2f}" for v in s - r)]))

    print("\n## A real-trained logistic regression on one kind of statistic, on sim windows\n")
    print(row(["statistics", "balanced accuracy %", *(f"share called {c} %" for c in classes)]))
    print(row(["---"] * (2 + len(classes))))
    for kind in real:
        model = make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000))
        pred = model.fit(real[kind], ry).predict(sim[kind])
        bal = np.mean([np.mean(pred[sy == c] == c) for c in classes])
        print(row([kind, f"{100 * bal:.1f}", *(f"{100 * np.mean(pred == c):.0f}"
                                             for c in classes)]))

    bands = band_edges_hz(W, rate)
    print("\n## Where the band power differs: median ln band power, sim - real\n")
    print(row(["class", "axis", *(f"{lo:.1f}-{hi:.1f} Hz" for lo, hi in bands)]))
    print(row(["---"] * (2 + len(bands))))
    nb, na = len(bands), len(cal.IMU_AXES)
    for cls in classes:
        diff = (np.median(sim["ln bands"][sy == cls], 0)
                - np.median(real["ln bands"][ry == cls], 0)).reshape(nb, na)
        for j, a in enumerate(cal.IMU_AXES):
            print(row([cls, a, *(f"{d:+.2f}" for d in diff[:, j])]))

    print("\n## Where the level comes from: ln(window std), one drive per material at the "
          "class's median real speed, material_variation 0\n")
    print(row(["class", "material", "speed m/s", "simulation", *cal.IMU_AXES]))
    print(row(["---"] * (4 + len(cal.IMU_AXES))))
    parts = (("vibration model whole", vib),
             ("lug impacts only", dataclasses.replace(vib, ripple_ms2=0.0, ripple_per_nm=0.0)),
             ("drivetrain ripple only", dataclasses.replace(vib, impact_ms2=0.0)),
             ("no vibration model", None))
    for cls in classes:
        name = cal.DEFAULT_MAPPING[cls]
        v = float(np.median(targets[cls]["speeds"]))
        r = np.median(real["ln std"][ry == cls], 0)
        print(row([cls, "real", f"{v:.2f}", "BorealTC", *(f"{x:.2f}" for x in r)]))
        for label, vibration in parts:
            x = drive_imu(get_material(name), v, args.seconds, args.seed, 0.0, vibration, rate)
            s = np.median(np.log(windows(x, rate).std(axis=1) + 1e-9), 0)
            print(row([cls, name, f"{v:.2f}", label, *(f"{y:.2f}" for y in s)]), flush=True)


if __name__ == "__main__":
    main()
