"""Load a stable-baselines3 PPO/SAC ``model.zip`` for prediction without unpickling anything,
and check what a model folder says about it before believing it.

SB3 stores the spaces, the policy class, schedules and buffers of a model as cloudpickle inside
the zip's ``data`` JSON, and ``PPO.load`` unpickles them: loading someone else's model could run
their code. Here every pickled entry is replaced before SB3 sees it (SB3's ``custom_objects``):
the policy class by the algorithm's ``MlpPolicy``, the spaces by Boxes rebuilt from the readable
fields SB3 writes beside the pickle, schedules by constants, buffers by None. The weights are
read by SB3 with ``torch.load(weights_only=True)``. Enough to ``predict``, not to resume
training; a model with other pickled entries (a custom policy class or activation) is refused
with their names.

A hostile or damaged zip cannot make the load allocate or run what it asks for either: the zip
is read once (size-checked members, CRC-checked by ``zipfile``) and SB3 loads those bytes;
entries SB3 never saves (``env``, ``device``, buffers) are refused; space shapes and
``policy_kwargs`` (``net_arch`` widths, ...) are bounded; the sizes prediction does not use
(``n_steps``, ``buffer_size``, ``n_envs``, seeds) are replaced by small constants; the loaded
weights must be finite. ``config.json`` and ``obs_normalization.json`` beside a model are
checked by :func:`check_config` and :func:`read_normalization`.
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from terrain_env.utils.limits import MAX_FRAME_SKIP, MAX_PARALLEL, MAX_SEED, MAX_STEPS

# pickled entries that prediction does not read: replaced by None
_UNUSED = ("_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer",
           "ep_success_buffer", "rollout_buffer_class", "replay_buffer_class", "action_noise")
_SCHEDULES = ("lr_schedule", "clip_range", "clip_range_vf")
# sizes and seeds of training, replaced where present: SB3 allocates buffers from them
_SMALL = {"n_envs": 1, "n_steps": 2, "batch_size": 2, "buffer_size": 2, "learning_starts": 0,
          "gradient_steps": 1, "n_epochs": 1, "seed": None, "learning_rate": 3e-4,
          "optimize_memory_usage": False, "replay_buffer_kwargs": {},
          "rollout_buffer_kwargs": {}, "tensorboard_log": None}
# what SB3 never saves (its _excluded_save_params): a file holding one was not written by it
_NEVER_SAVED = ("policy", "device", "env", "replay_buffer", "rollout_buffer",
                "_vec_normalize_env", "_logger", "_custom_logger")
_MEMBERS = ("data", "policy.pth", "policy.optimizer.pth", "pytorch_variables.pth",
            "actor.optimizer.pth", "critic.optimizer.pth", "ent_coef_optimizer.pth",
            "tensors.pth", "_stable_baselines3_version", "system_info.txt")
MAX_MEMBER_BYTES = 256 << 20  # one member of the zip, uncompressed
MAX_SPACE = 100_000  # values in an observation or action
MAX_LAYERS, MAX_UNITS = 16, 4096  # policy_kwargs net_arch
_POLICY_FLAGS = ("use_sde", "full_std", "use_expln", "squash_output", "ortho_init",
                 "share_features_extractor", "normalize_images")


def _array(text: str) -> np.ndarray:
    """A numpy repr as SB3 writes it ('[-1. -1.]', wrapped over lines) -> array."""
    if not isinstance(text, str) or "..." in text:
        raise ValueError(f"cannot read a summarised or missing array {str(text)[:40]!r}")
    return np.array(text.replace("[", " ").replace("]", " ").split(), float)


def _box(item: dict, path="model", what: str = "space"):
    from gymnasium import spaces

    if not isinstance(item, dict) or "gymnasium.spaces.box.Box" not in item.get(":type:", ""):
        found = item.get(":type:") if isinstance(item, dict) else item
        raise ValueError(f"{path}: only Box spaces can be loaded safely, {what} is {found!r:.80}")
    try:
        shape = item["_shape"]
        shape = tuple(json.loads(shape) if isinstance(shape, str) else shape)
        if not shape or not all(isinstance(d, int) and not isinstance(d, bool) and d >= 1
                                for d in shape) or math.prod(shape) > MAX_SPACE:
            raise ValueError(f"shape {shape!r:.60} must be positive whole numbers, at most "
                             f"{MAX_SPACE} values")
        low, high = _array(item["low"]), _array(item["high"])
        dtype = np.dtype(item["dtype"])
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: the saved {what} cannot be read safely ({e})") from None
    n = math.prod(shape)
    if low.size != n or high.size != n or dtype.kind != "f" or np.isnan(low).any() \
            or np.isnan(high).any():
        raise ValueError(f"{path}: {what} bounds do not match its shape {shape} and float dtype")
    return spaces.Box(low.reshape(shape).astype(dtype), high.reshape(shape).astype(dtype), shape,
                      dtype)


def saved_observation_shape(path: str | os.PathLike) -> tuple[int, ...]:
    """The observation shape a model was trained on, read from its zip (nothing unpickled)."""
    return _box(_read(path)[0]["observation_space"], path, "observation_space").shape


_POLICY_MODULES = {"ppo": "stable_baselines3.common.policies",
                   "sac": "stable_baselines3.sac.policies"}


def _algo(data: dict, path) -> str:
    """``"ppo"`` or ``"sac"``, from the module of the model's saved policy class."""
    cls = data.get("policy_class")
    module = cls.get("__module__", "") if isinstance(cls, dict) else ""
    for algo, m in _POLICY_MODULES.items():
        if module == m:
            return algo
    raise ValueError(f"{path} is not a PPO/SAC MlpPolicy model (policy from "
                     f"{module or 'unknown'})")


def _read(path: str | os.PathLike) -> tuple[dict, bytes]:
    """The zip's ``data`` JSON and the zip's bytes, read once with every member bounded."""
    try:
        raw = Path(path).read_bytes() if os.path.getsize(path) <= 4 * MAX_MEMBER_BYTES else None
        if raw is None:
            raise ValueError(f"larger than {4 * MAX_MEMBER_BYTES >> 20} MiB")
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            infos = z.infolist()
            extra = sorted(i.filename for i in infos if i.filename not in _MEMBERS)
            big = sorted(i.filename for i in infos if i.file_size > MAX_MEMBER_BYTES)
            if extra or big:
                raise ValueError(f"unexpected members {extra} or members over "
                                 f"{MAX_MEMBER_BYTES >> 20} MiB {big}")
            data = json.loads(z.read("data"))
            bad = z.testzip()  # CRC of every member: a flipped weight byte stops here
            if bad is not None:
                raise ValueError(f"member {bad!r} fails its CRC check (corrupt)")
    except (OSError, zipfile.BadZipFile, KeyError, ValueError, EOFError, zlib.error) as e:
        raise ValueError(f"{path} is not a readable stable-baselines3 model zip: {e}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: its 'data' entry is not a JSON object")
    return data, raw


def _check_policy_kwargs(kw, path) -> None:
    if not isinstance(kw, dict):
        raise ValueError(f"{path}: policy_kwargs must be a JSON object, got {kw!r:.80}")
    for key, value in kw.items():
        if key == "net_arch":
            layers = value if isinstance(value, list) else \
                [u for v in value.values() for u in (v if isinstance(v, list) else [None])] \
                if isinstance(value, dict) else [None]
            if len(layers) > 3 * MAX_LAYERS or not all(
                    isinstance(u, int) and not isinstance(u, bool) and 1 <= u <= MAX_UNITS
                    for u in layers):
                raise ValueError(f"{path}: policy_kwargs net_arch must be lists of at most "
                                 f"{MAX_LAYERS} layers of 1..{MAX_UNITS} units, got "
                                 f"{value!r:.80}")
        elif key in _POLICY_FLAGS:
            if not isinstance(value, bool):
                raise ValueError(f"{path}: policy_kwargs {key} must be true or false")
        elif key in ("log_std_init", "clip_mean"):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value) or abs(value) > 100:
                raise ValueError(f"{path}: policy_kwargs {key} must be a number in [-100, 100]")
        elif key == "n_critics":
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 10:
                raise ValueError(f"{path}: policy_kwargs n_critics must be in [1, 10]")
        else:
            raise ValueError(f"{path}: policy_kwargs {key!r} cannot be loaded safely; allowed: "
                             f"net_arch, {', '.join(_POLICY_FLAGS)}, log_std_init, clip_mean, "
                             f"n_critics")


def load_sb3(path: str | os.PathLike, algo: str | None = None):
    """``PPO.load`` / ``SAC.load`` of ``path`` on the CPU with every pickled entry replaced;
    ``algo`` None: the one the saved policy class belongs to."""
    from stable_baselines3 import PPO, SAC

    data, raw = _read(path)
    saved = _algo(data, path)
    algo = algo or saved
    if algo not in _POLICY_MODULES:
        raise ValueError(f"unknown algo {algo!r}; allowed: {list(_POLICY_MODULES)}")
    if saved != algo:
        raise ValueError(f"{path} is a {saved.upper()} model, not {algo.upper()}")
    odd = sorted(k for k in data if k in _NEVER_SAVED or k.startswith("__"))
    if odd:
        raise ValueError(f"{path} holds entries SB3 never saves {odd}: refusing it")
    _check_policy_kwargs(data.get("policy_kwargs", {}), path)
    cls = {"ppo": PPO, "sac": SAC}[algo]
    pickled = {k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v}
    objects: dict = {k: None for k in _UNUSED}
    # constants (prediction reads none of them; SB3 asserts clip ranges are positive)
    objects.update({k: 0.2 for k in _SCHEDULES if k in pickled})
    objects.update({k: v for k, v in _SMALL.items() if k in data})
    if "train_freq" in data:  # SAC's TrainFreq namedtuple
        objects["train_freq"] = (1, "step")
    objects["policy_class"] = cls.policy_aliases["MlpPolicy"]
    objects["observation_space"] = _box(data.get("observation_space"), path, "observation_space")
    objects["action_space"] = _box(data.get("action_space"), path, "action_space")
    left = sorted(pickled - set(objects))
    if left:
        raise ValueError(f"{path} stores pickled {left}; refusing to unpickle them (only "
                         "MlpPolicy models with plain policy_kwargs load safely)")
    try:
        model = cls.load(io.BytesIO(raw), device="cpu", custom_objects=objects)
    except (ValueError, TypeError, KeyError, RuntimeError, AssertionError, AttributeError,
            OSError, EOFError, zipfile.BadZipFile) as e:
        raise ValueError(f"{path}: stable-baselines3 cannot load it ({type(e).__name__}: "
                         f"{str(e)[:200]})") from None
    bad = [n for n, p in model.policy.named_parameters() if not bool(p.isfinite().all())]
    if bad:
        raise ValueError(f"{path}: policy weights {bad[:4]} hold NaN or inf")
    return model


# -- the files beside a model ------------------------------------------------------------------
def _whole(cfg: dict, key: str, low: int, high: int, path) -> None:
    v = cfg.get(key)
    if v is not None and (isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high):
        raise ValueError(f"{path}: {key} must be a whole number in [{low}, {high}], got {v!r:.40}")


def _strings(cfg: dict, key: str, path, limit: int = 1000) -> None:
    v = cfg.get(key)
    if v is not None and (not isinstance(v, list) or len(v) > limit
                          or not all(isinstance(s, str) and s for s in v)):
        raise ValueError(f"{path}: {key} must be a list of at most {limit} names, got {v!r:.80}")


def check_config(cfg, path, robots=("rover", "quadruped"), algos=("ppo", "sac")) -> dict:
    """``cfg`` (a model's ``config.json``) if every field the loaders use is of its type and in
    its bounds, else a ValueError naming the file, the field and what is allowed."""
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: expected a JSON object, got {type(cfg).__name__}")
    for key, allowed in (("robot", robots), ("algo", algos)):
        if key in cfg and cfg[key] not in allowed:
            raise ValueError(f"{path}: {key} {cfg[key]!r:.40} is not one of {list(allowed)}")
    for key, kind in (("normalize", bool), ("belief", str), ("belief_kwargs", dict),
                      ("env_kwargs", dict), ("algo_kwargs", dict), ("layout", (str, dict))):
        if cfg.get(key) is not None and not isinstance(cfg[key], kind):
            raise ValueError(f"{path}: {key} has the wrong type ({type(cfg[key]).__name__})")
    _whole(cfg, "steps", 1, MAX_STEPS, path)
    _whole(cfg, "seed", 0, MAX_SEED, path)
    _whole(cfg, "n_envs", 1, MAX_PARALLEL, path)
    _strings(cfg, "belief_classes", path)
    _strings(cfg, "obs_fields", path)
    env = cfg.get("env_kwargs") or {}
    _whole(env, "frame_skip", 1, MAX_FRAME_SKIP, f"{path}: env_kwargs")
    _whole(env, "max_episode_steps", 1, 10**7, f"{path}: env_kwargs")
    reserved = sorted({"belief", "belief_kwargs", "obs_fields", "layout"} & set(env))
    if reserved:
        raise ValueError(f"{path}: env_kwargs {reserved} are not env options")
    for key, v in env.items():
        if isinstance(v, float) and not math.isfinite(v) or isinstance(v, (list, dict)) \
                and len(json.dumps(v)) > 10_000:
            raise ValueError(f"{path}: env_kwargs {key} = {v!r:.40} is not a usable value")
    return cfg


def read_normalization(path: str | os.PathLike, shape: tuple[int, ...]):
    """``(mean, var, clip_obs, epsilon)`` of an ``obs_normalization.json`` for observations
    of ``shape``; ValueError naming the file for anything unusable."""
    try:
        stats = json.loads(Path(path).read_text())
        mean = np.asarray(stats["mean"], float)
        var = np.asarray(stats["var"], float)
        clip, eps = stats["clip_obs"], stats["epsilon"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{path} is not readable observation statistics ({type(e).__name__}: "
                         f"{e}); expected JSON with mean, var, clip_obs, epsilon") from None
    if mean.shape != tuple(shape) or var.shape != tuple(shape):
        raise ValueError(f"{path} holds statistics of shape {mean.shape}/{var.shape}; the model "
                         f"reads {tuple(shape)}")
    if not (np.isfinite(mean).all() and np.isfinite(var).all() and (var >= 0).all()):
        raise ValueError(f"{path}: mean and var must be finite and var >= 0")
    for name, v in (("clip_obs", clip), ("epsilon", eps)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < math.inf:
            raise ValueError(f"{path}: {name} must be a number > 0, got {v!r:.40}")
    return mean, var, float(clip), float(eps)
