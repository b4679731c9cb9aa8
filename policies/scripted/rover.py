"""Scripted rover controller: a speed scheduler, believed terrain -> commanded speed.

The table (``rover_speed_table.json``, written by ``examples/rover_speed_search.py``) holds the
best constant speed per material from a grid search on single-material courses, and the best
single ("blind") speed over the course mix; a preset's materials and blind speed may be tuned
on that preset's course instead (``tuned_on_course``: rate-limited speed changes at borders
move the optimum). Steering is the env's lane assist, so the action's
yaw part is 0. Belief modes: ``argmax`` (speed of the most likely terrain), ``expected``
(probability-weighted speed), ``cautious`` (the slowest speed among terrains with probability
>= ``threshold``: a costly confusion, ice taken for concrete, is avoided at the price of speed).

Unseen ground: a belief may carry an ``unknown`` entry (a classifier with novelty scores, see
``TerrainBelief``). In every mode, when ``unknown`` holds at least ``unknown_threshold`` of the
belief, or the top known class less than ``min_confidence``, the scheduler drives the
``safe_speed`` (default: the slowest speed of the table), the careful choice on ground it
cannot name. ``min_confidence=0`` and ``unknown_threshold=1`` turn that off.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from policies.scripted.space import BeliefInput, Param, ParamSpace, TunableController
from terrain_env.robots.rover import MAX_SPEED

SPEED_TABLE = Path(__file__).resolve().parent / "rover_speed_table.json"
MODES = ("argmax", "expected", "cautious")
UNKNOWN = "unknown"  # the belief entry of a classifier's novelty detector


def load_speed_table(table: dict | str | Path | None = None) -> dict:
    if table is None:
        table = SPEED_TABLE
    if not isinstance(table, dict):
        table = json.loads(Path(table).read_text())
    if "speeds" not in table or "blind" not in table:
        raise ValueError("speed table needs 'speeds' (material -> m/s) and 'blind' (m/s)")
    return table


def blind_speed(table: dict, materials: Sequence[str] | None = None) -> float:
    """Best single speed: the course-tuned one if the table was tuned on exactly this material
    mix, else for ``materials`` (equal shares) from the grid, else the table's."""
    tuned = table.get("tuned_on_course")
    if tuned and materials is not None and sorted(materials) == sorted(tuned["materials"]):
        return float(tuned["blind"])
    grid, speeds = table.get("returns"), table.get("speeds_grid")
    if materials is None or not grid or not speeds or any(m not in grid for m in materials):
        return float(table["blind"])
    total = np.sum([grid[m] for m in materials], axis=0)
    return float(speeds[int(np.argmax(total))])


class RoverSpeedScheduler:
    """Chooses the commanded speed from the terrain belief in the observation.

    ``classes`` names the belief's entries and ``belief_slice`` locates them in the
    observation (``TerrainBelief`` exposes both as ``belief_classes`` and
    ``observation_structure["belief"]``); ``blind=True`` always drives the blind speed: the
    best single speed for the course's ``materials`` (from the table's grid), a fair blind
    baseline tuned on the same terrain mix.
    Follows SB3's ``predict(obs, state, episode_start, deterministic) -> (action, state)``.
    """

    def __init__(self, classes: Sequence[str] = (), belief_slice: slice | None = None,
                 table: dict | str | Path | None = None, mode: str = "argmax",
                 blind: bool = False, threshold: float = 0.2, max_speed: float = MAX_SPEED,
                 materials: Sequence[str] | None = None, unknown_threshold: float = 0.5,
                 min_confidence: float = 0.0, safe_speed: float | None = None):
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; allowed: {list(MODES)}")
        for name, v in (("threshold", threshold), ("unknown_threshold", unknown_threshold),
                        ("min_confidence", min_confidence)):
            if not (isinstance(v, int | float) and 0 <= v <= 1):
                raise ValueError(f"{name} must be a probability in [0, 1], got {v!r}")
        self.table = load_speed_table(table)
        self.classes = tuple(classes)
        self.belief_slice = belief_slice
        self.mode, self.blind, self.threshold = mode, bool(blind or belief_slice is None), threshold
        self.max_speed = float(max_speed)  # the env's full drive speed: action = speed / this
        speeds = self.table["speeds"]
        missing = [c for c in self.classes if c not in speeds and c != UNKNOWN]
        if missing and not self.blind:
            raise ValueError(f"speed table has no speed for {missing}; it has {sorted(speeds)}")
        self.blind_speed = blind_speed(self.table, materials)
        self.safe_speed = float(min(speeds.values()) if safe_speed is None else safe_speed)
        if not 0 < self.safe_speed <= self.max_speed:
            raise ValueError(f"safe_speed must be in (0, {self.max_speed}] m/s, got {safe_speed!r}")
        self.unknown_threshold, self.min_confidence = float(unknown_threshold), \
            float(min_confidence)
        self._unknown = self.classes.index(UNKNOWN) if UNKNOWN in self.classes else None
        known = [i for i, c in enumerate(self.classes) if c != UNKNOWN]
        self._known = np.array(known, np.int64)
        self._v = np.array([speeds[self.classes[i]] if self.classes[i] in speeds
                            else self.blind_speed for i in known], float)

    @classmethod
    def from_env(cls, env, **kw) -> RoverSpeedScheduler:
        """Read the belief layout from an env wrapped in ``TerrainBelief`` (blind if none)."""
        layout = getattr(env.unwrapped, "layout", None)
        if layout is not None:
            kw.setdefault("materials", layout.materials)
        robot = getattr(env.unwrapped, "robot", None)
        if robot is not None and hasattr(robot, "max_speed"):
            kw.setdefault("max_speed", robot.max_speed)
        classes = getattr(env, "belief_classes", None)
        structure = getattr(env, "observation_structure", {})
        if not classes or "belief" not in structure:
            return cls(blind=True, **kw)
        return cls(classes, structure["belief"], **kw)

    def speed(self, belief: np.ndarray | None) -> float:
        """Commanded speed (m/s) for a belief vector over ``classes``."""
        if self.blind or belief is None:
            return self.blind_speed
        full = np.asarray(belief, float)
        p = full[self._known]
        if (self._unknown is not None and full[self._unknown] >= self.unknown_threshold) or \
                p.max() / max(p.sum(), 1e-9) < self.min_confidence:
            return self.safe_speed
        if self.mode == "argmax":
            return float(self._v[int(np.argmax(p))])
        if self.mode == "expected":
            return float(p @ self._v / max(p.sum(), 1e-9))
        plausible = p >= min(self.threshold, p.max())
        return float(self._v[plausible].min())

    def predict(self, obs: np.ndarray, state=None, episode_start=None,
                deterministic: bool = True):
        obs = np.asarray(obs)
        batched = obs.ndim == 2
        rows = obs if batched else obs[None]
        acts = np.zeros((len(rows), 2), np.float32)
        for i, o in enumerate(rows):
            belief = None if self.blind else o[self.belief_slice]
            acts[i, 0] = self.speed(belief) / self.max_speed
        return (acts if batched else acts[0]), state


# -- tunable controllers (policies.scripted.registry) -----------------------------------------
SPEED_LOW = 0.2  # m/s: the slowest tuned speed (a creep still finishes a course in time)


def top_of(top_speed: float | None) -> float:
    """The upper bound of a tuned speed: the robot's top speed (None: the fastest rover's)."""
    if top_speed is None:
        return MAX_SPEED
    top = float(top_speed)
    if not SPEED_LOW < top <= MAX_SPEED:
        raise ValueError(f"top_speed must be in ({SPEED_LOW:g}, {MAX_SPEED:g}] m/s (the "
                         f"slowest tuned speed, the fastest rover), got {top_speed!r}")
    return top


def _speed(name: str, doc: str, top_speed: float | None) -> Param:
    return Param(name, SPEED_LOW, top_of(top_speed), doc=doc)


def clip_speed(v: float, top_speed: float | None) -> float:
    return float(np.clip(v, SPEED_LOW, top_of(top_speed)))


def top_speed_of(env) -> float | None:
    """The env's robot's top speed (m/s), the bound of the speeds its controllers command;
    None for a robot without one (the quadruped)."""
    top = getattr(getattr(env.unwrapped, "robot", None), "max_speed", None)
    return None if top is None else float(top)


def _drive(env) -> float:
    """The speed a full forward action commands (the top speed, or the fastest rover's)."""
    top = top_speed_of(env)
    return MAX_SPEED if top is None else top


class ConstantSpeed(TunableController):
    """Blind: one speed for the whole course, the open-loop baseline."""

    name, robot, uses_belief = "constant", "rover", False
    doc = "one commanded speed for the whole course (blind, open loop)"

    @classmethod
    def space(cls, classes: Sequence[str] = (), top_speed: float | None = None) -> ParamSpace:
        return ParamSpace((_speed("speed", "commanded speed, m/s", top_speed),))

    @classmethod
    def default_params(cls, classes: Sequence[str] = (),
                       materials: Sequence[str] | None = None,
                       top_speed: float | None = None) -> dict[str, float]:
        return {"speed": clip_speed(blind_speed(load_speed_table(), materials), top_speed)}

    @classmethod
    def blind_params(cls, constant: Mapping[str, float],
                     classes: Sequence[str] = ()) -> dict[str, float]:
        return {"speed": float(constant["speed"])}

    def __init__(self, params: Mapping[str, float], env) -> None:
        self._action = np.array([params["speed"] / _drive(env), 0.0], np.float32)

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return self._action.copy()


class SpeedScheduler(TunableController):
    """Belief -> speed: a speed per believed class (argmax with a switching margin), a speed
    before the first belief, and a safe speed when the belief says ``unknown`` or its top class
    holds less than ``min_confidence``. Every class at one speed is the constant controller."""

    name, robot, uses_belief = "scheduler", "rover", True
    doc = "speed per believed class, with hysteresis and a safe speed on unknown ground"

    @classmethod
    def space(cls, classes: Sequence[str] = (), top_speed: float | None = None) -> ParamSpace:
        known = [c for c in classes if c != UNKNOWN]
        if not known:
            raise ValueError("the scheduler needs a belief with at least one class; got "
                             f"{list(classes)!r} (use the constant controller when blind)")
        ps = [_speed(f"speed.{c}", f"speed when {c} is believed, m/s", top_speed)
              for c in known]
        ps += [_speed("blind_speed", "speed before the first belief, m/s", top_speed),
               _speed("safe_speed", "speed on unknown or unsure ground, m/s", top_speed),
               Param("min_confidence", 0.0, 1.0, doc="top-class share below which to go safe"),
               Param("hysteresis", 0.0, 0.5, doc="probability margin a new class needs to "
                                                  "take over")]
        if UNKNOWN in classes:
            ps.append(Param("unknown_threshold", 0.0, 1.0,
                            doc="'unknown' probability above which to go safe"))
        return ParamSpace(tuple(ps))

    @classmethod
    def default_params(cls, classes: Sequence[str] = (),
                       materials: Sequence[str] | None = None,
                       top_speed: float | None = None) -> dict[str, float]:
        table = load_speed_table()
        blind = clip_speed(blind_speed(table, materials), top_speed)
        speeds = table["speeds"]
        out = {f"speed.{c}": clip_speed(speeds.get(c, blind), top_speed)
               for c in classes if c != UNKNOWN}
        out.update(blind_speed=blind, safe_speed=clip_speed(min(speeds.values()), top_speed),
                   min_confidence=0.0, hysteresis=0.0)
        if UNKNOWN in classes:
            out["unknown_threshold"] = 0.5
        return out

    @classmethod
    def blind_params(cls, constant: Mapping[str, float],
                     classes: Sequence[str] = ()) -> dict[str, float]:
        v = float(constant["speed"])
        out = {f"speed.{c}": v for c in classes if c != UNKNOWN}
        out.update(blind_speed=v, safe_speed=v, min_confidence=0.0, hysteresis=0.0)
        if UNKNOWN in classes:
            out["unknown_threshold"] = 1.0
        return out

    def __init__(self, params: Mapping[str, float], env) -> None:
        self.belief = BeliefInput(env)
        classes = self.belief.classes
        self.space(classes).validate(params)
        self._known = np.array([i for i, c in enumerate(classes) if c != UNKNOWN], np.int64)
        self._unknown = classes.index(UNKNOWN) if UNKNOWN in classes else None
        self._v = np.array([params[f"speed.{classes[i]}"] for i in self._known], float)
        self.blind, self.safe = params["blind_speed"], params["safe_speed"]
        self.min_confidence, self.hysteresis = params["min_confidence"], params["hysteresis"]
        self.unknown_threshold = params.get("unknown_threshold", 1.0)
        self.drive = _drive(env)
        self._current: int | None = None  # index into the known classes

    def speed(self, belief: np.ndarray | None) -> float:
        if belief is None:
            return self.blind
        p = belief[self._known]
        top = int(np.argmax(p))
        if (self._unknown is not None and belief[self._unknown] >= self.unknown_threshold
                and self.unknown_threshold < 1.0) or \
                p[top] / max(p.sum(), 1e-9) < self.min_confidence:
            return self.safe
        if self._current is None or p[top] > p[self._current] + self.hysteresis:
            self._current = top
        return float(self._v[self._current])

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return np.array([self.speed(self.belief.read(info)) / self.drive, 0.0], np.float32)
