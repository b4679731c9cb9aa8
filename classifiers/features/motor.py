"""Motor channels of a skid-steer drive, as BorealTC's Husky reports them and the rover simulates.

Base channels: ``curL``, ``curR`` (each side's motor current, A) and ``velL``, ``velR`` (each
side's wheel speed, m/s). Derived channels are computed by the classifier from the base ones,
so a stream only has to carry the four: ``cur_sum``/``cur_diff`` (total load and its left-right
imbalance, which turning adds) and ``vel_sum``/``vel_diff`` (twice the forward speed, and the
turn rate times the track). The motor drive reports at its own slow rate (BorealTC: 6.5 Hz);
``classifiers.borealtc`` holds each reading until the next (zero-order hold) on the IMU clock.

Every method reads motor channels only when asked (``motor_channels=``), never by default: a
model fitted before the rover exposed them keeps the inputs it was fitted on.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

MOTOR_BASE: tuple[str, ...] = ("curL", "curR", "velL", "velR")
#: derived name -> (first base channel, second base channel, sign of the second)
MOTOR_DERIVED: dict[str, tuple[str, str, float]] = {
    "cur_sum": ("curL", "curR", 1.0),
    "cur_diff": ("curL", "curR", -1.0),
    "vel_sum": ("velL", "velR", 1.0),
    "vel_diff": ("velL", "velR", -1.0),
}
#: every motor channel a method can be asked for (``motor_channels=MOTOR_CHANNELS``)
MOTOR_CHANNELS: tuple[str, ...] = MOTOR_BASE + tuple(MOTOR_DERIVED)
MOTOR_SUMMARY: tuple[str, ...] = ("mean", "std", "min", "max")


def derivable(channels: Sequence[str]) -> list[str]:
    """Derived motor channels that ``channels`` lack but whose base channels they carry."""
    have = set(channels)
    return [d for d, (a, b, _) in MOTOR_DERIVED.items() if d not in have and {a, b} <= have]


def resolve_motor(motor_channels: Sequence[str] | None, channels: Sequence[str],
                  method: str) -> list[str]:
    """Validated list of the motor channels a method was asked for (None or () = none)."""
    if motor_channels is None:
        return []
    if isinstance(motor_channels, str):
        raise ValueError(f"{method}: motor_channels must be a sequence of names from "
                         f"{MOTOR_CHANNELS} or None, got the string {motor_channels!r}")
    wanted = list(motor_channels)
    unknown = [c for c in wanted if c not in MOTOR_CHANNELS]
    if unknown:
        raise ValueError(f"{method}: unknown motor channels {unknown}; allowed: {MOTOR_CHANNELS}")
    available = set(channels) | set(derivable(channels))
    missing = [c for c in wanted if c not in available]
    if missing:
        raise ValueError(f"{method} needs motor channels {missing} that are not in the data "
                         f"(derived ones need their base channels {MOTOR_BASE}); available: "
                         f"{list(channels)}")
    return wanted


class ChannelPlan:
    """Which stream columns a method reads, and how the derived ones are made from them.

    ``stream`` are the names read from the offered columns (``stream_index`` their positions);
    ``apply(X)`` maps windows of those columns ``[..., len(stream)]`` to the method's inputs
    ``[..., len(inputs)]``: plain channels copied, derived ones the sum or difference of two
    columns (exact in float64, so a stream fed sample by sample gives the same values).
    """

    def __init__(self, offered: Sequence[str], inputs: Sequence[str]):
        offered = list(offered)
        self.inputs = tuple(inputs)
        stream: list[str] = []
        for c in self.inputs:
            for s in (MOTOR_DERIVED[c][:2] if c in MOTOR_DERIVED and c not in offered else (c,)):
                if s not in stream:
                    stream.append(s)
        self.stream = tuple(stream)
        self.stream_index = np.array([offered.index(c) for c in stream], dtype=np.int64)
        self._plain = np.array([self.stream.index(c) for c in self.inputs if c in self.stream],
                               dtype=np.int64)
        self.derived = [c for c in self.inputs if c not in self.stream]
        self.identity = not self.derived and self.stream == self.inputs
        # apply() is two gathers: every input takes its first column (plain ones: itself), then
        # the derived ones add or subtract their second; x + (-1 * y) is x - y bit for bit
        first = [self.stream.index(MOTOR_DERIVED[c][0] if c in self.derived else c)
                 for c in self.inputs]
        self._first = np.array(first, dtype=np.int64)
        self._dpos = np.array([i for i, c in enumerate(self.inputs) if c in self.derived],
                              dtype=np.int64)
        self._dfirst = self._first[self._dpos]
        self._dsecond = np.array([self.stream.index(MOTOR_DERIVED[c][1]) for c in self.derived],
                                 dtype=np.int64)
        self._dsign = np.array([MOTOR_DERIVED[c][2] for c in self.derived])  # +1 or -1

    def apply(self, X: np.ndarray) -> np.ndarray:
        """Stream columns ``[..., len(stream)]`` -> method inputs ``[..., len(inputs)]``."""
        if self.identity:
            return X
        out = X.take(self._first, axis=-1)
        if len(self._dpos):  # a float32 sum is exact in float64, so this rounds as X's dtype
            out[..., self._dpos] = (X.take(self._dfirst, axis=-1)
                                    + self._dsign * X.take(self._dsecond, axis=-1))
        return out


def motor_summary(X: np.ndarray) -> np.ndarray:
    """Per-window mean, std, min and max of each motor channel, ``[n, T, M] -> [n, 4 M]``.

    The FFT methods take these instead of spectra: a 1.7 s window holds about 11 readings of a
    6.5 Hz drive, held constant between readings, so its spectrum is mostly the hold's steps;
    the load level (current) and the speed are what tell the terrains apart.
    """
    X = np.asarray(X, dtype=np.float64)
    return np.concatenate([X.mean(axis=1), X.std(axis=1), X.min(axis=1), X.max(axis=1)], axis=1)
