"""The demo (``make demo``): signatures, then a classifier in the loop against blind and oracle.

1. Drives the rover at a constant speed over the ``sarcevic2023`` course and prints, per
   material, vibration RMS (accelerometer minus its 0.1 s moving average), mean sinkage and
   mean wheel slip; writes ``imu_trace.png`` and ``signatures.csv``.
2. Collects a small rover dataset (scripted drives, seeds 0..), trains ``sarcevic2023`` on it
   (0.5 s windows; reused when ``runs/demo/sarcevic2023`` already exists), and runs
   ``compare`` for the scripted speed scheduler with belief ``none`` (blind), the classifier
   and the ``oracle`` on held-out layouts (shuffled stripes, seeds from 10 000), printing the
   table and writing the plots under ``runs/demo/compare``.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from terrain_env.envs.rover import RoverEnv
from terrain_env.experiments.signatures import high_pass_rms, wheel_penetration
from terrain_env.utils.files import save_figure, write_atomic
from terrain_env.utils.outputs import Output


def drive(layout: str = "sarcevic2023", speed: float = 1.0, seed: int = 0) -> dict:
    """One constant-speed run; per-substep accelerometer, per-step terrain, sinkage, slip."""
    env = RoverEnv(layout=layout)
    env.reset(seed=seed)
    ch = env.sensor_channels
    acc_i = [ch.index(f"acc_{k}") for k in "xyz"]
    a = np.array([speed / env.robot.max_speed, 0.0])
    acc, terrain, sink, slip, xs = [], [], [], [], []
    for _ in range(env.spec.max_episode_steps if env.spec else 5000):
        _, _, term, _, info = env.step(a)
        acc.append(info["sensors"][:, acc_i])
        terrain.append(info["terrain"])
        sink.append(wheel_penetration(env))
        slip.append(info["wheel_slip"])
        xs.append(info["position"][0])
        if term:
            break
    env.close()
    return {"acc": np.stack(acc), "terrain": terrain, "sinkage": np.array(sink),
            "slip": np.array(slip), "x": np.array(xs), "dt": env.dt,
            "rate": env.sensor_rate_hz, "termination": info["termination"]}


def summarise(run: dict) -> list[dict]:
    rows = []
    terrain = np.array(run["terrain"], dtype=object)
    window = int(0.1 * run["rate"])
    for mat in dict.fromkeys(run["terrain"]):
        if mat is None:
            continue
        sel = np.flatnonzero(terrain == mat)[25:]  # skip the transition into the stripe
        if sel.size < 10:
            continue
        rows.append({
            "material": mat,
            "vibration_rms": high_pass_rms(run["acc"][sel].reshape(-1, 3).astype(float), window),
            "sinkage_mm": 1000 * float(run["sinkage"][sel].mean()),
            "slip_m_s": float(run["slip"][sel].mean()),
        })
    return rows


def plot_trace(run: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from terrain_env.terrain.materials import get_material

    acc = run["acc"]  # [steps, substeps, 3]
    t = np.arange(acc.shape[0] * acc.shape[1]) / run["rate"]
    fig, ax = plt.subplots(figsize=(11, 4))
    for k, name in enumerate("xyz"):
        ax.plot(t, acc[:, :, k].ravel(), lw=0.4, label=f"acc_{name}")
    terr = run["terrain"]
    start = 0
    for i in range(1, len(terr) + 1):
        if i == len(terr) or terr[i] != terr[start]:
            if terr[start] is not None:
                ax.axvspan(start * run["dt"], i * run["dt"], alpha=0.3,
                           color=get_material(terr[start]).rgba[:3], lw=0)
                ax.text((start + i) / 2 * run["dt"], ax.get_ylim()[1] * 0.95, terr[start],
                        ha="center", va="top", fontsize=8)
            start = i
    ax.set(xlabel="time (s)", ylabel="acceleration (m/s^2)",
           title="Rover IMU over the course, shaded by true terrain")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def write_csv(rows: list[dict], path: Path) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, buf.getvalue())


def run_signatures(out_dir: str | Path = "runs/demo", layout: str = "sarcevic2023",
                   speed: float = 1.0, seed: int = 0) -> list[dict]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    run = drive(layout, speed, seed)
    rows = summarise(run)
    print(f"Rover at {speed} m/s over '{layout}' (seed {seed}), ended: {run['termination']}")
    print(f"{'material':<16} {'vib RMS m/s^2':>14} {'sinkage mm':>11} {'slip m/s':>9}")
    for r in rows:
        print(f"{r['material']:<16} {r['vibration_rms']:>14.3f} {r['sinkage_mm']:>11.2f} "
              f"{r['slip_m_s']:>9.3f}")
    write_csv(rows, out / "signatures.csv")
    plot_trace(run, out / "imu_trace.png")
    print(f"wrote {out / 'signatures.csv'} and {out / 'imu_trace.png'}")
    return rows


def demo_outputs(out_dir: str | Path, retrain: bool = False, role: str = "out") -> list[Output]:
    """The folder and the files :func:`run_demo` writes at its top level (the dataset and
    model only when they are made anew)."""
    out = Path(out_dir)
    where = f"written by the demo in {role}"
    files = [("signatures.csv", "text"), ("imu_trace.png", "png"), ("compare", "folder")]
    if retrain or not (out / "sarcevic2023").exists():
        files += [("data.h5", "hdf5"), ("sarcevic2023", "safetensors")]
    outs = [Output(out, "folder", role)]
    outs += [Output(out / n, kind, where, named=False) for n, kind in files]
    if retrain or not (out / "sarcevic2023").exists():
        from terrain_env.experiments.train_classifier import train_outputs

        outs.append(train_outputs(out / "sarcevic2023")[1])
    return outs


def run_demo(out_dir: str | Path = "runs/demo", layout: str = "sarcevic2023",
             speed: float = 1.0, seed: int = 0, seeds: int = 6, retrain: bool = False,
             force: bool = False) -> dict:
    """The whole demo; returns the signature rows and the comparison summary. Its outputs are
    checked before the first drive (``force``: as in ``terrain_env.utils.outputs``)."""
    import time

    from terrain_env.experiments.collect import collect
    from terrain_env.experiments.compare import compare, markdown
    from terrain_env.experiments.train_classifier import train
    from terrain_env.utils.outputs import check_outputs

    check_outputs(demo_outputs(out_dir, retrain), force=force, hint="force=True")
    t0 = time.perf_counter()
    out = Path(out_dir)
    rows = run_signatures(out, layout, speed, seed)
    model = out / "sarcevic2023"
    if retrain or not model.exists():
        data = out / "data.h5"
        print(f"\ncollecting a rover dataset on '{layout}' -> {data}")
        collect("rover", layout, [0.6, 1.0, 1.4], 2, 40.0, data, seed=seed, force=force)
        # 0.5 s windows: in the loop a shorter decision delay closes more of the blind-to-oracle
        # gap than the paper's 1.28 s (docs/results/2026-12-13-belief-rover.md)
        print("training sarcevic2023 (acc + gyro + mag, 0.5 s windows at 400 Hz)")
        rep = train("sarcevic2023", data, model, window_s=0.5, hop_s=0.1,
                    params={"hidden_sizes": (10, 20), "restarts": 2}, seed=seed, force=force)
        print(f"held-out-run accuracy {rep['accuracy']:.3f}; model saved to {model}")
    else:
        print(f"\nreusing the trained classifier {model} (pass --retrain to train anew)")
    print(f"\ncomparing belief modes on held-out '{layout}' layouts ({seeds} seeds)")
    summary = compare("rover", "scripted", f"none,classifier:{model},oracle", [layout], seeds,
                      out / "compare", force=force)
    print(markdown(summary))
    print(f"wrote {out / 'compare'} (episodes.csv, summary.md, plots); "
          f"demo took {time.perf_counter() - t0:.0f} s")
    return {"signatures": rows, "summary": summary}
