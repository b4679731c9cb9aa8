"""Single-thread timings of the classifiers' hot paths.

Numbers: docs/results/2026-12-13-classifier-latency.md.

    .venv/bin/python bench/classifier_latency.py

* sarcevic2023 streaming time-domain features: seconds per sample per channel, amortised, fed in
  blocks of 1, 8 (a 400 Hz stream read by a 50 Hz controller) and 400 samples; also the whole
  ``OnlineClassifier.update`` (features + MLP at every 0.05 s hop).
* filters: ``OnlineClassifier.update`` per control step (8 samples of a 400 Hz stream) with the
  EMA, the Bayes filter, and the Bayes filter + novelty (``class-gaussian``, the default, and
  ``mahalanobis``); the extra microseconds of each.
* bai2019: one 1 s, 100 Hz, 3-axis window through ``predict_proba`` (target < 100 us).
* fusion2025: one 0.5 s, 50 Hz window of 24 channels (acc, gyro, foot velocities, command)
  through ``predict_proba``, with the small heatmap backbone and with the default ResNet-18
  (untrained weights: the time does not depend on them).
* tcn: one 1.7 s, 100 Hz BorealTC window (acc + gyro, + the eight motor channels) through
  ``predict_proba``, default size (the time does not depend on the weights).
* load: ``classifiers.io.load`` of a saved ``svm-fft`` (4000 training windows of 1.7 s at
  100 Hz, 6 channels), which puts the fitted SVC back, against refitting it from the stored
  training features (what a file from another scikit-learn version costs).
* ``--loop``: the rover with a ``sarcevic2023`` belief in the loop, IMU only and IMU + motor
  channels, with the EMA or the Bayes filter (and novelty), against bare physics
  (``bench/env_step.py``'s method; needs MuJoCo). The models are fitted on a short rover
  recording made here (0.5 s windows, as BENCHMARKS.md's belief row), temperature-calibrated
  on held-out runs.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

# this file is named like the package: look for ``classifiers`` in the repository, not in bench/
sys.path[0] = str(Path(__file__).resolve().parents[1])
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

import classifiers  # noqa: E402
from classifiers.online import OnlineClassifier  # noqa: E402

torch.set_num_threads(1)
IMU = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")


def cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        return next(line.split(":", 1)[1].strip() for line in out.splitlines()
                    if line.startswith("Model name"))
    except (OSError, subprocess.CalledProcessError, StopIteration):
        return platform.processor() or "unknown"


def best_of(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench_sarcevic(seconds: float = 10.0) -> dict:
    rate, rng = 400.0, np.random.default_rng(0)
    X = rng.normal(size=(200, 128, 6))
    X[:100] *= 1.5
    clf = classifiers.make("sarcevic2023", sample_rate_hz=rate, channels=IMU, hidden_sizes=(20,),
                           restarts=1, max_epochs=5).fit(X, np.repeat(["a", "b"], 100))
    stream = rng.normal(size=(int(seconds * rate), 6))
    n, C = stream.shape
    out = {}
    for block in (1, 8, 400):
        ext = clf.streaming_extractor(hop=20)

        def feed(ext=ext, block=block):
            ext.reset()
            for i in range(0, n, block):
                ext.update(stream[i : i + block])

        out[f"tdf_update_us_per_sample_channel_block{block}"] = 1e6 * best_of(feed, 3) / (n * C)
    online = OnlineClassifier(clf, rate, IMU, hop_s=0.05)

    def loop():
        online.reset()
        for i in range(0, n, 8):
            online.update(stream[i : i + 8])

    out["online_update_us_per_sample_channel_block8"] = 1e6 * best_of(loop, 3) / (n * C)
    return out


def bench_filters(seconds: float = 20.0) -> dict:
    """``OnlineClassifier.update`` per 8-sample block (a 400 Hz stream, 50 Hz control) of a
    calibrated sarcevic2023 model: EMA, Bayes filter, Bayes + novelty (the default
    ``class-gaussian`` score, and ``mahalanobis`` on the MLP's streamed features); the extra
    cost of the filter and of novelty per control step."""
    rate, rng = 400.0, np.random.default_rng(0)
    X = rng.normal(size=(240, 200, 6))
    X[120:] *= 1.5
    y = np.repeat(["a", "b"], 120)
    groups = np.repeat(np.arange(8), 30)
    clf = classifiers.make("sarcevic2023", sample_rate_hz=rate, channels=IMU, hidden_sizes=(10,),
                           restarts=1, max_epochs=5, random_state=0)
    clf.fit(X, y, calibration="temperature", groups=groups)
    stream = rng.normal(size=(int(seconds * rate), 6))
    steps = len(stream) // 8
    out = {}
    import copy

    maha = copy.deepcopy(clf).refit_novelty(X, y, groups, novelty="mahalanobis")
    for label, kw, model in (
            ("ema", {}, clf), ("bayes", {"bayes_switch": 0.01}, clf),
            ("bayes_novelty", {"bayes_switch": 0.01, "novelty": True}, clf),
            ("bayes_novelty_mahalanobis", {"bayes_switch": 0.01, "novelty": True}, maha)):
        online = OnlineClassifier(model, rate, IMU, hop_s=0.05, **kw)

        def loop(online=online):
            online.reset()
            for i in range(0, steps * 8, 8):
                online.update(stream[i : i + 8])

        out[f"online_{label}_us_per_control_step"] = 1e6 * best_of(loop, 5) / steps
    base = out["online_ema_us_per_control_step"]
    out["bayes_filter_extra_us_per_step"] = out["online_bayes_us_per_control_step"] - base
    out["novelty_extra_us_per_step"] = (out["online_bayes_novelty_us_per_control_step"]
                                        - out["online_bayes_us_per_control_step"])
    out["novelty_mahalanobis_extra_us_per_step"] = (
        out["online_bayes_novelty_mahalanobis_us_per_control_step"]
        - out["online_bayes_us_per_control_step"])
    return out


def bench_bai(repeats: int = 2000) -> dict:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(100, 100, 3))
    clf = classifiers.make("bai2019", sample_rate_hz=100.0, channels=IMU[:3], epochs=2)
    clf.fit(X, np.repeat(["a", "b"], 50))
    one = X[:1]
    t = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        clf.predict_proba(one)
        t.append(time.perf_counter() - t0)
    batch = best_of(lambda: clf.predict_proba(X)) / len(X)
    return {"bai2019_predict_proba_us_per_window_single": 1e6 * float(np.median(t)),
            "bai2019_predict_proba_us_per_window_batch100": 1e6 * batch}


def bench_fusion(repeats: int = 200) -> dict:
    from classifiers.models.fusion import Fusion2025

    chans = (*IMU, *(f"foot_vel_{leg}_{a}" for leg in ("FL", "FR", "RL", "RR") for a in "xyz"),
             "cmd_vx", "cmd_vy", "cmd_vz", "cmd_wx", "cmd_wy", "cmd_wz")
    rng = np.random.default_rng(0)
    X = rng.normal(size=(16, 25, len(chans)))
    Y = rng.integers(0, 2, size=(16, 4)).astype(float)
    out = {}
    for backbone in ("small", "resnet18"):
        clf = Fusion2025(channels=chans, heatmap_backbone=backbone, epochs=1, n_threads=1)
        clf.fit(X, Y)
        one = X[:1]
        clf.predict_proba(one)  # compile / build the eval plan
        t = []
        for _ in range(repeats if backbone == "small" else repeats // 10):
            t0 = time.perf_counter()
            clf.predict_proba(one)
            t.append(time.perf_counter() - t0)
        out[f"fusion2025_{backbone}_predict_proba_ms_per_window"] = 1e3 * float(np.median(t))
    return out


def bench_tcn(repeats: int = 300) -> dict:
    from classifiers.features.motor import MOTOR_BASE, MOTOR_CHANNELS

    chans = IMU + MOTOR_BASE
    rng = np.random.default_rng(0)
    X = rng.normal(size=(32, 170, len(chans)))
    y = np.repeat(["a", "b"], 16)
    out = {}
    for label, motor in (("imu", None), ("imu+motor", MOTOR_CHANNELS)):
        clf = classifiers.make("tcn", sample_rate_hz=100.0, channels=chans, motor_channels=motor,
                               epochs=1, n_threads=1, random_state=0).fit(X, y)
        one = X[:1]
        clf.predict_proba(one)
        t = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            clf.predict_proba(one)
            t.append(time.perf_counter() - t0)
        out[f"tcn_{label}_predict_proba_ms_per_window"] = 1e3 * float(np.median(t))
        out[f"tcn_{label}_predict_proba_ms_per_window_batch32"] = (
            1e3 * best_of(lambda c=clf: c.predict_proba(X)) / len(X))
        out[f"tcn_{label}_parameters"] = int(clf.n_parameters_)
    return out


def bench_load(n: int = 4000) -> dict:
    import tempfile

    from classifiers import io

    rng = np.random.default_rng(0)
    X = rng.normal(size=(n, 170, 6))
    y = np.repeat(np.array(["a", "b", "c", "d"]), n // 4)
    for k in range(4):
        X[y == "abcd"[k]] *= 1.0 + 0.3 * k
    clf = classifiers.make("svm-fft", sample_rate_hz=100.0, channels=IMU).fit(X, y)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "svm.safetensors"
        io.save(clf, path)
        loaded = io.load(path)
        load_s = best_of(lambda: io.load(path), 3)
        refit_s = best_of(loaded._refit, 1)
    return {"svm_fft_train_windows": n,
            "svm_fft_support_vectors": int(len(clf.model_.support_vectors_)),
            "svm_fft_load_s": load_s, "svm_fft_refit_on_load_s": refit_s}


def bench_motor_loop(steps: int = 1500, repeats: int = 3) -> dict:
    """env.step / bare physics with a sarcevic2023 belief (IMU, IMU + motor) on the rover."""
    import importlib.util
    import tempfile

    import gymnasium as gym

    from classifiers import io
    from classifiers.data import load_dataset, make_windows
    from classifiers.features.motor import MOTOR_CHANNELS
    from terrain_env.experiments.collect import collect

    spec = importlib.util.spec_from_file_location("env_step", Path(__file__).with_name(
        "env_step.py"))
    env_step = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(env_step)
    act = lambda i: np.array([0.5, 0.0], np.float32)  # noqa: E731
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        data = collect("rover", "sarcevic2023", speeds=[0.6, 1.4], runs=1, seconds=20,
                       out=Path(tmp) / "rover.h5", seed=0, progress=False)
        params = {"hidden_sizes": (10,), "restarts": 1, "max_epochs": 30}
        motor = {**params, "motor_channels": MOTOR_CHANNELS}
        bayes = {"filter": "bayes"}
        # label: (classifier params, TerrainBelief options); EMA filter unless said
        cases = {"none": (None, None), "imu": (params, None), "imu+motor": (motor, None),
                 "imu_bayes": (params, bayes), "imu_bayes_novelty": (params, {**bayes,
                                                                          "novelty": True}),
                 "imu_bayes_novelty_mahalanobis": (params, {**bayes, "novelty": True}),
                 "imu+motor_bayes": (motor, bayes)}
        ds = load_dataset(data)
        w = make_windows(ds, 0.5, 0.05)
        models: dict[str, str] = {}
        for label, (p, opts) in cases.items():
            belief = None
            if p is not None:  # only the timing matters here: calibrated on held-out runs
                key = "motor" if "motor_channels" in p else "imu"
                if key not in models:
                    clf = classifiers.make("sarcevic2023", sample_rate_hz=ds.sample_rate_hz,
                                           channels=ds.channels, random_state=0, **p)
                    clf.fit(w.X, w.y, calibration="temperature", groups=w.groups)
                    models[key] = str(Path(tmp) / f"{key}.safetensors")
                    io.save(clf, models[key])
                    out[f"loop_{key}_channels"] = len(clf.used_channels_)
                if label.endswith("_mahalanobis"):  # the same weights, the other score
                    clf = io.load(models[key]).refit_novelty(w.X, w.y, w.groups,
                                                             novelty="mahalanobis")
                    models[label] = str(Path(tmp) / f"{label}.safetensors")
                    io.save(clf, models[label])
                    key = label
                belief = models[key]
            r = env_step.bench_env(
                lambda b=belief, o=opts: gym.make("terrain_env/Rover-v0", layout="sarcevic2023",
                                                  belief=b, belief_kwargs=o), act, steps,
                repeats)
            out[f"loop_{label}_env_step_us"] = r["env_step_us"]
            out[f"loop_{label}_bare_us"] = r["bare_us"]
            out[f"loop_{label}_ratio"] = r["ratio"]
    return out


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loop", action="store_true", help="also the rover with a belief in the "
                    "loop, IMU only and IMU + motor (needs MuJoCo; about a minute)")
    names = ("sarcevic", "filters", "bai", "fusion", "tcn", "load")
    ap.add_argument("--only", nargs="+", choices=names, default=names)
    ap.add_argument("--repeats", type=int, default=3, help="--loop: runs per case, the fastest "
                    "kept for env.step and for bare physics (more: steadier on a shared machine)")
    args = ap.parse_args()
    benches = {"sarcevic": bench_sarcevic, "filters": bench_filters, "bai": bench_bai,
               "fusion": bench_fusion, "tcn": bench_tcn, "load": bench_load}
    results = {"cpu": cpu_model(), "threads": 1, "numpy": np.__version__}
    for name in args.only:
        results.update(benches[name]())
    if args.loop:
        results.update(bench_motor_loop(repeats=args.repeats))
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
