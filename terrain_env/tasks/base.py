"""The ``Task`` protocol: what a robot env asks of its task, in dm_control composer's lifecycle.

``TerrainEnv.reset`` and ``TerrainEnv.step`` (written once, in :mod:`terrain_env.envs.base`)
call a task at fixed points::

    reset:  arena, robot placed, stream reset -> initialize_episode(env, rng)
    step:   before_step(env, action) -> robot acts, physics runs, stream read
            -> after_step(env, ok, rng) -> should_terminate(env) (only when the physics is ok)
            -> reward_terms(env, failed)

Episodes are truncated after ``config.time_limit_s`` seconds of simulated time, whatever the
``frame_skip``. The reward is the sum of named terms, each a small expression of the step's
measurements times its weight from the task's config; every term lands in ``info`` as
``reward_<term>``. When the physics blew up, every term but ``failure_term`` is zeroed by the
env, so a broken step only pays the failure penalty.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any, ClassVar, Protocol, TypeVar, runtime_checkable

import numpy as np

from terrain_env.utils.checks import check_real


@runtime_checkable
class Task(Protocol):
    """A task: its reward terms, termination and per-episode state (see the module docs)."""

    #: name used by the envs' ``task=`` argument
    name: ClassVar[str]
    #: reward term names, in summation order
    terms: ClassVar[tuple[str, ...]]
    #: the term kept when the physics blew up (the failure penalty)
    failure_term: ClassVar[str]

    #: the task's settings; ``config.time_limit_s`` is the episode's length in seconds
    config: Any

    def initialize_episode(self, env: Any, rng: np.random.Generator) -> None:
        """Reset the task's state once the robot is placed."""

    def before_step(self, env: Any, action: np.ndarray) -> None:
        """Record what the reward needs from before the physics (e.g. the start position)."""

    def after_step(self, env: Any, ok: bool, rng: np.random.Generator) -> None:
        """Measure the step (``ok``: the physics stayed finite) and advance the schedule."""

    def should_terminate(self, env: Any) -> str | None:
        """Why the episode ends now ("finished" is a success), or None."""

    def reward_terms(self, env: Any, failed: bool) -> dict[str, float]:
        """The step's weighted reward terms, in ``terms`` order (they sum to the reward)."""


def check_terms(task: Task, terms: dict[str, float]) -> None:
    """Raise if ``terms`` does not hold exactly the task's declared terms, in order (tests)."""
    if tuple(terms) != tuple(task.terms):
        raise ValueError(f"task {task.name!r} returned terms {list(terms)}, declared "
                         f"{list(task.terms)}")


C = TypeVar("C")


def check_config(cfg: Any, what: str, positive: tuple[str, ...] = (),
                 ranges: tuple[str, ...] = ()) -> None:
    """Every field of a task config a finite number >= 0 (> 0 if in ``positive``), or for
    ``ranges`` a (lo, hi) pair of finite numbers; errors name the field and the value."""
    for f in fields(cfg):
        v, name = getattr(cfg, f.name), f"{what} config {f.name}"
        if f.name in ranges:
            if not isinstance(v, tuple | list | np.ndarray) or len(v) != 2:
                raise ValueError(f"{name} must be a (lo, hi) pair of numbers, got {v!r}")
            lo, hi = (check_real(f"{name}[{i}]", x) for i, x in enumerate(v))
            if lo > hi:
                raise ValueError(f"{name} must be (lo, hi) with lo <= hi, got {v!r}")
        else:
            check_real(name, v, 0.0, strict=f.name in positive)


def config_from_any(cls: type[C], cfg: C | dict | None, what: str) -> C:
    """A task config from a config, a dict of overrides (unknown keys named) or None."""
    if cfg is None:
        return cls()
    if isinstance(cfg, cls):
        return cfg
    if not isinstance(cfg, dict):
        raise ValueError(f"{what} config must be a {cls.__name__}, a dict or None, got {cfg!r}")
    allowed = {f.name for f in fields(cls)}
    unknown = sorted(set(cfg) - allowed, key=str)
    if unknown:
        raise ValueError(f"unknown {what} config key(s) {unknown}; allowed: {sorted(allowed)}")
    return cls(**cfg)
