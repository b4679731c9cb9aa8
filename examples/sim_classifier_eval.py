"""The three papers' classifiers on simulated data: run-held-out accuracy (issue 4's targets).

Collects each paper's preset with the matching robot (scripted drives, seeds 0..), splits by run
(never by window), trains the paper's method with its defaults (window, rate) and reports
accuracy on the held-out runs. Writes ``runs/sim_eval/results.json`` and prints a table.

    python examples/sim_classifier_eval.py [--quick]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import classifiers
from classifiers.data import group_split, load_dataset, make_windows
from classifiers.evaluate import metrics
from classifiers.models.fusion import masked_label_accuracy
from terrain_env.experiments.collect import collect
from terrain_env.utils.files import write_json

SETUPS = {
    # name: robot, layout, speeds, motions, window_s, hop_s, rate_hz, params
    "bai2019": ("rover", "bai2019", [0.5, 1.0, 1.5], ("forward",), 1.0, 0.25, 100.0,
                {"epochs": 300}),
    "sarcevic2023": ("rover", "sarcevic2023", [0.6, 1.2], ("forward",), 1.28, 0.1, 400.0,
                     {"hidden_sizes": (10, 20, 40), "restarts": 2}),
    "fusion2025": ("quadruped", "fusion2025", [0.4, 0.7], ("forward", "turning"), 0.5, 0.1,
                   50.0, {"heatmap_backbone": "small", "lr": 1e-3, "epochs": 6,
                          "n_threads": 1}),
}


def run(name: str, runs: int, seconds: float, out: Path, seed: int = 0) -> dict:
    robot, layout, speeds, motions, win, hop, rate, params = SETUPS[name]
    data_path = out / f"{name}.h5"
    t0 = time.perf_counter()
    if not data_path.exists():
        collect(robot, layout, speeds, runs, seconds, data_path, seed=seed, motions=motions,
                progress=False)
    data = load_dataset(data_path)
    w = make_windows(data, win, hop, rate_hz=rate)
    tr, te = group_split(w.groups, 0.25, seed)
    clf = classifiers.make(name, sample_rate_hz=rate, channels=list(data.channels),
                           random_state=seed, **params)
    if name == "fusion2025":
        clf.fit(w.X[tr], w.labels[tr])
        proba = clf.predict_proba(w.X[te])
        acc = masked_label_accuracy(w.labels[te], proba)
        score = {"mean_label_accuracy": float(acc["mean"]), "per_label": acc["per_label"]}
    else:
        clf.fit(w.X[tr], w.y[tr])
        rep = metrics(w.y[te], clf.predict_proba(w.X[te]), [str(c) for c in clf.classes_])
        score = {"accuracy": rep["accuracy"], "per_class": rep.get("per_class"),
                 "confusion": rep.get("confusion")}
    return {"method": name, "robot": robot, "layout": layout, "runs": len(data.runs),
            "train_runs": int(len(set(w.groups[tr]))), "test_runs": int(len(set(w.groups[te]))),
            "windows_train": int(len(tr)), "windows_test": int(len(te)), "window_s": win,
            "rate_hz": rate, "params": params, "seed": seed,
            "wall_s": round(time.perf_counter() - t0, 1), **score}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer, shorter runs")
    ap.add_argument("--methods", default="bai2019,sarcevic2023,fusion2025")
    ap.add_argument("--out", default="runs/sim_eval")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs, seconds = (2, 25.0) if args.quick else (4, 45.0)
    results = [run(m, runs, seconds, out) for m in args.methods.split(",")]
    write_json(out / "results.json", results)
    for r in results:
        key = "accuracy" if "accuracy" in r else "mean_label_accuracy"
        print(f"{r['method']:14s} {r['layout']:13s} {key} {r[key]:.3f}  "
              f"({r['train_runs']} train / {r['test_runs']} test runs, {r['wall_s']} s)")


if __name__ == "__main__":
    main()
