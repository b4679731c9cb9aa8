"""Surface heights of textured tiles, sampled on lattices aligned to the tile edges.

Each tile's texture fades to zero height over ``FADE_M`` at its borders (ramps start and end at
zero too), so neighbouring tiles — boxes or heightfields, of any cell size — meet without a
step. Heights are in metres above z = 0, arrays are indexed ``[iy, ix]`` like MuJoCo's hfield
rows (y) and columns (x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter

from terrain_env.terrain.materials import TerrainMaterial

FADE_M = 0.15
STONE_DENSITY_PER_M2 = 4.0
STONE_HEIGHT_M = 0.025
STONE_SIGMA_M = 0.03
GROOVE_WIDTH_M = 0.02


@dataclass(frozen=True)
class TileSurface:
    """Heights of one tile on its lattice: ``heights[iy, ix]`` at ``(xs[ix], ys[iy])``."""

    xs: np.ndarray
    ys: np.ndarray
    heights: np.ndarray

    def height_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear interpolation (exact along cell edges, where MuJoCo's triangles agree)."""
        fx = np.clip((x - self.xs[0]) / (self.xs[1] - self.xs[0]), 0, len(self.xs) - 1.000001)
        fy = np.clip((y - self.ys[0]) / (self.ys[1] - self.ys[0]), 0, len(self.ys) - 1.000001)
        ix, iy = fx.astype(int), fy.astype(int)
        tx, ty = fx - ix, fy - iy
        h = self.heights
        return ((1 - tx) * (1 - ty) * h[iy, ix] + tx * (1 - ty) * h[iy, ix + 1]
                + (1 - tx) * ty * h[iy + 1, ix] + tx * ty * h[iy + 1, ix + 1])


def _lattice(a: float, b: float, cell: float) -> np.ndarray:
    n = max(2, int(round((b - a) / cell)))
    return np.linspace(a, b, n + 1)


def _fade(v: np.ndarray, a: float, b: float) -> np.ndarray:
    """1 inside, smoothly 0 at both ends of [a, b]."""
    w = min(FADE_M, (b - a) / 4)
    t = np.clip(np.minimum(v - a, b - v) / w, 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _noise(shape: tuple[int, int], cell: float, rms: float, wavelength: float,
           rng: np.random.Generator) -> np.ndarray:
    """Gaussian-filtered white noise scaled to ``rms``: a band-limited random surface."""
    z = gaussian_filter(rng.standard_normal(shape), sigma=max(wavelength / (2 * np.pi * cell), 0.5),
                        mode="wrap")
    std = z.std()
    return z * (rms / std) if std > 0 else z


def tile_surface(material: TerrainMaterial, x0: float, x1: float, y0: float, y1: float,
                 rng: np.random.Generator) -> TileSurface:
    """Sample the textured surface of one tile of ``material`` spanning [x0,x1] x [y0,y1]."""
    cell = material.hfield_cell_m
    xs, ys = _lattice(x0, x1, cell), _lattice(y0, y1, cell)
    gx, gy = np.meshgrid(xs, ys)  # [ny, nx]
    cell_x = xs[1] - xs[0]
    rms, lam, pat = material.roughness_rms_m, material.roughness_wavelength_m, material.pattern
    tex = np.zeros_like(gx)
    if pat in ("noise", "stones", "ramp"):
        tex += _noise(gx.shape, cell_x, rms, lam, rng)
    if pat == "stones":
        n = rng.poisson(STONE_DENSITY_PER_M2 * (x1 - x0) * (y1 - y0))
        cx, cy = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)
        hgt = STONE_HEIGHT_M * rng.uniform(0.6, 1.0, n)
        for sx, sy, sh in zip(cx, cy, hgt, strict=True):
            tex += sh * np.exp(-((gx - sx) ** 2 + (gy - sy) ** 2) / (2 * STONE_SIGMA_M**2))
    elif pat == "grooves":  # paving joints every `lam` metres in both directions, `rms` deep
        in_joint = (np.mod(gx - x0, lam) < GROOVE_WIDTH_M) | (np.mod(gy - y0, lam) < GROOVE_WIDTH_M)
        tex = np.where(in_joint, -rms, 0.0)
    elif pat == "bricks":  # staggered bricks lam x lam/2 with uniform height offsets +-rms
        row = np.floor((gy - y0) / (lam / 2)).astype(int)
        col = np.floor((gx - x0) / lam + 0.5 * (row % 2)).astype(int)
        offsets = rng.uniform(-rms, rms, size=(row.max() + 2, col.max() + 2))
        tex = offsets[row, col]
    elif pat == "ripples":
        tex = rms * np.sqrt(2) * np.sin(2 * np.pi * gx / lam + rng.uniform(0, 2 * np.pi))
    heights = tex * _fade(gx, x0, x1) * _fade(gy, y0, y1)
    if pat == "ramp":  # up then down along x, zero at both ends
        rise = np.tan(np.radians(material.slope_deg))
        # faded across y too, so a ramp tile in a grid has no step at its sides
        heights = heights + rise * np.minimum(gx - x0, x1 - gx) * _fade(gy, y0, y1)
    return TileSurface(xs, ys, heights)
