"""Observation fields declared once: names, widths, units and bounds of a flat observation.

A robot's constants module declares its fields in order; :class:`ObservationLayout` derives
everything else from that one declaration: ``structure`` (name -> slice, what
``env.observation_structure`` returns), the kernels' write offsets, the Box bounds and the
Markdown table of the env docstring.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Bound of fields with no tighter physical limit (float32-safe, far outside any real value).
WIDE = 1000.0


@dataclass(frozen=True)
class ObsField:
    """One named field of the observation vector."""

    name: str
    size: int
    unit: str
    doc: str
    low: float = -WIDE
    high: float = WIDE


class ObservationLayout:
    """Offsets, slices and bounds of fields laid out in declaration order."""

    def __init__(self, fields: Sequence[ObsField]):
        names = [f.name for f in fields]
        if len(set(names)) != len(names):
            raise ValueError(f"observation field names must be distinct, got {names}")
        self.fields = tuple(fields)
        self.structure: dict[str, slice] = {}
        start = 0
        for f in self.fields:
            self.structure[f.name] = slice(start, start + f.size)
            start += f.size
        self.size = start

    def offset(self, name: str) -> int:
        """First index of field ``name``."""
        if name not in self.structure:
            raise KeyError(f"no observation field {name!r}; fields: {list(self.structure)}")
        return self.structure[name].start

    def offsets(self, names: Sequence[str]) -> np.ndarray:
        """First indices of ``names`` as an int64 array (what the compiled kernels take)."""
        return np.array([self.offset(n) for n in names], np.int64)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-element float32 low and high bounds."""
        low = np.concatenate([np.full(f.size, f.low, np.float32) for f in self.fields])
        high = np.concatenate([np.full(f.size, f.high, np.float32) for f in self.fields])
        return low, high

    def markdown(self) -> str:
        """The Markdown table of the fields (index, name, size, unit, bounds, meaning)."""
        rows = ["| index | field | size | unit | bounds | meaning |",
                "| --- | --- | --- | --- | --- | --- |"]
        for f in self.fields:
            sl = self.structure[f.name]
            idx = str(sl.start) if f.size == 1 else f"{sl.start}-{sl.stop - 1}"
            rows.append(f"| {idx} | `{f.name}` | {f.size} | {f.unit} | [{f.low:g}, {f.high:g}] "
                        f"| {f.doc} |")
        return "\n".join(rows)
