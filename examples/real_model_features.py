"""What a real-trained random forest reads, on real and on simulated drives.

``rf-tdf`` (nine time-domain features per IMU axis) trained on BorealTC's calibration half, as
``sim2real`` trains it. Its most used features (how many of its tree nodes split on each) and,
per class, their median over the real evaluation half's windows and over simulated lane drives
of the class's material (one 10 s drive at the median wheel speed of the class's calibration
runs, report seeds from ``--seed``), with what the model calls those simulated windows.

    python examples/real_model_features.py PATH/TO/borealtc [--top 10] [--seed 20000]
"""

from __future__ import annotations

import argparse

import numpy as np


def main(argv: list[str] | None = None) -> None:
    import classifiers
    from classifiers.borealtc import PAPER_HOP_S, PAPER_WINDOW_S
    from classifiers.features.tdf import TDF_NAMES, tdf_batch
    from terrain_env.experiments import sim2real as s2r
    from terrain_env.terrain.materials import get_material

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", help="BorealTC's folder")
    ap.add_argument("--top", type=int, default=10, help="features to show (default 10)")
    ap.add_argument("--seed", type=int, default=20000, help="first simulated drive's seed")
    args = ap.parse_args(argv)

    plan = s2r.check_sim2real("husky", "borealtc", args.root, "rf-tdf")
    data, split, speeds, _, motor_rate = s2r.load_real(plan)
    rate = float(data.sample_rate_hz)
    W, H = int(round(PAPER_WINDOW_S * rate)), int(round(PAPER_HOP_S * rate))
    cols = [list(data.channels).index(c) for c in plan.channels]
    X_cal, y_cal, _ = s2r.real_set(data, split, "calibration", cols, W, H)
    X_eval, y_eval, _ = s2r.real_set(data, split, "evaluation", cols, W, H)
    clf = classifiers.make("rf-tdf", sample_rate_hz=rate, channels=plan.channels,
                           random_state=0, **plan.methods["rf-tdf"]).fit(X_cal, y_cal)
    X_sim, y_sim = [], []
    for k, c in enumerate(plan.classes):
        job = (plan.robot, get_material(plan.mapping[c]), float(np.median(speeds[c])), 10.0,
               args.seed + k, plan.channels, motor_rate, None, plan.variation)
        w = s2r.cut_windows(s2r.drive(job)["x"], W, H)
        X_sim.append(w)
        y_sim += [c] * len(w)
    X_sim, y_sim = np.concatenate(X_sim), np.array(y_sim)
    names = [f"{ch}:{f}" for ch in clf.used_channels_ for f in TDF_NAMES]
    F_real = tdf_batch(X_eval, clf.th_, clf.th_slope_).reshape(len(X_eval), -1)
    F_sim = tdf_batch(X_sim, clf.th_, clf.th_slope_).reshape(len(X_sim), -1)
    used = clf.tree_feature_[clf.tree_feature_ >= 0]
    splits = np.bincount(used, minlength=len(names))
    print("Median per class, real evaluation half / simulated drive:\n")
    print("| feature | splits | " + " | ".join(plan.classes) + " |")
    print("| --- | --- |" + " --- |" * len(plan.classes))
    for j in np.argsort(-splits)[:args.top]:
        cells = [f"{np.median(F_real[y_eval == c, j]):.3g} / {np.median(F_sim[y_sim == c, j]):.3g}"
                 for c in plan.classes]
        print(f"| {names[j]} | {splits[j]} | " + " | ".join(cells) + " |")
    pred = clf.predict(X_sim)
    print("\nThe model's calls on the simulated drives: " + "; ".join(
        f"{c}: " + ", ".join(f"{p} {np.mean(pred[y_sim == c] == p):.0%}"
                             for p in plan.classes if np.any(pred[y_sim == c] == p))
        for c in plan.classes))


if __name__ == "__main__":
    main()
