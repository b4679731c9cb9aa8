"""``terrain-env tune``: one tuner for every scripted controller and belief.

Seeded black-box optimisation with Optuna over the controller's declared
:class:`~policies.scripted.space.ParamSpace`, scored by the mean episode return over the
training layouts and seeds (train block, 0-9999 only). Every (controller, belief) pair gets the
same number of trials and the same episodes per trial. The first trial is the blind solution
(the ``constant`` controller's values mapped into the controller's space, or the constant's own
defaults when tuning ``constant``), so a belief-using controller's best is never below blind on
the tuning seeds. The default sampler, CMA-ES, searches around that blind solution (a step of a
sixth of each range); TPE and random search sample the whole box (with a 16-trial budget they
found less on the same tuning seeds: in 10 to 18 dimensions most of the box is far from any
good setting). A one-parameter space (the rover's constant speed) is searched at random.

Trials run one after another; a trial's episodes run in parallel on the executor (local
processes or Ray), so the study does not depend on the number of workers. Each trial's sampler
is seeded by ``(seed, trial number)`` and reads the history from the study, so an interrupted
study resumed from its SQLite file draws the same trials as one run straight through.

Writes ``DIR/params.json`` (the best values, robot, belief and its classes, layouts, seeds,
trials, score, versions; ``policies.scripted.registry.load_params`` reads it),
``DIR/trials.csv`` and ``DIR/study.db``.
"""

from __future__ import annotations

import math
import os
import platform
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from terrain_env.experiments.compare import (
    BeliefMode,
    _job,
    _make_env,
    _oracle_classes,
    check_env_kwargs,
    executor_scope,
    held_out_layout,
    named_layouts,
    parse_beliefs,
    top_speed,
)
from terrain_env.experiments.executor import check_executor
from terrain_env.experiments.summary import BLIND_MODES, csv_text
from terrain_env.utils.files import write_atomic, write_json
from terrain_env.utils.limits import MAX_RUNS
from terrain_env.utils.outputs import Output, check_outputs
from terrain_env.utils.seeds import TRAIN, check_block
from terrain_env.wrappers.belief import find_belief

SAMPLERS = ("cmaes", "tpe", "random")
MAX_TRIALS = 10_000
STUDY = "study.db"
GUARD_LEVEL = 0.95  # the recheck guard's two-sided Student-t level


def make_sampler(kind: str, seed: int, n_startup: int, x0: Mapping[str, float] | None = None):
    """A fresh Optuna sampler seeded for one trial (the history comes from the study).
    CMA-ES searches around ``x0`` (the blind first trial) with the default step, a sixth of
    each parameter's range, after that one start-up trial."""
    import warnings

    import optuna

    if kind == "tpe":
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=n_startup,
                                          multivariate=True)
    if kind == "cmaes":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            warnings.simplefilter("ignore", FutureWarning)  # x0: kept until optuna 6
            return optuna.samplers.CmaEsSampler(x0=dict(x0) if x0 else None, seed=seed,
                                                n_startup_trials=1 if x0 else n_startup,
                                                warn_independent_sampling=False)
    if kind == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    raise ValueError(f"unknown sampler {kind!r}; allowed: {list(SAMPLERS)}")


def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for pkg in ("terrain-gym", "mujoco", "gymnasium", "optuna", "numpy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def belief_classes(robot: str, layout: dict, mode: BeliefMode, okw: dict,
                   env_kwargs: Mapping[str, Any] | None = None) -> tuple[str, ...]:
    """The classes a belief mode has on a course (one env built and closed)."""
    env = _make_env(robot, layout, mode, okw, env_kwargs=env_kwargs)
    try:
        w = find_belief(env)
        return tuple(w.belief_classes) if w is not None else ()
    finally:
        env.close()


class Objective:
    """Scores a controller's values: mean return over fixed (layout, seed) episodes."""

    def __init__(self, robot: str, controller: str, mode: BeliefMode,
                 layouts: Mapping[str, dict], seeds: Sequence[int], okw: dict,
                 classes: Sequence[str], executor, max_steps: int | None = None,
                 progress: bool = False, env_kwargs: Mapping[str, Any] | None = None):
        self.robot, self.controller, self.mode, self.layouts = robot, controller, mode, layouts
        self.seeds, self.okw, self.classes = list(seeds), okw, tuple(classes)
        self.executor, self.max_steps, self.progress = executor, max_steps, progress
        self.env_kwargs = dict(env_kwargs or {})

    def rows(self, params: Mapping[str, float]) -> list[dict]:
        from policies.scripted.registry import ControllerSpec, get_controller

        uses = get_controller(self.robot, self.controller).uses_belief
        spec = ControllerSpec(self.robot, self.controller, dict(params),
                              belief_classes=self.classes if uses else None)
        jobs = [(self.robot, name, lay, self.mode, spec, s, self.okw, "argmax", False,
                 self.max_steps, self.env_kwargs)
                for name, lay in self.layouts.items() for s in self.seeds]
        return self.executor.map(_job, jobs, progress="episodes" if self.progress else None)

    def __call__(self, params: Mapping[str, float]) -> float:
        rows = self.rows(params)
        return float(sum(r["return"] for r in rows) / len(rows))


def tune_paths(out: str | os.PathLike) -> list[Output]:
    out = Path(out)
    return [Output(out, "folder", "--out"),
            Output(out / "params.json", "json", "written by tune in --out", named=False,
                   keys=frozenset({"format", "controller", "params"})),
            Output(out / "trials.csv", "text", "written by tune in --out", named=False)]


def tune(robot: str, controller: str, belief: str | Sequence,
         layouts: Sequence[str | dict] | Mapping[str, str | dict],
         train_seeds: int, trials: int, out: str | os.PathLike, *, seed: int = 0,
         seed_offset: int = TRAIN, sampler: str = "cmaes",
         constant: Mapping[str, float] | None = None, workers: int = 1,
         executor: Any = "local", ray_address: str | None = None,
         max_steps: int | None = None, window_s: float | None = None,
         hop_s: float | None = None, smoothing: float = 0.0, progress: bool = True,
         force: bool = False, on_trial: Callable[[int, float], None] | None = None,
         recheck_seeds: int = 0, recheck_top: int = 1,
         oracle_kwargs: Mapping[str, Any] | None = None,
         env_kwargs: Mapping[str, Any] | None = None) -> dict:
    """Tune ``controller`` with ``belief`` on training seeds; returns the params document.

    ``constant``: the blind values to start from (the ``constant`` controller's, e.g. its own
    tuned ``params``); default: its untuned defaults for the course. ``recheck_seeds > 0``:
    the ``recheck_top`` best trials (default: the best) and the blind first trial are driven
    again on that many further training seeds and the best mean over all their episodes
    wins, so a trial that won on a lucky draw of few tuning seeds (the winner's curse) does
    not; it replaces the
    blind first trial only if it beats it on the recheck seeds (the guard of
    :func:`_recheck`). A study already in
    ``out`` is resumed (its settings must match); ``trials`` is the total, not the number to
    add. ``oracle_kwargs``: the oracle's shape in the comparison the values are for (a
    multi-label oracle beside a multi-label classifier; see ``compare``); default: the one
    this belief implies. ``env_kwargs``: options of every episode's env (``robot="husky"``,
    ``material_variation=1.0``; ``compare.check_env_kwargs``), recorded in the document.
    """
    import optuna

    from policies.scripted.registry import (
        ControllerSpec,
        get_controller,
        params_document,
    )

    cls = get_controller(robot, controller)
    env_kwargs = check_env_kwargs(robot, env_kwargs)
    if not 1 <= trials <= MAX_TRIALS:
        raise ValueError(f"trials must be in [1, {MAX_TRIALS}], got {trials!r}")
    if not 1 <= train_seeds <= MAX_RUNS:
        raise ValueError(f"train_seeds must be in [1, {MAX_RUNS}], got {train_seeds!r}")
    if sampler not in SAMPLERS:
        raise ValueError(f"unknown sampler {sampler!r}; allowed: {list(SAMPLERS)}")
    seeds = check_block(seed_offset, train_seeds, "train", "tuning seeds")
    if recheck_seeds:  # before any episode, not after the study
        check_block(seeds[-1] + 1, recheck_seeds, "train", "recheck seeds")
    from terrain_env.experiments.executor import Executor

    if not isinstance(executor, Executor):
        check_executor(executor, ray_address)
    modes = parse_beliefs(belief, window_s, hop_s, smoothing)
    if len(modes) != 1:
        raise ValueError(f"tune takes one belief, got {[m.label for m in modes]}")
    mode = modes[0]
    blind_mode = mode.source in BLIND_MODES
    if cls.uses_belief and blind_mode:
        raise ValueError(f"controller {controller!r} acts on a belief; give --belief oracle or "
                         f"classifier:MODEL (blind controllers: constant, reactive)")
    if not cls.uses_belief and not blind_mode:
        raise ValueError(f"controller {controller!r} is blind; tune it with --belief none")
    if not layouts:
        raise ValueError("no layout to tune on")
    check_outputs(tune_paths(out), {f"belief {mode.label}": mode.source}
                  if mode.is_classifier else {}, force, "force=True")
    specs = {name: held_out_layout(lay) for name, lay in named_layouts(layouts).items()}
    okw = dict(oracle_kwargs) if oracle_kwargs is not None else _oracle_classes(modes)
    classes = belief_classes(robot, next(iter(specs.values())), mode, okw, env_kwargs) \
        if cls.uses_belief else ()
    top = top_speed(robot, env_kwargs)  # a slower rover's space ends at its top speed
    space = cls.space(classes, top)
    materials = sorted({m for s in specs.values() for m in _materials(s)})
    const_cls = get_controller(robot, "constant")
    start = const_cls.space(top_speed=top).validate(
        constant if constant is not None else const_cls.default_params((), materials, top))
    first = cls.blind_params(start, classes) if controller != "constant" else start
    if first is not None:
        first = space.validate(first)

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    settings = {"robot": robot, "controller": controller, "belief": mode.label,
                "belief_source": mode.source if not mode.is_classifier else
                os.path.abspath(mode.source), "belief_classes": list(classes),
                "layouts": list(specs), "train_seeds": [seeds[0], seeds[-1]], "seed": seed,
                "sampler": sampler, "trials": trials, "space": space.names}
    if env_kwargs:  # only when set: studies tuned without them resume as they were
        settings["env_kwargs"] = env_kwargs
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{(out / STUDY).resolve()}"
    study = optuna.create_study(study_name="tune", storage=storage, direction="maximize",
                                load_if_exists=True)
    known = study.user_attrs.get("settings")
    if known is None:
        for k, v in settings.items():
            study.set_user_attr(k, v)
        study.set_user_attr("settings", settings)
        if first is not None:
            study.enqueue_trial(first)
    elif {k: v for k, v in known.items() if k != "trials"} != \
            {k: v for k, v in settings.items() if k != "trials"}:
        diff = sorted(k for k in settings if known.get(k) != settings[k] and k != "trials")
        raise ValueError(f"{str(out / STUDY)!r} holds a study with other settings ({diff}); "
                         f"tune into another --out or remove it")
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(t.number, state=TrialState.FAIL)  # interrupted: drawn again below
    n_startup = max(1, min(10, trials // 3))
    done = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
    with executor_scope(executor, workers, ray_address) as ex:
        objective = Objective(robot, controller, mode, specs, seeds, okw, classes, ex,
                              max_steps, env_kwargs=env_kwargs)
        from tqdm import tqdm

        bar = tqdm(total=trials, initial=min(done, trials), desc=f"tune {controller}/"
                   f"{mode.label}", disable=not progress)
        while done < trials:
            number = len(study.trials)
            study.sampler = make_sampler(sampler, _trial_seed(seed, done), n_startup, first)
            trial = study.ask()
            params = space.suggest(trial)
            rows = objective.rows(params)
            score = float(sum(r["return"] for r in rows) / len(rows))
            trial.set_user_attr("success", float(sum(r["success"] for r in rows) / len(rows)))
            study.tell(trial, score)
            done += 1
            bar.update(1)
            if on_trial is not None:
                on_trial(number, score)
        bar.close()
        complete = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
        complete.sort(key=lambda t: t.number)
        complete = complete[:trials]
        best, recheck = _recheck(complete, recheck_seeds, recheck_top, first is not None,
                                 seeds, objective)
    blind_score = complete[0].value if first is not None else math.nan
    spec = ControllerSpec(robot, controller, space.validate(best.params),
                          belief_classes=tuple(classes) if cls.uses_belief else None)
    doc = params_document(spec, mode.label, **{k: v for k, v in settings.items()
                                               if k not in ("robot", "controller", "belief",
                                                            "belief_classes")},
                          layout_specs=specs, episodes_per_trial=len(specs) * len(seeds),
                          score=best.value, best_trial=best.number, recheck=recheck,
                          first_trial="blind" if first is not None else "sampled",
                          first_trial_score=blind_score, study=STUDY,
                          space_bounds=space.describe(), versions=_versions())
    write_json(out / "params.json", doc)
    trial_rows = [{"trial": t.number, "score": t.value, "success": t.user_attrs.get("success"),
                   **t.params} for t in complete]
    write_atomic(out / "trials.csv", csv_text(trial_rows))
    return doc


def _recheck(complete: list, n_seeds: int, top: int, has_blind: bool, seeds: Sequence[int],
             objective: Objective, level: float = GUARD_LEVEL) -> tuple[Any, dict]:
    """The trial to keep: the best by tuning score, or with ``n_seeds`` the best finalist by
    its mean over the tuning and the recheck episodes (tuning seeds, then the next ones).

    With a blind first trial, the guard: that finalist replaces the blind trial only when it
    beats it on the recheck episodes, paired by (layout, seed), with the lower end of the
    ``level`` Student-t interval above 0. On few, noisy seeds a tuned setting has to show it
    is better before it is kept, so tuning cannot leave a controller below its blind start
    by luck (the winner's curse); every controller goes through the same rule. With ``top=1``
    (the default) the finalist is the best tuning trial, chosen before the recheck seeds are
    drawn, so the guard's interval is not biased by a choice on the same episodes; when the
    best trial is the blind one nothing is driven again."""
    from terrain_env.experiments.stats import paired_t

    best = max(complete, key=lambda t: (t.value, -t.number))
    if not n_seeds:
        return best, {}
    extra = check_block(seeds[-1] + 1, n_seeds, "train", "recheck seeds")
    ranked = sorted(complete, key=lambda t: (-t.value, t.number))[:max(1, top)]
    finalists = ranked + ([complete[0]] if has_blind and complete[0] not in ranked else [])
    if has_blind and finalists == [complete[0]]:
        return complete[0], {"seeds": [extra[0], extra[-1]], "top": top,
                             "kept": complete[0].number, "scores": {}}
    checker = Objective(objective.robot, objective.controller, objective.mode,
                        objective.layouts, extra, objective.okw, objective.classes,
                        objective.executor, objective.max_steps,
                        env_kwargs=objective.env_kwargs)
    n_t, n_r = len(seeds), len(extra)
    scores, returns = {}, {}
    for t in finalists:
        returns[t.number] = [r["return"] for r in checker.rows(t.params)]
        again = float(sum(returns[t.number]) / len(returns[t.number]))
        scores[t.number] = {"tuning": t.value, "recheck": again,
                            "combined": (t.value * n_t + again * n_r) / (n_t + n_r)}
    keep = max(finalists, key=lambda t: (scores[t.number]["combined"], -t.number))
    out = {"seeds": [extra[0], extra[-1]], "top": top}
    if has_blind and keep is not complete[0]:
        blind = complete[0]
        iv = paired_t([a - b for a, b in zip(returns[keep.number], returns[blind.number],
                                                strict=True)],
                      level)
        passed = bool(iv.low > 0)  # nan (one episode) does not pass
        out["guard"] = {"candidate": keep.number, "gap": iv.estimate, "low": iv.low,
                        "high": iv.high, "level": level, "passed": passed}
        if not passed:
            keep = blind
    out.update(kept=keep.number, scores={str(k): v for k, v in scores.items()})
    return keep, out


def _trial_seed(seed: int, k: int) -> int:
    return (seed * 1_000_003 + k) % (2**32)


def _materials(spec: dict) -> list[str]:
    from terrain_env.terrain.layout import TerrainLayout

    return list(TerrainLayout.from_spec(spec).classes)


def tune_spec(doc: Mapping[str, Any]):
    """The ``ControllerSpec`` of a params document (as :func:`tune` returns it)."""
    from policies.scripted.registry import ControllerSpec, get_controller

    uses = get_controller(doc["robot"], doc["controller"]).uses_belief
    return ControllerSpec(doc["robot"], doc["controller"], doc["params"],
                          belief_classes=tuple(doc["belief_classes"]) if uses else None)
