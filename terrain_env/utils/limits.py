"""Bounds shared by the CLI, the Python APIs and the loaders of saved configs, so a typo or a
hostile file (``frame_skip`` 1e6, a seed of 2**80, a 10 kHz resample) fails at once with the
bound named instead of running for hours. Each covers real use with room to spare; raise one
here if a real experiment needs more."""

from __future__ import annotations

PHYSICS_HZ = 400  # the models' physics rate
MAX_FRAME_SKIP = PHYSICS_HZ  # one decision per simulated second
MAX_SEED = 2**32 - 1  # numpy's legacy seeding (SB3, MuJoCo textures) takes 32 bits
MAX_PARALLEL = 256  # vector envs or worker processes
MAX_RATE_HZ = 10_000.0  # resampling target of a classifier's streams
MAX_WINDOW_S = 60.0  # a classifier window or hop
MAX_RUN_S = 3600.0  # one collected run or one rendered video
MAX_RUNS = 10_000  # runs per speed, or comparison episodes per layout and mode
MAX_STEPS = 10**9  # environment steps of one training run
