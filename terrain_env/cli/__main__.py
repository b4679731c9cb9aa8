"""``python -m terrain_env.cli``: the same as the ``terrain-env`` console script."""

from terrain_env.cli import main

main()
