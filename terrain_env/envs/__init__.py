"""The robot envs: ``RoverEnv`` (``terrain_env/Rover-v0``) and ``QuadrupedEnv``
(``terrain_env/Quadruped-v0``), both built on :class:`~terrain_env.envs.base.TerrainEnv`."""

from terrain_env.envs.quadruped import QuadrupedEnv
from terrain_env.envs.rover import RoverEnv

__all__ = ["QuadrupedEnv", "RoverEnv"]
