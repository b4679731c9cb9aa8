"""Terrain layouts: where each material lies, as data.

A :class:`TerrainLayout` is a validated description (``from_spec(dict | str)``); calling
:meth:`TerrainLayout.sample` with a ``numpy.random.Generator`` realises it as a
:class:`TileMap`, a rectilinear grid of tiles with one material each. Stripes run along +x
(the course direction); the robot starts near x = 0.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from terrain_env.terrain.materials import MATERIAL_NAMES, get_material

KINDS = ("stripes", "grid", "patches")

PRESETS: dict[str, dict] = {
    # paper 000 (Bai 2019): the Jackal's five terrains
    "bai2019": {"kind": "stripes", "materials": ["concrete", "grass", "sand", "gravel",
                                                  "grass_stone"], "length_m": 6.0},
    # paper 001 (Sarcevic 2023): six outdoor terrains
    "sarcevic2023": {"kind": "stripes", "materials": ["concrete", "grass", "pebbles", "sand",
                                                       "paving_stone", "synthetic_track"],
                     "length_m": 6.0},
    "mixed": {"kind": "grid", "materials": list(MATERIAL_NAMES), "tile_m": 2.0,
              "n_x": 12, "n_y": 4},
    # paper 002 (quadruped): its five conditions, one stripe layout each and all together
    "flat": {"kind": "stripes", "materials": ["concrete", "synthetic_track"], "length_m": 4.0},
    "slippery": {"kind": "stripes", "materials": ["snow", "sand"], "length_m": 4.0},
    "slope": {"kind": "stripes", "materials": ["slope"], "length_m": 6.0},
    "uneven": {"kind": "stripes", "materials": ["uneven_bricks"], "length_m": 6.0},
    "soft": {"kind": "stripes", "materials": ["grass", "carpet"], "length_m": 4.0},
    # paper 002's five conditions, each material twice in 3 m stripes (48 m): a 30 s episode
    # meets most of them and does not reach the end (the velocity task pays per second)
    "fusion2025": {"kind": "stripes", "materials": ["concrete", "snow", "slope",
                                                     "uneven_bricks", "grass", "carpet",
                                                     "synthetic_track", "sand"] * 2,
                   "length_m": 3.0},
}

_DEFAULTS = {
    "stripes": {"length_m": 6.0, "width_m": 4.0, "shuffle": False, "lead_in_m": 1.0},
    "grid": {"tile_m": 2.0, "n_x": 8, "n_y": 4},
    "patches": {"tile_m": 1.0, "n_x": 16, "n_y": 6, "n_patches": 8},
}
_ALLOWED_KEYS = {k: {"kind", "materials", *v} for k, v in _DEFAULTS.items()}


@dataclass(frozen=True)
class TileMap:
    """A realised layout: tile edges along x and y and one material name per tile."""

    x_edges: np.ndarray  # [nx + 1], increasing
    y_edges: np.ndarray  # [ny + 1], increasing
    materials: tuple[str, ...]  # distinct material names, index = material id
    tile_material: np.ndarray  # [nx, ny] int, index into ``materials``

    @property
    def shape(self) -> tuple[int, int]:
        return self.tile_material.shape

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return (self.x_edges[0], self.x_edges[-1], self.y_edges[0], self.y_edges[-1])

    def tile_index(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tile indices of points (-1 outside the arena)."""
        ix = np.searchsorted(self.x_edges, x, side="right") - 1
        iy = np.searchsorted(self.y_edges, y, side="right") - 1
        nx, ny = self.shape
        outside = (ix < 0) | (ix >= nx) | (iy < 0) | (iy >= ny)
        return np.where(outside, -1, ix), np.where(outside, -1, iy)

    def material_id_at(self, x, y) -> np.ndarray:
        """Material ids of points, vectorised; -1 outside the arena."""
        nx, ny = self.shape
        ix = np.searchsorted(self.x_edges, x, side="right") - 1
        iy = np.searchsorted(self.y_edges, y, side="right") - 1
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        flat = self.tile_material.ravel()
        return np.where(inside, flat[np.clip(ix, 0, nx - 1) * ny + np.clip(iy, 0, ny - 1)], -1)

    def lookup_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """(x edges, y edges, raveled tile materials, tiles along y): the arguments of the
        compiled ``terrain.kernels.material_ids``."""
        return (self.x_edges.astype(np.float64), self.y_edges.astype(np.float64),
                self.tile_material.ravel().astype(np.int64), int(self.shape[1]))

    def key(self) -> tuple:
        """Hashable identity, so an arena is rebuilt only when the layout changes."""
        return (self.x_edges.tobytes(), self.y_edges.tobytes(), self.materials,
                self.tile_material.tobytes())


@dataclass(frozen=True)
class TerrainLayout:
    """A validated layout description; ``sample(rng)`` realises it."""

    kind: str
    materials: tuple[str, ...]
    params: dict

    @classmethod
    def from_spec(cls, spec: dict | str | TerrainLayout) -> TerrainLayout:
        """Build from a dict (``{"kind": ..., "materials": [...], ...}``) or a preset name."""
        if isinstance(spec, TerrainLayout):
            return spec
        if isinstance(spec, str):
            if spec not in PRESETS:
                raise ValueError(f"unknown layout preset {spec!r}; allowed: {sorted(PRESETS)}")
            spec = PRESETS[spec]
        if not isinstance(spec, dict):
            raise ValueError(f"layout must be a dict or a preset name, got {type(spec).__name__}")
        spec = copy.deepcopy(spec)
        kind = spec.get("kind")
        if kind not in KINDS:
            raise ValueError(f"unknown layout kind {kind!r}; allowed: {list(KINDS)}")
        unknown = set(spec) - _ALLOWED_KEYS[kind]
        if unknown:
            raise ValueError(
                f"unknown key(s) {sorted(unknown)} for a {kind} layout; "
                f"allowed: {sorted(_ALLOWED_KEYS[kind])}"
            )
        materials = spec.get("materials")
        if not materials or isinstance(materials, str):
            raise ValueError("layout needs a non-empty list `materials`")
        for m in materials:
            get_material(m)  # raises with the allowed names
        params = {**_DEFAULTS[kind], **{k: v for k, v in spec.items()
                                         if k not in ("kind", "materials")}}
        cls._validate(kind, materials, params)
        return cls(kind, tuple(materials), params)

    @staticmethod
    def _validate(kind: str, materials: list[str], p: dict) -> None:
        def positive(name: str, value) -> None:
            vals = np.atleast_1d(np.asarray(value, dtype=float))
            if vals.size == 0 or not np.all(np.isfinite(vals)) or np.any(vals <= 0):
                raise ValueError(f"layout {name} must be > 0, got {value!r}")

        if kind == "stripes":
            positive("length_m", p["length_m"])
            positive("width_m", p["width_m"])
            lengths = np.atleast_1d(p["length_m"])
            if lengths.size not in (1, len(materials)):
                raise ValueError(
                    f"length_m has {lengths.size} values for {len(materials)} materials"
                )
            if p["lead_in_m"] < 0:
                raise ValueError(f"layout lead_in_m must be >= 0, got {p['lead_in_m']!r}")
        else:
            positive("tile_m", p["tile_m"])
            for k in ("n_x", "n_y") + (("n_patches",) if kind == "patches" else ()):
                if int(p[k]) != p[k] or p[k] < 1:
                    raise ValueError(f"layout {k} must be a positive integer, got {p[k]!r}")

    def to_spec(self) -> dict:
        return {"kind": self.kind, "materials": list(self.materials), **self.params}

    @property
    def length_m(self) -> float:
        """Course length along x (stripes) or arena length (grids)."""
        p = self.params
        if self.kind == "stripes":
            lengths = np.broadcast_to(np.atleast_1d(p["length_m"]), (len(self.materials),))
            return float(p["lead_in_m"] + lengths.sum())
        return float(p["tile_m"] * p["n_x"])

    def sample(self, rng: np.random.Generator) -> TileMap:
        """Realise the layout (orders, random tiles) with ``rng``."""
        p = self.params
        mats = list(self.materials)
        if self.kind == "stripes":
            lengths = np.broadcast_to(np.atleast_1d(p["length_m"]), (len(mats),)).astype(float)
            order = rng.permutation(len(mats)) if p["shuffle"] else np.arange(len(mats))
            seq = [mats[i] for i in order]
            lengths = lengths[order]
            if p["lead_in_m"] > 0:  # start pad of the first material: the robot settles there
                lengths = np.concatenate([[p["lead_in_m"] + lengths[0]], lengths[1:]])
            x_edges = np.concatenate([[0.0], np.cumsum(lengths)])
            x_edges -= p["lead_in_m"]
            w = float(p["width_m"])
            names = tuple(dict.fromkeys(seq))
            ids = np.array([[names.index(m)] for m in seq], dtype=np.int64)
            return TileMap(x_edges, np.array([-w / 2, w / 2]), names, ids)
        nx, ny, t = int(p["n_x"]), int(p["n_y"]), float(p["tile_m"])
        x_edges = np.arange(nx + 1) * t - 1.0  # robot starts 1 m inside the first column
        y_edges = (np.arange(ny + 1) - ny / 2) * t
        if self.kind == "grid":
            ids = rng.integers(0, len(mats), size=(nx, ny))
        else:  # patches: nearest of n random centres, each centre a random material
            centres = rng.uniform([0, 0], [nx, ny], size=(int(p["n_patches"]), 2))
            cmat = rng.integers(0, len(mats), size=len(centres))
            gx, gy = np.meshgrid(np.arange(nx) + 0.5, np.arange(ny) + 0.5, indexing="ij")
            d = (gx[..., None] - centres[:, 0]) ** 2 + (gy[..., None] - centres[:, 1]) ** 2
            ids = cmat[np.argmin(d, axis=-1)]
        used = sorted(set(ids.ravel().tolist()))
        names = tuple(mats[i] for i in used)
        remap = {u: k for k, u in enumerate(used)}
        ids = np.vectorize(remap.get)(ids).astype(np.int64)
        return TileMap(x_edges, y_edges, names, ids)
