"""Statistics and tables of ``terrain-env compare``: per-mode means with 95 % t intervals, the gap
to blind paired by layout and seed, and the share of the blind-to-oracle gap closed.

Rows are labelled by belief-mode name (``none``, ``oracle``, a classifier's name); the blind
reference is the first of :data:`BLIND_MODES` present and the full gap is measured to ``oracle``.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np

BLIND_MODES = ("none", "uniform")


def ci95(x: np.ndarray) -> float:
    """Half-width of the 95 % t confidence interval of the mean (nan below 2 samples)."""
    from scipy import stats

    x = np.asarray(x, float)
    if len(x) < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def summarise(rows: list[dict]) -> list[dict]:
    """Per belief mode: means, CIs, gap to blind (paired by layout and seed), share closed."""
    modes = list(dict.fromkeys(r["belief"] for r in rows))
    by = {m: {(r["layout"], r["seed"]): r for r in rows if r["belief"] == m} for m in modes}
    blind = next((m for m in BLIND_MODES if m in by), None)
    mean = {m: float(np.mean([r["return"] for r in by[m].values()])) for m in modes}
    out = []
    for m in modes:
        ret = np.array([r["return"] for r in by[m].values()])
        s = {"belief": m, "n": len(ret), "return_mean": mean[m], "return_ci95": ci95(ret)}
        for k in ("success", "time_s", "vibration", "energy", "falls", "online_accuracy",
                  "belief_age_s"):
            v = np.array([r[k] for r in by[m].values()], float)
            s[k] = float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")
        if blind is not None:
            keys = sorted(set(by[m]) & set(by[blind]))
            d = np.array([by[m][k]["return"] - by[blind][k]["return"] for k in keys])
            s["gap_to_blind"] = float(d.mean()) if len(d) else float("nan")
            s["gap_ci95"] = ci95(d)
            s["gain_pct"] = 100 * s["gap_to_blind"] / abs(mean[blind]) if mean[blind] else \
                float("nan")
            full = mean.get("oracle", float("nan")) - mean[blind]
            s["share_closed"] = s["gap_to_blind"] / full if full and np.isfinite(full) else \
                float("nan")
        out.append(s)
    return out


def markdown(summary: list[dict]) -> str:
    """The summary as the Markdown table printed by the CLI and written to ``summary.md``."""
    head = ("| belief | n | return (95 % CI) | gap to blind (paired 95 % CI) | gain % | "
            "share closed | success | falls | online acc | belief age s |")
    lines = [head, "|" + " --- |" * 10]
    for s in summary:
        g = s.get("gap_to_blind", float("nan"))
        lines.append(
            f"| {s['belief']} | {s['n']} | {s['return_mean']:.3f} ± {s['return_ci95']:.3f} | "
            f"{g:+.3f} ± {s.get('gap_ci95', float('nan')):.3f} | "
            f"{s.get('gain_pct', float('nan')):+.1f} | {s.get('share_closed', float('nan')):.2f}"
            f" | {s['success']:.2f} | {s['falls']:.2f} | {s['online_accuracy']:.3f} | "
            f"{s['belief_age_s']:.2f} |")
    return "\n".join(lines)


def csv_text(rows: list[dict]) -> str:
    """Rows as CSV text, columns in first-seen order (rows may lack some: left empty)."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, keys, restval="")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()
