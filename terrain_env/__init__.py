"""terrain-gym: Gymnasium/MuJoCo environments for terrain-aware locomotion.

Importing the package registers the env ids ``terrain_env/Rover-v0`` and
``terrain_env/Quadruped-v0`` (see :mod:`terrain_env.registration`); it imports neither MuJoCo
nor the envs, so the classifiers can use its small utilities without the simulator.
"""

from terrain_env.registration import register_envs

__version__ = "0.1.0"

register_envs()
