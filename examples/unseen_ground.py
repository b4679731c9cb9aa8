"""Unseen ground: a classifier trained on six materials drives a course that adds three more.

    python examples/unseen_ground.py [--seeds 20] [--out runs/unseen_ground]

Trains ``sarcevic2023`` (0.5 s windows, temperature-calibrated and with a novelty threshold at
5 % false alarms, both on held-out training runs) on rover drives over the six
``sarcevic2023`` materials (collection seed 0, training block). The course: those six plus
ice, snow and uneven bricks (6 m stripes, shuffled per seed). Every controller is tuned on
that course by the common tuner with the benchmark's budget (16 trials x 2 training seeds,
the guard on 6 more; ``--trials`` etc. change it), then all are compared on report seeds
20000+:

* ``constant`` and ``reactive``: blind;
* ``scheduler`` with ``argmax``: a speed per class at the classifier's belief, which names one
  of the six;
* ``scheduler`` with ``novelty``: Bayes-filtered belief with an ``unknown`` entry, so the
  tuned scheduler also has a safe speed for unknown ground or a weak belief;
* ``scheduler`` with the ``oracle``.

The controllers know the course (they are tuned on its training seeds); the classifier never
saw three of its materials. Prints the comparison table and the paired gaps novelty - argmax
and novelty - blind with their bootstrap intervals (``paired.json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import classifiers
from classifiers import io
from classifiers.data import load_dataset, make_windows
from terrain_env.experiments.collect import collect
from terrain_env.experiments.compare import BeliefMode, compare, markdown
from terrain_env.experiments.stats import paired, paired_bootstrap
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
    ap.add_argument("--trials", type=int, default=16, help="tuning trials per pair")
    ap.add_argument("--tune-seeds", type=int, default=2, help="training seeds per trial")
    ap.add_argument("--recheck", type=int, default=6, help="guard seeds per pair")
    ap.add_argument("--out", default="runs/unseen_ground", help="output folder")
    ap.add_argument("--workers", type=int, default=2, help="processes over episodes")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = str(train_model(out))
    layout = {"kind": "stripes", "materials": KNOWN + UNSEEN, "length_m": 6.0, "shuffle": True}
    modes = ["none", BeliefMode("argmax", model, {}),
             BeliefMode("novelty", model, {"filter": "bayes", "novelty": True}), "oracle"]
    summary = compare("rover", "constant,reactive,scheduler", modes, [layout], args.seeds,
                      out / "compare", seed_offset=20_000, workers=args.workers, force=True,
                      tune_trials=args.trials, tune_seeds=args.tune_seeds,
                      tune_recheck=args.recheck)
    print(markdown(summary))
    import csv

    with open(out / "compare" / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    ret: dict[str, dict[int, float]] = {}
    for r in rows:
        ret.setdefault(f"{r['controller']}/{r['belief']}", {})[int(r["seed"])] = \
            float(r["return"])
    novelty = next(k for k in ret if k.endswith("/novelty"))
    argmax = next(k for k in ret if k.endswith("/argmax"))
    result = {"pairs": sorted(ret)}
    for name, ref in (("argmax", argmax), ("blind", "constant/none"),
                      ("reactive", "reactive/none")):
        _, (a, b) = paired(ret[novelty], ret[ref])
        c = paired_bootstrap(a, b, n_resamples=2000, seed=0)
        result[f"novelty_minus_{name}"] = {"gap": c.gap.estimate, "low": c.gap.low,
                                           "high": c.gap.high, "n": c.n,
                                           "significant": c.gap.significant}
    write_json(out / "paired.json", result)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
