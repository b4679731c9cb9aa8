"""Scripted quadruped controller: a gait scheduler, terrain condition -> trot parameters.

The table (``gait_table.json``, written by ``examples/quadruped_gait_search.py``) holds, per
condition of paper 002 (flat, slippery, slope, uneven, soft), the gait setting that scored best
in a grid search, and the best single ("blind") setting. The controller tracks the task's
velocity command scaled by the setting's speed factor.

On ground the belief cannot name (an ``unknown`` belief, see ``TerrainBelief``) it takes the
``safe`` setting: the table's slowest, highest-stepping condition setting, the careful choice.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from policies.scripted.space import BeliefInput, Param, ParamSpace, TunableController
from terrain_env.robots.quadruped.gait import GaitCommand, action_from_command

GAIT_TABLE = Path(__file__).resolve().parent / "gait_table.json"
CONDITIONS = ("flat", "slippery", "slope", "uneven", "soft")


@dataclass(frozen=True)
class GaitSetting:
    """One row of the gait table."""

    speed_factor: float = 1.0  # gait vx = speed_factor x commanded vx
    step_height: float = 0.07  # m
    step_freq: float = 3.0  # Hz

    def action(self, command: np.ndarray) -> np.ndarray:
        """Normalised gait action for the env's 6-D command (vx, vy, vz, wx, wy, wz)."""
        cmd = GaitCommand(vx=self.speed_factor * float(command[0]), vy=float(command[1]),
                          yaw_rate=float(command[5]), step_freq=self.step_freq,
                          step_height=self.step_height)
        return action_from_command(cmd)


def condition_from_labels(labels: np.ndarray) -> str:
    """Paper 002's condition from a (roughness, slippage, softness, slope) vector (NaN = no)."""
    lab = np.nan_to_num(np.asarray(labels, dtype=float), nan=0.0) > 0.5
    if lab[3]:
        return "slope"
    if lab[0]:
        return "uneven"
    if lab[1]:
        return "slippery"
    if lab[2]:
        return "soft"
    return "flat"


class GaitScheduler:
    """Picks the table's setting for the current condition (``blind=True``: one setting)."""

    def __init__(self, table: dict | str | Path = GAIT_TABLE, blind: bool = False) -> None:
        if not isinstance(table, dict):
            table = json.loads(Path(table).read_text())
        missing = [c for c in CONDITIONS if c not in table["conditions"]]
        if missing:
            raise ValueError(f"gait table lacks condition(s) {missing}; needs {list(CONDITIONS)}")
        keys = ("speed_factor", "step_height", "step_freq")
        self.settings = {c: GaitSetting(**{k: table["conditions"][c][k] for k in keys})
                         for c in CONDITIONS}
        self.blind_setting = GaitSetting(**{k: table["blind"][k] for k in keys})
        self.safe_setting = min(self.settings.values(),
                                key=lambda g: (g.speed_factor, -g.step_height))
        self.blind = blind

    def action(self, command: np.ndarray, labels: np.ndarray | None = None,
               unknown: bool = False) -> np.ndarray:
        """Gait action for a command and the believed terrain labels (ignored when blind);
        ``unknown``: the belief says the ground is none it knows."""
        if self.blind or labels is None:
            return self.blind_setting.action(command)
        if unknown:
            return self.safe_setting.action(command)
        return self.settings[condition_from_labels(labels)].action(command)


# -- tunable controllers (policies.scripted.registry) -----------------------------------------
GAIT_KEYS = ("speed_factor", "step_height", "step_freq")
GAIT_BOUNDS = {"speed_factor": (0.5, 1.6), "step_height": (0.03, 0.12), "step_freq": (2.0, 4.5)}
GAIT_DOCS = {"speed_factor": "gait vx / commanded vx", "step_height": "swing height, m",
             "step_freq": "steps per second, Hz"}
UNKNOWN = "unknown"


def _gait_params(prefix: str, what: str) -> list[Param]:
    return [Param(f"{prefix}{k}", *GAIT_BOUNDS[k], doc=f"{GAIT_DOCS[k]} ({what})")
            for k in GAIT_KEYS]


def _setting(params: Mapping[str, float], prefix: str = "") -> GaitSetting:
    return GaitSetting(**{k: float(params[f"{prefix}{k}"]) for k in GAIT_KEYS})


def _table_setting(row: Mapping[str, float], prefix: str = "") -> dict[str, float]:
    return {f"{prefix}{k}": float(np.clip(row[k], *GAIT_BOUNDS[k])) for k in GAIT_KEYS}


def belief_conditions(classes: Sequence[str], multilabel: bool) -> list[str]:
    """The conditions a belief over ``classes`` can name, in ``CONDITIONS`` order."""
    if multilabel:
        return list(CONDITIONS)
    from terrain_env.terrain.materials import get_material

    named = {condition_from_labels(get_material(c).label_vector) for c in classes
             if c != UNKNOWN}
    return [c for c in CONDITIONS if c in named]


class ConstantGait(TunableController):
    """Blind: one gait setting for the whole course."""

    name, robot, uses_belief = "constant", "quadruped", False
    doc = "one gait setting (speed factor, step height, step frequency) for the whole course"

    @classmethod
    def space(cls, classes: Sequence[str] = (), top_speed: float | None = None) -> ParamSpace:
        return ParamSpace(tuple(_gait_params("", "whole course")))

    @classmethod
    def default_params(cls, classes: Sequence[str] = (),
                       materials: Sequence[str] | None = None,
                       top_speed: float | None = None) -> dict[str, float]:
        return _table_setting(json.loads(GAIT_TABLE.read_text())["blind"])

    @classmethod
    def blind_params(cls, constant: Mapping[str, float],
                     classes: Sequence[str] = ()) -> dict[str, float]:
        return {k: float(constant[k]) for k in GAIT_KEYS}

    def __init__(self, params: Mapping[str, float], env) -> None:
        self.setting = _setting(params)

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return self.setting.action(info["command"])


class TunedGaitScheduler(TunableController):
    """Belief -> gait: a setting per condition the belief can name (flat, slippery, slope,
    uneven, soft), one before the first belief, and a safe one when it says ``unknown``.
    Every condition at one setting is the constant controller."""

    name, robot, uses_belief = "scheduler", "quadruped", True
    doc = "gait setting per believed condition, a safe setting on unknown ground"

    @classmethod
    def _conditions(cls, classes: Sequence[str]) -> list[str]:
        from terrain_env.terrain.labels import LABEL_NAMES

        conds = belief_conditions(classes, tuple(classes) == tuple(LABEL_NAMES))
        if not conds:
            raise ValueError(f"the gait scheduler needs a belief with at least one class; got "
                             f"{list(classes)!r} (use the constant controller when blind)")
        return conds

    @classmethod
    def space(cls, classes: Sequence[str] = (), top_speed: float | None = None) -> ParamSpace:
        ps = [p for c in cls._conditions(classes) for p in _gait_params(f"{c}.", c)]
        ps += _gait_params("blind.", "before the first belief")
        if UNKNOWN in classes:
            ps += _gait_params("safe.", "unknown ground")
        return ParamSpace(tuple(ps))

    @classmethod
    def default_params(cls, classes: Sequence[str] = (),
                       materials: Sequence[str] | None = None,
                       top_speed: float | None = None) -> dict[str, float]:
        table = json.loads(GAIT_TABLE.read_text())
        out: dict[str, float] = {}
        for c in cls._conditions(classes):
            out.update(_table_setting(table["conditions"][c], f"{c}."))
        out.update(_table_setting(table["blind"], "blind."))
        if UNKNOWN in classes:
            safe = min((table["conditions"][c] for c in CONDITIONS),
                       key=lambda g: (g["speed_factor"], -g["step_height"]))
            out.update(_table_setting(safe, "safe."))
        return out

    @classmethod
    def blind_params(cls, constant: Mapping[str, float],
                     classes: Sequence[str] = ()) -> dict[str, float]:
        prefixes = [f"{c}." for c in cls._conditions(classes)] + ["blind."] + \
            (["safe."] if UNKNOWN in classes else [])
        return {f"{p}{k}": float(constant[k]) for p in prefixes for k in GAIT_KEYS}

    def __init__(self, params: Mapping[str, float], env) -> None:
        from terrain_env.terrain.materials import get_material

        self.belief = BeliefInput(env)
        classes = self.belief.classes
        self.space(classes).validate(params)
        self.settings = {c: _setting(params, f"{c}.") for c in self._conditions(classes)}
        self.blind = _setting(params, "blind.")
        self.safe = _setting(params, "safe.") if UNKNOWN in classes else self.blind
        # class index -> condition name (None: the novelty entry)
        self._cond = [None if c == UNKNOWN else
                      condition_from_labels(get_material(c).label_vector)
                      for c in classes] if not self.belief.multilabel else None

    def setting(self, belief: np.ndarray | None) -> GaitSetting:
        if belief is None:
            return self.blind
        if self._cond is None:
            return self.settings[condition_from_labels(belief)]
        cond = self._cond[int(np.argmax(belief))]
        return self.safe if cond is None else self.settings[cond]

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return self.setting(self.belief.read(info)).action(info["command"])
