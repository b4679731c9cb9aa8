"""Golden rollouts: fixed-seed episodes of both robots whose every output is recorded.

``python tests/golden_rollouts.py`` writes ``tests/data/golden_rollouts.npz``;
``tests/test_golden.py`` replays the same cases and asserts that observations, sensor streams,
rewards and infos are bit-identical. Re-record only when a behaviour change is intended, and
say so in the commit.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

import terrain_env  # noqa: F401  (registers the ids)

PATH = Path(__file__).parent / "data" / "golden_rollouts.npz"
VERSION_KEY = "meta/mujoco"  # physics differs between MuJoCo releases: a recording holds one
STEPS = 120

#: name -> (env id, gym.make kwargs, action mode)
CASES: dict[str, tuple[str, dict]] = {
    "rover_sarcevic_velocity": ("terrain_env/Rover-v0", {"layout": "sarcevic2023"}),
    "rover_mixed_speed_oracle": ("terrain_env/Rover-v0",
                                 {"layout": "mixed", "action_mode": "speed", "belief": "oracle"}),
    "rover_sarcevic_oracle": ("terrain_env/Rover-v0",
                              {"layout": "sarcevic2023", "belief": "oracle"}),
    "rover_mixed_wheels": ("terrain_env/Rover-v0", {"layout": "mixed", "action_mode": "wheels"}),
    "rover_sarcevic_no_variation": ("terrain_env/Rover-v0",
                                    {"layout": "sarcevic2023", "material_variation": 0.0}),
    "quadruped_fusion_no_variation": ("terrain_env/Quadruped-v0",
                                      {"layout": "fusion2025", "material_variation": 0.0}),
    "quadruped_fusion_gait": ("terrain_env/Quadruped-v0", {"layout": "fusion2025"}),
    "quadruped_fusion_gait_oracle": ("terrain_env/Quadruped-v0",
                                     {"layout": "fusion2025", "belief": "oracle"}),
    "quadruped_mixed_joints": ("terrain_env/Quadruped-v0",
                               {"layout": "mixed", "action_mode": "joints"}),
    "quadruped_mixed_gait_oracle": ("terrain_env/Quadruped-v0",
                                    {"layout": "mixed", "belief": "oracle"}),
}


def _action(space: gym.spaces.Box, t: int) -> np.ndarray:
    """A deterministic, smoothly varying action that exercises every action dimension."""
    n = space.shape[0]
    a = 0.4 + 0.3 * np.sin(0.05 * t + np.arange(n))
    if n >= 12:  # joint targets: small offsets around the stance
        a = 0.2 * np.sin(0.2 * t + np.arange(n))
    return a.astype(np.float32)


def _info_value(v):
    if v is None:
        return "None"
    if isinstance(v, str | bool):
        return str(v)
    if isinstance(v, tuple) and v and all(isinstance(x, str | None) for x in v):
        return "|".join(str(x) for x in v)
    return np.asarray(v)


def rollout(env_id: str, kwargs: dict, steps: int = STEPS) -> dict[str, np.ndarray]:
    """Every output of ``steps`` env steps from ``reset(seed=123)`` (reset again on an end)."""
    env = gym.make(env_id, **kwargs)
    out: dict[str, list] = {"obs": [], "reward": [], "terminated": [], "truncated": []}
    obs, info = env.reset(seed=123)
    infos = [info]
    out["obs"].append(obs)
    for t in range(steps):
        obs, r, term, trunc, info = env.step(_action(env.action_space, t))
        out["obs"].append(obs)
        out["reward"].append(r)
        out["terminated"].append(term)
        out["truncated"].append(trunc)
        infos.append(info)
        if term or trunc:
            obs, info = env.reset(seed=1000 + t)
            out["obs"].append(obs)
            infos.append(info)
    env.close()
    arrays = {k: np.asarray(v) for k, v in out.items()}
    keys = sorted({k for i in infos for k in i})
    for k in keys:
        vals = [_info_value(i.get(k, "absent")) for i in infos]
        if all(isinstance(v, str) for v in vals):
            arrays[f"info/{k}"] = np.asarray(vals)
        elif k == "sensors":
            arrays["info/sensors"] = np.concatenate(vals)
        else:
            vals = [np.full(1, np.nan) if isinstance(v, str) else np.atleast_1d(v) for v in vals]
            arrays[f"info/{k}"] = np.concatenate(vals)
    return arrays


def mujoco_version() -> str:
    import mujoco

    return mujoco.__version__


def record(path: Path = PATH) -> None:
    flat = {VERSION_KEY: np.asarray(mujoco_version())}
    for name, (env_id, kwargs) in CASES.items():
        for k, v in rollout(env_id, kwargs).items():
            flat[f"{name}/{k}"] = v
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, **flat)
    tmp.replace(path)
    print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB, {len(flat)} arrays)")


if __name__ == "__main__":
    record()
