"""Load a stable-baselines3 PPO/SAC ``model.zip`` for prediction without unpickling anything.

SB3 stores the spaces, the policy class, schedules and buffers of a model as cloudpickle inside
the zip's ``data`` JSON, and ``PPO.load`` unpickles them: loading someone else's model could run
their code. Here every pickled entry is replaced before SB3 sees it (SB3's ``custom_objects``):
the policy class by the algorithm's ``MlpPolicy``, the spaces by Boxes rebuilt from the readable
fields SB3 writes beside the pickle, schedules by constants, buffers by None. The weights are
read by SB3 with ``torch.load(weights_only=True)``. Enough to ``predict``, not to resume
training; a model with other pickled entries (a custom policy class or activation) is refused
with their names.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

# pickled entries that prediction does not read: replaced by None
_UNUSED = ("_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer",
           "ep_success_buffer", "rollout_buffer_class", "replay_buffer_class", "action_noise")
_SCHEDULES = ("lr_schedule", "clip_range", "clip_range_vf")


def _array(text: str) -> np.ndarray:
    """A numpy repr as SB3 writes it ('[-1. -1.]', wrapped over lines) -> array."""
    if "..." in text:
        raise ValueError(f"cannot read a summarised array {text[:40]!r}")
    return np.array(text.replace("[", " ").replace("]", " ").split(), float)


def _box(item: dict):
    from gymnasium import spaces

    if "gymnasium.spaces.box.Box" not in item.get(":type:", ""):
        raise ValueError(f"only Box spaces can be loaded safely, got {item.get(':type:')}")
    shape = item["_shape"]
    shape = tuple(json.loads(shape) if isinstance(shape, str) else shape)
    low, high = _array(item["low"]), _array(item["high"])
    n = int(np.prod(shape))
    if low.size != n or high.size != n:
        raise ValueError(f"space bounds do not match its shape {shape}")
    dtype = np.dtype(item["dtype"])
    return spaces.Box(low.reshape(shape).astype(dtype), high.reshape(shape).astype(dtype), shape,
                      dtype)


def saved_observation_shape(path: str | os.PathLike) -> tuple[int, ...]:
    """The observation shape a model was trained on, read from its zip (nothing unpickled)."""
    return _box(_data(path)["observation_space"]).shape


_POLICY_MODULES = {"ppo": "stable_baselines3.common.policies",
                   "sac": "stable_baselines3.sac.policies"}


def _algo(data: dict, path) -> str:
    """``"ppo"`` or ``"sac"``, from the module of the model's saved policy class."""
    module = data.get("policy_class", {}).get("__module__", "")
    for algo, m in _POLICY_MODULES.items():
        if module == m:
            return algo
    raise ValueError(f"{path} is not a PPO/SAC MlpPolicy model (policy from "
                     f"{module or 'unknown'})")


def _data(path: str | os.PathLike) -> dict:
    try:
        with zipfile.ZipFile(path) as z:
            return json.loads(z.read("data"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError) as e:
        raise ValueError(f"{path} is not a stable-baselines3 model zip: {e}") from None


def load_sb3(path: str | os.PathLike, algo: str | None = None):
    """``PPO.load`` / ``SAC.load`` of ``path`` on the CPU with every pickled entry replaced;
    ``algo`` None: the one the saved policy class belongs to."""
    from stable_baselines3 import PPO, SAC

    data = _data(path)
    saved = _algo(data, path)
    algo = algo or saved
    if algo not in _POLICY_MODULES:
        raise ValueError(f"unknown algo {algo!r}; allowed: {list(_POLICY_MODULES)}")
    if saved != algo:
        raise ValueError(f"{path} is a {saved.upper()} model, not {algo.upper()}")
    cls = {"ppo": PPO, "sac": SAC}[algo]
    pickled = {k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v}
    objects: dict = {k: None for k in _UNUSED}
    # constants (prediction reads none of them; SB3 asserts clip ranges are positive)
    objects.update({k: 0.2 for k in _SCHEDULES if k in pickled})
    if "train_freq" in pickled:  # SAC's TrainFreq namedtuple
        objects["train_freq"] = (1, "step")
    objects["policy_class"] = cls.policy_aliases["MlpPolicy"]
    objects["observation_space"] = _box(data["observation_space"])
    objects["action_space"] = _box(data["action_space"])
    left = sorted(pickled - set(objects))
    if left:
        raise ValueError(f"{path} stores pickled {left}; refusing to unpickle them (only "
                         "MlpPolicy models with plain policy_kwargs load safely)")
    return cls.load(Path(path), device="cpu", custom_objects=objects)
