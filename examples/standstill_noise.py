"""The IMU standing still: BorealTC's Husky against the simulated one.

Real: every stretch of at least 3 s in which both wheel speeds read under 1 mm/s (1 s cut at
each end); per IMU axis at 100 Hz, the standard deviation after a 1 s moving average and the
median absolute sample-to-sample step (what the time-domain features' thresholds and counts
read). Sim: the Husky standing on asphalt for 7 s (``--seed``), resampled to 100 Hz as
``sim2real`` does, with the sensor stream as the env gives it (noise, motor and chassis
effects; the Husky's IMU noise is ``model.HUSKY_IMU_NOISE``, fitted by ``calibrate-sim
--rest``), with the IMU's white noise off, and with ``sensor_noise=False`` (the rigid
simulation's own jitter: the motor and chassis terms go with the noise).

    python examples/standstill_noise.py PATH/TO/borealtc [--seed 20000]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

AXES = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")
RATE = 100.0


def _stats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from scipy.ndimage import uniform_filter1d

    hp = x - uniform_filter1d(x, int(RATE), axis=0, mode="nearest")
    return hp.std(axis=0), np.median(np.abs(np.diff(x, axis=0)), axis=0)


def _row(name: str, sd: np.ndarray, step: np.ndarray) -> str:
    return (f"| {name} | " + " | ".join(f"{a:.3g} / {b:.3g}" for a, b in zip(sd, step,
                                                                           strict=True)) + " |")


def main(argv: list[str] | None = None) -> None:
    from terrain_env.envs.rover import RoverEnv
    from terrain_env.experiments import calibrate as cal
    from terrain_env.experiments.calibrate_rest import imu_noise_of
    from terrain_env.experiments.reproduce.common import single_material_layout

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", help="BorealTC's folder (<root>/<CLASS>/imu_N.csv.gz, pro_N.csv.gz)")
    ap.add_argument("--seed", type=int, default=20000, help="the simulated episode's seed")
    args = ap.parse_args(argv)

    data, _ = cal.load_split(args.root, list(cal.DEFAULT_MAPPING))
    ch = list(data.channels)
    cols = [ch.index(a) for a in AXES]
    real = []
    for r in data.runs:
        x = np.asarray(r["sensors"], np.float64)
        still = (np.abs(x[:, ch.index("velL")]) < 1e-3) & (np.abs(x[:, ch.index("velR")]) < 1e-3)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            if b - a >= 3 * RATE:
                real.append(_stats(x[a + int(RATE):b - int(RATE)][:, cols]))
    print(f"{len(real)} real stretches standing still\n")
    print("Per axis: std after a 1 s moving average / median |step| (m/s^2, rad/s), 100 Hz\n")
    print("| source | " + " | ".join(AXES) + " |")
    print("| --- |" + " --- |" * len(AXES))
    print(_row(f"real, median of {len(real)}", np.median([s for s, _ in real], axis=0),
               np.median([d for _, d in real], axis=0)))
    quiet = {a: dataclasses.replace(n, white_std=0.0) for a, n in imu_noise_of("husky").items()}
    cases = {"sim, as the env streams it": {},
             "sim, the IMU's white noise off": {"noise_overrides": quiet},
             "sim, sensor_noise=False": {"sensor_noise": False}}
    for label, kw in cases.items():
        env = RoverEnv(layout=single_material_layout("asphalt", 10.0), robot="husky",
                       action_mode="velocity", lane_assist=False, **kw)
        env.reset(seed=args.seed)
        blocks = [env.step(np.zeros(2, np.float32))[4]["sensors"]
                  for _ in range(int(round(7.5 / env.dt)))]
        names = env.sensor_channels
        x = np.concatenate(blocks)[:, [names.index(a) for a in AXES]]
        env.close()
        y = cal.resample(x, env.sensor_rate_hz, RATE)[int(RATE):]  # after the settle
        print(_row(label, *_stats(y)))


if __name__ == "__main__":
    main()
