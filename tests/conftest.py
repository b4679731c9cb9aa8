"""Shared fixtures."""

from __future__ import annotations

import pytest


@pytest.fixture
def one_torch_thread():
    """Tiny networks run far slower with several threads (and fight the other xdist worker)."""
    import torch

    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


@pytest.fixture
def cli(capsys):
    """``cli(argv) -> (exit code, stdout, stderr)`` of ``terrain-env argv`` in this process."""
    from terrain_env.cli import main

    def run(argv: list[str]) -> tuple[int, str, str]:
        try:
            main(argv)
            code = 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
        out, err = capsys.readouterr()
        return code, out, err

    return run


def _write_borealtc_run(folder, n: int, seconds: float, rng, shake: float) -> None:
    """A made-up BorealTC run: a 100 Hz IMU whose vibration (``shake``) sets the class, gravity
    on z, and a 10 Hz motor file at 0.3 m/s."""
    import numpy as np

    t = np.arange(int(seconds * 100)) / 100
    imu = np.column_stack([t, *(0.05 * shake * rng.standard_normal((3, len(t)))),
                           *(shake * rng.standard_normal((2, len(t)))),
                           9.81 + 0.5 * shake * rng.standard_normal(len(t))])
    tp = np.arange(0.0, seconds, 0.1)
    pro = np.column_stack([tp, np.full(len(tp), 3.0), np.full(len(tp), 3.2),
                           np.full(len(tp), 0.3), np.full(len(tp), 0.3)])
    np.savetxt(folder / f"imu_{n:02d}.csv", imu, delimiter=",", header="time,wx,wy,wz,ax,ay,az",
               comments="")
    np.savetxt(folder / f"pro_{n:02d}.csv", pro, delimiter=",", header="time,curL,curR,velL,velR",
               comments="")


@pytest.fixture
def fake_borealtc(tmp_path):
    """``fake_borealtc({"ICE": 0.3, ...}, runs, seconds) -> root``: a BorealTC-like tree of
    made-up runs, one folder per class with its vibration level (seeded, deterministic)."""
    import numpy as np

    def build(shakes: dict[str, float], runs: int, seconds: float):
        root = tmp_path / "borealtc"
        rng = np.random.default_rng(0)
        for cls, shake in shakes.items():
            (root / cls).mkdir(parents=True)
            for n in range(runs):
                _write_borealtc_run(root / cls, n, seconds, rng, shake)
        return root

    return build


@pytest.fixture
def run_example(capsys):
    """``run_example("motion_only", [args]) -> stdout``: ``examples/<name>.py``'s ``main``
    run in-process with warnings silenced (real-data loaders warn about skipped runs)."""
    import importlib.util
    import warnings
    from pathlib import Path

    def run(name: str, argv: list[str]) -> str:
        path = Path(__file__).resolve().parents[1] / "examples" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        capsys.readouterr()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mod.main(argv)
        return capsys.readouterr().out

    return run
