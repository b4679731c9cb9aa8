"""The compare figures: each writes a PNG from a made-up trace (no simulation), also on a grid
layout with all 13 materials and on multi-label beliefs."""

from __future__ import annotations

import numpy as np
import pytest

from terrain_env.experiments import plots
from terrain_env.terrain.materials import MATERIAL_NAMES


def _trace(materials: list[str], n_y: int, seed: int, n: int = 400,
           multilabel: bool = False) -> dict:
    """A robot driving along +x over a grid of ``len(materials) x n_y`` 2 m tiles."""
    rng = np.random.default_rng(seed)
    n_x = max(len(materials), 2)
    tiles = rng.integers(0, len(materials), size=(n_x, n_y))
    tiles[: len(materials), 0] = np.arange(len(materials))  # the lane meets every material
    x = np.linspace(0.1, 2.0 * n_x - 0.1, n)
    true = [materials[tiles[int(v // 2), 0]] for v in x]
    classes = ["roughness", "slippage", "softness", "slope"] if multilabel else materials
    probs, believed = [], []
    for i, name in enumerate(true):
        if i < 10:  # before the first window
            probs.append(None)
            believed.append(None)
            continue
        b = rng.random(len(classes))
        if not multilabel:
            b[classes.index(name)] += 2.0 * rng.random()
            b /= b.sum()
        probs.append(b)
        believed.append(None if multilabel else classes[int(np.argmax(b))])
    p = [float(np.max(b)) if b is not None else float("nan") for b in probs]
    return {"x": list(x), "y": list(1.0 + 0.05 * rng.standard_normal(n)), "true": true,
            "believed": believed, "p": p, "speed": list(1.0 + 0.2 * rng.standard_normal(n)),
            "t": list(0.02 * np.arange(n)), "probs": probs, "classes": classes,
            "map": (np.arange(n_x + 1) * 2.0, np.arange(n_y + 1) * 2.0 - 1.0, tuple(materials),
                    tiles)}


LAYOUTS = {"stripes": (["concrete", "sand", "grass"], 1), "mixed": (list(MATERIAL_NAMES), 4)}


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_trace_plots_write_pngs(tmp_path, layout) -> None:
    materials, n_y = LAYOUTS[layout]
    traces = {m: _trace(materials, n_y, seed) for seed, m in
              enumerate(["none", "oracle", "classifier"])}
    traces["none"]["believed"] = [None] * len(traces["none"]["true"])
    for name, fn in (("timeline", plots.plot_timeline), ("trajectory", plots.plot_trajectory),
                     ("speed", plots.plot_speed)):
        fn(traces, tmp_path / f"{name}.png", f"rover on {layout}")
    plots.plot_belief(traces["classifier"], tmp_path / "belief.png", "classifier")
    for name in ("timeline", "trajectory", "speed", "belief"):
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_belief_plot_multilabel_and_missing_fields(tmp_path) -> None:
    trace = _trace(["concrete", "ice"], 1, 0, multilabel=True)
    plots.plot_belief(trace, tmp_path / "b.png", "multi-label")
    assert (tmp_path / "b.png").stat().st_size > 0
    del trace["probs"]
    with pytest.raises(ValueError, match="probs"):
        plots.plot_belief(trace, tmp_path / "c.png", "no probs")


def test_returns_plot(tmp_path) -> None:
    rng = np.random.default_rng(0)
    rows = [{"layout": lay, "belief": m, "seed": s, "return": float(rng.normal(i, 1))}
            for lay in ("bai2019", "mixed") for i, m in enumerate(["none", "uniform", "oracle"])
            for s in range(5)]
    rows.append({"layout": "mixed", "belief": "classifier", "seed": 0, "return": 1.0})  # n = 1
    plots.plot_returns(rows, tmp_path / "r.png", "rover")
    assert (tmp_path / "r.png").stat().st_size > 0
    with pytest.raises(ValueError, match="at least one"):
        plots.plot_returns([], tmp_path / "e.png", "empty")


def test_colours_are_distinct_for_every_material() -> None:
    cols = [plots.colour(m) for m in MATERIAL_NAMES]
    assert len(set(cols)) == len(MATERIAL_NAMES)
    assert plots.colour(None) == plots.NO_BELIEF


def test_speed_plot_needs_a_speed(tmp_path) -> None:
    trace = _trace(["concrete"], 1, 0)
    trace["speed"] = [float("nan")] * len(trace["speed"])
    with pytest.raises(ValueError, match="finite speed"):
        plots.plot_speed({"none": trace}, tmp_path / "s.png", "no speed")
