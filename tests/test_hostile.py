"""Issue 16, classes 2 and 3: corrupt or hand-edited datasets, classifier files and SB3 model
folders, built here in ``tmp_path``, are refused at load with the file named, and nothing in
them is unpickled. Each case edits one thing of a good file (the good file loads)."""

from __future__ import annotations

import json
import re
import shutil
import warnings
import zipfile
from pathlib import Path

import h5py
import numpy as np
import pytest
from safetensors import safe_open
from safetensors.numpy import save_file

import classifiers
from classifiers import io
from classifiers.data import load_dataset, write_dataset

pytestmark = [pytest.mark.reliability, pytest.mark.usefixtures("one_torch_thread")]

CHANNELS = ["acc_x", "acc_y", "acc_z", "gyro_z"]
CLASSES = ["concrete", "grass", "sand"]


def _refused(load, path: Path, *match: str, named: Path | None = None):
    """``load(path)`` raises a ValueError naming ``named`` (default: ``path``) and matching."""
    with pytest.raises(ValueError) as info:
        load(path)
    text = str(info.value)
    assert str(named or path) in text, text
    for m in match:
        assert re.search(m, text), (m, text)
    return text


# -- datasets ----------------------------------------------------------------------------------
def _runs(n: int = 3, T: int = 200) -> list[dict]:
    rng = np.random.default_rng(0)
    return [{"sensors": rng.normal(size=(T, 4)).astype(np.float32),
             "terrain": np.repeat([0, 1, 2, 1], T // 4), "labels": np.zeros((T, 4), np.float32),
             "attrs": {"run_id": i, "speed": 1.0}} for i in range(n)]


@pytest.fixture
def dataset(tmp_path) -> Path:
    path = tmp_path / "d.h5"
    write_dataset(path, _runs(), {"sample_rate_hz": 100.0, "channels": CHANNELS,
                                  "classes": CLASSES})
    load_dataset(path)  # the good file loads
    return path


def _meta(f, **change) -> None:
    meta = json.loads(f.attrs["meta"])
    meta.update(change)
    f.attrs["meta"] = json.dumps(meta)


def _replace(f, name: str, data) -> None:
    del f[name]
    f[name] = data


DATASET_EDITS = {
    "terrain -1": (lambda f: _replace(f, "runs/1/terrain", np.full(200, -1, np.int32)),
                   r"run 1: terrain indices must be in \[0, 3\).*\[-1\]"),
    "terrain 7": (lambda f: _replace(f, "runs/2/terrain", np.full(200, 7, np.int32)),
                  r"run 2: terrain indices"),
    "terrain floats": (lambda f: _replace(f, "runs/0/terrain", np.zeros(200)),
                       r"run 0: terrain must be .*integer"),
    "terrain too short": (lambda f: _replace(f, "runs/0/terrain", np.zeros(10, np.int32)),
                          r"run 0: 'terrain' must be a dataset of T=200"),
    "channels shorter": (lambda f: _meta(f, channels=CHANNELS[:3]),
                         r"sensors must be \[T <= \d+, 3\].*got \(200, 4\)"),
    "channels longer": (lambda f: _meta(f, channels=[*CHANNELS, "mag_x"]), r"run 0: sensors"),
    "channels repeated": (lambda f: _meta(f, channels=["acc_x"] * 4), r"'channels' must be"),
    "no classes": (lambda f: _meta(f, classes=[]), r"'classes' must be a non-empty"),
    "rate text": (lambda f: _meta(f, sample_rate_hz="fast"), r"sample_rate_hz' must be"),
    "rate negative": (lambda f: _meta(f, sample_rate_hz=-100), r"sample_rate_hz' must be"),
    "meta missing": (lambda f: f.attrs.__delitem__("meta"), r"'meta' attribute is missing"),
    "meta not JSON": (lambda f: f.attrs.__setitem__("meta", "{bad"), r"'meta' .*not valid JSON"),
    "meta a list": (lambda f: f.attrs.__setitem__("meta", "[1]"), r"meta must be a JSON object"),
    "meta key": (lambda f: f.attrs.__setitem__("meta", json.dumps({"channels": CHANNELS})),
                 r"meta needs 'sample_rate_hz'"),
    "no runs group": (lambda f: f.__delitem__("runs"), r"'runs' group is missing"),
    "no runs": (lambda f: [f["runs"].__delitem__(k) for k in list(f["runs"])],
                r"at least one run"),
    "run name": (lambda f: f["runs"].move("1", "one"), r"run names must be 0, 1, ...*'one'"),
    "run not a group": (lambda f: (f["runs"].__delitem__("1"), f["runs"].create_dataset(
        "1", data=[1])), r"run 1 is not an HDF5 group"),
    "no sensors": (lambda f: f.__delitem__("runs/2/sensors"), r"run 2: the 'sensors' dataset"),
    "sensors NaN": (lambda f: f["runs/0/sensors"].__setitem__((5, 1), np.nan),
                    r"run 0: sensors hold NaN or inf \(first at sample 5, column 1\)"),
    "sensors text": (lambda f: _replace(f, "runs/0/sensors", np.full((200, 4), "x", "S1")),
                     r"run 0: sensors must be numbers"),
    "labels width": (lambda f: _replace(f, "runs/0/labels", np.zeros((200, 3))),
                     r"run 0: labels must be numbers \[T=200, 4\]"),
    "attrs missing": (lambda f: f["runs/1"].attrs.__delitem__("attrs"),
                      r"run 1: the 'attrs' attribute is missing"),
    "attrs not JSON": (lambda f: f["runs/1"].attrs.__setitem__("attrs", "{"),
                       r"run 1: the 'attrs' attribute is not valid JSON"),
    "speed text": (lambda f: f["runs/1"].attrs.__setitem__("attrs", '{"speed": "fast"}'),
                   r"run 1: attrs 'speed' must be a finite number"),
    "run ids shared": (lambda f: f["runs/2"].attrs.__setitem__("attrs", '{"run_id": 0}'),
                       r"runs 0 and 2 share run_id 0"),
    "format version": (lambda f: f.attrs.__setitem__("format_version", 9),
                       r"format version 9"),
    "format": (lambda f: f.attrs.__setitem__("format", "other"), r"not a terrain-gym dataset"),
}


@pytest.mark.parametrize("case", DATASET_EDITS)
def test_corrupt_dataset_is_refused(case: str, dataset: Path) -> None:
    edit, match = DATASET_EDITS[case]
    with h5py.File(dataset, "r+") as f:
        edit(f)
    _refused(load_dataset, dataset, match)


def test_corrupt_chunk_and_junk_are_refused(dataset: Path, tmp_path) -> None:
    with h5py.File(dataset, "r") as f:
        info = f["runs/1/sensors"].id.get_chunk_info(0)
    raw = bytearray(dataset.read_bytes())
    raw[info.byte_offset:info.byte_offset + 64] = b"\xff" * 64
    dataset.write_bytes(bytes(raw))
    _refused(load_dataset, dataset, r"run 1: cannot read 'sensors'")
    for name, data in (("empty.h5", b""), ("text.h5", b"not hdf5"),
                       ("cut.h5", raw[:len(raw) // 3])):
        (tmp_path / name).write_bytes(bytes(data))
        _refused(load_dataset, tmp_path / name, r"not a readable HDF5")


def test_write_refuses_what_load_refuses(tmp_path) -> None:
    meta = {"sample_rate_hz": 100.0, "channels": CHANNELS, "classes": CLASSES}
    bad = _runs(1)
    bad[0]["terrain"] = bad[0]["terrain"] - 1
    with pytest.raises(ValueError, match=r"x.h5: run 0: terrain indices"):
        write_dataset(tmp_path / "x.h5", bad, meta)
    with pytest.raises(ValueError, match=r"'channels' must be"):
        write_dataset(tmp_path / "x.h5", _runs(1), {**meta, "channels": "acc_x"})
    assert not (tmp_path / "x.h5").exists()


# -- classifier files --------------------------------------------------------------------------
def _fit(name: str, **extra):
    cls = classifiers.get_class(name)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(36, 20, 4)) + (np.arange(36) % 3)[:, None, None]
    y = np.array(CLASSES)[np.arange(36) % 3]
    params = {**getattr(cls, "test_params", {}), **extra}
    return classifiers.make(name, sample_rate_hz=50.0, channels=CHANNELS, **params).fit(X, y)


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("models")
    out = {}
    for name, extra in (("sarcevic2023", {}), ("cnn1d", {"input_channels": CHANNELS})):
        out[name] = d / f"{name}.safetensors"
        io.save(_fit(name, **extra), out[name])
    return out


def _parts(path: Path) -> tuple[dict, dict]:
    with safe_open(str(path), framework="numpy") as f:
        header = json.loads(f.metadata()["terrain_gym"])
        return header, {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118


def _rewrite(path: Path, header: dict, arrays: dict, checksum: str = "recompute") -> None:
    """``recompute``: a consistent file, as a hostile author would write; ``keep``: the old
    checksum (a corrupted file); ``drop``: no checksum and no manifest (an old file)."""
    header = dict(header)
    if checksum == "drop":
        header.pop("sha256", None)
        header.pop("tensors", None)
    elif checksum == "recompute":
        header["tensors"] = {k: [v.dtype.str, list(v.shape)] for k, v in arrays.items()}
        header["sha256"] = io._digest(header, arrays)
    save_file(arrays, str(path), metadata={"terrain_gym": json.dumps(header)})


def _variant(models, tmp_path, name: str, checksum: str, edit) -> Path:
    header, arrays = _parts(models[name])
    edit(header, arrays)
    path = tmp_path / f"{name}-edited.safetensors"
    _rewrite(path, header, arrays, checksum)
    return path


def _first_weight(arrays: dict) -> str:
    """The largest float tensor: a weight matrix every prediction reads."""
    return max((k for k, v in arrays.items() if v.dtype.kind == "f"
                and not k.startswith(("novelty_", "calibration_"))), key=lambda k: arrays[k].size)


MODEL_EDITS = {
    "tensor missing": (lambda h, a: a.pop(_first_weight(a)),
                       {"keep": r"tensors \['\w.*'\] are missing",
                        "recompute": r"does not (fit|run)", "drop": r"does not (fit|run)"}),
    "tensor shape": (lambda h, a: a.update({(k := _first_weight(a)): a[k][..., :1].copy()}),
                     {"keep": r"tensor '.*' is <f\d", "recompute": r"does not (fit|run)",
                      "drop": r"does not (fit|run)"}),
    "tensor NaN": (lambda h, a: a[_first_weight(a)].flat.__setitem__(0, np.nan),
                   {"keep": r"checksum mismatch", "recompute": r"holds NaN or inf",
                    "drop": r"holds NaN or inf"}),
    "classes empty": (lambda h, a: h["state"].update(classes_={"__str_array__": []}),
                      {"keep": r"checksum mismatch", "recompute": r"classes_ must be a non-empty",
                       "drop": r"classes_ must be a non-empty"}),
    "classes repeated": (lambda h, a: h["state"].update(
        classes_={"__str_array__": ["sand", "sand", "sand"]}),
        {"recompute": r"classes_ must be", "drop": r"classes_ must be"}),
    "window huge": (lambda h, a: h["state"].update(window_samples_=10**9),
                    {"keep": r"checksum mismatch", "recompute": r"window_samples_ must be",
                     "drop": r"window_samples_ must be"}),
    "window zero": (lambda h, a: h["state"].update(window_samples_=0),
                    {"recompute": r"window_samples_ must be"}),
    "window text": (lambda h, a: h["state"].update(window_samples_="20"),
                    {"recompute": r"window_samples_ must be"}),
    "rate zero": (lambda h, a: h["params"].update(sample_rate_hz=0),
                  {"recompute": r"sample_rate_hz must be"}),
    "channels empty": (lambda h, a: h["params"].update(channels=[]),
                       {"recompute": r"channels must be a non-empty"}),
    "channel index": (lambda h, a: a.update(channel_index_=np.array([0, 9], np.int64)),
                      {"recompute": r"channel_index_ must be indices"}),
    "unknown method": (lambda h, a: h.update(registry_name="nope"),
                       {"recompute": r"unknown classifier 'nope'"}),
    "unknown param": (lambda h, a: h["params"].update(colour="red"),
                      {"recompute": r"does not fit.*colour"}),
    "header types": (lambda h, a: h.update(params=[1]), {"recompute": r"'params' must be a dict"}),
}
# A consistently rewritten numpy weight of another shape can broadcast through the network and
# still give probabilities: only the class knows its shapes (its ``_validate_loaded`` hook);
# torch modules check them on load_state_dict, and a damaged file fails the manifest.
_UNSEEN: set[tuple[str, str, str]] = set()
CASES = [(case, name, how) for case, (_, how_match) in MODEL_EDITS.items()
         for how in how_match for name in ("sarcevic2023", "cnn1d")
         if (case, name, how) not in _UNSEEN]


@pytest.mark.parametrize(("case", "name", "checksum"), CASES,
                         ids=[f"{c}-{n}-{h}" for c, n, h in CASES])
def test_corrupt_model_is_refused(case, name, checksum, models, tmp_path) -> None:
    edit, matches = MODEL_EDITS[case]
    path = _variant(models, tmp_path, name, checksum, edit)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "drop": the no-checksum warning
        _refused(io.load, path, matches[checksum])


@pytest.mark.parametrize("name", ["sarcevic2023", "cnn1d"])
def test_flipped_bytes_and_truncation(name, models, tmp_path) -> None:
    raw = bytearray(models[name].read_bytes())
    header_end = 8 + int.from_bytes(raw[:8], "little")
    for k, offset in enumerate((header_end + 40, len(raw) - 3)):  # inside the weights
        flipped = bytearray(raw)
        flipped[offset] ^= 0x10
        path = tmp_path / f"flip{k}.safetensors"
        path.write_bytes(bytes(flipped))
        _refused(io.load, path, r"checksum mismatch")
    (tmp_path / "cut.safetensors").write_bytes(bytes(raw[:len(raw) // 2]))
    _refused(io.load, tmp_path / "cut.safetensors", r"not a terrain-gym model file")


def test_huge_layer_is_refused_without_allocating(models, tmp_path) -> None:
    """A consistent header asking for 1e9-channel convolutions: checked on torch's meta device
    against the saved tensors, so the refusal takes no memory."""
    path = _variant(models, tmp_path, "cnn1d", "recompute",
                    lambda h, a: h["params"].update(widths={"__tuple__": [10**9, 10**9]}))
    _refused(io.load, path, r"does not fit a CNN1DClassifier")


def test_old_file_without_checksum_loads_with_a_warning(models, tmp_path) -> None:
    path = _variant(models, tmp_path, "sarcevic2023", "drop", lambda h, a: None)
    with pytest.warns(UserWarning, match="has no checksum"):
        clf = io.load(path)
    good = io.load(models["sarcevic2023"])
    X = np.random.default_rng(1).normal(size=(3, 20, 4))
    np.testing.assert_array_equal(clf.predict_proba(X), good.predict_proba(X))


def test_foreign_files_are_refused(models, tmp_path) -> None:
    save_file({"w": np.zeros(2, np.float32)}, str(tmp_path / "other.safetensors"))
    _refused(io.load, tmp_path / "other.safetensors", r"not a terrain-gym model")
    (tmp_path / "x.safetensors").write_text("hello")
    _refused(io.load, tmp_path / "x.safetensors", r"unreadable safetensors")
    header, arrays = _parts(models["sarcevic2023"])
    save_file(arrays, str(tmp_path / "v.safetensors"),
              metadata={"terrain_gym": json.dumps({**header, "format_version": 7})})
    _refused(io.load, tmp_path / "v.safetensors", r"format version 7")


# -- SB3 model folders -------------------------------------------------------------------------
SHORT = {"kind": "stripes", "materials": ["concrete", "sand"], "length_m": 2.0}


@pytest.fixture(scope="module")
def agent(tmp_path_factory) -> Path:
    from policies.rl import train

    out = tmp_path_factory.mktemp("agent")
    train("rover", "oracle", 64, seed=0, out=out, n_envs=1, layout=SHORT, tensorboard=False,
          algo_kwargs={"n_steps": 64, "batch_size": 32, "n_epochs": 1})
    return out


@pytest.fixture
def folder(agent, tmp_path) -> Path:
    from policies.rl import load_policy

    shutil.copytree(agent, tmp_path / "a")
    load_policy(tmp_path / "a" / "model.zip")  # the good folder loads
    return tmp_path / "a"


def _load(path: Path):
    from policies.rl import load_policy

    return load_policy(path)


def _edit_json(path: Path, **change) -> None:
    cfg = json.loads(path.read_text())
    for key, value in change.items():
        if "." in key:
            outer, inner = key.split(".")
            cfg[outer][inner] = value
        else:
            cfg[key] = value
    path.write_text(json.dumps(cfg))


def _edit_zip(model: Path, edit=None, member: str = "data", replace: bytes | None = None):
    with zipfile.ZipFile(model) as z:
        members = {n: z.read(n) for n in z.namelist()}
    if edit is not None:
        data = json.loads(members["data"])
        edit(data)
        members["data"] = json.dumps(data).encode()
    if replace is not None:
        members[member] = replace
    with zipfile.ZipFile(model, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)


CONFIG_EDITS = {
    "frame_skip 1e6": ({"env_kwargs.frame_skip": 10**6}, r"frame_skip must be .* \[1, 400\]"),
    "frame_skip float": ({"env_kwargs.frame_skip": 8.5}, r"frame_skip must be a whole"),
    "frame_skip negative": ({"env_kwargs.frame_skip": -8}, r"frame_skip"),
    "n_envs 1e12": ({"n_envs": 10**12}, r"n_envs must be a whole number in \[1, 256\]"),
    "steps text": ({"steps": "many"}, r"steps must be"),
    "seed negative": ({"seed": -1}, r"seed must be"),
    "normalize text": ({"normalize": "yes"}, r"normalize has the wrong type"),
    "robot": ({"robot": "tank"}, r"robot 'tank' is not one of"),
    "algo": ({"algo": "dqn"}, r"algo 'dqn' is not one of"),
    "obs_fields": ({"obs_fields": [1, 2]}, r"obs_fields must be a list"),
    "belief_classes": ({"belief_classes": "sand"}, r"belief_classes must be a list"),
    "env_kwargs list": ({"env_kwargs": [1]}, r"env_kwargs has the wrong type"),
    "env_kwargs reserved": ({"env_kwargs.belief": "oracle"}, r"env_kwargs \['belief'\]"),
}


@pytest.mark.parametrize("case", CONFIG_EDITS)
def test_hostile_config_is_refused(case, folder) -> None:
    change, match = CONFIG_EDITS[case]
    _edit_json(folder / "config.json", **change)
    _refused(_load, folder / "model.zip", match, named=folder / "config.json")


def test_missing_or_bad_normalization_is_refused(folder) -> None:
    norm = folder / "obs_normalization.json"
    good = norm.read_text()
    stats = json.loads(good)
    for change, match in (({"mean": stats["mean"][:-1]}, r"statistics of shape"),
                          ({"var": [-1.0] * len(stats["var"])}, r"var >= 0"),
                          ({"mean": [float("nan")] * len(stats["mean"])}, r"finite"),
                          ({"clip_obs": 0}, r"clip_obs must be"),
                          ({"epsilon": "x"}, r"epsilon must be")):
        norm.write_text(json.dumps({**stats, **change}))
        _refused(_load, folder / "model.zip", match, named=norm)
    norm.write_text("{")
    _refused(_load, folder / "model.zip", r"not readable observation statistics", named=norm)
    norm.unlink()
    (folder / "vecnormalize.pkl").unlink()
    _refused(_load, folder / "model.zip", r"normalize: true but .* is missing", named=norm)
    norm.write_text(good)
    _edit_json(folder / "config.json", normalize=False)
    _refused(_load, folder / "model.zip", r"normalize: false but", named=folder)


DATA_EDITS = {
    "obs shape 1e12": (lambda d: d["observation_space"].update(_shape=[10**12]),
                       r"at most 100000 values"),
    "obs shape 1e6 x 1e6": (lambda d: d["observation_space"].update(_shape=[10**6, 10**6]),
                            r"at most 100000 values"),
    "obs shape float": (lambda d: d["observation_space"].update(_shape=[23.5]),
                        r"positive whole numbers"),
    "action not a Box": (lambda d: d["action_space"].update({":type:": "Discrete"}),
                         r"only Box spaces"),
    "net_arch 1e12": (lambda d: d.update(policy_kwargs={"net_arch": [10**12]}),
                      r"net_arch must be"),
    "net_arch deep": (lambda d: d.update(policy_kwargs={"net_arch": {"pi": [8] * 99}}),
                      r"net_arch must be"),
    "policy kwarg": (lambda d: d.update(policy_kwargs={"optimizer_class": "x"}),
                     r"policy_kwargs 'optimizer_class' cannot be loaded"),
    "env entry": (lambda d: d.update(env="CartPole-v1"), r"entries SB3 never saves \['env'\]"),
    "device entry": (lambda d: d.update(device="cuda"), r"never saves \['device'\]"),
    "dunder entry": (lambda d: d.update(__class__="x"), r"never saves"),
    "policy class": (lambda d: d["policy_class"].update(__module__="evil"), r"not a PPO/SAC"),
    "pickled extra": (lambda d: d.update(payload={":type:": "x", ":serialized:": "gAR9lC4="}),
                      r"stores pickled \['payload'\]"),
    "n_steps text": (lambda d: d.update(n_steps="many"), None),  # replaced: loads
    "n_steps 1e12": (lambda d: d.update(n_steps=10**12, n_envs=10**6, seed=-5), None),
}


@pytest.mark.parametrize("case", DATA_EDITS)
def test_hostile_zip_data(case, folder, monkeypatch) -> None:
    import pickle

    import cloudpickle

    def refuse(*a, **k):
        raise AssertionError("unpickled")

    edit, match = DATA_EDITS[case]
    _edit_zip(folder / "model.zip", edit)
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(cloudpickle, "loads", refuse)
    if match is None:  # training sizes are replaced: the model loads, small and fast
        from policies.safe_load import saved_observation_shape

        obs = np.zeros(saved_observation_shape(folder / "model.zip"), np.float32)
        assert _load(folder / "model.zip")(obs).shape == (2,)
    else:
        _refused(_load, folder / "model.zip", match)


def test_corrupt_weights_and_members(folder) -> None:
    import io as pyio

    import torch

    model = folder / "model.zip"
    good = model.read_bytes()
    with zipfile.ZipFile(model) as z:
        state = torch.load(pyio.BytesIO(z.read("policy.pth")), weights_only=True)
    first = next(iter(state))
    state[first] = torch.full_like(state[first], float("nan"))
    buf = pyio.BytesIO()
    torch.save(state, buf)
    _edit_zip(model, member="policy.pth", replace=buf.getvalue())
    _refused(_load, model, r"policy weights .* hold NaN")
    state.pop(first)
    buf = pyio.BytesIO()
    torch.save(state, buf)
    _edit_zip(model, member="policy.pth", replace=buf.getvalue())
    _refused(_load, model, r"stable-baselines3 cannot load it")
    model.write_bytes(good)
    _edit_zip(model, member="extra.pkl", replace=b"\x80\x04.")
    _refused(_load, model, r"unexpected members \['extra.pkl'\]")
    raw = bytearray(good)
    at = raw.find(b"policy.pth") + 200  # inside the stored weights
    raw[at] ^= 0xFF
    model.write_bytes(bytes(raw))
    _refused(_load, model, r"not a readable stable-baselines3 model zip")
    model.write_text("not a zip")
    _refused(_load, model, r"not a readable stable-baselines3 model zip")
