"""The 12-DoF quadruped: constants (channels, action modes, observation fields), the model
loader that accepts user MJCFs, leg kinematics, the trot generator and compiled kernels; its
MJCF files are in ``xmls/``.

The constants import without MuJoCo (the classifiers read the channel names); the model
classes load on first use.
"""

from __future__ import annotations

from typing import Any

from terrain_env.robots.quadruped.constants import (
    ACTION_MODES,
    COMMAND_CHANNELS,
    FOOT_VEL_CHANNELS,
    JOINT_SUFFIXES,
    LEG_JOINTS,
    LEGS,
    STREAM_SENSORS,
    observation_layout,
)

_MODEL = ("QuadrupedModel", "QuadrupedSpec", "QUADRUPED_XML", "QUADRUPED_SCALED_XML")

__all__ = ["ACTION_MODES", "COMMAND_CHANNELS", "FOOT_VEL_CHANNELS", "JOINT_SUFFIXES",
           "LEGS", "LEG_JOINTS", "STREAM_SENSORS", "observation_layout", *_MODEL]


def __getattr__(name: str) -> Any:
    if name in _MODEL:
        from terrain_env.robots.quadruped import model

        return getattr(model, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
