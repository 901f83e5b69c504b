"""Geometry builders: particle lattices for the study's specimens, with their walls.

Rig frame (DESIGN.md): origin at the centre of the specimen's top surface, z up;
the foam interface is the plane x = 0. Particles sit at the centres of a cubic
lattice of spacing dx = edge / resolution, so the specimen's faces lie half a
spacing outside the outer particle centres, where the walls go.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.materials import Material, MaterialTable, foam_pair, preset, resolve

from .errors import SPHInputError
from .numerics import Numerics
from .particles import Particles
from .walls import Wall, box_walls

#: Particles per edge allowed (a 512^3 run would not fit in memory here).
RESOLUTION_RANGE = (2, 512)
WEAK_SIDES = ("-x", "+x")
#: Uniform blocks of one half's density (calibration probes of each backbone).
UNIFORM = (None, "weak", "strong")


@dataclass
class Model:
    """A specimen ready for `Simulation`: particles, material table, walls, domain box (m)."""

    particles: Particles
    table: MaterialTable
    walls: list[Wall]
    lo: np.ndarray
    hi: np.ndarray
    dx: float

    @property
    def domain(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lo, self.hi


def check_resolution(resolution) -> int:
    lo, hi = RESOLUTION_RANGE
    if isinstance(resolution, bool) or int(resolution) != resolution or not lo <= resolution <= hi:
        raise SPHInputError("resolution", resolution, f"an integer in [{lo}, {hi}] particles per edge")
    return int(resolution)


def check_positive(field: str, value, unit: str) -> float:
    v = float(value)
    if not (v > 0.0 and np.isfinite(v)):
        raise SPHInputError(field, value, f"> 0 {unit}, finite")
    return v


def lattice(lo, counts, dx: float) -> np.ndarray:
    """Cell-centre points (n, 3) of counts[0] x counts[1] x counts[2] cells of size dx
    from corner lo (m)."""
    axes = [lo[k] + (np.arange(counts[k]) + 0.5) * dx for k in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([a.ravel() for a in g], axis=1)


def block(size, resolution: int, materials: list[Material], mat=None, *, numerics=None,
          mass_scaling: float = 1.0, walls: str = "five", friction: float = 0.15) -> Model:
    """A box of `size` (m, 3) with its top face at z = 0, centred in x and y;
    `resolution` particles along size[0]. `mat`: material id per particle (default 0),
    or a function of the positions. walls: 'five' (bottom + sides), 'none', 'bottom'."""
    n = check_resolution(resolution)
    size = np.array([check_positive(f"size[{k}]", s, "m") for k, s in enumerate(size)])
    mass_scaling = check_positive("mass_scaling", mass_scaling, "(density factor)")
    if walls not in ("five", "none", "bottom"):
        raise SPHInputError("walls", walls, "five | none | bottom")
    num = numerics or Numerics.from_defaults()
    dx = size[0] / n
    counts = np.maximum(1, np.round(size / dx).astype(int))
    lo = np.array([-0.5 * counts[0] * dx, -0.5 * counts[1] * dx, -counts[2] * dx])
    hi = lo + counts * dx
    x = lattice(lo, counts, dx)
    ids = np.zeros(x.shape[0], dtype=np.int64) if mat is None else (
        np.asarray(mat(x) if callable(mat) else mat, dtype=np.int64))
    table = MaterialTable.of(*materials)
    rho = np.array([m.density_kg_m3 for m in materials])[ids] * mass_scaling
    parts = Particles.create(x, dx, ids, rho, num.h_factor)
    wl = {"five": box_walls(lo, hi, friction), "none": [],
          "bottom": box_walls(lo, hi, friction)[:1]}[walls]
    return Model(parts, table, wl, lo, hi, float(dx))


def foam_sandwich(resolution: int, family: str = "CF-Issa", edge: float = 25.4e-3,
                  weak_side: str = "-x", uniform: str | None = None, **kw) -> Model:
    """The two-density foam cube: `edge` (m; 22.4e-3 as tested, 25.4e-3 as in the
    study's model), split at x = 0; the 20 PCF half on `weak_side`, the 30 PCF half on
    the other. Five walls (bottom, sides), friction 0.15 unless given.
    uniform='weak' or 'strong': the whole cube of that half's foam instead (the
    macro-element's calibration probes of each half's backbone)."""
    if weak_side not in WEAK_SIDES:
        raise SPHInputError("weak_side", weak_side, " | ".join(WEAK_SIDES))
    if uniform not in UNIFORM:
        raise SPHInputError("uniform", uniform, "weak | strong | None (the sandwich)")
    weak, strong = foam_pair(family)
    if uniform is not None:
        return block((edge, edge, edge), resolution, [weak if uniform == "weak" else strong], **kw)
    sign = -1.0 if weak_side == "-x" else 1.0
    return block((edge, edge, edge), resolution, [weak, strong],
                 mat=lambda x: np.where(sign * x[:, 0] > 0.0, 0, 1), **kw)


def indentation_prism(resolution: int, material: str = "SB-CF-187", marrow_fraction: float = 0.0,
                      seed: int = 0, **kw) -> Model:
    """The chapter-3 trabecular prism, 10 x 10 x 20 mm (z tall), `resolution`
    particles per 10 mm edge. With marrow_fraction F in (0, 1), a random share F of
    the particles (seeded) is marrow and the rest bone, as the study's bone-marrow
    model draws them (it reports the bone share: 18 % flat, 28 % sharp). F = 1 would
    be a prism of marrow with no bone at all, not a bone specimen: it is refused."""
    f = float(marrow_fraction)
    if not (0.0 <= f < 1.0):    # also refuses NaN
        raise SPHInputError("marrow_fraction", marrow_fraction, "[0, 1)")
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise SPHInputError("seed", seed, "an integer >= 0")
    bone = resolve(material)
    mats = [bone, preset("marrow")] if marrow_fraction > 0.0 else [bone]

    def pick(x):
        if marrow_fraction <= 0.0:
            return np.zeros(x.shape[0], dtype=np.int64)
        rng = np.random.default_rng(int(seed))
        n_marrow = int(round(marrow_fraction * x.shape[0]))
        ids = np.zeros(x.shape[0], dtype=np.int64)
        ids[rng.permutation(x.shape[0])[:n_marrow]] = 1
        return ids

    return block((10e-3, 10e-3, 20e-3), resolution, mats, mat=pick, **kw)
