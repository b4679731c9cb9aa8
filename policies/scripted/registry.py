"""The tunable scripted controllers by robot and name, and their ``params.json`` files.

``get_controller("rover", "reactive")`` gives the class; :class:`ControllerSpec` is a picklable
factory (robot, name, values) that ``compare`` and the tuner call once per episode with the
wrapped env. ``params.json`` (written by ``terrain-env tune``) holds the controller's name, the
robot, the belief it was tuned with and its classes, the values, and how they were found; loading
it checks it against the robot and belief it is used with, so a file tuned for another robot or
other classes fails before any episode runs.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from policies.scripted.rover import top_speed_of
from policies.scripted.space import BeliefInput, TunableController

# robot -> name -> "module:Class" (imported on use: the CLI lists names without the simulator)
CONTROLLERS: dict[str, dict[str, str]] = {
    "rover": {"constant": "policies.scripted.rover:ConstantSpeed",
              "reactive": "policies.scripted.reactive:RoverReactive",
              "scheduler": "policies.scripted.rover:SpeedScheduler"},
    "quadruped": {"constant": "policies.scripted.quadruped:ConstantGait",
                  "reactive": "policies.scripted.reactive:QuadrupedReactive",
                  "scheduler": "policies.scripted.quadruped:TunedGaitScheduler"},
}
PARAMS_FORMAT = "terrain-gym controller params"
PARAMS_VERSION = 1


def controller_names(robot: str) -> list[str]:
    if robot not in CONTROLLERS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {sorted(CONTROLLERS)}")
    return list(CONTROLLERS[robot])


def get_controller(robot: str, name: str) -> type[TunableController]:
    """The controller class, or a ``ValueError`` naming the allowed names for the robot."""
    names = controller_names(robot)
    if name not in names:
        raise ValueError(f"unknown controller {name!r} for the {robot}; allowed: {names}, a "
                         f"params.json written by 'terrain-env tune', or an SB3 model.zip")
    module, _, cls = CONTROLLERS[robot][name].partition(":")
    return getattr(importlib.import_module(module), cls)


@dataclass(frozen=True)
class ControllerSpec:
    """A scripted controller with fixed values (``None``: its untuned defaults for the env's
    belief and course). Called with an env, it builds a fresh controller for one episode."""

    robot: str
    name: str
    params: Mapping[str, float] | None = None
    label: str = ""
    belief_classes: tuple[str, ...] | None = None  # the classes the values were tuned for
    meta: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        get_controller(self.robot, self.name)
        if not self.label:
            object.__setattr__(self, "label", self.name)

    @property
    def cls(self) -> type[TunableController]:
        return get_controller(self.robot, self.name)

    def check_belief(self, classes: Sequence[str]) -> None:
        """A clear error when these values cannot drive with a belief over ``classes``."""
        cls = self.cls
        if not cls.uses_belief:
            return
        if self.belief_classes is not None and tuple(classes) != tuple(self.belief_classes):
            raise ValueError(f"controller {self.label!r} was tuned for belief classes "
                             f"{list(self.belief_classes)}, but the belief has {list(classes)}")
        if self.params is not None:
            cls.space(classes).validate(self.params)

    def __call__(self, env) -> TunableController:
        cls = self.cls
        classes = BeliefInput(env).classes if cls.uses_belief else ()
        top = top_speed_of(env)
        if self.params is None:
            layout = getattr(env.unwrapped, "layout", None)
            params = cls.default_params(classes, layout.classes if layout is not None else None,
                                        top)
        else:
            self.check_belief(classes)
            params = dict(self.params)
        try:
            checked = cls.space(classes, top).validate(params)
        except ValueError as e:
            if top is None or not cls.space(classes).contains(params):
                raise
            raise ValueError(f"controller {self.label!r} commands more than this robot's top "
                             f"speed ({top:g} m/s): {e}") from None  # values for a faster robot
        return cls(checked, env)


def params_document(spec: ControllerSpec, belief: str, **meta: Any) -> dict:
    """The JSON document of ``params.json`` for ``spec`` tuned with belief ``belief``."""
    if spec.params is None:
        raise ValueError("only a controller with values can be saved")
    return {"format": PARAMS_FORMAT, "version": PARAMS_VERSION, "robot": spec.robot,
            "controller": spec.name, "belief": belief,
            "belief_classes": list(spec.belief_classes or ()), "params": dict(spec.params),
            **meta}


def load_params(path: str | os.PathLike, robot: str | None = None) -> ControllerSpec:
    """A ``params.json`` as a spec, checked for format, robot and the controller's space."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"cannot read controller params {str(path)!r}: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != PARAMS_FORMAT:
        raise ValueError(f"{str(path)!r} is not a params file written by 'terrain-env tune' "
                         f"(no \"format\": \"{PARAMS_FORMAT}\")")
    if doc.get("version") != PARAMS_VERSION:
        raise ValueError(f"{str(path)!r}: params version {doc.get('version')!r}; this version "
                         f"reads {PARAMS_VERSION}")
    for key in ("robot", "controller", "params", "belief_classes"):
        if key not in doc:
            raise ValueError(f"{str(path)!r}: missing key {key!r}")
    if robot is not None and doc["robot"] != robot:
        raise ValueError(f"{str(path)!r} was tuned for the {doc['robot']}, not the {robot}")
    if doc["robot"] not in CONTROLLERS:
        raise ValueError(f"{str(path)!r}: unknown robot {doc['robot']!r}; allowed: "
                         f"{sorted(CONTROLLERS)}")
    classes = tuple(doc["belief_classes"])
    spec = ControllerSpec(doc["robot"], doc["controller"], doc["params"],
                          label=path.parent.name if path.name == "params.json" else path.stem,
                          belief_classes=classes if get_controller(
                              doc["robot"], doc["controller"]).uses_belief else None,
                          meta={k: v for k, v in doc.items() if k != "params"})
    try:
        spec.cls.space(classes).validate(spec.params)
    except ValueError as e:
        raise ValueError(f"{str(path)!r}: {e}") from None
    return spec
