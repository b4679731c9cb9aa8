"""Figures of ``terrain-env compare`` (and the video overlay's colours), drawn from the traces of
``run_episode(record=True)``: per step ``x``, ``y``, ``true``, ``believed`` (argmax name or
None), ``p`` (its probability), ``speed``, the terrain ``map`` (x edges, y edges, material
names, tile indices) and, where recorded, ``t`` (s), ``probs`` (belief vectors or None) and
``classes`` (their names).

Every figure names materials through a legend of colour patches, never text on tiles, so grid
layouts with all 13 materials stay readable. Colours are a fixed qualitative palette rather
than the render colours, four of which are near-identical greys.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from terrain_env.utils.files import save_figure

# tab20 colours, hue chosen to hint at the material (grass green, sand khaki, ice cyan, ...)
PALETTE = {
    "concrete": "#7f7f7f", "paving_stone": "#c49c94", "synthetic_track": "#d62728",
    "grass": "#2ca02c", "sand": "#dbdb8d", "gravel": "#8c564b", "pebbles": "#ff7f0e",
    "grass_stone": "#98df8a", "snow": "#aec7e8", "ice": "#17becf", "carpet": "#9467bd",
    "uneven_bricks": "#e377c2", "slope": "#bcbd22",
}
NO_BELIEF = "#ffffff"  # drawn with a grey edge in legends
MODE_COLOURS = {"none": "#222222", "uniform": "#999999", "oracle": "#1f77b4"}
_MORE_MODES = ("#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")
Traces = dict[str, dict[str, Any]]  # belief mode -> trace


def colour(name: str | None) -> Any:
    """Plot colour of a material; a material not in the palette gets its render colour."""
    if name in PALETTE:
        return PALETTE[name]
    from terrain_env.terrain.materials import MATERIALS

    return MATERIALS[name].rgba if name in MATERIALS else NO_BELIEF


def mode_colours(modes: Sequence[str]) -> dict[str, str]:
    """Line colour per belief mode: fixed for the standard modes, then a cycle in order."""
    extra = iter(_MORE_MODES * (1 + len(modes) // len(_MORE_MODES)))
    return {m: MODE_COLOURS.get(m) or next(extra) for m in modes}


def _dashes(i: int) -> str:
    """Line style of the ``i``-th mode, so that modes with identical lines stay visible."""
    return ("-", "--", ":", "-.")[i % 4]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | os.PathLike) -> None:
    save_figure(fig, path)
    _pyplot().close(fig)


def _runs(x: np.ndarray, names: Sequence[str | None]) -> list[tuple[float, float, str | None]]:
    """Consecutive samples with the same name -> (start, end, name), cut halfway between."""
    if len(x) == 0:
        return []
    mid = (x[1:] + x[:-1]) / 2
    edges = np.concatenate([[x[0]], mid, [x[-1]]])
    out, start = [], 0
    for i in range(1, len(names) + 1):
        if i == len(names) or names[i] != names[start]:
            out.append((float(edges[start]), float(edges[i]), names[start]))
            start = i
    return out


def _material_legend(fig, names: Sequence[str | None], title: str,
                     none_label: str = "no belief") -> None:
    """Patches for ``names`` below the axes, in as many columns as fit the figure's width, then
    the axes laid out in the space left above them."""
    plt = _pyplot()
    names = list(dict.fromkeys(names))
    handles = [plt.Rectangle((0, 0), 1, 1, facecolor=colour(n), edgecolor="0.5", lw=0.5)
               for n in names]
    labels = [n.replace("_", " ") if n else none_label for n in names]
    ncol = max(1, min(len(names), int(fig.get_figwidth() / 1.35)))
    leg = fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False,
                     title="material", title_fontsize=8)
    fig.suptitle(title, fontsize=10)
    height = leg.get_window_extent(fig.canvas.get_renderer()).height / fig.bbox.height
    fig.tight_layout(rect=(0, height + 0.04, 1, 1))


def _smooth(v: np.ndarray, n: int) -> np.ndarray:
    """Centred running mean over ``n`` samples, ignoring nan, shorter at the ends."""
    ok = np.isfinite(v)
    k = np.ones(max(1, n))
    num = np.convolve(np.where(ok, v, 0.0), k, "same")
    den = np.convolve(ok.astype(float), k, "same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / den


def _time(t: dict) -> tuple[np.ndarray, str]:
    if "t" in t:
        return np.asarray(t["t"], float), "time (s)"
    return np.arange(len(t["true"]), dtype=float), "control step"


def plot_timeline(traces: Traces, path: str | os.PathLike, title: str) -> None:
    """Per mode, along the course: true material (upper band), believed argmax (lower band)
    and the believed class's probability (black line across the lower band)."""
    plt = _pyplot()
    modes = [m for m, t in traces.items() if any(b is not None for b in t["believed"])]
    modes = modes or list(traces)[:1]
    fig, axes = plt.subplots(len(modes), 1, figsize=(11, 1.3 * len(modes) + 1.6), squeeze=False,
                             sharex=True)
    for ax, m in zip(axes[:, 0], modes, strict=True):
        t = traces[m]
        x = np.asarray(t["x"], float)
        for row, key in ((1.05, "true"), (0.0, "believed")):
            for a, b, n in _runs(x, t[key]):
                ax.broken_barh([(a, b - a)], (row, 0.9), facecolors=colour(n), lw=0)
        ax.plot(x, 0.9 * np.asarray(t["p"], float), "k-", lw=0.7)
        ax.set_yticks([0.45, 1.5], ["believed", "true"], fontsize=8)
        ax.set_ylim(0, 1.95)
        ax.set_ylabel(m, rotation=0, ha="right", va="center", fontsize=9)
    xs = np.concatenate([np.asarray(traces[m]["x"], float) for m in modes])
    if len(xs):
        axes[-1, 0].set_xlim(xs.min(), xs.max())
    axes[-1, 0].set_xlabel("course x (m); black line: probability of the believed material")
    names = [n for m in modes for n in list(traces[m]["true"]) + list(traces[m]["believed"])]
    _material_legend(fig, sorted(set(names), key=lambda n: (n is None, n or "")), title)
    _save(fig, path)


def plot_trajectory(traces: Traces, path: str | os.PathLike, title: str) -> None:
    """Terrain map (tiles in material colours) with each mode's path, dots = believed material.
    Paths are offset in y by mode so that identical ones stay visible."""
    plt = _pyplot()
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D

    xe, ye, mats, tiles = next(iter(traces.values()))["map"]
    xe, ye = np.asarray(xe, float), np.asarray(ye, float)
    span = (xe[-1] - xe[0], ye[-1] - ye[0])  # axes about 8.5 in wide beside the mode legend
    fig, ax = plt.subplots(figsize=(11, float(np.clip(8.5 * span[1] / span[0], 1.2, 6.0)) + 1.8))
    cmap = ListedColormap([colour(m) for m in mats])
    ax.pcolormesh(xe, ye, np.asarray(tiles).T, cmap=cmap, vmin=-0.5, vmax=len(mats) - 0.5,
                  alpha=0.55, shading="flat")
    lines = mode_colours(list(traces))
    for k, (m, t) in enumerate(traces.items()):
        x = np.asarray(t["x"], float)
        y = np.asarray(t["y"], float) + 0.2 * (k - (len(traces) - 1) / 2)
        ax.plot(x, y, _dashes(k), color=lines[m], lw=1.2)
        every = max(1, len(x) // 150)
        ax.scatter(x[::every], y[::every], s=10, c=[colour(n) for n in t["believed"][::every]],
                   edgecolors=lines[m], linewidths=0.4, zorder=3)
    ax.legend([Line2D([], [], color=c, ls=_dashes(k), lw=1.5)
               for k, c in enumerate(lines.values())], list(lines),
              title="belief mode", fontsize=8, title_fontsize=8, loc="upper left",
              bbox_to_anchor=(1.0, 1.0))
    ys = np.concatenate([np.asarray(t["y"], float) for t in traces.values()] + [ye])
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(min(ye[0], ys.min() - 0.3), max(ye[-1], ys.max() + 0.3))
    ax.set_aspect("equal" if span[0] / span[1] < 8 else "auto")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m); paths offset by mode")
    names = list(mats) + [n for t in traces.values() for n in t["believed"]]
    _material_legend(fig, sorted(set(names), key=lambda n: (n is None, n or "")),
                     title + ": tiles = true material, dots = believed material")
    _save(fig, path)


def plot_speed(traces: Traces, path: str | os.PathLike, title: str, smooth: int = 25) -> None:
    """Speed against course x, one line per mode (running mean over ``smooth`` steps), over a
    background of the true material under the robot (the oracle's path, else the first)."""
    if not any(np.isfinite(np.asarray(t["speed"], float)).any() for t in traces.values()):
        raise ValueError(f"plot_speed: no mode of {list(traces)} has a finite speed")
    plt = _pyplot()
    ref = traces.get("oracle") or next(iter(traces.values()))
    fig, ax = plt.subplots(figsize=(11, 4.2))
    for a, b, n in _runs(np.asarray(ref["x"], float), ref["true"]):
        ax.axvspan(a, b, color=colour(n), alpha=0.45, lw=0)
    for k, (m, c) in enumerate(mode_colours(list(traces)).items()):
        v = np.asarray(traces[m]["speed"], float)
        if np.isfinite(v).any():
            ax.plot(traces[m]["x"], _smooth(v, smooth), _dashes(k), color=c, lw=1.4, label=m)
    ax.legend(title="belief mode", fontsize=8, title_fontsize=8, loc="upper left",
              bbox_to_anchor=(1.0, 1.0))
    ax.margins(x=0)
    ax.set_xlabel("course x (m)")
    ax.set_ylabel(f"speed (m/s, mean of {smooth} steps)")
    ax.grid(alpha=0.3, lw=0.5)
    _material_legend(fig, sorted(set(ref["true"])), title + ": background = true material")
    _save(fig, path)


def plot_belief(trace: dict, path: str | os.PathLike, title: str) -> None:
    """Belief probabilities over time as stacked areas per class, with the true material as a
    strip underneath (needs ``probs`` and ``classes`` in the trace)."""
    plt = _pyplot()
    if "probs" not in trace or "classes" not in trace:
        raise ValueError(f"plot_belief needs a trace with 'probs' and 'classes'; this one has "
                         f"{sorted(trace)}")
    classes = list(trace["classes"])
    t, xlabel = _time(trace)
    p = np.array([np.full(len(classes), np.nan) if b is None else np.asarray(b, float)
                  for b in trace["probs"]]).reshape(len(t), len(classes))
    fig, (ax, strip) = plt.subplots(2, 1, figsize=(11, 4.2), sharex=True,
                                    gridspec_kw={"height_ratios": [6, 1]})
    stacked = np.nanmax(np.abs(p.sum(axis=1) - 1), initial=0.0) < 1e-3  # a distribution
    if stacked:
        ax.stackplot(t, np.nan_to_num(p).T, colors=[colour(c) for c in classes], lw=0)
    else:  # multi-label scores (each in [0, 1], no sum): one line per label
        for c, col in zip(classes, mode_colours(classes).values(), strict=True):
            ax.plot(t, p[:, classes.index(c)], color=col, lw=1.2, label=c.replace("_", " "))
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_ylim(0, 1)
    if len(t) > 1:
        ax.set_xlim(t[0], t[-1])
    ax.set_ylabel("belief probability" if stacked else "label score")
    for a, b, n in _runs(t, trace["true"]):
        strip.axvspan(a, b, color=colour(n), lw=0)
    wrong = [b is not None and b != n for b, n in zip(trace["believed"], trace["true"],
                                                      strict=True)]
    strip.fill_between(t, 0, 0.25, where=wrong, color="k", lw=0, step="mid")
    strip.set_yticks([0.6], ["true"], fontsize=8)
    strip.set_ylim(0, 1)
    strip.set_xlabel(xlabel + "; black marks in the strip: argmax is wrong")
    names = classes if stacked else []
    names += sorted(set(trace["true"]) - set(names))
    _material_legend(fig, names, title)
    _save(fig, path)


def plot_returns(rows: Sequence[dict], path: str | os.PathLike, title: str) -> None:
    """Mean episode return per mode with its 95 % t interval, one panel per layout, with the
    episodes as faint dots so the spread behind the interval shows."""
    from terrain_env.experiments.summary import ci95

    if not rows:
        raise ValueError("plot_returns needs at least one episode row, got none")
    plt = _pyplot()
    layouts = list(dict.fromkeys(r["layout"] for r in rows))
    modes = list(dict.fromkeys(r["belief"] for r in rows))
    colours = mode_colours(modes)
    fig, axes = plt.subplots(1, len(layouts), figsize=(max(5.0, 3.4 * len(layouts)),
                                                       1.2 + 0.5 * len(modes)), squeeze=False,
                             sharey=True)
    for ax, lay in zip(axes[0], layouts, strict=True):
        for i, m in enumerate(modes):
            ret = np.array([r["return"] for r in rows if r["layout"] == lay and r["belief"] == m],
                           float)
            if not len(ret):
                continue
            ci = ci95(ret)
            ax.scatter(ret, np.full(len(ret), i) + np.linspace(-0.15, 0.15, len(ret)), s=8,
                       color=colours[m], alpha=0.35, lw=0)
            ax.errorbar(ret.mean(), i, xerr=ci if np.isfinite(ci) else None, fmt="o",
                        color=colours[m], capsize=4, ms=5)
        ax.set_yticks(range(len(modes)), modes)
        ax.set_ylim(len(modes) - 0.5, -0.5)
        ax.set_title(lay, fontsize=9)
        ax.set_xlabel("episode return")
        ax.grid(axis="x", alpha=0.3, lw=0.5)
    fig.suptitle(title + ": mean with 95 % interval, dots = episodes", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    _save(fig, path)
