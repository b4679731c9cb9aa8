"""``terrain-env train`` / ``terrain-env evaluate``: a named classifier on an HDF5 dataset.

``train`` fits with a split by run (``classifiers.evaluate.train_on_dataset``), saves the model
(``classifiers.io.save``) and writes a JSON report of the held-out runs; ``evaluate`` scores a
saved model on another dataset (e.g. runs collected with other seeds), all runs held out.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from classifiers import io
from classifiers.data import load_dataset, make_windows
from classifiers.evaluate import latency_per_window, metrics, train_on_dataset
from terrain_env.utils.files import write_json


def train(method: str, dataset: str | os.PathLike, out: str | os.PathLike, window_s: float = 1.0,
          hop_s: float = 0.05, params: dict | None = None, rate_hz: float | None = None,
          test_size: float = 0.25, seed: int = 0, report: str | os.PathLike | None = None) -> dict:
    """Fit ``method`` on ``dataset``, save it to ``out``; report next to it (``*.json``)."""
    if window_s <= 0 or hop_s <= 0:
        raise ValueError(f"window_s and hop_s must be > 0, got {window_s!r}, {hop_s!r}")
    clf, rep = train_on_dataset(method, dataset, window_s, params, hop_s=hop_s, rate_hz=rate_hz,
                                test_size=test_size, random_state=seed)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    io.save(clf, out)
    rep.update(dataset=str(dataset), model=str(out), params=params or {}, seed=seed)
    write_json(report or out.with_suffix(".json"), rep)
    return rep


def evaluate(model: str | os.PathLike, dataset: str | os.PathLike, hop_s: float = 0.05,
             out: str | os.PathLike | None = None) -> dict:
    """Score a saved model on every run of ``dataset`` (accuracy, per class, confusion, ECE)."""
    clf = io.load(model)
    data = load_dataset(dataset)
    window_s = clf.window_samples_ / float(clf.sample_rate_hz)
    w = make_windows(data, window_s, hop_s, rate_hz=float(clf.sample_rate_hz),
                     channels=list(clf.channels))
    known = np.isin(w.y, clf.classes_.astype(str))
    if not known.any():
        raise ValueError(f"no window of {dataset} has a class the model knows "
                         f"({list(clf.classes_)}); dataset classes: {list(data.classes)}")
    proba = clf.predict_proba(w.X[known])
    rep = metrics(w.y[known], proba, [str(c) for c in clf.classes_])
    rep.update(model=str(model), dataset=str(dataset), window_s=window_s, hop_s=hop_s,
               unknown_class_windows=int((~known).sum()),
               latency_ms=1e3 * latency_per_window(clf, w.X[:1]),
               runs=sorted(map(str, set(w.groups.tolist()))))
    if out is not None:
        write_json(out, rep)
    return rep
