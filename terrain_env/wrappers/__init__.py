"""Wrappers of the robot envs' observations: ``TerrainBelief`` adds a terrain belief,
``ObservationFields`` keeps some named fields."""

from terrain_env.wrappers.belief import SOURCES, TerrainBelief, find_belief
from terrain_env.wrappers.fields import ObservationFields, observation_structure

__all__ = ["SOURCES", "ObservationFields", "TerrainBelief", "find_belief",
           "observation_structure"]
