"""policies.rl: SB3 PPO smoke runs with every belief mode; the saved model drives compare."""

from __future__ import annotations

import json

import numpy as np
import pytest

from classifiers import io
from classifiers.evaluate import train_on_dataset
from terrain_env.experiments.collect import collect

SHORT = {"kind": "stripes", "materials": ["concrete", "sand", "grass"], "length_m": 2.0,
         "shuffle": True}
FAST = {"n_steps": 256, "batch_size": 128, "n_epochs": 2}


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


@pytest.fixture(scope="module")
def model_path(tmp_path_factory) -> str:
    d = tmp_path_factory.mktemp("rl")
    collect("rover", SHORT, [1.0], 2, 10.0, d / "d.h5", seed=0, progress=False)
    clf, _ = train_on_dataset("sarcevic2023", d / "d.h5", 0.5,
                              {"hidden_sizes": (5,), "restarts": 1, "max_epochs": 20})
    io.save(clf, d / "m.safetensors")
    return str(d / "m.safetensors")


@pytest.mark.parametrize("belief", ["none", "uniform", "oracle", "classifier"])
def test_ppo_2000_steps_each_belief(belief: str, model_path: str, tmp_path) -> None:
    from policies.rl import load_policy, train

    src = model_path if belief == "classifier" else belief
    path = train("rover", src, 2000, seed=0, out=tmp_path, n_envs=2, layout=SHORT,
                 algo_kwargs=FAST, tensorboard=belief == "oracle", checkpoint_every=1024)
    assert path.is_file() and (tmp_path / "vecnormalize.pkl").is_file()
    assert any((tmp_path / "checkpoints").iterdir())
    if belief == "oracle":
        assert any((tmp_path / "tb").iterdir())
    from terrain_env.registration import make_rover

    env = make_rover(layout=SHORT, belief=src)
    policy = load_policy(path, env.observation_space)
    obs, _ = env.reset(seed=0)
    a = policy(obs)
    assert a.shape == (2,) and np.all(np.abs(a) <= 1)


def test_model_in_compare_and_shape_check(tmp_path) -> None:
    from policies.rl import load_policy, train
    from terrain_env.experiments.compare import compare
    from terrain_env.registration import make_rover

    path = train("rover", "oracle", 512, seed=1, out=tmp_path / "p", n_envs=2, layout=SHORT,
                 algo_kwargs=FAST, tensorboard=False)
    s = compare("rover", str(path), "oracle", [SHORT], 1, tmp_path / "c", max_steps=50,
                progress=False, plots=False)
    assert s[0]["n"] == 1 and np.isfinite(s[0]["return_mean"])
    with pytest.raises(ValueError, match="trained with another belief mode"):
        load_policy(path, make_rover(layout=SHORT, belief="none").observation_space)


def test_obs_fields_model_is_evaluated_with_its_fields(tmp_path) -> None:
    from policies.rl import model_config, train
    from terrain_env.experiments.compare import compare

    fields = ["speed_estimate", "lane_offset", "heading_error", "progress"]
    path = train("rover", "oracle", 256, seed=2, out=tmp_path / "p", n_envs=1, layout=SHORT,
                 algo_kwargs=FAST, tensorboard=False, obs_fields=fields)
    assert model_config(path)["obs_fields"] == fields
    from stable_baselines3 import PPO

    assert PPO.load(path).observation_space.shape == (4 + 3,)  # 4 fields + 3 materials
    s = compare("rover", str(path), "oracle", [SHORT], 1, tmp_path / "c", max_steps=30,
                progress=False, plots=False)  # builds its env with the model's fields
    assert s[0]["n"] == 1 and np.isfinite(s[0]["return_mean"])


def test_env_kwargs_are_saved_and_used_by_compare(tmp_path) -> None:
    from stable_baselines3 import PPO

    from policies.rl import model_config, train
    from terrain_env.experiments.compare import compare

    path = train("rover", "oracle", 256, seed=2, out=tmp_path / "p", n_envs=1, layout=SHORT,
                 algo_kwargs=FAST, tensorboard=False, env_kwargs={"action_mode": "speed"})
    assert model_config(path)["env_kwargs"] == {"action_mode": "speed"}
    assert PPO.load(path).action_space.shape == (1,)
    s = compare("rover", str(path), "oracle", [SHORT], 1, tmp_path / "c", max_steps=30,
                progress=False, plots=False)  # builds a speed-mode env for it
    assert s[0]["n"] == 1 and np.isfinite(s[0]["return_mean"])
    with pytest.raises(ValueError, match="own arguments"):
        train("rover", "oracle", 10, out=tmp_path / "q", env_kwargs={"obs_fields": ["x"]})


def test_ppo_is_deterministic_for_a_seed(tmp_path) -> None:
    from stable_baselines3 import PPO

    from policies.rl import train

    a = train("rover", "oracle", 256, seed=3, out=tmp_path / "a", n_envs=1, layout=SHORT,
              algo_kwargs=FAST, tensorboard=False)
    b = train("rover", "oracle", 256, seed=3, out=tmp_path / "b", n_envs=1, layout=SHORT,
              algo_kwargs=FAST, tensorboard=False)
    pa, pb = PPO.load(a).policy.state_dict(), PPO.load(b).policy.state_dict()
    assert all(np.array_equal(pa[k].numpy(), pb[k].numpy()) for k in pa)


def test_bad_rl_arguments(tmp_path) -> None:
    from policies.rl import train

    with pytest.raises(ValueError, match="unknown algo 'dqn'"):
        train("rover", "none", 10, out=tmp_path, algo="dqn")
    with pytest.raises(ValueError, match="unknown robot 'tank'"):
        train("tank", "none", 10, out=tmp_path)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_models_load_without_unpickling(algo: str, tmp_path, monkeypatch) -> None:
    """load_policy rebuilds what SB3 pickles (spaces, policy class, schedules) and reads the
    normalisation from JSON: it works with every unpickler disabled, and acts like SB3's load."""
    import pickle

    import cloudpickle
    from stable_baselines3 import PPO, SAC

    from policies.rl import load_policy, train
    from terrain_env.registration import make_rover

    kw = FAST if algo == "ppo" else {"learning_starts": 64, "buffer_size": 1000,
                                     "batch_size": 32}
    path = train("rover", "oracle", 200, seed=5, out=tmp_path / "p", algo=algo, n_envs=1,
                 layout=SHORT, algo_kwargs=kw, tensorboard=False)
    env = make_rover(layout=SHORT, belief="oracle")
    obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
    reference = (PPO if algo == "ppo" else SAC).load(path, device="cpu")
    stats = json.loads((tmp_path / "p" / "obs_normalization.json").read_text())
    normed = np.clip((obs - stats["mean"]) / np.sqrt(np.add(stats["var"], stats["epsilon"])),
                     -10, 10).astype(np.float32)

    def refuse(*a, **k):
        raise AssertionError("unpickled")

    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(cloudpickle, "loads", refuse)
    policy = load_policy(path, env.observation_space)
    for o, n in zip(obs, normed, strict=True):
        assert np.array_equal(policy(o), reference.predict(n, deterministic=True)[0])
    (tmp_path / "p" / "obs_normalization.json").unlink()
    with pytest.raises(ValueError, match="pickles are not loaded"):
        load_policy(path, env.observation_space)


def test_train_policy_cli_saves_env_and_algo_options(tmp_path) -> None:
    from policies.rl import model_config
    from terrain_env.cli import main

    main(["train-policy", "--robot", "rover", "--belief", "oracle", "--steps", "64",
          "--n-envs", "1", "--layout", "flat", "--action-mode", "speed", "--frame-skip", "16",
          "--use-sde", "--out", str(tmp_path)])
    cfg = model_config(tmp_path / "model.zip")
    assert cfg["env_kwargs"] == {"action_mode": "speed", "frame_skip": 16}
    assert cfg["algo_kwargs"]["use_sde"] is True


def test_belief_classes_are_lined_up_at_evaluation(model_path: str, tmp_path) -> None:
    """An oracle-trained agent evaluated with a classifier's belief (sorted classes, while the
    oracle follows the layout's order) reads each class where it was trained to."""
    from policies.rl import load_policy, model_config, train
    from terrain_env.registration import make_rover
    from terrain_env.wrappers import find_belief

    path = train("rover", "oracle", 256, seed=2, out=tmp_path / "p", n_envs=1, layout=SHORT,
                 algo_kwargs=FAST, tensorboard=False)
    assert model_config(path)["belief_classes"] == SHORT["materials"]  # concrete, sand, grass
    env = make_rover(layout=SHORT, belief="oracle", belief_kwargs={"classes": sorted(
        SHORT["materials"])})
    w = find_belief(env)
    sl = w.observation_structure["belief"]
    same_order = load_policy(path, env.observation_space)
    lined_up = load_policy(path, env.observation_space, w.belief_classes, sl)
    obs, _ = env.reset(seed=0)
    trained_view = obs.copy()
    trained_view[sl] = obs[sl][[0, 2, 1]]  # sorted (concrete, grass, sand) -> trained order
    assert np.array_equal(lined_up(obs), same_order(trained_view))
    with pytest.raises(ValueError, match="trained with belief classes"):
        load_policy(path, env.observation_space, ["concrete", "ice", "sand"], sl)


def test_trains_without_tensorboard(tmp_path, monkeypatch, capsys) -> None:
    """A plain install has no TensorBoard: training still runs, says so in one line, and
    every file it writes (model, stats, checkpoints) is complete with no temporaries left."""
    import sys

    import stable_baselines3.common.logger as sb3_logger
    import stable_baselines3.common.utils as sb3_utils

    from policies import rl

    monkeypatch.setitem(sys.modules, "tensorboard", None)  # `import tensorboard` fails
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)
    for module in (sb3_logger, sb3_utils):  # what SB3 sees without it
        monkeypatch.setattr(module, "SummaryWriter", None)
    with monkeypatch.context() as m, pytest.raises(ImportError, match="tensorboard"):
        m.setattr(rl, "tensorboard_available", lambda: True)  # the failure users saw
        rl.train("rover", "none", 64, out=tmp_path / "x", n_envs=1, layout=SHORT)
    capsys.readouterr()
    path = rl.train("rover", "none", 256, seed=0, out=tmp_path, n_envs=1, layout=SHORT,
                    algo_kwargs=FAST, checkpoint_every=128)
    err = capsys.readouterr().err.splitlines()
    assert err.count(rl.TENSORBOARD_MISSING) == 1 and "terrain-gym[rl]" in rl.TENSORBOARD_MISSING
    assert path.is_file() and not (tmp_path / "tb").exists()
    names = sorted(p.name for p in (tmp_path / "checkpoints").iterdir())
    assert names == ["ppo_128_steps.zip", "ppo_256_steps.zip", "ppo_vecnormalize_128_steps.pkl",
                     "ppo_vecnormalize_256_steps.pkl"]
    assert not [p for p in tmp_path.rglob(".*") if ".tmp" in p.name]
