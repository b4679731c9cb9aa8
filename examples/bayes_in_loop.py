"""The Bayes-filtered terrain belief in the loop against the same classifier offline.

    python examples/bayes_in_loop.py [--out runs/bayes_in_loop] [--seeds 10] [--no-variants]
        [--window-s S] [--design]

Three cases: the rover with ``sarcevic2023`` (0.5 s windows, layout ``sarcevic2023``), the
rover with ``bai2019`` (1 s windows at 100 Hz, layout ``bai2019``) and the quadruped with
``sarcevic2023`` (0.5 s windows, layout ``fusion2025``; chosen on design seeds with
``--design --window-s``, docs/results/2026-12-25-bayes-quadruped-variation.md). Per case:

1. Train on a training recording (collection seed 0), calibration ``temperature-floor`` on
   held-out training runs (falling back to ``temperature``, the floor-0 limit, where the floor
   fit overflows).
2. Offline window accuracy on a held-out recording (collection seed 20000, same speeds and
   layout): windows every 0.05 s on one terrain (the usual figure), every window labelled
   at its centre, per speed and per terrain; for the rover also on a held-out recording at
   the speeds its scheduler commands on the course (collection seed 21000).
3. Replay of that recording's streams through ``OnlineClassifier`` (the loop's online
   classifier, one window every 0.05 s): accuracy of the belief's argmax against the true
   terrain at every sample, and the decision delay at borders (seconds from a border until the
   argmax first names the new terrain; borders not followed before the next one are counted),
   for no filter, an EMA (0.7) and the Bayes filter at several persistences (``patch_m`` at
   the run's speed).
4. The persistence for the loop is the ``patch_m`` with the best replay accuracy on the
   held-out quarter of the training runs (a model fitted on the other three quarters), never
   on the report seeds; the loop passes it with ``speed_mps`` = the mean recorded speed.
5. In the loop, episodes on seeds 20000+ (``--seeds``): the scripted scheduler driven by the
   belief (``RoverSpeedScheduler`` / ``GaitScheduler``) and the blind scheduler with the same
   belief computed but unused, each with ``filter="bayes"`` and with no filter (and the
   scheduler with the wrapper's default persistence, the stripe length at 1 m/s), and the
   robot driven as the recordings were (``RecordedConditions``) with the Bayes filter. Step
   accuracy (``online_accuracy``) with 95 % t intervals over episodes, border delays and
   per-terrain accuracy from the episode traces.

6. Trained at the scheduler's speeds (rover cases; off with ``--no-variants``): the same
   classifier trained the same way on a training recording at the speeds the scheduler
   commands on the course in place of the recorded speeds (collection seed 1000), the
   persistence chosen the same way on its runs, offline window accuracy on the held-out
   recording at those speeds of step 2 (seed 21000), and the belief-driven scheduler with
   ``filter="bayes"`` in the loop on seeds 20000+ (``speed_mps`` = the mean of those speeds).
7. Trained at the scheduler's gaits (the quadruped case; off with ``--no-variants``): the
   same, with the training recording (collection seed 2000) and a held-out recording
   (collection seed 22000) walked at each gait-table setting the scheduler uses on the course
   (``GaitScheduler``'s settings for the course's materials and its blind setting), at the
   task speeds it scales (the case's speeds x the setting's speed factor, capped at the
   gait's top speed as the action is), ``case.runs`` runs per setting and speed. Its table
   scores both models' belief-driven scheduler rows against their offline accuracy on that
   recording.

``--window-s`` replaces the cases' window length (give it its own ``--out``). ``--design``
moves every held-out recording and episode from the report block to the design block (seeds
20000+ -> 10000+, 21000 -> 11000, 22000 -> 12000), for choosing a setting such as the window
before a report run measures it.

Data, models and episode rows are cached in ``--out``, so a rerun resumes; ``results.json``
holds every number and ``tables.md`` the printed tables. Nothing is written elsewhere.
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

import classifiers
import terrain_env
from classifiers import io
from classifiers.data import Dataset, group_split, load_dataset, make_windows, write_dataset
from classifiers.filters import BayesFilter, replay, switch_probability
from classifiers.online import OnlineClassifier, run_offline
from terrain_env.experiments.collect import collect, record_run
from terrain_env.experiments.compare import (
    BeliefMode,
    ScriptedController,
    held_out_layout,
    run_episode,
)
from terrain_env.experiments.summary import ci95
from terrain_env.terrain.layout import PRESETS, TerrainLayout
from terrain_env.utils.files import write_atomic, write_json

TRAIN_SEED, REPORT_SEED = 0, 20_000
LOOP_SPEEDS_SEED = 21_000  # the held-out recording at the scheduler's speeds
VARIANT_TRAIN_SEED = 1_000  # the training recording at the scheduler's speeds (runs 1000+)
GAIT_TRAIN_SEED = 2_000  # the quadruped's training recording at the scheduler's gaits (2000+)
GAIT_TEST_SEED = 22_000  # the quadruped's held-out recording at the scheduler's gaits (22000+)
DESIGN_OFFSET = -10_000  # --design: held-out recordings and episodes in the design block


def use_design_seeds() -> None:
    """Move the held-out recordings and the episodes to the design block (``--design``)."""
    global REPORT_SEED, LOOP_SPEEDS_SEED, GAIT_TEST_SEED
    REPORT_SEED, LOOP_SPEEDS_SEED, GAIT_TEST_SEED = (
        s + DESIGN_OFFSET for s in (20_000, 21_000, 22_000))
PATCHES_M = (1.5, 3.0, 6.0, 12.0, 24.0, 48.0)  # Bayes persistences replayed
EMA = 0.7  # weight of the previous belief in the EMA row
TARGET_POINTS = 5.0  # in-loop accuracy within this many points of the offline window accuracy
SARCEVIC = {"hidden_sizes": (10, 20, 40), "restarts": 2, "max_epochs": 100}


@dataclass(frozen=True)
class Case:
    """One robot, classifier and course, with the recording and training settings."""

    name: str
    robot: str
    method: str
    layout: str
    speeds: tuple[float, ...]
    runs: int
    seconds: float
    window_s: float
    train_hop_s: float
    rate_hz: float | None = None
    params: dict = field(default_factory=dict)
    recorded_speed: float | None = None  # rover: the recorded speed RecordedConditions drives
    # quadruped: gait settings (speed_factor, step_height m, step_freq Hz) walked at each speed
    # (None: the default trot)
    gaits: tuple[tuple[float, float, float], ...] | None = None

    def jobs(self) -> list[tuple[float, dict | None]]:
        """(commanded speed, gait setting) per recorded run: ``runs`` per speed (and per gait
        setting, the speed capped where the setting would drive faster than the gait's top
        speed)."""
        if self.gaits is None:
            return [(float(s), None) for s in self.speeds for _ in range(self.runs)]
        from terrain_env.experiments.collect import max_speed

        top = max_speed(self.robot)
        out = []
        for sf, h, f in self.gaits:
            g = {"speed_factor": sf, "step_height": h, "step_freq": f}
            out += [(min(float(s), top / sf), g) for s in self.speeds for _ in range(self.runs)]
        return out

    @property
    def speed_mps(self) -> float:
        """The loop's ``speed_mps``: the mean recorded speed (with gait settings the mean
        driven speed over the runs)."""
        if self.gaits is None:
            return float(np.mean(self.speeds))
        return float(np.mean([s * g["speed_factor"] for s, g in self.jobs()]))

    @property
    def loop_gaits(self) -> tuple[tuple[float, float, float], ...] | None:
        """Quadruped: the gait-table settings the scheduler uses on this course (those of its
        materials' conditions and the blind setting), as (speed_factor, step_height,
        step_freq); None for the rover."""
        if self.robot != "quadruped":
            return None
        from policies.scripted.quadruped import GaitScheduler, condition_from_labels
        from terrain_env.terrain.materials import get_material

        sched = GaitScheduler()
        used = {sched.settings[condition_from_labels(get_material(m).label_vector)]
                for m in PRESETS[self.layout]["materials"]} | {sched.blind_setting}
        return tuple(sorted((g.speed_factor, g.step_height, g.step_freq) for g in used))

    def at_loop_gaits(self) -> Case | None:
        """The quadruped case recorded at :attr:`loop_gaits` (None for the rover)."""
        gaits = self.loop_gaits
        if gaits is None:
            return None
        return replace(self, name=f"{self.name}-loop-gaits", gaits=gaits)

    def at_loop_speeds(self) -> Case | None:
        """The case with its recordings at :attr:`loop_speeds` in place of its own speeds
        (None for the quadruped)."""
        speeds = self.loop_speeds
        if speeds is None:
            return None
        return replace(self, name=f"{self.name}-loop-speeds", speeds=speeds)

    @property
    def loop_speeds(self) -> tuple[float, ...] | None:
        """Rover: the speeds the scheduler commands on this course (the speed table's for
        its materials, and the blind speed); None for the quadruped (its gaits are not a
        recording's constant trot)."""
        if self.robot != "rover":
            return None
        from policies.scripted.rover import blind_speed, load_speed_table

        table, mats = load_speed_table(), PRESETS[self.layout]["materials"]
        return tuple(sorted({float(table["speeds"][m]) for m in mats} |
                            {blind_speed(table, mats)}))


CASES = (
    Case("rover-sarcevic2023", "rover", "sarcevic2023", "sarcevic2023", (0.6, 1.0, 1.4, 1.8),
         3, 40.0, 0.5, 0.05, None, SARCEVIC, 1.0),
    Case("rover-bai2019", "rover", "bai2019", "bai2019", (0.4, 0.8, 1.2, 1.6, 2.0), 3, 40.0,
         1.0, 0.25, 100.0, {"epochs": 100}, 1.2),
    Case("quadruped-sarcevic2023", "quadruped", "sarcevic2023", "fusion2025", (0.4, 0.7, 1.0),
         4, 30.0, 0.5, 0.05, None, SARCEVIC),
)


# -- data and models ---------------------------------------------------------------------------
def record(case: Case, path: Path, seed: int, speeds: Sequence[float] | None = None
           ) -> Dataset:
    """The case's recording with collection seed ``seed`` at ``speeds`` (default the case's),
    cached at ``path``.

    A layout that repeats materials (``fusion2025``) is recorded run by run with
    ``record_run`` and its class list written once per material: ``collect`` writes the
    repeated list, which ``write_dataset`` refuses.
    """
    speeds = case.speeds if speeds is None else tuple(speeds)
    if not path.exists():
        mats = list(PRESETS[case.layout]["materials"])
        if len(set(mats)) == len(mats) and case.gaits is None:
            collect(case.robot, case.layout, speeds, case.runs, case.seconds, path,
                    seed=seed, progress=False)
        else:
            lay = TerrainLayout.from_spec({**PRESETS[case.layout], "shuffle": True})
            jobs = replace(case, speeds=speeds).jobs()
            recs = []
            for k, (speed, gait) in enumerate(jobs):
                rec = record_run(case.robot, lay, float(speed), case.seconds, seed + k,
                                 gait=gait)
                rec["attrs"].update(run_id=k, layout=case.layout)
                recs.append(rec)
            meta = {"sample_rate_hz": recs[0].pop("_rate"), "channels":
                    list(recs[0].pop("_channels")), "classes": list(dict.fromkeys(mats)),
                    "robot": case.robot, "layout": lay.to_spec(), "seed": seed,
                    "software_version": terrain_env.__version__,
                    "label_names": ["roughness", "slippage", "softness", "slope"]}
            for r in recs[1:]:
                del r["_rate"], r["_channels"]
            write_dataset(path, recs, meta)
    return load_dataset(path)


def windows(case: Case, ds: Dataset, hop_s: float, runs: Sequence[int] | None = None,
            pure: bool = True):
    """Windows of ``ds`` (only the runs with ids in ``runs`` when given) at the case's window
    and rate."""
    if runs is not None:
        keep = [r for r in ds.runs if int(r["attrs"]["run_id"]) in set(runs)]
        ds = Dataset(keep, ds.channels, ds.sample_rate_hz, ds.classes, ds.meta)
    return make_windows(ds, case.window_s, hop_s, rate_hz=case.rate_hz, pure=pure)


def train(case: Case, ds: Dataset, path: Path, runs: Sequence[int] | None = None) -> dict:
    """Fit the case's classifier on ``ds`` (the runs ``runs``, default all) and save it to
    ``path``; returns how it was calibrated (cached: an existing model is kept)."""
    info_path = path.with_suffix(".json")
    if path.exists() and info_path.exists():
        return json.loads(info_path.read_text())
    w = windows(case, ds, case.train_hop_s, runs)
    rate = case.rate_hz or ds.sample_rate_hz
    t0 = time.perf_counter()
    calibration = "temperature-floor"
    clf = classifiers.make(case.method, sample_rate_hz=rate, channels=ds.channels,
                           random_state=TRAIN_SEED, **case.params)
    try:
        clf.fit(w.X, w.y, calibration=calibration, groups=w.groups)
    except OverflowError:  # the floor's logit ran off to -inf: the floor-0 limit is temperature
        calibration = "temperature"
        clf = classifiers.make(case.method, sample_rate_hz=rate, channels=ds.channels,
                               random_state=TRAIN_SEED, **case.params)
        clf.fit(w.X, w.y, calibration=calibration, groups=w.groups)
    io.save(clf, path)
    floor = getattr(clf, "calibration_floor_", None)
    info = {"calibration": calibration, "fit_s": time.perf_counter() - t0,
            "windows": len(w.y), "runs": sorted(int(g) for g in set(w.groups.tolist())),
            "temperature": float(np.ravel(clf.calibration_temperature_)[0]),
            "floor": None if floor is None else float(np.ravel(floor)[0])}
    write_json(info_path, info)
    return info


def offline_accuracy(case: Case, clf: Any, ds: Dataset) -> dict:
    """Window accuracy of ``predict`` on every run of ``ds``, windows every 0.05 s."""
    out: dict[str, Any] = {}
    for key, pure in (("pure", True), ("all", False)):
        w = windows(case, ds, 0.05, pure=pure)
        hit = clf.predict(w.X) == w.y
        out[key] = float(hit.mean())
        out[f"{key}_windows"] = len(hit)
        if pure:
            out["per_speed"] = {f"{s:g}": float(hit[w.speeds == s].mean())
                                for s in sorted(set(w.speeds.tolist()))}
            out["per_terrain"] = {c: float(hit[w.y == c].mean()) for c in sorted(set(w.y))}
            out["per_terrain_speed"] = {
                f"{c} at {s:g}": float(hit[(w.y == c) & (w.speeds == s)].mean())
                for c in sorted(set(w.y)) for s in sorted(set(w.speeds.tolist()))
                if ((w.y == c) & (w.speeds == s)).any()}
    return out


# -- replay ------------------------------------------------------------------------------------
def filtered(raw: np.ndarray, kind: str, value: float = 0.0) -> np.ndarray:
    """Beliefs after each window from calibrated window probabilities ``raw [n, K]``:
    ``"none"`` (each window alone), ``"ema"`` (``value`` = weight of the previous belief) or
    ``"bayes"`` (``value`` = switch probability per window), as ``OnlineClassifier`` filters."""
    if kind == "none" or len(raw) == 0:
        return raw.copy()
    if kind == "ema":
        out = np.empty_like(raw)
        out[0] = raw[0]
        for i in range(1, len(raw)):
            out[i] = value * out[i - 1] + (1 - value) * raw[i]
        return out
    if kind == "bayes":
        return replay(BayesFilter(raw.shape[1], value), raw)
    raise ValueError(f"unknown filter {kind!r}")


def follow(truth: np.ndarray, pred: np.ndarray, dt: float,
           settle_s: float = 0.0) -> dict:
    """Accuracy and border delays of predictions ``pred`` against ``truth`` on a time grid of
    step ``dt`` (class indices; ``pred`` < 0 before the first belief, ``truth`` < 0 where
    unknown). A border is where ``truth`` changes with a belief already there; its delay is
    the time until ``pred`` first names the new class, or it is ``missed`` when that does
    not happen before the next border. ``acc_settled``: accuracy at least ``settle_s`` after
    the latest border."""
    truth, pred = np.asarray(truth), np.asarray(pred)
    has = (pred >= 0) & (truth >= 0)
    idx = np.flatnonzero((truth[1:] != truth[:-1]) & (truth[1:] >= 0)) + 1
    borders = [int(b) for b in idx if pred[b - 1] >= 0]
    delays, missed = [], 0
    end_of = dict(zip(idx.tolist(), [*idx[1:].tolist(), len(truth)][:len(idx)], strict=True))
    for b in borders:
        hits = np.flatnonzero(pred[b:end_of[b]] == truth[b])
        if len(hits):
            delays.append(float(hits[0] * dt))
        else:
            missed += 1
    latest = np.full(len(truth), -1)
    latest[idx] = idx
    latest = np.maximum.accumulate(latest)  # index of the latest border (-1: none yet)
    since = np.where(latest >= 0, (np.arange(len(truth)) - latest) * dt, np.inf)
    settled = has & (since >= settle_s)
    hit = pred == truth
    return {"n": int(has.sum()), "hits": int(hit[has].sum()),
            "n_settled": int(settled.sum()), "hits_settled": int(hit[settled].sum()),
            "delays": delays, "missed": missed}


def pooled(parts: Sequence[dict]) -> dict:
    """Accuracies and delay statistics over several :func:`follow` results."""
    n, hits = sum(p["n"] for p in parts), sum(p["hits"] for p in parts)
    ns, hs = sum(p["n_settled"] for p in parts), sum(p["hits_settled"] for p in parts)
    d = np.array([x for p in parts for x in p["delays"]])
    return {"acc": hits / n if n else float("nan"),
            "acc_settled": hs / ns if ns else float("nan"),
            "borders": len(d) + sum(p["missed"] for p in parts), "missed": sum(
                p["missed"] for p in parts),
            "delay_median_s": float(np.median(d)) if len(d) else float("nan"),
            "delay_mean_s": float(d.mean()) if len(d) else float("nan"),
            "delay_p90_s": float(np.percentile(d, 90)) if len(d) else float("nan")}


def filter_grid(hop_s: float, speed: float) -> list[tuple[str, str, float]]:
    """(row label, filter kind, value) of the replayed filters at a run's ``speed``."""
    rows = [("none", "none", 0.0), (f"ema {EMA:g}", "ema", EMA)]
    rows += [(f"bayes {p:g} m", "bayes", switch_probability(hop_s, p, speed))
             for p in PATCHES_M]
    return rows


def replay_runs(case: Case, clf: Any, ds: Dataset, runs: Sequence[int] | None = None) -> dict:
    """Replay every run of ``ds`` (or those in ``runs``) through the online classifier: per
    filter row, accuracy per sample and border delays (see :func:`follow`)."""
    online = OnlineClassifier(clf, ds.sample_rate_hz, ds.channels)
    index = {c: i for i, c in enumerate(online.classes)}
    to_clf = np.array([index.get(c, -1) for c in ds.classes])
    parts: dict[str, list[dict]] = {}
    for run in ds.runs:
        if runs is not None and int(run["attrs"]["run_id"]) not in set(runs):
            continue
        stream = np.asarray(run["sensors"])
        online.reset()
        online.update(stream)
        at = np.array([e[0] for e in online.raw_events])
        raw = np.stack([e[1] for e in online.raw_events])
        truth = to_clf[np.asarray(run["terrain"])]
        held = np.searchsorted(at, np.arange(len(stream)), side="right") - 1
        for label, kind, value in filter_grid(online.hop_s, float(run["attrs"]["speed"])):
            top = filtered(raw, kind, value).argmax(axis=1)
            pred = np.where(held >= 0, top[np.maximum(held, 0)], -1)
            parts.setdefault(label, []).append(
                follow(truth, pred, 1.0 / ds.sample_rate_hz, case.window_s))
    return {label: pooled(p) for label, p in parts.items()}


def replay_check(clf: Any, ds: Dataset, patch_m: float) -> float:
    """Largest difference between :func:`filtered` and ``run_offline`` with the Bayes filter
    on the first run (0 when the replay is what the loop computes)."""
    run = ds.runs[0]
    hop = float(getattr(clf, "default_hop_s", 0.05))
    s = switch_probability(hop, patch_m, float(run["attrs"]["speed"]))
    online = OnlineClassifier(clf, ds.sample_rate_hz, ds.channels)
    online.update(np.asarray(run["sensors"]))
    raw = np.stack([e[1] for e in online.raw_events])
    bayes = OnlineClassifier(clf, ds.sample_rate_hz, ds.channels, bayes_switch=s)
    events = np.stack([b for _, b in run_offline(bayes, np.asarray(run["sensors"]), 800)])
    return float(np.abs(events - filtered(raw, "bayes", s)).max())


# -- the loop ----------------------------------------------------------------------------------
class RecordedConditions:
    """Drives as the recordings did, the belief unused: the rover at the constant recorded
    speed ``speed``, the quadruped in the recordings' trot (speed factor 1, 7 cm steps, 3 Hz)
    at the task's command."""

    def __init__(self, robot: str, speed: float | None, env: Any) -> None:
        self.robot, self.speed = robot, speed
        self.max_speed = float(env.unwrapped.robot.max_speed) if robot == "rover" else 0.0

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        if self.robot == "rover":
            return np.array([self.speed / self.max_speed, 0.0], np.float32)
        from policies.scripted.quadruped import GaitSetting

        return GaitSetting().action(info["command"])


def loop_modes(case: Case, model: str, patch_m: float
               ) -> list[tuple[str, str, BeliefMode, bool | None]]:
    """(cache key, row label, belief mode, blind) of the in-loop rows: the belief-driven
    scheduler (blind False), the blind scheduler (True) or :class:`RecordedConditions` (None);
    the chosen persistence at the case's ``speed_mps``, for the scheduler also the wrapper's
    default (the layout's stripe length at 1 m/s)."""
    bayes = {"filter": "bayes", "patch_m": patch_m, "speed_mps": case.speed_mps}
    chosen = f"bayes {patch_m:g} m at {case.speed_mps:g} m/s"
    stripe = float(PRESETS[case.layout]["length_m"])
    recorded = f"constant {case.recorded_speed:g} m/s" if case.robot == "rover" else \
        "recorded trot"
    tag = f"{patch_m:g}m"  # in the cache keys: rows of another persistence are not reused
    return [(f"sched_bayes{tag}", f"scheduler, {chosen}", BeliefMode("bayes", model, bayes),
             False),
            ("sched_bayes_default", f"scheduler, bayes {stripe:g} m at 1 m/s (default)",
             BeliefMode("bayes", model, {"filter": "bayes"}), False),
            ("sched_raw", "scheduler, no filter", BeliefMode("raw", model, {}), False),
            (f"blind_bayes{tag}", f"blind, {chosen}", BeliefMode("bayes", model, bayes), True),
            ("blind_raw", "blind, no filter", BeliefMode("raw", model, {}), True),
            (f"recorded_bayes{tag}", f"{recorded}, {chosen}", BeliefMode("bayes", model, bayes),
             None)]


def episode(case: Case, mode: BeliefMode, blind: bool | None, seed: int,
            classes: Sequence[str], window_s: float) -> dict:
    """One in-loop episode (``blind`` as in :func:`loop_modes`): ``compare``'s row plus border
    delays and per-terrain accuracy from its trace."""
    controller: Any = "scripted" if blind is False else functools.partial(
        ScriptedController, case.robot, blind=True) if blind else functools.partial(
        RecordedConditions, case.robot, case.recorded_speed)
    row = run_episode(case.robot, case.layout, held_out_layout(case.layout), mode, controller,
                      seed, {}, record=True)
    tr = row.pop("_trace")
    index = {c: i for i, c in enumerate(classes)}
    truth = np.array([index.get(c, -1) for c in tr["true"]])
    pred = np.array([-1 if b is None else index.get(b, -1) for b in tr["believed"]])
    dt = tr["t"][1] - tr["t"][0] if len(tr["t"]) > 1 else 0.02
    row["follow"] = follow(truth, pred, dt, window_s)
    speed = np.asarray(tr["speed"], float)
    row["per_terrain"] = {c: {"steps": int((truth == i).sum()),
                              "acc": float((pred[truth == i] == i).mean()) if (truth == i).any()
                              else float("nan"),
                              "speed": float(speed[truth == i].mean()) if (truth == i).any()
                              else float("nan")}
                          for c, i in index.items()}
    return row


def run_loop(case: Case, model: str, patch_m: float, seeds: int, folder: Path,
             classes: Sequence[str], first: int | None = None) -> dict:
    """Every in-loop row (the first ``first`` of :func:`loop_modes` when given) over seeds
    20000+ (episode rows cached in ``folder``)."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for key, label, mode, blind in loop_modes(case, model, patch_m)[:first]:
        rows = []
        for s in range(seeds):
            path = folder / f"{key}_{REPORT_SEED + s}.json"
            if not path.exists():
                write_json(path, episode(case, mode, blind, REPORT_SEED + s, classes,
                                         case.window_s))
            rows.append(json.loads(path.read_text()))
        acc = np.array([r["online_accuracy"] for r in rows])
        steps: dict[str, dict] = {}
        for r in rows:
            for c, v in r["per_terrain"].items():
                d = steps.setdefault(c, {"steps": 0, "hits": 0.0, "speed": 0.0})
                if v["steps"]:
                    d["steps"] += v["steps"]
                    d["hits"] += v["acc"] * v["steps"]
                    d["speed"] += v["speed"] * v["steps"]
        out[label] = {"seeds": [r["seed"] for r in rows], "acc": acc.tolist(),
                      "acc_mean": float(acc.mean()), "acc_ci95": ci95(acc),
                      "return_mean": float(np.mean([r["return"] for r in rows])),
                      "return_ci95": ci95(np.array([r["return"] for r in rows])),
                      **{f"loop_{k}": v for k, v in pooled([r["follow"] for r in rows]).items()},
                      "per_terrain": {c: {"acc": d["hits"] / d["steps"], "speed": d["speed"] /
                                          d["steps"], "steps": d["steps"]}
                                      for c, d in steps.items() if d["steps"]}}
    return out


# -- tables ------------------------------------------------------------------------------------
def pct(x: float) -> str:
    return "nan" if x != x else f"{100 * x:.1f}"


def tables(results: dict) -> str:
    """The Markdown tables of ``results``."""
    lines = ["## Offline window accuracy (held-out recordings, windows every 0.05 s)", "",
             "| case | calibration | recording | one-terrain windows % | every window % "
             "(centre label) | per commanded speed % |", "| --- | --- | --- | --- | --- | --- |"]
    for name, r in results["cases"].items():
        recs = [(f"recorded speeds, seed {REPORT_SEED}", r["offline"])]
        if "loop_speeds" in r["offline"]:
            recs.append((f"scheduler's speeds, seed {LOOP_SPEEDS_SEED}",
                         r["offline"]["loop_speeds"]))
        for what, o in recs:
            speeds = ", ".join(f"{s}: {pct(a)}" for s, a in o["per_speed"].items())
            lines.append(f"| {name} | {r['model']['calibration']} | {what} | {pct(o['pure'])} "
                         f"| {pct(o['all'])} | {speeds} |")
    for name, r in results["cases"].items():
        lines += ["", f"## Replay, {name} (held-out recording, every sample)", "",
                  "| filter | switch per 0.05 s hop at 1 m/s | acc % | acc % settled | borders | "
                  "not followed | delay median s | delay mean s | delay p90 s |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for label, v in r["replay"].items():
            p = label.split()[1] if label.startswith("bayes") else None
            sw = f"{switch_probability(0.05, float(p), 1.0):.4f}" if p else ""
            mark = "**" if label == f"bayes {r['patch_m']:g} m" else ""
            lines.append(f"| {mark}{label}{mark} | {sw} | {pct(v['acc'])} | "
                         f"{pct(v['acc_settled'])} | {v['borders']} | {v['missed']} | "
                         f"{v['delay_median_s']:.2f} | {v['delay_mean_s']:.2f} | "
                         f"{v['delay_p90_s']:.2f} |")
    lines += ["", "## Persistence chosen on the training recording", "",
              "| case | patch_m | replay acc % on held-out training runs (per patch_m) |",
              "| --- | --- | --- |"]
    for name, r in results["cases"].items():
        sel = ", ".join(f"{k.split()[1]}: {pct(v['acc'])}" for k, v in r["selection"].items()
                        if k.startswith("bayes"))
        lines.append(f"| {name} | {r['patch_m']:g} | none: "
                     f"{pct(r['selection']['none']['acc'])}; {sel} |")
    lines += ["", f"## In the loop (seeds {REPORT_SEED}+, mean over episodes with 95 % t "
              "interval)", "",
              "| case | controller, filter | episodes | step acc % | offline % | gap points | "
              "within 5 | acc % settled | delay median s | not followed / borders | return |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, r in results["cases"].items():
        off = r["offline"]["pure"]
        for label, v in r["loop"].items():
            gap = 100 * (v["acc_mean"] - off)
            ok = "yes" if gap >= -TARGET_POINTS else "no"
            lines.append(f"| {name} | {label} | {len(v['acc'])} | {pct(v['acc_mean'])} ± "
                         f"{100 * v['acc_ci95']:.1f} | {pct(off)} | {gap:+.1f} | {ok} | "
                         f"{pct(v['loop_acc_settled'])} | {v['loop_delay_median_s']:.2f} | "
                         f"{v['loop_missed']} / {v['loop_borders']} | {v['return_mean']:.2f} ± "
                         f"{v['return_ci95']:.2f} |")
    lines += ["", "## In the loop per terrain (step acc % / mean speed m/s, pooled steps)", ""]
    for name, r in results["cases"].items():
        terr = sorted({c for v in r["loop"].values() for c in v["per_terrain"]})
        lines += [f"**{name}**", "", "| controller, filter | " + " | ".join(terr) + " |",
                  "| --- |" + " --- |" * len(terr)]
        for label, v in r["loop"].items():
            cells = [f"{pct(v['per_terrain'][c]['acc'])} / {v['per_terrain'][c]['speed']:.2f}"
                     if c in v["per_terrain"] else "" for c in terr]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        offline = [("offline windows, recorded speeds", r["offline"])]
        if "loop_speeds" in r["offline"]:
            offline.append(("offline windows, scheduler's speeds", r["offline"]["loop_speeds"]))
        for what, o in offline:
            cells = [pct(o["per_terrain"][c]) if c in o["per_terrain"] else "" for c in terr]
            lines.append(f"| {what} | " + " | ".join(cells) + " |")
        lines.append("")
    if any("loop_speeds" in results["cases"].get(n, {}).get("offline", {})
           for n in results.get("variants", {})):
        lines += variant_tables(results)
    if any("loop_speeds" not in results["cases"].get(n, {}).get("offline", {})
           for n in results.get("variants", {})):
        lines += gait_variant_tables(results)
    return "\n".join(lines)


def variant_tables(results: dict) -> list[str]:
    """The tables of the cases trained at the scheduler's speeds, next to the same case
    trained at its recorded speeds (both scored on the seed-21000 recording)."""
    lines = ["## Trained at the scheduler's speeds (held-out recording at those speeds, "
             f"seed {LOOP_SPEEDS_SEED}; belief-driven scheduler with the Bayes filter in the "
             f"loop, seeds {REPORT_SEED}+)", "",
             "| case | training speeds | calibration (T, floor) | patch_m | offline % "
             "(one-terrain windows) | every window % | per speed % | episodes | step acc % | "
             "gap points | within 5 | delay median s | not followed / borders | return |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | "
             "--- |"]
    for name, v in rover_variants(results).items():
        base = results["cases"][name]
        rows = [("recorded", base, base["offline"]["loop_speeds"]),
                ("scheduler's", v, v["offline"])]
        for what, r, o in rows:
            speeds = ", ".join(f"{s:g}" for s in r["case"]["speeds"])
            per = ", ".join(f"{s}: {pct(a)}" for s, a in o["per_speed"].items())
            lines.append(f"| {name} | {what}: {speeds} | {calibration_cell(r)} | "
                         f"{r['patch_m']:g} | {pct(o['pure'])} | {pct(o['all'])} | {per} | "
                         f"{loop_cells(r, o)} |")
    lines += ["", "## Trained at the scheduler's speeds per terrain (scheduler with the Bayes "
              "filter: step acc % / mean speed m/s; offline: one-terrain windows %, seed "
              f"{LOOP_SPEEDS_SEED}, at "
              "every speed and at the speed the table commands on that terrain)", ""]
    from policies.scripted.rover import load_speed_table

    table = load_speed_table()["speeds"]
    for name, v in rover_variants(results).items():
        base = results["cases"][name]
        terr = sorted(v["offline"]["per_terrain"])
        lines += [f"**{name}**", "", "| trained at, row | " + " | ".join(terr) + " |",
                  "| --- |" + " --- |" * len(terr)]
        for what, r, o in (("recorded", base, base["offline"]["loop_speeds"]),
                           ("scheduler's", v, v["offline"])):
            own = {c: o["per_terrain_speed"].get(f"{c} at {float(table[c]):g}", float("nan"))
                   for c in terr}
            lines += terrain_rows(what, r, o, terr, "offline at its speed", own)
        lines.append("")
    return lines


def bayes_loop(r: dict) -> dict:
    """The loop row of the belief-driven scheduler with the chosen Bayes persistence."""
    return r["loop"][next(k for k in r["loop"] if k.startswith("scheduler, bayes")
                          and "default" not in k)]


def calibration_cell(r: dict) -> str:
    m = r["model"]
    floor = "none" if m["floor"] is None else f"{m['floor']:.2g}"
    return f"{m['calibration']} ({m['temperature']:.2f}, {floor})"


def loop_cells(r: dict, o: dict) -> str:
    """Episodes, step accuracy ± CI, gap to offline, within the target, border delay,
    borders not followed, return ± CI."""
    lp = bayes_loop(r)
    gap = 100 * (lp["acc_mean"] - o["pure"])
    return (f"{len(lp['acc'])} | {pct(lp['acc_mean'])} ± {100 * lp['acc_ci95']:.1f} | "
            f"{gap:+.1f} | {'yes' if gap >= -TARGET_POINTS else 'no'} | "
            f"{lp['loop_delay_median_s']:.2f} | {lp['loop_missed']} / {lp['loop_borders']} | "
            f"{lp['return_mean']:.2f} ± {lp['return_ci95']:.2f}")


def terrain_rows(what: str, r: dict, o: dict, terr: Sequence[str], own_label: str,
                 own: dict) -> list[str]:
    """Per-terrain rows of one model: the loop (scheduler with the Bayes filter: step acc %
    / mean speed), offline on every window, and offline at the terrain's own setting."""
    pt = bayes_loop(r)["per_terrain"]
    return [f"| {what}, loop | " + " | ".join(
                f"{pct(pt[c]['acc'])} / {pt[c]['speed']:.2f}" if c in pt else "" for c in terr)
            + " |",
            f"| {what}, offline | " + " | ".join(
                pct(o["per_terrain"].get(c, float("nan"))) for c in terr) + " |",
            f"| {what}, {own_label} | " + " | ".join(pct(own[c]) for c in terr) + " |"]


def rover_variants(results: dict) -> dict:
    """The variants trained at the scheduler's speeds (cases with a seed-21000 recording)."""
    return {n: v for n, v in results.get("variants", {}).items()
            if "loop_speeds" in results["cases"][n]["offline"]}


def gait_label(g: dict | Sequence[float]) -> str:
    sf, h, f = (g["speed_factor"], g["step_height"], g["step_freq"]) if isinstance(g, dict) \
        else g
    return f"x{sf:g} {100 * h:g} cm {f:g} Hz"


def gait_variant_tables(results: dict) -> list[str]:
    """The tables of the quadruped trained at the scheduler's gaits, next to the same case
    trained in the recordings' trot (both scored on the seed-22000 recording)."""
    lines = ["", "## Trained at the scheduler's gaits (quadruped; held-out recording at those "
             f"settings, seed {GAIT_TEST_SEED}; belief-driven scheduler with the Bayes filter in "
             "the loop, "
             f"seeds {REPORT_SEED}+)", "",
             "| case | training gaits (speed factor, step height, step freq) | calibration "
             "(T, floor) | patch_m | offline % (one-terrain windows) | every window % | "
             "per gait % | episodes | step acc % | gap points | within 5 | delay median s | "
             "not followed / borders | return |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | "
             "--- |"]
    rovers = rover_variants(results)
    for name, v in results["variants"].items():
        if name in rovers:
            continue
        base = results["cases"][name]
        for what, r, o in (("recorded trot: x1 7 cm 3 Hz", base, v["base_offline"]),
                           ("scheduler's: " + ", ".join(gait_label(g) for g in
                                                        v["case"]["gaits"]), v, v["offline"])):
            per = ", ".join(f"{g}: {pct(a)}" for g, a in o["per_gait"].items())
            lines.append(f"| {name} | {what} | {calibration_cell(r)} | {r['patch_m']:g} at "
                         f"{r['speed_mps']:.3g} m/s | {pct(o['pure'])} | {pct(o['all'])} | "
                         f"{per} | {loop_cells(r, o)} |")
        terr = sorted(v["offline"]["per_terrain"])
        lines += ["", f"**{name} per terrain** (scheduler with the Bayes filter: step acc % / "
                  "mean speed m/s; offline: one-terrain windows %, seed "
                  f"{GAIT_TEST_SEED}, at every setting "
                  "and at the setting the table gives that terrain)", "",
                  "| trained at, row | " + " | ".join(terr) + " |",
                  "| --- |" + " --- |" * len(terr)]
        for what, r, o in (("recorded trot", base, v["base_offline"]),
                           ("scheduler's gaits", v, v["offline"])):
            own = {c: o["per_terrain_own_gait"].get(c, float("nan")) for c in terr}
            lines += terrain_rows(what, r, o, terr, "offline at its setting", own)
        lines.append("")
    return lines


def offline_by_gait(case: Case, clf: Any, ds: Dataset) -> dict:
    """:func:`offline_accuracy` on a recording at gait settings, with one-terrain window
    accuracy per setting (``per_gait``) and per terrain at the setting the gait table gives
    that terrain (``per_terrain_own_gait``)."""
    from policies.scripted.quadruped import GaitScheduler, condition_from_labels
    from terrain_env.terrain.materials import get_material

    out = offline_accuracy(case, clf, ds)
    by: dict[str, list[dict]] = {}
    for r in ds.runs:
        by.setdefault(gait_label(r["attrs"]["gait"]), []).append(r)
    hits: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for g, runs in sorted(by.items()):
        w = make_windows(Dataset(runs, ds.channels, ds.sample_rate_hz, ds.classes, ds.meta),
                         case.window_s, 0.05, rate_hz=case.rate_hz, pure=True)
        hits[g] = (clf.predict(w.X) == w.y, w.y)
    out["per_gait"] = {g: float(h.mean()) for g, (h, _) in hits.items()}
    sched = GaitScheduler()
    own = {}
    for c in sorted({c for _, y in hits.values() for c in set(y.tolist())}):
        s = sched.settings[condition_from_labels(get_material(c).label_vector)]
        h, y = hits.get(gait_label((s.speed_factor, s.step_height, s.step_freq)), (None, None))
        if h is not None and (y == c).any():
            own[c] = float(h[y == c].mean())
    out["per_terrain_own_gait"] = own
    return out


# -- driver ------------------------------------------------------------------------------------
def fit_and_select(case: Case, train_ds: Dataset, d: Path) -> tuple[list[int], dict, float,
                                                                    dict]:
    """The persistence (a model on 3/4 of the training runs, replayed on the other quarter)
    and the model on every training run, saved to ``d / "model.safetensors"``: (selection
    runs, selection replay, chosen ``patch_m``, model info)."""
    w = windows(case, train_ds, case.train_hop_s)
    tr, te = group_split(w.groups, 0.25, TRAIN_SEED)
    fit_runs = sorted(int(g) for g in set(w.groups[tr].tolist()))
    sel_runs = sorted(int(g) for g in set(w.groups[te].tolist()))
    train(case, train_ds, d / "select.safetensors", fit_runs)
    selection = replay_runs(case, io.load(d / "select.safetensors"), train_ds, sel_runs)
    bayes = {k: v for k, v in selection.items() if k.startswith("bayes")}
    best = max(bayes, key=lambda k: bayes[k]["acc"])
    patch_m = float(best.split()[1])
    model_info = train(case, train_ds, d / "model.safetensors")
    return sel_runs, selection, patch_m, model_info


def belief_classes(case: Case, model: str) -> list[str]:
    """The belief's class list in the case's loop with ``model``."""
    from terrain_env.registration import make_quadruped, make_rover
    from terrain_env.wrappers.belief import find_belief

    make = make_rover if case.robot == "rover" else make_quadruped
    env = make(layout=held_out_layout(case.layout), belief=model)
    classes = list(find_belief(env).belief_classes)
    env.close()
    return classes


def run_variant(case: Case, out: Path, seeds: int) -> dict | None:
    """Trained at the scheduler's speeds (None for the quadruped): training recording at
    ``case.loop_speeds`` (seed 1000), persistence and model as :func:`run_case`, offline on
    the held-out recording at those speeds (seed 21000, the one :func:`run_case` scores),
    and the belief-driven scheduler with the Bayes filter in the loop. Cached under
    ``out / case.name / "loop_speeds"``."""
    var = case.at_loop_speeds()
    if var is None:
        return run_gait_variant(case, out, seeds)
    d = out / case.name / "loop_speeds"
    d.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    train_ds = record(var, d / "train.h5", VARIANT_TRAIN_SEED)
    test_ds = record(case, out / case.name / "test_loop_speeds.h5", LOOP_SPEEDS_SEED,
                     case.loop_speeds)
    sel_runs, selection, patch_m, model_info = fit_and_select(var, train_ds, d)
    offline = offline_accuracy(var, io.load(d / "model.safetensors"), test_ds)
    model = str(d / "model.safetensors")
    loop = run_loop(var, model, patch_m, seeds, d / "loop", belief_classes(var, model), 1)
    return {"case": asdict(var), "speed_mps": var.speed_mps, "train_seed": VARIANT_TRAIN_SEED,
            "test_seed": LOOP_SPEEDS_SEED, "model": model_info, "selection_runs": sel_runs,
            "selection": selection, "patch_m": patch_m, "offline": offline, "loop": loop,
            "wall_s": time.perf_counter() - t0}


def run_gait_variant(case: Case, out: Path, seeds: int) -> dict | None:
    """Trained at the scheduler's gaits (the quadruped; None for the rover): training
    recording at ``case.loop_gaits`` (seed 2000), persistence and model as :func:`run_case`,
    offline on a held-out recording at those settings (seed 22000) for this model and the
    case's own, and the belief-driven scheduler with the Bayes filter in the loop. Cached
    under ``out / case.name / "loop_gaits"``."""
    var = case.at_loop_gaits()
    if var is None:
        return None
    d = out / case.name / "loop_gaits"
    d.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    train_ds = record(var, d / "train.h5", GAIT_TRAIN_SEED)
    test_ds = record(var, d / "test.h5", GAIT_TEST_SEED)
    sel_runs, selection, patch_m, model_info = fit_and_select(var, train_ds, d)
    offline = offline_by_gait(var, io.load(d / "model.safetensors"), test_ds)
    base_offline = offline_by_gait(case, io.load(out / case.name / "model.safetensors"), test_ds)
    model = str(d / "model.safetensors")
    loop = run_loop(var, model, patch_m, seeds, d / "loop", belief_classes(var, model), 1)
    return {"case": asdict(var), "speed_mps": var.speed_mps, "train_seed": GAIT_TRAIN_SEED,
            "test_seed": GAIT_TEST_SEED, "model": model_info, "selection_runs": sel_runs,
            "selection": selection, "patch_m": patch_m, "offline": offline,
            "base_offline": base_offline, "loop": loop, "wall_s": time.perf_counter() - t0}


def run_case(case: Case, out: Path, seeds: int) -> dict:
    """Every measurement of one case (cached under ``out / case.name``)."""
    d = out / case.name
    d.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    train_ds = record(case, d / "train.h5", TRAIN_SEED)
    test_ds = record(case, d / "test.h5", REPORT_SEED)
    sel_runs, selection, patch_m, model_info = fit_and_select(case, train_ds, d)
    clf = io.load(d / "model.safetensors")
    offline = offline_accuracy(case, clf, test_ds)
    if case.loop_speeds is not None:
        loop_ds = record(case, d / "test_loop_speeds.h5", LOOP_SPEEDS_SEED, case.loop_speeds)
        offline["loop_speeds"] = offline_accuracy(case, clf, loop_ds)
    rep = replay_runs(case, clf, test_ds)
    check = replay_check(clf, test_ds, patch_m)
    model = str(d / "model.safetensors")
    loop = run_loop(case, model, patch_m, seeds, d / "loop", belief_classes(case, model))
    return {"case": asdict(case), "speed_mps": case.speed_mps, "model": model_info,
            "selection_runs": sel_runs, "selection": selection, "patch_m": patch_m,
            "offline": offline, "replay": rep, "replay_check_max_diff": check, "loop": loop,
            "wall_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/bayes_in_loop", help="output and cache folder")
    ap.add_argument("--seeds", type=int, default=10, help="in-loop episodes (seeds 20000+)")
    ap.add_argument("--cases", default=",".join(c.name for c in CASES),
                    help="comma-separated case names")
    ap.add_argument("--variants", action=argparse.BooleanOptionalAction, default=True,
                    help="also train at the scheduler's speeds (rover cases) and gaits "
                    "(quadruped)")
    ap.add_argument("--window-s", type=float, default=None,
                    help="window length (s) for every chosen case in place of its own")
    ap.add_argument("--design", action="store_true",
                    help="held-out recordings and episodes on design seeds (10000+)")
    args = ap.parse_args()
    if args.window_s is not None and not 0 < args.window_s <= 10:
        raise SystemExit(f"--window-s must be in (0, 10] s, got {args.window_s!r}")
    if args.design:
        use_design_seeds()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    wanted = [c for c in args.cases.split(",") if c]
    unknown = [c for c in wanted if c not in {k.name for k in CASES}]
    if unknown:
        raise SystemExit(f"unknown cases {unknown}; allowed: {[c.name for c in CASES]}")
    t0 = time.perf_counter()
    results: dict[str, Any] = {"seeds": args.seeds, "first_seed": REPORT_SEED, "cases": {}}
    for case in CASES:
        if case.name in wanted:
            if args.window_s is not None:
                case = replace(case, window_s=args.window_s)
            results["cases"][case.name] = run_case(case, out, args.seeds)
            print(f"{case.name}: {results['cases'][case.name]['wall_s']:.0f} s", flush=True)
            var = run_variant(case, out, args.seeds) if args.variants else None
            if var is not None:
                results.setdefault("variants", {})[case.name] = var
                what = "gaits" if case.robot == "quadruped" else "speeds"
                print(f"{case.name} at the scheduler's {what}: {var['wall_s']:.0f} s",
                      flush=True)
    results["wall_s"] = time.perf_counter() - t0
    write_json(out / "results.json", results)
    text = tables(results)
    write_atomic(out / "tables.md", text + "\n")
    print(text)


if __name__ == "__main__":
    main()
