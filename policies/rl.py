"""Train stable-baselines3 agents on the terrain envs with any belief mode, and load them back.

``train`` builds ``n_envs`` copies of the env (``gym.make(id, belief=...)``: each worker owns its
classifier), normalises observations and rewards with ``VecNormalize`` (the rover's raw
observation mixes m/s, rad and Nm; the stats are saved as ``vecnormalize.pkl`` next to the
model), logs to TensorBoard under ``out/tb`` when TensorBoard is installed (an optional extra,
``terrain-gym[rl]``: training does not need it) and checkpoints under ``out/checkpoints``. Every
file is written to a temporary name and renamed. The result ``out/model.zip`` is what
``terrain-env compare --controller out/model.zip`` loads: :func:`load_policy` re-applies the
saved normalisation to raw observations.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from terrain_env.registration import ROBOT_IDS
from terrain_env.utils.files import atomic_path, write_atomic
from terrain_env.utils.limits import MAX_PARALLEL, MAX_SEED, MAX_STEPS
from terrain_env.utils.outputs import Output, check_outputs

ENV_IDS = ROBOT_IDS


def _env_id(robot: str) -> str:
    """``module:id`` so that subprocess workers import (and register) the package first."""
    return f"terrain_env:{ENV_IDS[robot]}"
ALGOS = ("ppo", "sac")


def _env_kwargs(robot: str, belief: Any, layout: str | dict | None,
                belief_kwargs: dict | None, obs_fields: Sequence[str] | None = None,
                env_kwargs: dict | None = None) -> dict:
    kw: dict = {**(env_kwargs or {}), "belief": belief}
    if "frame_skip" in kw and "max_episode_steps" not in kw:  # the same seconds
        from terrain_env.registration import time_limit_steps

        kw["max_episode_steps"] = time_limit_steps(ENV_IDS[robot], kw["frame_skip"])
    if belief_kwargs:
        kw["belief_kwargs"] = belief_kwargs
    if obs_fields is not None:
        kw["obs_fields"] = list(obs_fields)
    if layout is not None:
        kw["layout"] = layout
    return kw


def make_vec(robot: str, belief: Any = "none", n_envs: int = 1, seed: int = 0,
             layout: str | dict | None = None, belief_kwargs: dict | None = None,
             subprocess: bool = False, obs_fields: Sequence[str] | None = None,
             env_kwargs: dict | None = None):
    """SB3 vector env of ``robot`` with the belief (and ``obs_fields``) applied inside each
    worker; ``env_kwargs`` go to the robot env (e.g. ``{"action_mode": "speed"}``)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import terrain_env  # noqa: F401  (registers the ids)

    if robot not in ENV_IDS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {list(ENV_IDS)}")
    return make_vec_env(_env_id(robot), n_envs=n_envs, seed=seed,
                        env_kwargs=_env_kwargs(robot, belief, layout, belief_kwargs,
                                               obs_fields, env_kwargs),
                        vec_env_cls=SubprocVecEnv if subprocess else DummyVecEnv)


TENSORBOARD_MISSING = ("TensorBoard is not installed: training without TensorBoard logs "
                       "(pip install 'terrain-gym[rl]' adds it)")


def tensorboard_available() -> bool:
    """Whether SB3 can log to TensorBoard: it raises ImportError for ``tensorboard_log``
    when torch's ``SummaryWriter`` does not import."""
    try:
        from torch.utils.tensorboard import SummaryWriter  # noqa: F401
    except ImportError:
        return False
    return True


NORMALIZATION_FILE = "obs_normalization.json"
#: keys every file of that name written by :func:`train` holds
CONFIG_KEYS = ("robot", "belief", "algo", "normalize")
NORMALIZATION_KEYS = ("mean", "var", "clip_obs", "epsilon")


def policy_paths(out: str | os.PathLike, belief: Any = "none", normalize: bool = True,
                 role: str = "out") -> tuple[list[Output], dict[str, Any]]:
    """What :func:`train` writes (the folder, then the files with fixed names in it) and
    reads (a classifier belief), for ``terrain_env.utils.outputs.check_outputs``."""
    from terrain_env.wrappers.belief import SOURCES

    out = Path(out)
    where = f"written by train-policy in {role}"
    files = [Output(out / "model.zip", "zip", where, named=False),
             Output(out / "config.json", "json", where, named=False, keys=CONFIG_KEYS),
             Output(out / "checkpoints", "folder", where, named=False)]
    if normalize:
        files += [Output(out / "vecnormalize.pkl", "pickle", where, named=False),
                  Output(out / NORMALIZATION_FILE, "json", where, named=False,
                         keys=NORMALIZATION_KEYS)]
    inputs = {"belief": os.fspath(belief)} if isinstance(belief, (str, os.PathLike)) and \
        os.fspath(belief) not in SOURCES else {}
    return [Output(out, "folder", role), *files], inputs


def train(robot: str, belief: Any = "none", steps: int = 100_000, seed: int = 0,
          out: str | os.PathLike = "runs/policy", algo: str = "ppo", n_envs: int = 4,
          layout: str | dict | None = None, belief_kwargs: dict | None = None,
          normalize: bool = True, checkpoint_every: int = 50_000, subprocess: bool = False,
          algo_kwargs: dict | None = None, tensorboard: bool = True, verbose: int = 0,
          torch_threads: int | None = 1, obs_fields: Sequence[str] | None = None,
          env_kwargs: dict | None = None, force: bool = False) -> Path:
    """Train ``algo`` for ``steps`` env steps; returns the path of the saved model.

    ``tensorboard=True`` logs to TensorBoard under ``out/tb`` when it is installed; when it is
    not, one line on stderr says so and training goes on without it.

    ``torch_threads=1`` by default: for these small MLPs extra threads cost more than they give.
    ``obs_fields``: keep only these fields of the env's observation (``ObservationFields``; the
    belief is appended after them); saved in ``config.json``, so ``compare`` builds its envs
    the same way. ``env_kwargs`` (e.g. ``{"action_mode": "speed"}``) go to the robot env and
    are saved there too. ``out`` is checked before the envs are built
    (``terrain_env.utils.outputs``; ``force`` writes over files of another kind or not
    written by this function).
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    from policies.checkpoints import AtomicCheckpointCallback

    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; allowed: {list(ALGOS)}")
    if algo == "sac" and robot != "rover":
        raise ValueError(f"SAC is set up for the rover only, got robot {robot!r}")
    for name, value, low, high in (("steps", steps, 1, MAX_STEPS), ("seed", seed, 0, MAX_SEED),
                                   ("n_envs", n_envs, 1, MAX_PARALLEL)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or \
                not low <= value <= high:
            raise ValueError(f"{name} must be a whole number in [{low}, {high}], got {value!r}")
    check_outputs(*policy_paths(out, belief, normalize), force, "force=True")
    if torch_threads is not None:
        torch.set_num_threads(int(torch_threads))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    reserved = {"belief", "belief_kwargs", "obs_fields", "layout"} & set(env_kwargs or {})
    if reserved:
        raise ValueError(f"env_kwargs {sorted(reserved)} have their own arguments of train()")
    venv = make_vec(robot, belief, n_envs, seed, layout, belief_kwargs, subprocess, obs_fields,
                    env_kwargs)
    if normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0)
    if tensorboard and not tensorboard_available():
        print(TENSORBOARD_MISSING, file=sys.stderr)
        tensorboard = False
    kw: dict = {"seed": seed, "verbose": verbose, "device": "cpu",
                "tensorboard_log": str(out / "tb") if tensorboard else None}
    if algo == "ppo":
        kw.update(n_steps=max(64, 1024 // n_envs), batch_size=64, gae_lambda=0.95,
                  gamma=0.99, ent_coef=0.0)
    kw.update(algo_kwargs or {})
    model = (PPO if algo == "ppo" else SAC)("MlpPolicy", venv, **kw)
    callbacks = [AtomicCheckpointCallback(max(checkpoint_every // n_envs, 1),
                                          str(out / "checkpoints"), name_prefix=algo,
                                          save_vecnormalize=normalize)]
    model.learn(total_timesteps=int(steps), callback=callbacks,
                tb_log_name=f"{algo}_{belief if isinstance(belief, str) else 'classifier'}")
    path = out / "model.zip"
    with atomic_path(path) as tmp:
        model.save(tmp)
    if normalize:
        with atomic_path(out / "vecnormalize.pkl") as tmp:  # SB3's format, to resume training
            venv.save(tmp)
        save_normalization(venv, out)
    config = {"robot": robot, "belief": belief if isinstance(belief, str) else repr(belief),
              "belief_classes": _belief_classes(robot, belief, layout, belief_kwargs,
                                                obs_fields, env_kwargs),
              "belief_kwargs": belief_kwargs or {}, "steps": int(steps), "seed": seed,
              "algo": algo, "n_envs": n_envs, "layout": layout, "normalize": normalize,
              "obs_fields": None if obs_fields is None else list(obs_fields),
              "env_kwargs": dict(env_kwargs or {}), "algo_kwargs": {**kw, **(algo_kwargs or {})}}
    write_atomic(out / "config.json", json.dumps(config, indent=1, default=str))
    venv.close()
    return path


def save_normalization(vec_normalize, directory: str | os.PathLike) -> Path:
    """Write a ``VecNormalize``'s observation statistics as JSON (what :func:`load_policy`
    reads: no pickle, so a model folder from someone else cannot run code when loaded)."""
    rms = vec_normalize.obs_rms
    stats = {"mean": np.asarray(rms.mean, float).tolist(),
             "var": np.asarray(rms.var, float).tolist(),
             "clip_obs": float(vec_normalize.clip_obs), "epsilon": float(vec_normalize.epsilon)}
    path = Path(directory) / NORMALIZATION_FILE
    write_atomic(path, json.dumps(stats))
    return path


def _belief_classes(robot: str, belief: Any, layout, belief_kwargs, obs_fields,
                    env_kwargs) -> list[str]:
    """The names of the belief entries the agent saw, in order (saved so that an evaluation
    with another source, e.g. a classifier after oracle training, can line them up)."""
    import gymnasium as gym

    from terrain_env.wrappers.belief import find_belief

    kw = _env_kwargs(robot, belief, layout, belief_kwargs, obs_fields, env_kwargs)
    kw.pop("max_episode_steps", None)
    env = gym.make(ENV_IDS[robot], **kw)
    wrapper = find_belief(env)
    classes = list(wrapper.belief_classes) if wrapper is not None else []
    env.close()
    return classes


def _belief_permutation(path, trained: Sequence[str] | None,
                        given: Sequence[str] | None) -> np.ndarray | None:
    """Index that reorders the env's belief entries into the trained order (None: same)."""
    if not trained or given is None or list(given) == list(trained):
        return None
    if sorted(given) != sorted(trained):
        raise ValueError(f"model {path} was trained with belief classes {list(trained)}; the "
                         f"env's belief has {list(given)}")
    return np.array([list(given).index(c) for c in trained])


def model_config(path: str | os.PathLike) -> dict:
    """The ``config.json`` saved beside a model by :func:`train` (``{}`` if there is none),
    checked (``policies.safe_load.check_config``): a ValueError names the file and the field."""
    from policies.safe_load import check_config

    cfg = Path(path).parent / "config.json"
    if not cfg.is_file():
        return {}
    try:
        data = json.loads(cfg.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{cfg} is not readable JSON ({e})") from None
    return check_config(data, cfg, tuple(ENV_IDS), ALGOS)


def load_policy(path: str | os.PathLike, observation_space=None,
                belief_classes: Sequence[str] | None = None,
                belief_slice: slice | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """Deterministic ``obs -> action`` of a saved model, with its ``obs_normalization.json``
    if any (``vecnormalize.pkl`` is never unpickled: :func:`save_normalization` converts one
    you trust).

    ``observation_space`` (the env's) is checked against the model's, so a model trained
    blind cannot silently read a belief it never saw (or the reverse). ``belief_classes`` and
    ``belief_slice`` (the env's ``TerrainBelief.belief_classes`` and
    ``observation_structure["belief"]``) are lined up with the classes the model was trained
    on: the same names in another order are permuted (an oracle over the layout's order, a
    classifier over its sorted classes), other names raise. A ``config.json`` saying
    ``normalize: true`` needs its ``obs_normalization.json``: without it the policy would read
    raw observations it never saw.
    """
    from policies.safe_load import load_sb3, read_normalization, saved_observation_shape

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no model file at {path}")
    shape = saved_observation_shape(path)
    if observation_space is not None and shape != observation_space.shape:
        raise ValueError(f"model {path} reads observations of shape {shape}; the env gives "
                         f"{observation_space.shape} (trained with another belief mode?)")
    cfg = model_config(path)
    model = load_sb3(path, cfg.get("algo"))
    perm = _belief_permutation(path, cfg.get("belief_classes"), belief_classes)
    norm = path.parent / NORMALIZATION_FILE
    mean = var = None
    clip, eps = 10.0, 1e-8
    if norm.is_file():
        if cfg.get("normalize") is False:
            raise ValueError(f"{path.parent}/config.json says normalize: false but "
                             f"{NORMALIZATION_FILE} is there: which one is wrong?")
        mean, var, clip, eps = read_normalization(norm, model.observation_space.shape)
    elif (path.parent / "vecnormalize.pkl").exists():
        raise ValueError(f"{path.parent} has vecnormalize.pkl but no {NORMALIZATION_FILE}: "
                         "pickles are not loaded (they can run code). If you trust it, convert "
                         "it once: policies.rl.save_normalization(VecNormalize.load(pkl, venv), "
                         "folder)")
    elif cfg.get("normalize"):
        raise ValueError(f"{path.parent}/config.json says normalize: true but {norm} is "
                         f"missing: the policy would read raw observations it was not trained "
                         f"on")

    def policy(obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, np.float32)
        if perm is not None:
            o = o.copy()
            o[..., belief_slice] = o[..., belief_slice][..., perm]
        if mean is not None:
            o = np.clip((o - mean) / np.sqrt(var + eps), -clip, clip).astype(np.float32)
        action, _ = model.predict(o, deterministic=True)
        return action

    return policy
