"""Unseen ground: a classifier trained on six materials drives a course that adds three more.

    python examples/unseen_ground.py [--seeds 20] [--out runs/unseen_ground]

Trains ``sarcevic2023`` (0.5 s windows, temperature-calibrated and with a novelty threshold at
5 % false alarms, both on held-out training runs) on rover drives over the six
``sarcevic2023`` materials (collection seed 0, training block), then compares on courses of
those six plus ice, snow and uneven bricks (6 m stripes, shuffled), on report seeds 20000+:

* ``none``: the blind speed for the course's materials;
* ``argmax``: the speed table at the classifier's argmax, which must name one of the six;
* ``novelty``: Bayes-filtered belief with an ``unknown`` entry: unknown ground or a belief
  under 0.5 takes the table's slowest speed;
* ``oracle``: the true material's speed.

Prints the comparison table and the paired gap novelty - argmax per seed with its t interval.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import classifiers
from classifiers import io
from classifiers.data import load_dataset, make_windows
from terrain_env.experiments.collect import collect
from terrain_env.experiments.compare import BeliefMode, compare, markdown
from terrain_env.experiments.summary import ci95
from terrain_env.terrain.layout import PRESETS
from terrain_env.utils.files import write_json

KNOWN = list(PRESETS["sarcevic2023"]["materials"])
UNSEEN = ["ice", "snow", "uneven_bricks"]


def train_model(out: Path, seed: int = 0) -> Path:
    data = out / "data.h5"
    if not data.exists():
        collect("rover", {"kind": "stripes", "materials": KNOWN, "length_m": 6.0,
                          "shuffle": True}, [0.6, 1.0, 1.4], 3, 40.0, data, seed=seed)
    ds = load_dataset(data)
    w = make_windows(ds, 0.5, 0.1)
    clf = classifiers.make("sarcevic2023", sample_rate_hz=ds.sample_rate_hz,
                           channels=ds.channels, hidden_sizes=(10, 20), restarts=2,
                           random_state=seed)
    clf.fit(w.X, w.y, calibration="temperature", groups=w.groups)
    path = out / "sarcevic2023_calibrated.safetensors"
    io.save(clf, path)
    print(f"trained on {len(set(w.groups))} runs, {len(w.y)} windows; calibration "
          f"T={float(clf.calibration_temperature_[0]):.2f}, novelty threshold "
          f"{clf.novelty_threshold_:.2f} ({clf.novelty_threshold_from_})")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="report episodes (seeds 20000+)")
    ap.add_argument("--out", default="runs/unseen_ground", help="output folder")
    ap.add_argument("--workers", type=int, default=2, help="processes over episodes")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = str(train_model(out))
    layout = {"kind": "stripes", "materials": KNOWN + UNSEEN, "length_m": 6.0, "shuffle": True}
    modes = ["none", BeliefMode("argmax", model, {}),
             BeliefMode("novelty", model, {"filter": "bayes", "novelty": True}), "oracle"]
    summary = compare("rover", "scripted", modes, [layout], args.seeds, out / "compare",
                      seed_offset=20_000, workers=args.workers, force=True)
    print(markdown(summary))
    import csv

    with open(out / "compare" / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    ret = {(r["belief"], int(r["seed"])): float(r["return"]) for r in rows}
    seeds = sorted({s for _, s in ret})
    gap = np.array([ret["novelty", s] - ret["argmax", s] for s in seeds])
    vs_blind = np.array([ret["novelty", s] - ret["none", s] for s in seeds])
    result = {"seeds": seeds, "novelty_minus_argmax": gap.tolist(),
              "novelty_minus_argmax_mean": float(gap.mean()),
              "novelty_minus_argmax_ci95": ci95(gap),
              "novelty_minus_blind_mean": float(vs_blind.mean()),
              "novelty_minus_blind_ci95": ci95(vs_blind)}
    write_json(out / "paired.json", result)
    print(json.dumps({k: v for k, v in result.items() if k != "seeds"}, indent=1))


if __name__ == "__main__":
    main()
