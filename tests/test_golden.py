"""The recorded golden rollouts replay bit for bit (observations, streams, rewards, infos)."""

from __future__ import annotations

import numpy as np
import pytest
from golden_rollouts import CASES, PATH, rollout


@pytest.fixture(scope="module")
def golden():
    if not PATH.exists():
        pytest.fail(f"{PATH} is missing: record it with `python tests/golden_rollouts.py`")
    with np.load(PATH) as data:
        return {k: data[k] for k in data.files}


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
