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
    # 30 s, a fixed horizon: the velocity task pays per second, so an episode that ended at the
    # course's end would pay a slow robot more; presets are long enough not to be finished
    max_episode_steps=1500,
)
