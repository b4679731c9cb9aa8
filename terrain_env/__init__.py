"""terrain-gym: Gymnasium/MuJoCo environments for terrain-aware locomotion.

Importing the package registers the env ids ``terrain_env/Rover-v0`` and
``terrain_env/Quadruped-v0``.
"""

from gymnasium.envs.registration import register

__version__ = "0.1.0"

register(
    id="terrain_env/Rover-v0",
    entry_point="terrain_env.envs.factory:make_rover",
    max_episode_steps=6000,  # 120 s: even the slowest scheduled speed finishes a preset course
)

register(
    id="terrain_env/Quadruped-v0",
    entry_point="terrain_env.envs.factory:make_quadruped",
    # 120 s: a preset course is crossed at the commanded speeds (a 30 s limit stopped halfway
    # along fusion2025, so the conditions of its second half never counted)
    max_episode_steps=6000,
)
