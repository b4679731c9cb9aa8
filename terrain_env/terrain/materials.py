"""Terrain materials: contact physics, surface geometry and labels, one frozen record each.

Every number here is a documented modelling choice (the signatures they produce are measured
in docs/results/2026-12-13-terrain-signatures.md). Contact parameters follow MuJoCo's conventions:

* ``friction`` = (slide, spin, roll). Tiles use condim 4, so MuJoCo applies slide and spin;
  roll (m) is applied by the robot as a rolling-resistance torque = roll x wheel load.
* ``solref`` = (time constant s, damping ratio); keep the time constant >= 5 physics steps.
* ``solimp`` = (dmin, dmax, width m): a low ``dmin`` and a wide ``width`` let a body sink.
* ``priority = 1`` on every tile so the terrain's values win over the robot's geoms.

Geometry: ``surface="box"`` for smooth materials (ice: one cheap box geom per tile),
``"hfield"`` for textured ones (all others: without a texture the IMU sees only sensor noise,
so smooth boxes of different materials are indistinguishable, and unrealistic), sampled at
``hfield_cell_m`` from a height function described by ``pattern``, ``roughness_rms_m`` and
``roughness_wavelength_m``.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np

from terrain_env.terrain.labels import LABEL_NAMES

PATTERNS = ("none", "noise", "grooves", "stones", "bricks", "ripples", "ramp")
NAN = float("nan")


@dataclass(frozen=True)
class TerrainMaterial:
    """One terrain type: MuJoCo contact parameters, surface geometry, render colour, labels."""

    name: str
    friction: tuple[float, float, float]
    solref: tuple[float, float]
    solimp: tuple[float, float, float]
    surface: str = "box"
    pattern: str = "none"
    roughness_rms_m: float = 0.0
    roughness_wavelength_m: float = 0.1
    hfield_cell_m: float = 0.05
    slope_deg: float = 0.0
    rgba: tuple[float, float, float, float] = (0.5, 0.5, 0.5, 1.0)
    # one value per LABEL_NAMES entry, in that order; NaN = masked ("X") as in paper 002.
    labels: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    description: str = ""
    #: how hard the tyre lugs strike this ground: scales the lug-impact excitation of a rover
    #: with a chassis vibration model (the Husky's ``terrain_env.robots.rover.vibration``; 1 =
    #: its ``impact_ms2``); robots without one ignore it. 1 is an unfitted prior; the BorealTC
    #: grounds carry fitted values
    impact_excitation: float = 1.0
    #: the bandwidth (Hz) of those lug strikes: short on hard or brittle ground, dull on soft
    impact_bandwidth_hz: float = 30.0
    extra: dict = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self) -> None:
        if self.surface not in ("box", "hfield"):
            raise ValueError(f"material {self.name!r}: surface {self.surface!r} not in box|hfield")
        if self.pattern not in PATTERNS:
            raise ValueError(f"material {self.name!r}: pattern {self.pattern!r} not in {PATTERNS}")
        if self.surface == "box" and self.pattern != "none":
            raise ValueError(f"material {self.name!r}: pattern {self.pattern!r} needs an hfield")
        if min(self.friction) < 0 or self.solref[0] <= 0:
            raise ValueError(f"material {self.name!r}: friction and solref must be positive")
        e = self.impact_excitation
        if not isinstance(e, numbers.Real) or isinstance(e, bool) or not 0.0 <= e <= 100.0:
            raise ValueError(f"material {self.name!r}: impact_excitation must be a number in "
                             f"[0, 100] (1 = asphalt), got {e!r}")
        f = self.impact_bandwidth_hz
        if not isinstance(f, numbers.Real) or isinstance(f, bool) or not 1.0 <= f <= 200.0:
            raise ValueError(f"material {self.name!r}: impact_bandwidth_hz must be a number in "
                             f"[1, 200] Hz, got {f!r}")
        if len(self.labels) != len(LABEL_NAMES):
            raise ValueError(f"material {self.name!r}: labels {self.labels} must give one value "
                             f"per label name {LABEL_NAMES}")

    @property
    def label_vector(self) -> np.ndarray:
        """The multi-label vector, ordered as ``LABEL_NAMES``, NaN where masked."""
        return np.array(self.labels, dtype=np.float32)


_STIFF_REF = (0.012, 1.0)
_STIFF_IMP = (0.95, 0.99, 0.001)

_CATALOG = [
    TerrainMaterial(
        "concrete", (0.9, 0.005, 0.001), _STIFF_REF, _STIFF_IMP,
        surface="hfield", pattern="noise", roughness_rms_m=0.0005, roughness_wavelength_m=0.1,
        hfield_cell_m=0.1, rgba=(0.62, 0.62, 0.60, 1), labels=(0, 0, 0, 0),
        description="concrete / asphalt: 0.5 mm texture on 10 cm facets",
    ),
    TerrainMaterial(
        "paving_stone", (0.8, 0.005, 0.0015), _STIFF_REF, _STIFF_IMP,
        surface="hfield", pattern="bricks", roughness_rms_m=0.003, roughness_wavelength_m=0.2,
        hfield_cell_m=0.025, rgba=(0.55, 0.45, 0.40, 1), labels=(1, 0, 0, 0),
        description="paving stones of 0.2 m laid +-3 mm uneven (5 mm joints alone are "
                    "bridged by a 0.1 m wheel: 0.5 mm dip)",
    ),
    TerrainMaterial(
        "synthetic_track", (0.9, 0.005, 0.002), (0.015, 1.0), (0.8, 0.95, 0.004),
        surface="hfield", pattern="noise", roughness_rms_m=0.001, roughness_wavelength_m=0.1,
        hfield_cell_m=0.1, rgba=(0.70, 0.25, 0.20, 1), labels=(0, 0, 0, 0),
        description="synthetic running track",
    ),
    TerrainMaterial(
        "grass", (0.55, 0.005, 0.006), (0.03, 0.7), (0.3, 0.95, 0.02),
        surface="hfield", pattern="noise", roughness_rms_m=0.006, roughness_wavelength_m=0.3,
        rgba=(0.25, 0.55, 0.20, 1), labels=(0, 0, 1, 0), description="grass: soft, damped",
    ),
    TerrainMaterial(
        # solimp width 15 mm: with 40 mm the quadruped's small, heavily loaded feet sank
        # through the soft layer (90th percentile 0.23 m) and the trot bogged for good
        "sand", (0.45, 0.01, 0.02), (0.03, 1.2), (0.1, 0.95, 0.015),
        surface="hfield", pattern="ripples", roughness_rms_m=0.003, roughness_wavelength_m=0.12,
        hfield_cell_m=0.04, rgba=(0.86, 0.76, 0.50, 1), labels=(NAN, 1, NAN, NAN),
        description="loose sand: sinkage, high rolling resistance, 4 mm ripples",
    ),
    TerrainMaterial(
        "gravel", (0.6, 0.005, 0.004), (0.02, 1.0), _STIFF_IMP,
        surface="hfield", pattern="noise", roughness_rms_m=0.006, roughness_wavelength_m=0.04,
        hfield_cell_m=0.02, rgba=(0.50, 0.48, 0.45, 1), labels=(1, 0, 0, 0),
        description="gravel: 6 mm rms at 4 cm (12 mm gave 1.8 g RMS: too harsh)",
    ),
    TerrainMaterial(
        "pebbles", (0.6, 0.005, 0.003), (0.02, 1.0), _STIFF_IMP,
        surface="hfield", pattern="noise", roughness_rms_m=0.004, roughness_wavelength_m=0.03,
        hfield_cell_m=0.02, rgba=(0.68, 0.64, 0.58, 1), labels=(1, 0, 0, 0),
        description="pebbles: 4 mm rms at 3 cm",
    ),
    TerrainMaterial(
        "grass_stone", (0.55, 0.005, 0.005), (0.03, 0.7), (0.3, 0.95, 0.02),
        surface="hfield", pattern="stones", roughness_rms_m=0.006, roughness_wavelength_m=0.3,
        hfield_cell_m=0.025, rgba=(0.40, 0.55, 0.30, 1), labels=(1, 0, 1, 0),
        description="grass with sparse 25 mm stones",
    ),
    TerrainMaterial(
        "snow", (0.25, 0.005, 0.01), (0.03, 1.0), (0.2, 0.95, 0.03),
        surface="hfield", pattern="noise", roughness_rms_m=0.003, roughness_wavelength_m=0.1,
        hfield_cell_m=0.05, rgba=(0.95, 0.96, 0.98, 1), labels=(NAN, 1, NAN, NAN),
        description="packed snow: slippery, soft, 3 mm texture",
    ),
    TerrainMaterial(
        "ice", (0.05, 0.001, 0.0005), _STIFF_REF, _STIFF_IMP,
        surface="box", rgba=(0.75, 0.88, 0.97, 1), labels=(0, 1, 0, 0), description="ice",
        impact_excitation=4.671, impact_bandwidth_hz=16.45,
    ),
    TerrainMaterial(
        "carpet", (0.8, 0.005, 0.004), (0.02, 1.0), (0.6, 0.95, 0.01),
        surface="hfield", pattern="noise", roughness_rms_m=0.001, roughness_wavelength_m=0.03,
        hfield_cell_m=0.05, rgba=(0.45, 0.30, 0.55, 1), labels=(0, 0, 1, 0),
        description="carpet: soft, high rolling resistance",
    ),
    TerrainMaterial(
        "uneven_bricks", (0.8, 0.005, 0.001), _STIFF_REF, _STIFF_IMP,
        surface="hfield", pattern="bricks", roughness_rms_m=0.025, roughness_wavelength_m=0.15,
        hfield_cell_m=0.025, rgba=(0.65, 0.30, 0.22, 1), labels=(1, 0, 0, 0),
        description="loose bricks, +-25 mm blocks of 0.15 m",
    ),
    TerrainMaterial(
        "slope", (0.8, 0.005, 0.001), _STIFF_REF, _STIFF_IMP,
        surface="hfield", pattern="ramp", roughness_rms_m=0.0005, roughness_wavelength_m=0.05,
        slope_deg=12.0, rgba=(0.58, 0.55, 0.50, 1), labels=(0, 0, 0, 1),
        description="12 deg ramp up then down",
    ),
]

# Materials of public proprioceptive data sets: BorealTC's classes (a Husky A200 on asphalt,
# indoor flooring, ice, sandy loam and snow; its ICE maps to ``ice``, its SNOW to
# ``deep_snow``) and the surfaces of other field data sets (dirt roads, packed snow; grass is
# ``grass``). Kept apart from the core catalogue so that the presets and tables built over it
# (``mixed``, the signatures, the speed table) stay as they are. The numbers are priors for
# ``terrain-env calibrate-sim`` to fit to real recordings: rolling-resistance coefficients
# (``roll / 0.098 m``) within the textbook ranges for pneumatic tyres (about 0.015 on asphalt,
# 0.04-0.05 on packed snow and dirt roads, 0.1-0.3 in loose soil and deep snow), the soft ones
# ordered as BorealTC's median motor currents (asphalt and flooring 2.3 A, snow 6.5 A, sandy
# loam 9.3 A); sinkage from soft contact (low ``solimp`` dmin, wide width), whose damping also
# drags a sunk wheel (docs/terrain.md, "Sinkage and resistance"). The ``impact_*`` fields of the
# BorealTC grounds (and of ``ice``) are the Husky's vibration fit (``HUSKY_VIBRATION`` in
# ``terrain_env.robots.rover.model``); they move only a robot with a vibration model.
_DATASET_CATALOG = [
    TerrainMaterial(
        "asphalt", (0.8, 0.005, 0.0015), _STIFF_REF, _STIFF_IMP,
        surface="hfield", pattern="noise", roughness_rms_m=0.001, roughness_wavelength_m=0.08,
        hfield_cell_m=0.02, rgba=(0.30, 0.30, 0.32, 1), labels=(0, 0, 0, 0),
        description="asphalt road: 1 mm texture at 8 cm (coarser than concrete), rolling "
                    "coefficient 0.015",
        impact_excitation=12.80, impact_bandwidth_hz=19.91,
    ),
    TerrainMaterial(
        "flooring", (0.6, 0.005, 0.0012), _STIFF_REF, _STIFF_IMP,
        surface="hfield", pattern="noise", roughness_rms_m=0.0003, roughness_wavelength_m=0.2,
        hfield_cell_m=0.05, rgba=(0.72, 0.62, 0.48, 1), labels=(0, 0, 0, 0),
        description="indoor flooring (vinyl or sealed concrete): smooth, 0.3 mm undulation, "
                    "rolling coefficient 0.012",
        impact_excitation=8.873, impact_bandwidth_hz=10.47,
    ),
    TerrainMaterial(
        "sandy_loam", (0.55, 0.01, 0.02), (0.03, 1.0), (0.15, 0.95, 0.025),
        surface="hfield", pattern="noise", roughness_rms_m=0.006, roughness_wavelength_m=0.25,
        hfield_cell_m=0.05, rgba=(0.55, 0.42, 0.28, 1), labels=(0, 1, 1, 0),
        description="sandy / silty loam forest trail (BorealTC's SANDY_LOAM): sinkage, "
                    "rolling coefficient 0.2, 6 mm ruts at 0.25 m",
        impact_excitation=19.26, impact_bandwidth_hz=5.46,
    ),
    TerrainMaterial(
        "packed_snow", (0.3, 0.005, 0.004), (0.02, 1.0), (0.5, 0.95, 0.01),
        surface="hfield", pattern="noise", roughness_rms_m=0.003, roughness_wavelength_m=0.15,
        hfield_cell_m=0.04, rgba=(0.88, 0.91, 0.95, 1), labels=(0, 1, 0, 0),
        description="packed (groomed or trodden) snow: slippery, firm, rolling coefficient "
                    "0.04",
    ),
    TerrainMaterial(
        "deep_snow", (0.3, 0.01, 0.012), (0.04, 1.2), (0.05, 0.9, 0.06),
        surface="hfield", pattern="noise", roughness_rms_m=0.005, roughness_wavelength_m=0.3,
        hfield_cell_m=0.05, rgba=(0.99, 0.99, 1.00, 1), labels=(0, 1, 1, 0),
        # 5 mm texture: with 8 mm, a start in a hollow held the Husky in place for good
        description="deep, loose snow (BorealTC's SNOW): the deepest sinkage, whose drag "
                    "adds to a rolling coefficient of 0.12; slippery, 5 mm texture at 0.3 m",
        impact_excitation=18.19, impact_bandwidth_hz=94.98,
    ),
    TerrainMaterial(
        "dirt_road", (0.65, 0.005, 0.005), (0.02, 1.0), (0.8, 0.95, 0.005),
        surface="hfield", pattern="noise", roughness_rms_m=0.005, roughness_wavelength_m=0.12,
        hfield_cell_m=0.03, rgba=(0.60, 0.50, 0.38, 1), labels=(1, 0, 0, 0),
        description="compacted dirt / gravel road: 5 mm bumps at 12 cm, slightly soft, "
                    "rolling coefficient 0.05",
    ),
]

MATERIALS: dict[str, TerrainMaterial] = {m.name: m for m in _CATALOG + _DATASET_CATALOG}
#: the core catalogue: the ``mixed`` preset, the signatures table and the speed table cover it
MATERIAL_NAMES: tuple[str, ...] = tuple(m.name for m in _CATALOG)
#: the materials of public data sets (BorealTC and other field recordings), valid in any layout
DATASET_MATERIAL_NAMES: tuple[str, ...] = tuple(m.name for m in _DATASET_CATALOG)
#: every material, core first
ALL_MATERIAL_NAMES: tuple[str, ...] = tuple(MATERIALS)


def get_material(name: str) -> TerrainMaterial:
    """Look a material up by name, with an error listing the allowed names."""
    try:
        return MATERIALS[name]
    except KeyError:
        raise ValueError(f"unknown material {name!r}; allowed: "
                         f"{list(ALL_MATERIAL_NAMES)}") from None
