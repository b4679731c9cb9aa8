"""Parameter spaces of the tunable scripted controllers, and the interface they share.

Every scripted controller (``policies.scripted.registry``) declares a :class:`ParamSpace`
(box bounds per named parameter), builds itself from a plain ``dict`` of values (what
``params.json`` holds) and acts through ``act(obs, info) -> action``. The tuner
(``terrain_env.experiments.tune``) samples the space; ``compare`` loads the tuned values. A
belief-using controller's space contains the blind solution: :meth:`TunableController.blind_params`
maps the ``constant`` controller's values to the point of this space that drives exactly like it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np


@dataclass(frozen=True)
class Param:
    """One tunable value in ``[low, high]`` (sampled on a log scale if ``log``)."""

    name: str
    low: float
    high: float
    log: bool = False
    doc: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low <= self.high):
            raise ValueError(f"parameter {self.name!r}: bounds [{self.low}, {self.high}] are not "
                             f"an interval")
        if self.log and self.low <= 0:
            raise ValueError(f"parameter {self.name!r}: a log scale needs low > 0, got {self.low}")

    def check(self, value: Any) -> float:
        """``value`` as a float, or a ``ValueError`` naming the parameter and its bounds."""
        ok = isinstance(value, int | float) and not isinstance(value, bool) and \
            math.isfinite(value) and self.low - 1e-12 <= value <= self.high + 1e-12
        if not ok:
            raise ValueError(f"parameter {self.name!r} must be a number in [{self.low:g}, "
                             f"{self.high:g}], got {value!r}")
        return float(value)


@dataclass(frozen=True)
class ParamSpace:
    """The named box a controller is tuned in (order = the order the tuner samples)."""

    params: tuple[Param, ...]

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"parameter names must be distinct, got {dup} twice")

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.params]

    def __len__(self) -> int:
        return len(self.params)

    def validate(self, values: Mapping[str, Any]) -> dict[str, float]:
        """Every parameter present and in bounds, nothing else; errors name the key."""
        if not isinstance(values, Mapping):
            raise ValueError(f"parameters must be a mapping name -> number, got "
                             f"{type(values).__name__}")
        missing = [n for n in self.names if n not in values]
        extra = sorted(k for k in values if k not in self.names)
        if missing or extra:
            raise ValueError(f"parameters do not match the space: missing {missing}, unknown "
                             f"{extra}; expected {self.names}")
        return {p.name: p.check(values[p.name]) for p in self.params}

    def contains(self, values: Mapping[str, Any]) -> bool:
        try:
            self.validate(values)
        except ValueError:
            return False
        return True

    def suggest(self, trial) -> dict[str, float]:
        """Values drawn by an Optuna trial (a fixed parameter is suggested too, as a point)."""
        return {p.name: float(trial.suggest_float(p.name, p.low, p.high, log=p.log))
                for p in self.params}

    def describe(self) -> list[dict]:
        """The space as JSON-able rows (for ``params.json`` and the docs)."""
        return [{"name": p.name, "low": p.low, "high": p.high, "log": p.log, "doc": p.doc}
                for p in self.params]


class TunableController:
    """Base of the scripted controllers. Subclasses set ``name``, ``robot``, ``uses_belief``
    and implement :meth:`space`, :meth:`default_params`, :meth:`blind_params`, ``__init__(params,
    env)`` and :meth:`act`. A new instance is built per episode, so state (filters, rate limits)
    starts fresh at every reset."""

    name: ClassVar[str] = ""
    robot: ClassVar[str] = ""
    uses_belief: ClassVar[bool] = False
    doc: ClassVar[str] = ""

    @classmethod
    def space(cls, classes: Sequence[str] = (), top_speed: float | None = None) -> ParamSpace:
        """The parameter box; ``classes`` are the belief's entries (belief-using controllers).
        ``top_speed``: the robot's top speed (m/s), the upper bound of every commanded speed
        (None: the fastest robot of the family), so a slower robot's tuner does not search
        speeds its drive clips; controllers that command no speed ignore it."""
        raise NotImplementedError

    @classmethod
    def default_params(cls, classes: Sequence[str] = (),
                       materials: Sequence[str] | None = None,
                       top_speed: float | None = None) -> dict[str, float]:
        """Untuned values (from the shipped tables) for a belief over ``classes`` on a course
        of ``materials``, inside ``space(classes, top_speed)``."""
        raise NotImplementedError

    @classmethod
    def blind_params(cls, constant: Mapping[str, float],
                     classes: Sequence[str] = ()) -> dict[str, float] | None:
        """The point of this space that drives exactly as the ``constant`` controller with
        values ``constant``; ``None`` if the space does not contain it."""
        return None

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        raise NotImplementedError


class BeliefInput:
    """What a belief-using controller reads: the wrapper's class names and, per step, the
    belief vector once the first window has filled (``None`` before, and when blind)."""

    def __init__(self, env) -> None:
        from terrain_env.wrappers.belief import find_belief

        self.wrapper = find_belief(env)
        self.classes: tuple[str, ...] = tuple(self.wrapper.belief_classes) \
            if self.wrapper is not None else ()
        self.multilabel = bool(self.wrapper is not None and self.wrapper.multilabel)

    def read(self, info: dict) -> np.ndarray | None:
        if self.wrapper is None or not np.isfinite(info.get("belief_age_s", math.inf)):
            return None
        return np.asarray(info["belief"], float)
