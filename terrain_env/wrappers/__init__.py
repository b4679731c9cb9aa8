"""Wrappers that add to what a robot env observes (``TerrainBelief``: a terrain belief)."""

from terrain_env.wrappers.belief import SOURCES, TerrainBelief, find_belief

__all__ = ["SOURCES", "TerrainBelief", "find_belief"]
