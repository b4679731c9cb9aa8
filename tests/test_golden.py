"""The recorded golden rollouts replay bit for bit (observations, streams, rewards, infos).

A recording holds one MuJoCo release's physics (contact solver changes between releases move
trajectories far apart); under another release the comparison is skipped, naming both, and the
per-seed determinism tests elsewhere still run."""

from __future__ import annotations

import numpy as np
import pytest
from golden_rollouts import CASES, PATH, VERSION_KEY, mujoco_version, rollout


@pytest.fixture(scope="module")
def golden():
    if not PATH.exists():
        pytest.fail(f"{PATH} is missing: record it with `python tests/golden_rollouts.py`")
    with np.load(PATH) as data:
        out = {k: data[k] for k in data.files}
    recorded = str(out.pop(VERSION_KEY, "unknown"))
    if recorded != mujoco_version():
        pytest.skip(f"golden rollouts were recorded with MuJoCo {recorded}, this is "
                    f"{mujoco_version()}: re-record with `python tests/golden_rollouts.py`")
    return out


@pytest.mark.parametrize("name", sorted(CASES))
def test_rollout_is_bit_identical(golden, name):
    env_id, kwargs = CASES[name]
    got = rollout(env_id, kwargs)
    want = {k.split("/", 1)[1]: v for k, v in golden.items() if k.startswith(f"{name}/")}
    assert sorted(got) == sorted(want), "recorded keys differ"
    for key, ref in want.items():
        new = got[key]
        assert new.dtype == ref.dtype and new.shape == ref.shape, key
        if new.tobytes() != ref.tobytes():  # bit for bit, NaN and -0.0 included
            diff = np.nanmax(np.abs(new - ref)) if new.dtype.kind == "f" else "not numeric"
            pytest.fail(f"{name}: {key} differs from the recording (max |diff| {diff})")
