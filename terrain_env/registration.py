"""Entry points of the registered ids: build a robot env and apply ``belief=...``.

``gym.make("terrain_env/Rover-v0", belief="oracle")`` calls :func:`make_rover`, which builds
``RoverEnv(**kwargs)`` and wraps it in ``TerrainBelief`` (inside gymnasium's ``TimeLimit``, so
the time limit and the env checker see the belief too). ``belief=None`` (default) returns the
bare env; ``belief_kwargs`` go to ``TerrainBelief`` (window_s, hop_s, smoothing, classes).
``obs_fields=[...]`` keeps only those fields of the env's own observation
(``ObservationFields``, below the belief: a belief is appended after them).

The registered time limits are env steps at the default ``frame_skip`` (rover 6000 = 120 s,
quadruped 1500 = 30 s); with another ``frame_skip`` pass ``max_episode_steps`` to keep the
same seconds (:func:`time_limit_steps` computes it; ``compare`` and ``policies.rl`` do so).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import register

ROVER_ID = "terrain_env/Rover-v0"
QUADRUPED_ID = "terrain_env/Quadruped-v0"
ENV_IDS = (ROVER_ID, QUADRUPED_ID)


def register_envs() -> None:
    """Register the env ids (idempotent: importing ``terrain_env`` twice is harmless)."""
    if ROVER_ID in gym.registry:
        return
    # 120 s: even the slowest scheduled speed finishes a preset course
    register(id=ROVER_ID, entry_point="terrain_env.registration:make_rover",
             max_episode_steps=6000)
    # 30 s, a fixed horizon: the velocity task pays per second, so an episode that ended at the
    # course's end would pay a slow robot more; presets are long enough not to be finished
    register(id=QUADRUPED_ID, entry_point="terrain_env.registration:make_quadruped",
             max_episode_steps=1500)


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
    if belief is None:
        if belief_kwargs:
            raise ValueError(f"belief_kwargs {sorted(belief_kwargs)} given without a belief")
        return env
    from terrain_env.wrappers.belief import TerrainBelief

    return TerrainBelief(env, belief, **(belief_kwargs or {}))


def time_limit_steps(env_id: str, frame_skip: int | None = None) -> int:
    """The registered time limit of ``env_id`` in steps of ``frame_skip`` (same seconds)."""
    import inspect

    import terrain_env  # noqa: F401  (registers the ids)
    from terrain_env.envs.quadruped import QuadrupedEnv
    from terrain_env.envs.rover import RoverEnv

    spec = gym.spec(env_id)
    if frame_skip is None:
        return int(spec.max_episode_steps)
    if int(frame_skip) < 1:
        raise ValueError(f"frame_skip must be >= 1, got {frame_skip!r}")
    cls = {"terrain_env/Rover-v0": RoverEnv, "terrain_env/Quadruped-v0": QuadrupedEnv}[spec.id]
    default = inspect.signature(cls).parameters["frame_skip"].default
    return max(1, round(spec.max_episode_steps * default / int(frame_skip)))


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
