"""Scripted quadruped controller: a gait scheduler, terrain condition -> trot parameters.

The table (``gait_table.json``, written by ``examples/quadruped_gait_search.py``) holds, per
condition of paper 002 (flat, slippery, slope, uneven, soft), the gait setting that scored best
in a grid search, and the best single ("blind") setting. The controller tracks the task's
velocity command scaled by the setting's speed factor.

On ground the belief cannot name (an ``unknown`` belief, see ``TerrainBelief``) it takes the
``safe`` setting: the table's slowest, highest-stepping condition setting, the careful choice.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from terrain_env.robots.quadruped.gait import GaitCommand, action_from_command

GAIT_TABLE = Path(__file__).resolve().parent / "gait_table.json"
CONDITIONS = ("flat", "slippery", "slope", "uneven", "soft")


@dataclass(frozen=True)
class GaitSetting:
    """One row of the gait table."""

    speed_factor: float = 1.0  # gait vx = speed_factor x commanded vx
    step_height: float = 0.07  # m
    step_freq: float = 3.0  # Hz

    def action(self, command: np.ndarray) -> np.ndarray:
        """Normalised gait action for the env's 6-D command (vx, vy, vz, wx, wy, wz)."""
        cmd = GaitCommand(vx=self.speed_factor * float(command[0]), vy=float(command[1]),
                          yaw_rate=float(command[5]), step_freq=self.step_freq,
                          step_height=self.step_height)
        return action_from_command(cmd)


def condition_from_labels(labels: np.ndarray) -> str:
    """Paper 002's condition from a (roughness, slippage, softness, slope) vector (NaN = no)."""
    lab = np.nan_to_num(np.asarray(labels, dtype=float), nan=0.0) > 0.5
    if lab[3]:
        return "slope"
    if lab[0]:
        return "uneven"
    if lab[1]:
        return "slippery"
    if lab[2]:
        return "soft"
    return "flat"


class GaitScheduler:
    """Picks the table's setting for the current condition (``blind=True``: one setting)."""

    def __init__(self, table: dict | str | Path = GAIT_TABLE, blind: bool = False) -> None:
        if not isinstance(table, dict):
            table = json.loads(Path(table).read_text())
        missing = [c for c in CONDITIONS if c not in table["conditions"]]
        if missing:
            raise ValueError(f"gait table lacks condition(s) {missing}; needs {list(CONDITIONS)}")
        keys = ("speed_factor", "step_height", "step_freq")
        self.settings = {c: GaitSetting(**{k: table["conditions"][c][k] for k in keys})
                         for c in CONDITIONS}
        self.blind_setting = GaitSetting(**{k: table["blind"][k] for k in keys})
        self.safe_setting = min(self.settings.values(),
                                key=lambda g: (g.speed_factor, -g.step_height))
        self.blind = blind

    def action(self, command: np.ndarray, labels: np.ndarray | None = None,
               unknown: bool = False) -> np.ndarray:
        """Gait action for a command and the believed terrain labels (ignored when blind);
        ``unknown``: the belief says the ground is none it knows."""
        if self.blind or labels is None:
            return self.blind_setting.action(command)
        if unknown:
            return self.safe_setting.action(command)
        return self.settings[condition_from_labels(labels)].action(command)
