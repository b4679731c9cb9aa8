"""``terrain-env compare``: one controller x belief modes x seeds on held-out layouts.

Every belief mode drives the same episodes (same layouts, same seeds, so the same stripe orders,
textures and sensor noise), which makes per-seed differences paired. Seeds start at
``seed_offset`` (10_000 by default) so they are never the seeds a classifier or controller was
tuned on; stripe layouts are shuffled, so each seed is a new course order. Writes under ``out``:
``episodes.csv`` (one row per episode), ``summary.csv`` and ``summary.md`` (per mode: mean
return with a 95 % t interval, gap to blind with a paired 95 % interval, share of the
blind-to-oracle gap closed) and the figures of :mod:`terrain_env.experiments.plots`:
``timeline_<layout>.png`` (belief vs true terrain along the course), ``trajectory_<layout>.png``
(paths over the terrain map, coloured by believed material), ``speed_<layout>.png`` (speed along
the course per mode), ``belief_<layout>_<mode>.png`` (belief probabilities over time against the
truth, where the trace holds them) and ``returns.png`` (return per mode, 95 % intervals).
Rows and plots are labelled by belief name: ``none``, ``uniform``, ``oracle``, or a classifier's
(``classifier:NAME=PATH``, or the file stem for ``classifier:PATH``), so several classifiers
share one table. The statistics are in :mod:`terrain_env.experiments.summary`.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from terrain_env.experiments.summary import BLIND_MODES, ci95, csv_text, markdown, summarise
from terrain_env.registration import ROBOT_IDS
from terrain_env.terrain.labels import LABEL_NAMES
from terrain_env.terrain.layout import PRESETS, TerrainLayout
from terrain_env.utils.files import write_atomic
from terrain_env.utils.limits import MAX_PARALLEL, MAX_RUNS, MAX_SEED
from terrain_env.utils.outputs import Output, check_outputs
from terrain_env.wrappers.belief import SOURCES, find_belief

ROBOTS = ("rover", "quadruped")
ENV_IDS = ROBOT_IDS
SEED_OFFSET = 10_000  # first episode seed: above every collection and tuning seed
__all__ = ["BLIND_MODES", "SEED_OFFSET", "BeliefMode", "ci95", "compare", "held_out_layout",
           "markdown", "parse_beliefs", "run_episode", "summarise"]
FAILURES = ("tipped", "lane_lost", "off_arena", "physics_error", "tilted", "fell_low")


@dataclass(frozen=True)
class BeliefMode:
    """A belief mode of the comparison: its name (the row label in the tables and plots), the
    wrapper's source (one of ``SOURCES`` or a classifier's model path) and its options."""

    label: str
    source: str
    kwargs: dict = field(default_factory=dict)

    @property
    def is_classifier(self) -> bool:
        return self.source not in SOURCES


CLASSIFIER = "classifier:"


def _classifier_mode(item: str, kwargs: dict) -> BeliefMode:
    """``classifier:NAME=PATH`` or ``classifier:PATH`` (named after the file stem); a left
    part holding a path separator is part of the path, not a name."""
    rest = item[len(CLASSIFIER):]
    name, sep, path = rest.partition("=")
    if not sep or "/" in name or os.sep in name:
        name, path = Path(rest).stem, rest
    if not path:
        raise ValueError(f"belief {item!r} has no model path; write classifier:PATH or "
                         f"classifier:NAME=PATH")
    if not name:
        raise ValueError(f"belief {item!r} has an empty name; write classifier:NAME=PATH")
    if name in SOURCES:
        raise ValueError(f"belief {item!r}: the name {name!r} is the {name} belief's; "
                         f"name the classifier otherwise (classifier:NAME=PATH)")
    if not os.path.isfile(path):
        raise ValueError(f"belief {item!r}: no model file at {path!r}")
    return BeliefMode(name, path, kwargs)


def parse_beliefs(spec: str | Sequence[str], window_s: float | None = None,
                  hop_s: float | None = None, smoothing: float = 0.0) -> list[BeliefMode]:
    """``"none,uniform,oracle,classifier:A=a.safetensors,classifier:b.safetensors"`` -> modes
    named ``none, uniform, oracle, A, b``; errors name the bad entry. The classifier options
    (``window_s``, ``hop_s``, ``smoothing``) apply to every classifier. A ``BeliefMode`` in
    the list is taken as it is (the Python API's way to give one classifier its own
    ``TerrainBelief`` options, e.g. ``filter="bayes"``, ``novelty=True``)."""
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    kw = {k: v for k, v in (("smoothing", smoothing), ("window_s", window_s), ("hop_s", hop_s))
          if v is not None}
    modes: list[BeliefMode] = []
    for item in (s if isinstance(s, BeliefMode) else s.strip() for s in items
                 if isinstance(s, BeliefMode) or s.strip()):
        if isinstance(item, BeliefMode):
            modes.append(item)
        elif item in SOURCES:
            modes.append(BeliefMode(item, item))
        elif item.startswith(CLASSIFIER):
            modes.append(_classifier_mode(item, kw))
        else:
            raise ValueError(f"unknown belief mode {item!r}; allowed: {list(SOURCES)}, "
                             f"classifier:PATH or classifier:NAME=PATH")
    if not modes:
        raise ValueError(f"no belief mode in {spec!r}; allowed: {list(SOURCES)}, "
                         f"classifier:PATH or classifier:NAME=PATH")
    _distinct([m.label for m in modes], "belief", "; name classifiers with classifier:NAME=PATH")
    return modes


def _distinct(labels: list[str], what: str, hint: str = "") -> None:
    """Row labels must be unique: two rows with one name could not be told apart."""
    dup = sorted({n for n in labels if labels.count(n) > 1})
    if dup:
        raise ValueError(f"{what} names must be distinct, got {dup} more than once in "
                         f"{labels}{hint}")


def held_out_layout(preset: str | dict, stripe_length_m: float | None = None) -> dict:
    """Preset (or spec) with shuffled stripes (and optionally another stripe length)."""
    if isinstance(preset, str) and preset not in PRESETS:
        raise ValueError(f"unknown layout preset {preset!r}; allowed: {sorted(PRESETS)}")
    spec = TerrainLayout.from_spec(preset).to_spec()
    if spec["kind"] == "stripes":
        spec["shuffle"] = True
        if stripe_length_m is not None:
            spec["length_m"] = float(stripe_length_m)
    return spec


def _oracle_classes(modes: Sequence[BeliefMode]) -> dict:
    """Oracle/uniform take a classifier's shape when it is multi-label (like for like)."""
    for m in modes:
        if m.is_classifier:
            from classifiers import io

            if io.load(m.source).multilabel:
                return {"classes": LABEL_NAMES}
    return {}


# -- controllers -------------------------------------------------------------------------------
class ScriptedController:
    """Rover speed scheduler / quadruped gait scheduler; blind until a belief exists."""

    def __init__(self, robot: str, env, blind: bool, rover_mode: str = "argmax"):
        self.robot, self.wrapper = robot, find_belief(env)
        if robot == "rover":
            from policies.scripted.rover import RoverSpeedScheduler

            self.sched = RoverSpeedScheduler(blind=True, mode=rover_mode,
                                             materials=env.unwrapped.layout.classes) \
                if blind else \
                RoverSpeedScheduler.from_env(self.wrapper, mode=rover_mode)
        else:
            from policies.scripted.quadruped import GaitScheduler
            from terrain_env.terrain.materials import get_material

            self.sched = GaitScheduler(blind=blind)
            names = self.wrapper.belief_classes if self.wrapper else ()
            # an 'unknown' entry (a classifier's novelty) has no label vector: the safe gait
            self._labels = None if self.wrapper is None or self.wrapper.multilabel else \
                np.stack([get_material(c).label_vector if c != "unknown" else
                          np.full(len(LABEL_NAMES), np.nan) for c in names]) if names else None
        self.blind = blind

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        belief = None if self.blind or not np.isfinite(info.get("belief_age_s", math.inf)) \
            else info["belief"]
        if self.robot == "rover":
            from terrain_env.robots.rover import MAX_SPEED

            return np.array([self.sched.speed(belief) / MAX_SPEED, 0.0], np.float32)
        unknown = False
        if belief is not None and self._labels is not None:
            top = int(np.argmax(belief))
            unknown = bool(np.isnan(self._labels[top]).all())
            belief = self._labels[top]
        return self.sched.action(info["command"], belief, unknown=unknown)


class ModelController:
    """A trained SB3 model (``policies.rl.load_policy``), deterministic actions."""

    def __init__(self, path: str, env):
        from policies.rl import load_policy

        wrapper = find_belief(env)
        classes = wrapper.belief_classes if wrapper is not None else None
        sl = wrapper.observation_structure.get("belief") if wrapper is not None else None
        self.policy = load_policy(path, env.observation_space, classes, sl)

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return self.policy(obs)


# -- episodes ----------------------------------------------------------------------------------
def _make_env(robot: str, layout: dict, mode: BeliefMode, extra: dict,
              max_steps: int | None = None, obs_fields: list[str] | None = None,
              env_kwargs: dict | None = None):
    from gymnasium.wrappers import TimeLimit

    from terrain_env.registration import make_quadruped, make_rover, time_limit_steps

    make = make_rover if robot == "rover" else make_quadruped
    kw = {**extra, **mode.kwargs} if mode.source in ("oracle", "uniform") else mode.kwargs
    env_kwargs = dict(env_kwargs or {})
    max_steps = max_steps or env_kwargs.pop("max_episode_steps", None)
    env = make(layout=layout, belief=mode.source, belief_kwargs=kw, obs_fields=obs_fields,
               **env_kwargs)
    return TimeLimit(env, max_steps or time_limit_steps(ENV_IDS[robot],
                                                        env_kwargs.get("frame_skip")))


#: env options a comparison sets itself (the course, the belief, the observation)
COMPARE_SETS = ("layout", "belief", "belief_kwargs", "obs_fields", "render_mode")


def check_env_kwargs(robot: str, env_kwargs: Mapping[str, Any] | None) -> dict:
    """``env_kwargs`` as a plain dict, checked against the env's constructor (``robot="husky"``,
    ``material_variation=1.0``, ``frame_skip=...``); a ValueError naming a key it does not
    take or one the comparison sets itself (``COMPARE_SETS``)."""
    import inspect

    from terrain_env.envs import QuadrupedEnv, RoverEnv

    if env_kwargs is None:
        return {}
    if not isinstance(env_kwargs, Mapping) or not all(isinstance(k, str) for k in env_kwargs):
        raise ValueError(f"env_kwargs must be a dict of option names to values, got "
                         f"{env_kwargs!r}")
    taken = [k for k in inspect.signature(
        (RoverEnv if robot == "rover" else QuadrupedEnv).__init__).parameters if k != "self"]
    for k in env_kwargs:
        if k in COMPARE_SETS:
            raise ValueError(f"env_kwargs {k!r} is set by the comparison itself; allowed: "
                             f"{sorted(set(taken) - set(COMPARE_SETS))}")
        if k not in taken and k != "max_episode_steps":
            raise ValueError(f"env_kwargs {k!r}: the {robot} env takes no such option; "
                             f"allowed: {sorted(set(taken) - set(COMPARE_SETS))}")
    return dict(env_kwargs)


def top_speed(robot: str, env_kwargs: Mapping[str, Any] | None = None) -> float | None:
    """The top speed (m/s) of the rover ``env_kwargs`` builds (its ``robot``, else the env's
    default); None for the quadruped, whose controllers command gaits."""
    from terrain_env.robots.rover import top_speed as spec_top_speed

    return spec_top_speed(robot, (env_kwargs or {}).get("robot") if robot == "rover" else None)


def merge_env_kwargs(model: Mapping[str, Any] | None, user: Mapping[str, Any] | None,
                     what: str = "the model") -> dict:
    """A model's env options (an RL agent's ``frame_skip``) with the comparison's; a
    ValueError where both set one option to different values (the agent would act in an env
    it was not trained in)."""
    out = dict(model or {})
    for k, v in (user or {}).items():
        if k in out and out[k] != v:
            raise ValueError(f"env_kwargs {k}={v!r}: {what} was trained with {k}={out[k]!r}")
        out[k] = v
    return out


def run_episode(robot: str, layout_name: str, layout: dict, mode: BeliefMode,
                controller: str | Callable,
                seed: int, oracle_kw: dict, rover_mode: str = "argmax",
                record: bool = False, max_steps: int | None = None,
                env_kwargs: Mapping[str, Any] | None = None) -> dict:
    """One episode -> a row of ``episodes.csv`` (and the trace for the plots if ``record``).
    ``env_kwargs``: options of the env (``check_env_kwargs``), beside those an RL model was
    trained with."""
    cfg: dict = {}
    if isinstance(controller, str) and controller != "scripted":
        # the observation fields and env options the model was trained with
        from policies.rl import model_config

        cfg = model_config(controller)
    env = _make_env(robot, layout, mode, oracle_kw, max_steps, cfg.get("obs_fields"),
                    merge_env_kwargs(cfg.get("env_kwargs"), env_kwargs, str(controller)))
    base = env.unwrapped
    if callable(controller):  # a Python controller factory: env -> object with act(obs, info)
        ctrl = controller(env)
        if not callable(getattr(ctrl, "act", None)):
            raise ValueError(f"controller factory {controller!r} returned {ctrl!r}, which has "
                             f"no act(obs, info) method")
    elif controller == "scripted":
        ctrl = ScriptedController(robot, env, mode.source in BLIND_MODES, rover_mode)
    else:
        ctrl = ModelController(controller, env)
    obs, info = env.reset(seed=seed)
    acc = [base.sensor_channels.index(f"acc_{a}") for a in "xyz"]
    sums: dict[str, float] = {}
    ret, steps, sq, n_sq = 0.0, 0, 0.0, 0
    correct, ages = [], []
    trace: dict = {"x": [], "y": [], "true": [], "believed": [], "p": [], "speed": [], "t": [],
                   "probs": []}
    term = trunc = False
    while not (term or trunc):
        obs, r, term, trunc, info = env.step(ctrl.act(obs, info))
        ret += r
        steps += 1
        for k, v in info.items():
            if k.startswith("reward_"):
                sums[k] = sums.get(k, 0.0) + float(v)
        a = info["sensors"][:, acc]
        sq += float(((a - a.mean(axis=0)) ** 2).sum())
        n_sq += a.size
        if info.get("belief_correct") is not None:
            correct.append(float(info["belief_correct"]))
        if np.isfinite(info.get("belief_age_s", math.inf)):
            ages.append(info["belief_age_s"])
        if record:
            w = find_belief(env)
            b = info.get("belief")
            trace["x"].append(float(info["position"][0]))
            trace["y"].append(float(info["position"][1]))
            trace["true"].append(info["terrain"])
            trace["speed"].append(float(info["speed"]) if "speed" in info else
                                  float(np.linalg.norm(np.asarray(info["velocity"])[:2])))
            trace["t"].append(steps * base.dt)
            has = b is not None and np.isfinite(info.get("belief_age_s", math.inf))
            trace["probs"].append(np.array(b, float) if has else None)
            trace["believed"].append(w.belief_classes[int(np.argmax(b))]
                                     if has and not w.multilabel else None)
            trace["p"].append(float(np.max(b)) if has else float("nan"))
    termination = info.get("termination")
    cfg = base.task_config
    row = {"belief": mode.label, "seed": seed, "layout": layout_name, "return": ret,
           **sums,
           # rover: reached the course end; quadruped: did not fail (finished or ran to the limit)
           "success": int(termination == "finished" if robot == "rover"
                          else termination in (None, "finished")),
           "time_s": steps * base.dt, "vibration": math.sqrt(sq / max(n_sq, 1)),
           "energy": -sums.get("reward_energy", 0.0) / cfg.energy_weight,
           "falls": int(termination in FAILURES),
           "online_accuracy": float(np.mean(correct)) if correct else float("nan"),
           "belief_age_s": float(np.mean(ages)) if ages else float("nan"),
           "termination": termination or "time_limit"}
    if record:
        tm = base.arena.tilemap
        trace["map"] = (tm.x_edges.copy(), tm.y_edges.copy(), tm.materials,
                        tm.tile_material.copy())
        w = find_belief(env)
        trace["classes"] = list(w.belief_classes) if w is not None else []
        row["_trace"] = trace
    env.close()
    return row


def _job(args: tuple) -> dict:
    return run_episode(*args)


# -- controllers of a comparison ---------------------------------------------------------------
@dataclass(frozen=True)
class ControllerEntry:
    """A controller of the comparison: its row label, what ``run_episode`` takes (``"scripted"``,
    a model path, a factory or a ``ControllerSpec``), whether it acts on a belief (``None``:
    with any belief) and the belief it was tuned with (a params file's)."""

    label: str
    controller: Any
    uses_belief: bool | None = None
    tuned_belief: str | None = None

    @property
    def spec(self):
        from policies.scripted.registry import ControllerSpec

        return self.controller if isinstance(self.controller, ControllerSpec) else None


def parse_controllers(spec: str | Callable | Sequence, robot: str) -> list[ControllerEntry]:
    """``"constant,reactive,scheduler,runs/t/params.json,agent/model.zip"`` -> entries; names are
    the registry's (untuned defaults), ``scripted`` the shipped table's scheduler; errors name
    the bad entry before any episode runs."""
    from policies.scripted.registry import (
        ControllerSpec,
        controller_names,
        get_controller,
        load_params,
    )

    items = [spec] if callable(spec) or isinstance(spec, ControllerSpec) else \
        (spec.split(",") if isinstance(spec, str) else list(spec))
    out: list[ControllerEntry] = []
    for item in items:
        if isinstance(item, ControllerEntry):
            out.append(item)
        elif isinstance(item, ControllerSpec):
            out.append(ControllerEntry(item.label, item, item.cls.uses_belief,
                                       item.meta.get("belief")))
        elif callable(item):
            out.append(ControllerEntry(getattr(item, "__name__", type(item).__name__), item))
        elif not isinstance(item, str) or not item.strip():
            continue
        elif (name := item.strip()) == "scripted":
            out.append(ControllerEntry("scripted", "scripted"))
        elif name in controller_names(robot):
            out.append(ControllerEntry(name, ControllerSpec(robot, name),
                                       get_controller(robot, name).uses_belief))
        elif name.endswith(".json"):
            if not os.path.isfile(name):
                raise ValueError(f"controller {name!r}: no params file there")
            c = load_params(name, robot)
            out.append(ControllerEntry(c.label, c, c.cls.uses_belief, c.meta.get("belief")))
        elif os.path.isfile(name):
            p = Path(name)
            out.append(ControllerEntry(p.parent.name if p.name == "model.zip" else p.stem, name))
        else:
            raise ValueError(f"unknown controller {name!r}; allowed: scripted, "
                             f"{controller_names(robot)}, a params.json written by "
                             f"'terrain-env tune' or an SB3 model.zip")
    if not out:
        raise ValueError(f"no controller in {spec!r}")
    _distinct([e.label for e in out], "controller")
    return out


def controller_pairs(entries: Sequence[ControllerEntry], modes: Sequence[BeliefMode]
                     ) -> tuple[list[tuple[ControllerEntry, BeliefMode]], list[str]]:
    """The (controller, belief) pairs that make sense, and a note per skipped pair."""
    pairs, notes = [], []
    labels = {m.label for m in modes}
    for e in entries:
        for m in modes:
            blind = m.source in BLIND_MODES
            if e.uses_belief is False and not blind:
                notes.append(f"skipped {e.label} with belief {m.label}: {e.label} is blind")
            elif e.uses_belief and blind:
                notes.append(f"skipped {e.label} with belief {m.label}: {e.label} acts on a "
                             f"belief")
            elif e.tuned_belief in labels and m.label != e.tuned_belief and not blind:
                notes.append(f"skipped {e.label} with belief {m.label}: tuned with "
                             f"{e.tuned_belief}")
            else:
                pairs.append((e, m))
    return pairs, notes


# -- plots -------------------------------------------------------------------------------------
def _plot(robot: str, title_name: str, rows: list[dict], traces: dict, out: Path,
          seed_offset: int) -> None:
    """The figures of :mod:`terrain_env.experiments.plots`; traces are the first seed's."""
    from terrain_env.experiments import plots

    for name, tr in traces.items():
        title = f"{robot} on {name}, seed {seed_offset}"
        plots.plot_timeline(tr, out / f"timeline_{name}.png", title)
        plots.plot_trajectory(tr, out / f"trajectory_{name}.png", title)
        if any(np.isfinite(np.asarray(t["speed"], float)).any() for t in tr.values()):
            plots.plot_speed(tr, out / f"speed_{name}.png", title)
        for m, t in tr.items():
            if any(b is not None for b in t.get("probs", ())):
                plots.plot_belief(t, out / f"belief_{name}_{_file_part(m)}.png",
                                  f"{title}, belief {m}")
    plots.plot_returns(rows, out / "returns.png", f"{robot}, controller {title_name}")


def _file_part(key: str) -> str:
    return key.replace("/", "-")


# -- driver ------------------------------------------------------------------------------------
def named_layouts(layouts: Sequence[str | dict] | Mapping[str, str | dict]
                  ) -> dict[str, str | dict]:
    """``{name: preset or spec}``: a mapping as given; a list names presets by themselves and
    specs ``customN``."""
    if isinstance(layouts, Mapping):
        return dict(layouts)
    if isinstance(layouts, str | dict):
        layouts = [layouts]
    return {lay if isinstance(lay, str) else f"custom{i}": lay for i, lay in enumerate(layouts)}


def _layout_names(layouts: Sequence[str | dict] | Mapping[str, str | dict]) -> list[str]:
    return list(named_layouts(layouts))


def _pair_key(e: ControllerEntry, m: BeliefMode, several: bool) -> str:
    return f"{e.label}/{m.label}" if several else m.label


def compare_paths(out: str | os.PathLike, layouts: Sequence[str | dict],
                  modes: Sequence[BeliefMode], controller: Any, plots: bool = True,
                  role: str = "out", robot: str = "rover") -> tuple[list[Output], dict[str, str]]:
    """What :func:`compare` writes (the folder, then the files with fixed names in it) and
    the files it reads, for ``terrain_env.utils.outputs.check_outputs``."""
    out = Path(out)
    entries = parse_controllers(controller, robot)
    pairs, _ = controller_pairs(entries, modes)
    several = len(entries) > 1
    files = [(n, "text") for n in ("episodes.csv", "summary.csv", "summary.md")]
    if plots:
        files.append(("returns.png", "png"))
        for name in _layout_names(layouts):
            files += [(f"{k}_{name}.png", "png") for k in ("timeline", "trajectory", "speed")]
            files += [(f"belief_{name}_{_file_part(_pair_key(e, m, several))}.png", "png")
                      for e, m in pairs]
    outputs = [Output(out, "folder", role)] + \
        [Output(out / n, kind, f"written by compare in {role}", named=False) for n, kind in files]
    inputs = {f"belief {m.label}": m.source for m in modes if m.is_classifier}
    for e in entries:
        if isinstance(e.controller, str) and e.controller != "scripted":
            inputs[f"controller {e.label}"] = e.controller
        elif e.spec is not None and e.spec.meta:
            inputs[f"controller {e.label}"] = None
    return outputs, inputs


@contextlib.contextmanager
def executor_scope(executor: Any, workers: int, address: str | None):
    """An executor for a block of work: the one given (left open: a benchmark shares its
    worker pool across every tuning study and comparison), or a new one closed at the end."""
    from terrain_env.experiments.executor import Executor, make_executor

    if isinstance(executor, Executor):
        yield executor
        return
    with make_executor(executor, workers, address) as ex:
        yield ex


def check_seeds(seed_offset: int, seeds: int) -> range:
    """Comparison seeds lie in one held-out block (selection or report), never in train."""
    from terrain_env.utils.seeds import block_of, check_block

    if not 0 <= seed_offset <= MAX_SEED - seeds + 1:
        raise ValueError(f"episode seeds {seed_offset}..{seed_offset + seeds - 1} must lie in "
                         f"[0, {MAX_SEED}]")
    block = block_of(seed_offset)
    if block == "train":
        raise ValueError(f"episode seeds start at {seed_offset}, in the train block (0-9999, "
                         f"collection and tuning); compare on selection seeds (10000-19999, "
                         f"the default) or report seeds (20000+, --final)")
    return check_block(seed_offset, seeds, block, "episode seeds")


def tune_entries(robot: str, entries: Sequence[ControllerEntry], modes: Sequence[BeliefMode],
                 layouts: Mapping[str, str | dict], trials: int, tune_seeds: int, out: Path,
                 **kw: Any) -> list[ControllerEntry]:
    """Tune every untuned registry controller with each belief it pairs with (the constant
    first: its values are every other controller's blind start); returns one entry per tuned
    pair, labelled ``name`` (blind) or ``name@belief``."""
    from policies.scripted.registry import ControllerSpec
    from terrain_env.experiments.tune import tune, tune_spec

    todo = [e for e in entries if e.spec is not None and e.spec.params is None]
    rest = [e for e in entries if e not in todo]
    pairs, _ = controller_pairs(todo, modes)
    # the oracle is tuned in the shape it is compared in (multi-label beside such a classifier)
    kw = {"oracle_kwargs": _oracle_classes(modes), **kw}
    const = tune(robot, "constant", "none", layouts, tune_seeds, trials,
                 out / "tune" / "constant", **kw)
    tuned: list[ControllerEntry] = []
    for e, m in pairs:
        if e.label == "constant":
            doc = const
        else:
            doc = tune(robot, e.spec.name, m.label if not m.is_classifier else
                       [m], layouts, tune_seeds, trials,
                       out / "tune" / f"{e.label}_{_file_part(m.label)}",
                       constant=const["params"], **kw)
        spec = tune_spec(doc)
        label = e.label if m.source in BLIND_MODES or sum(
            1 for ee, _ in pairs if ee is e) == 1 else f"{e.label}@{m.label}"
        tuned.append(ControllerEntry(label, ControllerSpec(spec.robot, spec.name, spec.params,
                                                           label, spec.belief_classes),
                                     e.uses_belief, m.label))
    return tuned + rest


def compare(robot: str, controller: Any, beliefs: str | Sequence[str],
            layouts: Sequence[str | dict],
            seeds: int, out: str | os.PathLike, seed_offset: int = SEED_OFFSET,
            stripe_length_m: float | None = None, window_s: float | None = None,
            hop_s: float | None = None, smoothing: float = 0.0, rover_mode: str = "argmax",
            workers: int = 1, plots: bool = True, progress: bool = True,
            max_steps: int | None = None, force: bool = False, tune_trials: int = 0,
            tune_seeds: int = 4, executor: Any = "local",
            ray_address: str | None = None, tune_recheck: int = 0,
            env_kwargs: Mapping[str, Any] | None = None) -> list[dict]:
    """Run the comparison, write the files, return the summary rows. ``out`` is checked
    before the first episode (``terrain_env.utils.outputs``; ``force`` writes over files of
    another kind).

    ``controller``: one or several (a comma-separated string or a list) of ``"scripted"`` (the
    shipped tables' scheduler), a registry name (``constant``, ``reactive``, ``scheduler``:
    untuned defaults, or tuned first with ``tune_trials > 0`` on ``tune_seeds`` training
    seeds, finalists re-scored on ``tune_recheck`` more), a ``params.json`` written by
    ``terrain-env tune``, a path to an SB3 ``model.zip``, or a Python factory called once per
    episode with the wrapped env, returning an object with ``act(obs, info) -> action`` (with
    ``workers > 1`` it must be picklable). Every (controller, belief) pair that makes sense
    runs; the others are skipped with a note. ``env_kwargs``: options of every episode's env
    (e.g. ``{"robot": "husky"}``, ``{"material_variation": 1.0}``), for tuning too; a tuned
    ``params.json`` must have been tuned with the same.
    """
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {list(ROBOTS)}")
    env_kwargs = check_env_kwargs(robot, env_kwargs)
    if not 1 <= seeds <= MAX_RUNS or not 1 <= workers <= MAX_PARALLEL:
        raise ValueError(f"seeds must be in [1, {MAX_RUNS}] and workers in [1, {MAX_PARALLEL}], "
                         f"got {seeds!r}, {workers!r}")
    check_seeds(seed_offset, seeds)
    from terrain_env.experiments.executor import Executor, check_executor
    from terrain_env.experiments.summary import markdown as _md

    if not isinstance(executor, Executor):
        check_executor(executor, ray_address)
    entries = parse_controllers(controller, robot)
    modes = parse_beliefs(beliefs, window_s, hop_s, smoothing)
    check_outputs(*compare_paths(out, layouts, modes, entries, plots, robot=robot), force,
                  "force=True")
    specs = {name: held_out_layout(lay, stripe_length_m)
             for name, lay in named_layouts(layouts).items()}
    okw = _oracle_classes(modes)
    # build one env per mode first: a bad source fails here, before any episode runs
    classes = {}
    for m in modes:
        env = _make_env(robot, next(iter(specs.values())), m, okw, env_kwargs=env_kwargs)
        w = find_belief(env)
        classes[m.label] = tuple(w.belief_classes) if w is not None else ()
        env.close()
    out = Path(out)
    if tune_trials:
        entries = tune_entries(robot, entries, modes, specs, tune_trials,
                               tune_seeds, out, workers=workers, executor=executor,
                               ray_address=ray_address, max_steps=max_steps,
                               window_s=window_s, hop_s=hop_s, smoothing=smoothing,
                               progress=progress, force=force, recheck_seeds=tune_recheck,
                               env_kwargs=env_kwargs)
    pairs, notes = controller_pairs(entries, modes)
    if not pairs:
        raise ValueError(f"no (controller, belief) pair to run: {'; '.join(notes)}")
    for e, m in pairs:
        if e.spec is not None:
            e.spec.check_belief(classes[m.label])
            tuned_with = dict((e.spec.meta or {}).get("env_kwargs") or {})
            if e.spec.meta and tuned_with != env_kwargs:
                raise ValueError(f"controller {e.label} was tuned with env_kwargs "
                                 f"{tuned_with}, this comparison has {env_kwargs}")
    several = len({e.label for e, _ in pairs}) > 1
    jobs = [(robot, name, spec, m, e.controller, seed_offset + s, okw, rover_mode, s == 0,
             max_steps, env_kwargs)
            for name, spec in specs.items() for s in range(seeds) for e, m in pairs]
    labels = [e.label for name in specs for _ in range(seeds) for e, _ in pairs]
    with executor_scope(executor, workers, ray_address) as ex:
        rows = ex.map(_job, jobs, progress="compare" if progress else None)
    rows = [{"controller": c, **r} for c, r in zip(labels, rows, strict=True)]
    out.mkdir(parents=True, exist_ok=True)
    traces: dict = {}
    for r in rows:
        t = r.pop("_trace", None)
        if t is not None:
            key = f"{r['controller']}/{r['belief']}" if several else r["belief"]
            traces.setdefault(r["layout"], {})[key] = t
    from terrain_env.utils.seeds import block_of

    summary = summarise(rows)
    write_atomic(out / "episodes.csv", csv_text(rows))
    write_atomic(out / "summary.csv", csv_text(summary))
    text = _md(summary, block=block_of(seed_offset))
    if notes:
        text += "\n\n" + "\n".join(f"- {n}" for n in notes)
    write_atomic(out / "summary.md", text + "\n")
    if plots:
        plot_rows = [{**r, "belief": f"{r['controller']}/{r['belief']}"} if several else r
                     for r in rows]
        _plot(robot, ",".join(dict.fromkeys(e.label for e, _ in pairs)), plot_rows, traces,
              out, seed_offset)
    return summary
