"""Argument checks shared by the envs, layouts, tasks, sensors and robot specs.

They run at construction and load only, never per step. Each error names the key and the bad
value and says what is allowed, so a typo or a wrong type fails where it was made, not at a
later reset or deep inside MuJoCo. Bools are refused where numbers are expected (``True`` is an
``int`` to Python but never a meaningful seed, size or weight), strings are never coerced.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable

import numpy as np


def is_int(value) -> bool:
    """A Python or numpy integer, not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def is_real(value) -> bool:
    """A Python or numpy real number (ints included), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def check_int(name: str, value, lo: int = 1, hi: int | None = None, limit: str = "") -> int:
    """``value`` as an int in [lo, hi]; ``limit`` names the constant that sets ``hi``."""
    if not is_int(value) or value < lo:
        want = "a positive integer" if lo == 1 else f"an integer >= {lo}"
        raise ValueError(f"{name} must be {want}, got {value!r}")
    if hi is not None and value > hi:
        raise ValueError(above_limit(name, value, hi, limit))
    return int(value)


def check_real(name: str, value, lo: float | None = None, *, strict: bool = False,
               hi: float | None = None, inf_ok: bool = False) -> float:
    """``value`` as a float >= lo (> lo if ``strict``), <= hi, finite unless ``inf_ok``."""
    ok = is_real(value) and not math.isnan(value) and (inf_ok or math.isfinite(value))
    if ok and lo is not None:
        ok = value > lo if strict else value >= lo
    if ok and hi is not None:
        ok = value <= hi
    if not ok:
        cond = [f"{'>' if strict else '>='} {lo:g}"] if lo is not None else []
        cond += [f"<= {hi:g}"] if hi is not None else []
        kind = "a number, inf allowed" if inf_ok else "a finite number"
        want = f"{' and '.join(cond)} ({kind})" if cond else kind
        raise ValueError(f"{name} must be {want}, got {value!r}")
    return float(value)


def check_bool(name: str, value) -> bool:
    """``value`` as a bool; a string such as ``'no'`` is refused (it would be truthy)."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_choice(what: str, value, allowed: Iterable) -> None:
    """ValueError naming the bad value and the allowed ones (unhashable values included)."""
    allowed = list(allowed)
    try:
        ok = isinstance(value, str) and value in allowed
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"unknown {what} {value!r}; allowed: {allowed}")


def check_str(name: str, value) -> str:
    """``value`` as a non-empty string (MuJoCo names, paths)."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name} must be a non-empty string, got {value!r}")
    return value


def above_limit(name: str, value, limit_value, limit: str) -> str:
    """The message of a size guard: the value, the limit and how to raise it."""
    how = f" (set {limit} higher to allow more)" if limit else ""
    return f"{name} {value!r} is above the limit {limit_value}{how}"
