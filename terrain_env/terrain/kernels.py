"""Compiled tile lookup for the env's hot path (numba; see ``terrain_env.sensors.kernels``)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def material_ids(points, rows, x_edges, y_edges, flat, ny, out):
    """Tile material id under ``points[rows[k], :2]`` into ``out[k]`` (-1 off the map);
    ``flat`` is ``TileMap.tile_material`` raveled (row-major over (x, y) tiles)."""
    nx = x_edges.shape[0] - 1
    for k in range(rows.shape[0]):
        x, y = points[rows[k], 0], points[rows[k], 1]
        ix = int(np.searchsorted(x_edges, x, side="right")) - 1
        iy = int(np.searchsorted(y_edges, y, side="right")) - 1
        out[k] = flat[ix * ny + iy] if 0 <= ix < nx and 0 <= iy < ny else -1
