"""``terrain-env train`` / ``terrain-env evaluate``: a named classifier on an HDF5 dataset.

``train`` fits with a split by run (``classifiers.evaluate.train_on_dataset``), saves the model
(``classifiers.io.save``) and writes a JSON report of the held-out runs; ``evaluate`` scores a
saved model on another dataset (e.g. runs collected with other seeds), all runs held out, with
its calibration (ECE, Brier, NLL) and optionally a reliability diagram.
"""

from __future__ import annotations

import math
import numbers
import os
from pathlib import Path

import numpy as np

from classifiers import io
from classifiers.data import load_dataset, make_windows
from classifiers.evaluate import latency_per_window, metrics, train_on_dataset
from terrain_env.utils.files import write_json
from terrain_env.utils.limits import MAX_RATE_HZ, MAX_WINDOW_S
from terrain_env.utils.outputs import Output, check_outputs

#: keys of every report :func:`train` writes (how a later run knows it may replace one)
REPORT_KEYS = ("method", "accuracy", "model", "dataset")


def report_path(out: str | os.PathLike, report: str | os.PathLike | None = None) -> Path:
    """Where :func:`train` writes its report: ``report``, or ``out`` with the suffix .json."""
    return Path(report) if report is not None else Path(out).with_suffix(".json")


def train_outputs(out: str | os.PathLike, report: str | os.PathLike | None = None,
                  roles: tuple[str, str] = ("out", "report")) -> list[Output]:
    """The files :func:`train` writes; a default report is not named by the user, so an
    existing file there is only replaced if it is an earlier report."""
    rep = Output(report_path(out, report), "json", roles[1]) if report is not None else \
        Output(report_path(out), "json", f"the default report of {roles[0]}", named=False,
               keys=REPORT_KEYS)
    return [Output(Path(out), "safetensors", roles[0]), rep]


def _check_span(name: str, value: float | None, top: float) -> None:
    if value is not None and not (isinstance(value, numbers.Real) and math.isfinite(value)
                                  and 0 < value <= top):
        raise ValueError(f"{name} must be in (0, {top:g}], got {value!r}")


def train(method: str, dataset: str | os.PathLike, out: str | os.PathLike, window_s: float = 1.0,
          hop_s: float = 0.05, params: dict | None = None, rate_hz: float | None = None,
          test_size: float = 0.25, seed: int = 0, report: str | os.PathLike | None = None,
          force: bool = False) -> dict:
    """Fit ``method`` on ``dataset``, save it to ``out``; report next to it (``*.json``).

    The outputs are checked before the fit (``terrain_env.utils.outputs``): neither may be the
    dataset, and ``force`` writes over files of another kind or a foreign default report.
    """
    _check_span("window_s", window_s, MAX_WINDOW_S)
    _check_span("hop_s", hop_s, MAX_WINDOW_S)
    _check_span("rate_hz", rate_hz, MAX_RATE_HZ)
    if window_s is None or hop_s is None:
        raise ValueError(f"window_s and hop_s must be > 0, got {window_s!r}, {hop_s!r}")
    check_outputs(train_outputs(out, report), {"dataset": dataset}, force, "force=True")
    clf, rep = train_on_dataset(method, dataset, window_s, params, hop_s=hop_s, rate_hz=rate_hz,
                                test_size=test_size, random_state=seed)
    out = Path(out)
    io.save(clf, out)
    rep.update(dataset=str(dataset), model=str(out), params=params or {}, seed=seed)
    write_json(report_path(out, report), rep)
    return rep


def evaluate_outputs(out: str | os.PathLike | None = None,
                     reliability: str | os.PathLike | None = None,
                     roles: tuple[str, str] = ("out", "reliability")) -> list[Output]:
    """The files :func:`evaluate` writes: the JSON report and the reliability diagram (PNG)."""
    return [Output(Path(path), kind, role) for path, kind, role in
            ((out, "json", roles[0]), (reliability, "png", roles[1])) if path is not None]


def evaluate(model: str | os.PathLike, dataset: str | os.PathLike, hop_s: float = 0.05,
             out: str | os.PathLike | None = None, force: bool = False,
             reliability: str | os.PathLike | None = None) -> dict:
    """Score a saved model on every run of ``dataset``: accuracy, per class, confusion, macro F1,
    ``ece`` (10 bins, as :func:`classifiers.evaluate.metrics` and ``train``'s report) and the
    calibration metrics ``ece_15`` (15 bins), ``brier`` and ``nll``
    (:func:`classifiers.calibration.calibration_metrics`).

    ``out`` (JSON report) and ``reliability`` (PNG reliability diagram, 15 bins) are checked
    before any work: never the model or the dataset, an existing file of another kind only with
    ``force``.
    """
    from classifiers.calibration import calibration_metrics, reliability_diagram

    _check_span("hop_s", hop_s, MAX_WINDOW_S)
    check_outputs(evaluate_outputs(out, reliability), {"model": model, "dataset": dataset},
                  force, "force=True")
    clf = io.load(model)
    data = load_dataset(dataset)
    window_s = clf.window_samples_ / float(clf.sample_rate_hz)
    w = make_windows(data, window_s, hop_s, rate_hz=float(clf.sample_rate_hz),
                     channels=list(clf.channels))
    classes = [str(c) for c in clf.classes_]
    known = np.isin(w.y, classes)
    if not known.any():
        raise ValueError(f"no window of {dataset} has a class the model knows "
                         f"({list(clf.classes_)}); dataset classes: {list(data.classes)}")
    proba = clf.predict_proba(w.X[known])
    rep = metrics(w.y[known], proba, classes)
    index = {c: i for i, c in enumerate(classes)}
    y_idx = np.array([index[c] for c in w.y[known]], dtype=np.int64)
    cal = calibration_metrics(proba, y_idx, n_bins=15)
    rep.update(ece_15=cal["ece"], brier=cal["brier"], nll=cal["nll"])
    if reliability is not None:
        reliability_diagram(proba, y_idx, reliability, n_bins=15,
                            title=f"{getattr(clf, 'registry_name', type(clf).__name__)} on "
                                  f"{Path(dataset).name}")
    rep.update(model=str(model), dataset=str(dataset), window_s=window_s, hop_s=hop_s,
               unknown_class_windows=int((~known).sum()),
               latency_ms=1e3 * latency_per_window(clf, w.X[:1]),
               runs=sorted(map(str, set(w.groups.tolist()))),
               reliability=None if reliability is None else str(reliability))
    if out is not None:
        write_json(out, rep)
    return rep
