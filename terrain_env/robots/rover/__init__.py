"""The wheeled rover: constants (channels, action modes, observation fields), variants' specs,
drive and compiled kernels; its MJCF files are in ``xmls/``."""

from terrain_env.robots.rover.constants import (
    ACTION_MODES,
    COMMAND_CHANNELS,
    MAX_SPEED,
    OBSERVATION,
    STREAM_FIELDS,
    STREAM_SENSORS,
    WHEEL_RADIUS,
    WHEELS,
)
from terrain_env.robots.rover.model import (
    DEFAULT_ROVER,
    ROVERS,
    MotorEffects,
    RoverSpec,
    get_rover,
    top_speed,
)

__all__ = ["ACTION_MODES", "COMMAND_CHANNELS", "DEFAULT_ROVER", "MAX_SPEED", "OBSERVATION",
           "ROVERS", "STREAM_FIELDS", "STREAM_SENSORS", "WHEELS", "WHEEL_RADIUS", "MotorEffects",
           "RoverSpec", "get_rover", "top_speed"]
