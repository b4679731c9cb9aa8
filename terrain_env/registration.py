"""Entry points of the registered ids: build a robot env and apply ``belief=...``.

``gym.make("terrain_env/Rover-v0", belief="oracle")`` calls :func:`make_rover`, which builds
``RoverEnv(**kwargs)`` and wraps it in ``TerrainBelief`` (inside gymnasium's wrappers, so the
env checker sees the belief too). ``belief=None`` (default) returns the bare env;
``belief_kwargs`` go to ``TerrainBelief`` (window_s, hop_s, smoothing, classes).
``obs_fields=[...]`` keeps only those fields of the env's own observation
(``ObservationFields``, below the belief: a belief is appended after them).

Time limits are seconds of simulated time owned by the task (``time_limit_s``: rover 120 s,
quadruped 30 s): the envs truncate themselves, so the limit holds at any ``frame_skip``.
:func:`time_limit_steps` gives it in control steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import register

from terrain_env.utils import limits
from terrain_env.utils.checks import check_int

ROVER_ID = "terrain_env/Rover-v0"
QUADRUPED_ID = "terrain_env/Quadruped-v0"
ENV_IDS = (ROVER_ID, QUADRUPED_ID)
#: robot name (what the CLI and experiments take) -> env id
ROBOT_IDS = {"rover": ROVER_ID, "quadruped": QUADRUPED_ID}
PHYSICS_HZ = 400  # the robots' MJCF timestep (1 / 0.0025 s)


def cls_tasks(cls: type) -> dict[str, type]:
    """The tasks an env class accepts (name -> Task class)."""
    import sys

    return sys.modules[cls.__module__].TASKS


def register_envs() -> None:
    """Register the env ids (idempotent: importing ``terrain_env`` twice is harmless)."""
    if ROVER_ID in gym.registry:
        return
    # No max_episode_steps: the envs truncate after their task's time_limit_s (rover 120 s,
    # quadruped 30 s) at any frame_skip; gym.make(..., max_episode_steps=N) can still cut short.
    register(id=ROVER_ID, entry_point="terrain_env.registration:make_rover")
    register(id=QUADRUPED_ID, entry_point="terrain_env.registration:make_quadruped")


def wrap_belief(env: gym.Env, belief: Any = None, belief_kwargs: dict | None = None,
                obs_fields: Sequence[str] | None = None) -> gym.Env:
    """``env`` with ``ObservationFields(env, obs_fields)`` if fields are given, then wrapped in
    ``TerrainBelief(env, belief, **belief_kwargs)``; bare if both are None."""
    if obs_fields is not None:
        from terrain_env.wrappers.fields import ObservationFields

        if isinstance(obs_fields, str):
            raise ValueError(f"obs_fields must be a list of field names, got the string "
                             f"{obs_fields!r}")
        env = ObservationFields(env, obs_fields)
    if belief_kwargs is not None and not isinstance(belief_kwargs, dict):
        raise ValueError(f"belief_kwargs must be a dict of TerrainBelief arguments, got "
                         f"{belief_kwargs!r}")
    if belief is None:
        if belief_kwargs:
            raise ValueError(f"belief_kwargs {sorted(belief_kwargs)} given without a belief")
        return env
    from terrain_env.wrappers.belief import TerrainBelief

    return TerrainBelief(env, belief, **(belief_kwargs or {}))


def time_limit_steps(env_id: str, frame_skip: int | None = None) -> int:
    """The episode length of ``env_id`` in control steps of ``frame_skip`` (None: the env's
    default), at the models' 400 Hz physics; the envs truncate there themselves."""
    import inspect

    from terrain_env.envs.quadruped import QuadrupedEnv
    from terrain_env.envs.rover import RoverEnv

    classes = {ROVER_ID: RoverEnv, QUADRUPED_ID: QuadrupedEnv}
    if env_id not in classes:
        raise ValueError(f"unknown env id {env_id!r}; allowed: {list(classes)}")
    cls = classes[env_id]
    params = inspect.signature(cls).parameters
    if frame_skip is None:
        frame_skip = params["frame_skip"].default
    check_int("frame_skip", frame_skip, 1, limits.MAX_FRAME_SKIP,
              "terrain_env.utils.limits.MAX_FRAME_SKIP")
    seconds = next(iter(cls_tasks(cls).values()))().config.time_limit_s
    return max(1, round(seconds * PHYSICS_HZ / int(frame_skip)))


def make_rover(belief: Any = None, belief_kwargs: dict | None = None,
               obs_fields: Sequence[str] | None = None, **kwargs) -> gym.Env:
    """``terrain_env/Rover-v0``: ``RoverEnv(**kwargs)``, with a terrain belief if asked."""
    from terrain_env.envs.rover import RoverEnv

    return wrap_belief(RoverEnv(**kwargs), belief, belief_kwargs, obs_fields)


def make_quadruped(belief: Any = None, belief_kwargs: dict | None = None,
                   obs_fields: Sequence[str] | None = None, **kwargs) -> gym.Env:
    """``terrain_env/Quadruped-v0``: ``QuadrupedEnv(**kwargs)``, with a belief if asked."""
    from terrain_env.envs.quadruped import QuadrupedEnv

    return wrap_belief(QuadrupedEnv(**kwargs), belief, belief_kwargs, obs_fields)
