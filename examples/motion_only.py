"""How much of sim-to-real comes from the way each class was driven, not from the ground.

``terrain-env sim2real --drives replay`` replays each real run's motion (speed, turning) on
its class's material. Here every class's runs are replayed on one material (``--material``): a
classifier trained on these drives can tell the classes apart only by how they were driven.
Its balanced accuracy on the real evaluation half is what the driving pattern alone transfers
(chance: 1 / classes); what ``sim2real`` scores above it is the ground's share. The other way,
a classifier trained on the real calibration half labels such one-ground drives of the
evaluation half's motions: what it gets right it reads from the motion.

    python examples/motion_only.py PATH/TO/borealtc [--material asphalt] [--methods rf-tdf,svm-fft]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np


def main(argv: list[str] | None = None) -> None:
    import classifiers
    from classifiers.borealtc import PAPER_HOP_S, PAPER_WINDOW_S
    from terrain_env.experiments import sim2real as s2r
    from terrain_env.experiments.executor import make_executor
    from terrain_env.terrain.materials import get_material

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", help="BorealTC's folder (<root>/<CLASS>/imu_N.csv.gz, pro_N.csv.gz)")
    ap.add_argument("--material", default="asphalt", help="the one ground (default asphalt)")
    ap.add_argument("--methods", default="rf-tdf,svm-fft", help="classifiers (default "
                    "rf-tdf,svm-fft)")
    ap.add_argument("--seconds", type=float, default=20.0, help="longest replayed piece (s)")
    ap.add_argument("--workers", type=int, default=1, help="parallel drives")
    args = ap.parse_args(argv)

    plan = s2r.check_sim2real("husky", "borealtc", args.root, args.methods)
    ground = get_material(args.material)
    data, split, _, _, motor_rate = s2r.load_real(plan)
    rate = float(data.sample_rate_hz)
    W, H = int(round(PAPER_WINDOW_S * rate)), int(round(PAPER_HOP_S * rate))
    cols = [list(data.channels).index(c) for c in plan.channels]

    def replays(half: str, seed0: int) -> tuple[np.ndarray, np.ndarray]:
        """The sim2real drives of ``half``, every class on the one ground."""
        jobs, labels = [], []
        for c in plan.classes:
            one = dataclasses.replace(plan, classes=[c])
            js = s2r.replay_jobs(one, {c: ground}, data, split, half, args.seconds, 1,
                                  seed0 + len(jobs), motor_rate, PAPER_WINDOW_S + 0.1)
            jobs += js
            labels += [c] * len(js)
        print(f"{len(jobs)} replays of the {half} half on {args.material}")
        with make_executor("local", args.workers) as ex:
            results = ex.map(s2r.drive, jobs)
        X, y = [], []
        for c, res in zip(labels, results, strict=True):
            if res["x"] is not None and len(res["x"]) >= W:
                w = s2r.cut_windows(res["x"], W, H)
                X.append(w)
                y += [c] * len(w)
        return np.concatenate(X), np.array(y)

    X_sim, y_sim = replays("calibration", s2r.TRAIN_SEED0)
    X_simt, y_simt = replays("evaluation", s2r.TEST_SEED0)
    X_cal, y_cal, _ = s2r.real_set(data, split, "calibration", cols, W, H)
    X_eval, y_eval, _ = s2r.real_set(data, split, "evaluation", cols, W, H)
    print("\nBalanced accuracy % with every class driven on one ground (recall per class):\n")
    print("| method | direction | balanced | " + " | ".join(plan.classes) + " |")
    print("| --- | --- | --- |" + " --- |" * len(plan.classes))
    for method, params in plan.methods.items():
        for direction, (Xa, ya, Xb, yb) in (("sim -> real", (X_sim, y_sim, X_eval, y_eval)),
                                            ("real -> sim", (X_cal, y_cal, X_simt, y_simt))):
            clf = classifiers.make(method, sample_rate_hz=rate, channels=plan.channels,
                                   random_state=0, **params).fit(Xa, ya)
            m = s2r.score(yb, clf.predict_proba(Xb), [str(c) for c in clf.classes_],
                          plan.classes)
            recall = " | ".join(f"{100 * m['per_class_accuracy'][c]:.1f}"
                                for c in plan.classes)
            print(f"| {method} | {direction} | {100 * m['balanced_accuracy']:.1f} | {recall} |")
    print(f"\nchance: {100 / len(plan.classes):.1f} %")


if __name__ == "__main__":
    main()
