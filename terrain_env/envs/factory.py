"""Entry points of the registered ids: build a robot env and apply ``belief=...``.

``gym.make("terrain_env/Rover-v0", belief="oracle")`` calls :func:`make_rover`, which builds
``RoverEnv(**kwargs)`` and wraps it in ``TerrainBelief`` (inside gymnasium's ``TimeLimit``, so
the time limit and the env checker see the belief too). ``belief=None`` (default) returns the
bare env; ``belief_kwargs`` go to ``TerrainBelief`` (window_s, hop_s, smoothing, classes).
``obs_fields=[...]`` keeps only those fields of the env's own observation
(``ObservationFields``, below the belief: a belief is appended after them).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym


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
