"""``ObservationFields``: keep only some named fields of a robot env's flat observation.

The envs name the parts of their observation vector in ``observation_structure`` (name ->
slice). Dropping fields is how to ask what an agent gets from them: e.g. a rover agent without
``acc_std``, ``gyro_mean`` and ``torque_mean`` has no proprioceptive cue of the terrain, so any
gain from a terrain belief is the belief's alone. ``gym.make(id, obs_fields=[...])`` applies it
below the belief (the belief, when there is one, is appended after the kept fields).
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces


def observation_structure(env: gym.Env) -> dict[str, slice]:
    """The ``observation_structure`` of the outermost layer of ``env`` that has one."""
    try:
        return dict(env.get_wrapper_attr("observation_structure"))
    except AttributeError:
        return {}


class ObservationFields(gym.ObservationWrapper):
    """Keep the fields ``fields`` (names of ``observation_structure``), in the order given."""

    def __init__(self, env: gym.Env, fields: Sequence[str]):
        super().__init__(env)
        structure = observation_structure(env)
        space = env.observation_space
        if not (isinstance(space, spaces.Box) and len(space.shape) == 1) or not structure:
            raise ValueError("ObservationFields needs a flat Box observation with an "
                             f"observation_structure, got {space}")
        fields = list(fields)
        unknown = [f for f in fields if f not in structure]
        if unknown or not fields or len(set(fields)) != len(fields):
            raise ValueError(f"obs_fields must be distinct names of {list(structure)}, got "
                             f"{fields}" + (f" (unknown: {unknown})" if unknown else ""))
        self.fields = tuple(fields)
        self._index = np.concatenate([np.arange(structure[f].start, structure[f].stop)
                                      for f in fields])
        self.observation_space = spaces.Box(space.low[self._index], space.high[self._index],
                                            dtype=space.dtype)
        self.observation_structure: dict[str, slice] = {}
        start = 0
        for f in fields:
            n = structure[f].stop - structure[f].start
            self.observation_structure[f] = slice(start, start + n)
            start += n

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return observation[self._index]
