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
from terrain_env.utils import checks

KINDS = ("stripes", "grid", "patches")

# Course size bounds, checked when a layout is built. The robots start at x = 0 and finish
# 0.3 m before the far end, so a shorter course would be "finished" within a few steps.
#: metres from the start (x = 0) to the arena's far end, at least
MIN_COURSE_M = 1.0
#: arena width (y), at least: the rover is 0.5 m wide and its lane weaves +-0.15 m
MIN_WIDTH_M = 1.0
# Size guards: the arena is rebuilt at every reset when ``texture_seed`` is None, and its cost
# grows with the tiles and heightfield cells (a 10 km stripe: 62 s and 7.4 GB per reset; a
# 1000 x 1000 grid never finishes). The presets stay far below: at most 49 m, 48 tiles and
# 0.19 M cells. Raise a limit by setting the constant, e.g.
# ``terrain_env.terrain.layout.MAX_HFIELD_CELLS = 10_000_000`` (in every process that builds
# envs: vector-env workers import the module afresh).
#: arena length or width in metres, at most
MAX_ARENA_M = 1000.0
#: tiles (geoms) per arena, at most: a 50 x 50 grid, about 0.2 s per build
MAX_TILES = 2500
#: heightfield cells per arena, at most: ~10x the largest preset, about 0.4 s per build
MAX_HFIELD_CELLS = 2_000_000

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


def _validate(kind: str, materials: tuple[str, ...], p: dict) -> None:
    """Types and ranges of every layout value (named), then the course bounds and size guards."""
    if not isinstance(kind, str) or kind not in KINDS:
        raise ValueError(f"unknown layout kind {kind!r}; allowed: {list(KINDS)}")
    if not materials:
        raise ValueError("layout needs a non-empty list `materials`")
    if len(materials) > MAX_TILES:  # before the per-name checks: a stripe per material
        raise ValueError(checks.above_limit("layout materials count", len(materials), MAX_TILES,
                                            "terrain_env.terrain.layout.MAX_TILES"))
    for m in materials:
        if not isinstance(m, str):
            raise ValueError(f"layout materials must be names, got {m!r}; allowed: "
                             f"{list(MATERIAL_NAMES)}")
        get_material(m)  # raises with the allowed names
    missing = sorted(set(_DEFAULTS[kind]) - set(p))
    if missing:
        raise ValueError(f"layout params lack {missing} for a {kind} layout")
    if kind == "stripes":
        lengths = p["length_m"]
        if isinstance(lengths, list | tuple | np.ndarray):
            if len(lengths) not in (1, len(materials)):
                raise ValueError(f"layout length_m has {len(lengths)} values for "
                                 f"{len(materials)} materials (give 1 or one per material)")
            for i, v in enumerate(lengths):
                checks.check_real(f"layout length_m[{i}]", v, 0.0, strict=True)
        else:
            checks.check_real("layout length_m", lengths, 0.0, strict=True)
        checks.check_real("layout width_m", p["width_m"], 0.0, strict=True)
        checks.check_real("layout lead_in_m", p["lead_in_m"], 0.0)
        checks.check_bool("layout shuffle", p["shuffle"])
    else:
        checks.check_real("layout tile_m", p["tile_m"], 0.0, strict=True)
        for k in ("n_x", "n_y") + (("n_patches",) if kind == "patches" else ()):
            checks.check_int(f"layout {k}", p[k])
    _check_size(kind, materials, p)


def _cells(lx: float, ly: float, cell: float) -> int:
    """Heightfield cells of one tile (``heightfield._lattice`` along both axes)."""
    return (max(2, int(round(lx / cell))) + 1) * (max(2, int(round(ly / cell))) + 1)


def _check_size(kind: str, materials: tuple[str, ...], p: dict) -> None:
    """Course at least MIN_COURSE_M x MIN_WIDTH_M; arena, tiles and cells within the guards."""
    mats = [get_material(m) for m in materials]
    cell = [m.hfield_cell_m if m.surface == "hfield" else 0.0 for m in mats]
    if kind == "stripes":
        lengths = np.broadcast_to(np.atleast_1d(np.asarray(p["length_m"], float)),
                                  (len(mats),))
        lead, width = float(p["lead_in_m"]), float(p["width_m"])
        far, total, tiles = float(lengths.sum()), lead + float(lengths.sum()), len(mats)
        what = "the sum of length_m"
    else:
        tile, nx, ny = float(p["tile_m"]), int(p["n_x"]), int(p["n_y"])
        far, total, width, tiles = tile * nx - 1.0, tile * nx, tile * ny, nx * ny
        what = "n_x x tile_m - 1: grids start 1 m inside the first column"
    if far < MIN_COURSE_M:
        raise ValueError(f"layout course is {far:g} m long ({what}); the robots start at x = 0 "
                         f"and need at least MIN_COURSE_M = {MIN_COURSE_M} m ahead")
    if width < MIN_WIDTH_M:
        raise ValueError(f"layout is {width:g} m wide; at least MIN_WIDTH_M = {MIN_WIDTH_M} m")
    limit = "terrain_env.terrain.layout.{}"
    for name, size in (("length (m)", total), ("width (m)", width)):
        if size > MAX_ARENA_M:
            raise ValueError(checks.above_limit(f"layout {name}", size, MAX_ARENA_M,
                                                limit.format("MAX_ARENA_M")))
    if tiles > MAX_TILES:
        raise ValueError(checks.above_limit("layout tile count", tiles, MAX_TILES,
                                            limit.format("MAX_TILES")))
    if kind == "patches" and int(p["n_patches"]) > MAX_TILES:
        raise ValueError(checks.above_limit("layout n_patches", int(p["n_patches"]), MAX_TILES,
                                            limit.format("MAX_TILES")))
    finest = min((c for c in cell if c > 0), default=0.0)
    if not finest:
        return
    if kind == "stripes":  # the lead-in widens whichever stripe comes first
        per = [_cells(float(v), width, c) if c else 0 for v, c in zip(lengths, cell, strict=True)]
        extra = max(_cells(float(v) + lead, width, c) - n if c else 0
                    for v, c, n in zip(lengths, cell, per, strict=True))
        n_cells = sum(per) + extra
    else:  # tiles are drawn at random: every tile may be the finest material
        n_cells = tiles * _cells(tile, tile, finest)
    if n_cells > MAX_HFIELD_CELLS:
        raise ValueError(checks.above_limit("layout heightfield cells", n_cells,
                                            MAX_HFIELD_CELLS, limit.format("MAX_HFIELD_CELLS")))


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
    """A validated layout description; ``sample(rng)`` realises it.

    Validated at construction (``__post_init__``): types and ranges of every value, named; the
    course at least ``MIN_COURSE_M`` long and ``MIN_WIDTH_M`` wide; and the size guards
    ``MAX_ARENA_M``, ``MAX_TILES`` and ``MAX_HFIELD_CELLS`` (see the module's constants).
    """

    kind: str
    materials: tuple[str, ...]
    params: dict

    def __post_init__(self) -> None:
        _validate(self.kind, self.materials, self.params)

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
        if not isinstance(kind, str) or kind not in KINDS:
            raise ValueError(f"unknown layout kind {kind!r}; allowed: {list(KINDS)}")
        unknown = set(spec) - _ALLOWED_KEYS[kind]
        if unknown:
            raise ValueError(
                f"unknown key(s) {sorted(unknown, key=str)} for a {kind} layout; "
                f"allowed: {sorted(_ALLOWED_KEYS[kind])}"
            )
        materials = spec.get("materials")
        if not isinstance(materials, list | tuple) or not materials:
            raise ValueError(f"layout needs a non-empty list `materials`, got {materials!r}")
        params = {**_DEFAULTS[kind], **{k: v for k, v in spec.items()
                                         if k not in ("kind", "materials")}}
        return cls(kind, tuple(materials), params)

    def to_spec(self) -> dict:
        return {"kind": self.kind, "materials": list(self.materials), **self.params}

    @property
    def classes(self) -> tuple[str, ...]:
        """The distinct materials in order of first appearance: the class list of a dataset
        or a belief (``materials`` may repeat one, as stripes do)."""
        return tuple(dict.fromkeys(self.materials))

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
