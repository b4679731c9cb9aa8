"""Re-export of :mod:`terrain_env.utils.files` for ``compare.py``; delete once it imports that."""
from terrain_env.utils.files import save_figure, write_atomic  # noqa: F401
