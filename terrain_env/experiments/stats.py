"""Paired percentile-bootstrap intervals for comparing belief modes and controllers.

Every mode of a comparison drives the same episodes (same layout, same seed), so a mode's
per-episode returns are paired with the blind reference's and the oracle's. The gap
``ours - blind``, the gain ``100 * gap / |mean(blind)|`` and the share of the blind-to-oracle
gap closed ``gap / mean(oracle - blind)`` are all resampled with the *same* episode indices
(one index draw per resample), so the three intervals describe the same resampled worlds and a
ratio's numerator and denominator move together, as they do across real seeds.

A ratio is only defined when its denominator is bounded away from 0: when a resample's
denominator is 0, or the denominator's own interval includes 0 (the oracle's gap, or the blind
mean, is not established), the ratio's interval is nan rather than an arbitrary large number.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

MIN_RESAMPLES = 2000
_CHUNK = 256  # resamples drawn at a time: bounds memory at 256 x n indices


@dataclass(frozen=True)
class Interval:
    """A point estimate and its percentile-bootstrap interval (nan where undefined)."""

    estimate: float
    low: float
    high: float

    @property
    def significant(self) -> bool:
        return significant(self.low, self.high)


@dataclass(frozen=True)
class PairedComparison:
    """The three paired statistics of one row against the blind (and oracle) reference."""

    n: int
    gap: Interval
    gain_pct: Interval
    share_closed: Interval
    n_resamples: int
    seed: int
    level: float


NAN_INTERVAL = Interval(float("nan"), float("nan"), float("nan"))


def significant(low: float, high: float) -> bool:
    """True when the interval ``[low, high]`` excludes 0 (False when it is undefined)."""
    return bool(np.isfinite(low) and np.isfinite(high) and (low > 0 or high < 0))


def paired(*samples: Mapping[Hashable, float]) -> tuple[list, list[np.ndarray]]:
    """Align samples keyed by their pairing key (e.g. ``(layout, seed)``): the sorted keys all
    of them hold, and one array per sample in that order."""
    keys = set(samples[0]) if samples else set()
    for s in samples[1:]:
        keys &= set(s)
    order = sorted(keys)
    return order, [np.array([s[k] for k in order], float) for s in samples]


def _ratio(num: float, num_res: np.ndarray, den: float, den_res: np.ndarray, scale: float,
           q: tuple[float, float], absolute: bool) -> Interval:
    """``scale * num / den`` with its interval, nan unless the denominator stays clear of 0."""
    est = scale * num / (abs(den) if absolute else den) if den != 0 else float("nan")
    if den_res is None or not len(den_res):
        return Interval(est, float("nan"), float("nan"))
    lo_d, hi_d = np.quantile(den_res, q)
    if np.any(den_res == 0) or not significant(lo_d, hi_d):
        return Interval(est, float("nan"), float("nan"))
    r = scale * num_res / (np.abs(den_res) if absolute else den_res)
    lo, hi = np.quantile(r, q)
    return Interval(est, float(lo), float(hi))


def paired_bootstrap(ours: Sequence[float], blind: Sequence[float],
                     oracle: Sequence[float] | None = None, *, n_resamples: int = 2000,
                     seed: int = 0, level: float = 0.95) -> PairedComparison:
    """Gap, gain % and share closed of ``ours`` against ``blind`` (and ``oracle``), from
    per-episode values already paired (element ``i`` of each is the same episode; see
    :func:`paired`). One ``default_rng(seed)`` index draw per resample serves all three, so
    the same input gives the same intervals. Below 2 pairs the intervals are nan."""
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)) or \
            n_resamples < MIN_RESAMPLES:
        raise ValueError(f"n_resamples must be a whole number >= {MIN_RESAMPLES} (fewer make "
                         f"the interval's ends noisy), got {n_resamples!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    a, b = np.asarray(ours, float), np.asarray(blind, float)
    c = None if oracle is None else np.asarray(oracle, float)
    if a.ndim != 1 or a.shape != b.shape or (c is not None and c.shape != a.shape):
        raise ValueError(f"paired samples must be 1-D and of one length, got shapes "
                         f"{a.shape}, {b.shape}" + ("" if c is None else f", {c.shape}"))
    if not (np.isfinite(a).all() and np.isfinite(b).all() and
            (c is None or np.isfinite(c).all())):
        raise ValueError("paired samples must be finite (drop or fill missing episodes first)")
    n = len(a)
    d = a - b
    full = None if c is None else c - b
    est_gap = float(d.mean()) if n else float("nan")
    est_blind = float(b.mean()) if n else float("nan")
    est_full = float("nan") if full is None or not n else float(full.mean())
    q = ((1 - level) / 2, (1 + level) / 2)
    if n < 2:
        gap = Interval(est_gap, float("nan"), float("nan"))
        gain = _ratio(est_gap, None, est_blind, None, 100.0, q, True)
        share = _ratio(est_gap, None, est_full, None, 1.0, q, False) if full is not None \
            else NAN_INTERVAL
        return PairedComparison(n, gap, gain, share, int(n_resamples), seed, level)
    rng = np.random.default_rng(seed)
    res_d, res_b, res_f = (np.empty(n_resamples) for _ in range(3))
    for start in range(0, n_resamples, _CHUNK):
        stop = min(start + _CHUNK, n_resamples)
        idx = rng.integers(0, n, size=(stop - start, n))
        res_d[start:stop] = d[idx].mean(axis=1)
        res_b[start:stop] = b[idx].mean(axis=1)
        if full is not None:
            res_f[start:stop] = full[idx].mean(axis=1)
    lo, hi = np.quantile(res_d, q)
    gap = Interval(est_gap, float(lo), float(hi))
    gain = _ratio(est_gap, res_d, est_blind, res_b, 100.0, q, True)
    share = _ratio(est_gap, res_d, est_full, res_f, 1.0, q, False) if full is not None \
        else NAN_INTERVAL
    return PairedComparison(n, gap, gain, share, int(n_resamples), seed, level)


def paired_t(diffs: Sequence[float], level: float = 0.95) -> Interval:
    """Mean of paired differences with its Student-t interval: for the few fresh seeds of a
    tuning recheck, where a percentile bootstrap over 4-12 values is too narrow. Below 2
    values the ends are nan; identical values give a zero-width interval."""
    from scipy import stats

    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    d = np.asarray(diffs, float)
    if d.ndim != 1 or not np.isfinite(d).all():
        raise ValueError("paired differences must be a finite 1-D sample")
    n = len(d)
    mean = float(d.mean()) if n else float("nan")
    if n < 2:
        return Interval(mean, float("nan"), float("nan"))
    half = float(stats.t.ppf((1 + level) / 2, n - 1) * d.std(ddof=1) / np.sqrt(n))
    return Interval(mean, mean - half, mean + half)
