"""Train stable-baselines3 agents on the terrain envs with any belief mode, and load them back.

``train`` builds ``n_envs`` copies of the env (``gym.make(id, belief=...)``: each worker owns its
classifier), normalises observations and rewards with ``VecNormalize`` (the rover's raw
observation mixes m/s, rad and Nm; the stats are saved as ``vecnormalize.pkl`` next to the
model), logs to TensorBoard under ``out/tb`` and checkpoints under ``out/checkpoints``. The
result ``out/model.zip`` is what ``terrain-env compare --controller out/model.zip`` loads:
:func:`load_policy` re-applies the saved normalisation to raw observations.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ENV_IDS = {"rover": "terrain_env/Rover-v0", "quadruped": "terrain_env/Quadruped-v0"}


def _env_id(robot: str) -> str:
    """``module:id`` so that subprocess workers import (and register) the package first."""
    return f"terrain_env:{ENV_IDS[robot]}"
ALGOS = ("ppo", "sac")


def _env_kwargs(robot: str, belief: Any, layout: str | dict | None,
                belief_kwargs: dict | None, obs_fields: Sequence[str] | None = None) -> dict:
    kw: dict = {"belief": belief}
    if belief_kwargs:
        kw["belief_kwargs"] = belief_kwargs
    if obs_fields is not None:
        kw["obs_fields"] = list(obs_fields)
    if layout is not None:
        kw["layout"] = layout
    return kw


def make_vec(robot: str, belief: Any = "none", n_envs: int = 1, seed: int = 0,
             layout: str | dict | None = None, belief_kwargs: dict | None = None,
             subprocess: bool = False, obs_fields: Sequence[str] | None = None):
    """SB3 vector env of ``robot`` with the belief (and ``obs_fields``) applied inside each
    worker."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import terrain_env  # noqa: F401  (registers the ids)

    if robot not in ENV_IDS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {list(ENV_IDS)}")
    return make_vec_env(_env_id(robot), n_envs=n_envs, seed=seed,
                        env_kwargs=_env_kwargs(robot, belief, layout, belief_kwargs,
                                               obs_fields),
                        vec_env_cls=SubprocVecEnv if subprocess else DummyVecEnv)


def train(robot: str, belief: Any = "none", steps: int = 100_000, seed: int = 0,
          out: str | os.PathLike = "runs/policy", algo: str = "ppo", n_envs: int = 4,
          layout: str | dict | None = None, belief_kwargs: dict | None = None,
          normalize: bool = True, checkpoint_every: int = 50_000, subprocess: bool = False,
          algo_kwargs: dict | None = None, tensorboard: bool = True, verbose: int = 0,
          torch_threads: int | None = 1, obs_fields: Sequence[str] | None = None) -> Path:
    """Train ``algo`` for ``steps`` env steps; returns the path of the saved model.

    ``torch_threads=1`` by default: for these small MLPs extra threads cost more than they give.
    ``obs_fields``: keep only these fields of the env's observation (``ObservationFields``; the
    belief is appended after them); saved in ``config.json``, so ``compare`` builds its envs
    the same way.
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from terrain_env.experiments.files import write_atomic

    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; allowed: {list(ALGOS)}")
    if algo == "sac" and robot != "rover":
        raise ValueError(f"SAC is set up for the rover only, got robot {robot!r}")
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps!r}")
    if torch_threads is not None:
        torch.set_num_threads(int(torch_threads))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    venv = make_vec(robot, belief, n_envs, seed, layout, belief_kwargs, subprocess, obs_fields)
    if normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0)
    kw: dict = {"seed": seed, "verbose": verbose, "device": "cpu",
                "tensorboard_log": str(out / "tb") if tensorboard else None}
    if algo == "ppo":
        kw.update(n_steps=max(64, 1024 // n_envs), batch_size=64, gae_lambda=0.95,
                  gamma=0.99, ent_coef=0.0)
    kw.update(algo_kwargs or {})
    model = (PPO if algo == "ppo" else SAC)("MlpPolicy", venv, **kw)
    callbacks = [CheckpointCallback(max(checkpoint_every // n_envs, 1), str(out / "checkpoints"),
                                    name_prefix=algo, save_vecnormalize=normalize)]
    model.learn(total_timesteps=int(steps), callback=callbacks,
                tb_log_name=f"{algo}_{belief if isinstance(belief, str) else 'classifier'}")
    path = out / "model.zip"
    model.save(path)
    if normalize:
        venv.save(str(out / "vecnormalize.pkl"))
    config = {"robot": robot, "belief": belief if isinstance(belief, str) else repr(belief),
              "belief_kwargs": belief_kwargs or {}, "steps": int(steps), "seed": seed,
              "algo": algo, "n_envs": n_envs, "layout": layout, "normalize": normalize,
              "obs_fields": None if obs_fields is None else list(obs_fields)}
    write_atomic(out / "config.json", json.dumps(config, indent=1, default=str))
    venv.close()
    return path


def model_config(path: str | os.PathLike) -> dict:
    """The ``config.json`` saved beside a model by :func:`train` (``{}`` if there is none)."""
    cfg = Path(path).parent / "config.json"
    return json.loads(cfg.read_text()) if cfg.is_file() else {}


def load_policy(path: str | os.PathLike, observation_space=None) -> Callable[[np.ndarray],
                                                                              np.ndarray]:
    """Deterministic ``obs -> action`` of a saved model, with its ``vecnormalize.pkl`` if any.

    ``observation_space`` (the env's) is checked against the model's, so a model trained
    blind cannot silently read a belief it never saw (or the reverse).
    """
    import pickle

    from stable_baselines3 import PPO, SAC

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no model file at {path}")
    cfg = model_config(path)
    algo = cfg.get("algo", "ppo") if cfg else None
    classes = {"ppo": [PPO], "sac": [SAC], None: [PPO, SAC]}[algo]
    model, err = None, None
    for cls in classes:
        try:
            model = cls.load(path, device="cpu")
            break
        except Exception as e:  # noqa: BLE001 (try the other algorithm)
            err = e
    if model is None:
        raise ValueError(f"{path} is not a PPO/SAC model: {err}")
    if observation_space is not None and model.observation_space.shape != \
            observation_space.shape:
        raise ValueError(f"model {path} reads observations of shape "
                         f"{model.observation_space.shape}; the env gives "
                         f"{observation_space.shape} (trained with another belief mode?)")
    norm = path.parent / "vecnormalize.pkl"
    mean = var = None
    clip, eps = 10.0, 1e-8
    if norm.exists():
        with open(norm, "rb") as f:
            vn = pickle.load(f)
        mean, var, clip, eps = vn.obs_rms.mean, vn.obs_rms.var, vn.clip_obs, vn.epsilon

    def policy(obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, np.float32)
        if mean is not None:
            o = np.clip((o - mean) / np.sqrt(var + eps), -clip, clip).astype(np.float32)
        action, _ = model.predict(o, deterministic=True)
        return action

    return policy
