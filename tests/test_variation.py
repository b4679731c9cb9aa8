"""Run-to-run variability (``material_variation``): on by default, off bit for bit with 0,
deterministic under a seed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import terrain_env  # noqa: F401  (registers the envs)
from terrain_env.envs.variation import (
    ACC_BIAS,
    DEFAULT_VARIATION,
    IMPACT_RANGE,
    MAX_VARIATION,
    MISALIGN_DEG,
    PAYLOAD_FRACTION,
)
from terrain_env.sensors.noise import NOISE_PRESETS

ROVER, QUAD = "terrain_env/Rover-v0", "terrain_env/Quadruped-v0"


def _rollout(env_id: str, n: int = 30, seed: int = 3, **kwargs) -> np.ndarray:
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    rng = np.random.default_rng(0)
    for _ in range(n):
        obs, reward, _, _, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        rows += [obs, np.array([reward]), info["sensors"].ravel()]
    env.close()
    return np.concatenate([np.ravel(r).astype(np.float64) for r in rows])


def _varied(env_id: str, seed: int, layout: str = "mixed", **kwargs):
    env = gym.make(env_id, layout=layout, material_variation=1.0, **kwargs).unwrapped
    env.reset(seed=seed)
    return env


def _signature(env) -> np.ndarray:
    """One reset's draws as one vector, read back from the model and the noise where the env
    applied them."""
    s = env.variation_draw
    mats = [v for m in s.materials for v in (*m.friction, *m.solref, *m.solimp,
                                             m.roughness_rms_m)]
    site, body = env._variation_targets()
    return np.concatenate([mats, s.imu_quat, s.acc_bias, s.gyro_bias, [s.payload_fraction],
                           env.model.site_quat[site], [env.model.body_mass[body]]])


@pytest.mark.parametrize("env_id", [ROVER, QUAD])
def test_the_default_is_the_realistic_variation_and_zero_turns_it_off(env_id):
    assert DEFAULT_VARIATION == 1.0
    a = _rollout(env_id)
    b = _rollout(env_id, material_variation=DEFAULT_VARIATION)
    assert a.tobytes() == b.tobytes()
    off = gym.make(env_id, material_variation=0).unwrapped
    off.reset(seed=3)
    assert off.variation_draw is None
    assert a.tobytes() != _rollout(env_id, material_variation=0.0).tobytes()
    # off: every reset drives the catalogue's materials
    for m in off.arena.materials:
        from terrain_env.terrain.materials import get_material

        assert m == get_material(m.name)


@pytest.mark.parametrize("env_id", [ROVER, QUAD])
def test_variation_is_seeded(env_id):
    a, b, c = (_signature(_varied(env_id, s)) for s in (5, 5, 6))
    assert a.tobytes() == b.tobytes()
    assert not np.allclose(a, c)
    one, two = _rollout(env_id, material_variation=1.0), _rollout(env_id, material_variation=1.0)
    assert one.tobytes() == two.tobytes()
    assert one.tobytes() != _rollout(env_id, material_variation=0.5).tobytes()


def test_draws_within_ranges_and_applied():
    base = gym.make(ROVER, layout="mixed", material_variation=0.0).unwrapped
    base.reset(seed=5)
    env = _varied(ROVER, 5)
    s = env.variation_draw
    site, body = env._variation_targets()
    # payload on the chassis, inside 0-20 % of the robot's mass; the wheel load follows it
    robot = float(base.model.body_subtreemass[body])
    added = float(env.model.body_mass[body] - base.model.body_mass[body])
    assert 0 < added <= PAYLOAD_FRACTION * robot + 1e-9
    assert np.isclose(added, s.payload_fraction * robot)
    assert np.isclose(env._wheel_load, (robot + added) * 9.81 / 4)
    # mounting rotation within 2 degrees per axis (so at most 2 sqrt(3) degrees overall)
    angle = 2 * np.degrees(np.arccos(min(1.0, abs(s.imu_quat[0]))))
    assert 0 < angle <= MISALIGN_DEG * np.sqrt(3) + 1e-9
    assert not np.allclose(env.model.site_quat[site], base.model.site_quat[site])
    assert np.all(np.abs(s.acc_bias) <= ACC_BIAS)
    # the materials differ from the catalogue's but keep their names and labels
    for m, ref in zip(s.materials, base.arena.materials, strict=True):
        assert m.name == ref.name and m.labels is ref.labels
        assert m.friction != ref.friction and m.solref[0] >= min(ref.solref[0], 0.012)
        ratio = m.impact_excitation / ref.impact_excitation
        assert ratio != 1.0 and 1 / (1 + IMPACT_RANGE) - 1e-9 <= ratio <= 1 + IMPACT_RANGE + 1e-9
    assert env.arena.rolling_table[:-1].tolist() == [m.friction[2] for m in s.materials]


def test_bias_joins_the_noise():
    env = gym.make(ROVER, material_variation=1.0).unwrapped
    env.reset(seed=8)
    ch, noise, s = env.stream.channels, env.stream.noise, env.variation_draw
    for prefix, bias, std in (("acc", s.acc_bias, NOISE_PRESETS["acc"].bias_std),
                              ("gyro", s.gyro_bias, NOISE_PRESETS["gyro"].bias_std)):
        cols = [ch.index(f"{prefix}_{a}") for a in "xyz"]
        # what is left after the drawn bias is the episode bias (std ``bias_std``)
        assert np.all(np.abs(noise.bias[cols] - bias) < 6 * std), prefix
        assert np.all(bias != 0)
    quiet = gym.make(ROVER, material_variation=1.0, sensor_noise=False).unwrapped
    quiet.reset(seed=8)
    assert quiet.stream.noise is None


@pytest.mark.parametrize("env_id", [ROVER, QUAD])
@pytest.mark.parametrize("layout", ["sarcevic2023", "mixed"])
def test_steps_without_physics_errors(env_id, layout):
    env = gym.make(env_id, layout=layout, material_variation=1.0)
    for seed in (0, 1):
        env.reset(seed=seed)
        for _ in range(200):
            _, _, terminated, truncated, info = env.step(np.full(env.action_space.shape, 0.3))
            assert not info["physics_error"], (layout, seed)
            if terminated or truncated:
                break


@pytest.mark.parametrize("bad", [-0.1, MAX_VARIATION + 1, float("nan"), "1"])
def test_bad_variation_is_refused(bad):
    with pytest.raises(ValueError, match="material_variation"):
        gym.make(ROVER, material_variation=bad)
