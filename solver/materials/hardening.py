"""Hardening curves: uniaxial compressive yield stress as a function of plastic strain.

A curve is a table of (plastic strain, stress) pairs, strictly increasing in strain,
with non-negative stress, interpolated linearly between points and extrapolated
beyond the last point with the slope of the last segment (so a densifying foam keeps
stiffening instead of going flat). Below the first point the first stress holds.

Strain here is the strain measure of the solver that uses the curve: the rate-form
(logarithmic, "true") strain accumulated by SPH and the single-element driver.

PU foam curves (`foam_curve`) are built from the three facts the study gives:
linear elastic to yield, a long gently rising plateau, and densification near the
Gibson-Ashby strain eps_D = 1 - 1.4 (rho / rho_s):

    sigma_c(ep) = sigma_y * (1 + h * ep) / (1 - (ep / ep_D) ** m)

with ep_D = -ln(1 - eps_D) (the engineering densification strain as true strain),
plateau slope h = 0.2 (per unit plastic strain: a ~10 % rise across the plateau,
as Sawbones compression curves show) and densification exponent m = 4 (flat to
about half of ep_D, steep beyond 0.9 ep_D). The table is sampled up to
0.97 ep_D, where the stress is about 9 sigma_y, and extrapolated linearly.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import MaterialError

#: Density of the solid polyurethane of rigid PU foam (kg/m^3), Gibson-Ashby.
PU_SOLID_DENSITY_KG_M3 = 1200.0
#: Plateau hardening slope h (per unit plastic strain) of the built foam curves.
FOAM_PLATEAU_SLOPE = 0.2
#: Densification exponent m of the built foam curves.
FOAM_DENSIFICATION_EXPONENT = 4.0
#: Largest tabulated plastic strain, as a fraction of ep_D.
FOAM_TABLE_END = 0.97
#: Points in a built foam table.
FOAM_TABLE_POINTS = 40


@dataclass(frozen=True)
class HardeningCurve:
    """Uniaxial compressive yield stress (Pa) vs plastic strain (-), validated."""

    plastic_strain: np.ndarray
    stress_pa: np.ndarray

    def __post_init__(self):
        ep = np.asarray(self.plastic_strain, dtype=float).ravel()
        sg = np.asarray(self.stress_pa, dtype=float).ravel()
        ctx = "hardening curve"
        if ep.size == 0 or ep.size != sg.size:
            raise MaterialError("hardening.points", (ep.size, sg.size),
                                "at least one (plastic strain, stress) pair, equal lengths", ctx)
        for name, arr in (("hardening.plastic_strain", ep), ("hardening.stress", sg)):
            bad = ~np.isfinite(arr)
            if bad.any():
                i = int(np.argmax(bad))
                raise MaterialError(f"{name}[{i}]", arr[i], "a finite number", ctx)
        if ep[0] < 0.0:
            raise MaterialError("hardening.plastic_strain[0]", ep[0], ">= 0", ctx)
        steps = np.diff(ep)
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0)) + 1
            raise MaterialError(f"hardening.plastic_strain[{i}]", ep[i],
                                f"strictly increasing (> {ep[i - 1]:g})", ctx)
        if (sg < 0).any():
            i = int(np.argmax(sg < 0))
            raise MaterialError(f"hardening.stress[{i}]", sg[i], ">= 0 Pa", ctx)
        if sg[0] <= 0.0:
            raise MaterialError("hardening.stress[0]", sg[0], "> 0 Pa (initial yield)", ctx)
        object.__setattr__(self, "plastic_strain", ep)
        object.__setattr__(self, "stress_pa", sg)

    @property
    def yield_pa(self) -> float:
        """Initial uniaxial yield stress (Pa)."""
        return float(self.stress_pa[0])

    def stress_at(self, plastic_strain) -> np.ndarray:
        """Yield stress (Pa) at the given plastic strain(s), with the documented extrapolation."""
        return interp_extrap(np.asarray(plastic_strain, dtype=float),
                             self.plastic_strain, self.stress_pa)

    @classmethod
    def from_csv(cls, path: str | Path) -> "HardeningCurve":
        """Read a curve from CSV columns `plastic_strain, stress_mpa` (a header row is optional)."""
        ep, s_mpa = read_two_column_csv(path, "plastic_strain", "stress_mpa")
        return cls(ep, s_mpa * 1e6)


def interp_extrap(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation, constant below xp[0], last-slope linear above xp[-1]."""
    y = np.interp(x, xp, fp)
    if xp.size >= 2:
        slope = (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
        above = x > xp[-1]
        y = np.where(above, fp[-1] + slope * (x - xp[-1]), y)
    return y


def read_two_column_csv(path: str | Path, xname: str, yname: str) -> tuple[np.ndarray, np.ndarray]:
    """Read two numeric columns from a CSV; raise MaterialError naming the file and row."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise MaterialError("csv", str(p), f"a readable CSV file ({exc.strerror})") from None
    xs, ys = [], []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row if c.strip() != ""]
        if not cells or cells[0].startswith("#"):
            continue
        if len(cells) < 2:
            raise MaterialError(f"{p.name}:{lineno}", row, f"two columns ({xname}, {yname})")
        try:
            x, y = float(cells[0]), float(cells[1])
        except ValueError:
            if not xs:  # a header row
                continue
            raise MaterialError(f"{p.name}:{lineno}", row, "numbers") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise MaterialError(f"{p.name}:{lineno}", row, "finite numbers")
        xs.append(x)
        ys.append(y)
    if len(xs) < 2:
        raise MaterialError("csv", str(p), f"at least two numeric rows of ({xname}, {yname})")
    return np.array(xs), np.array(ys)


def gibson_ashby_densification_strain(density_kg_m3: float,
                                      solid_density_kg_m3: float = PU_SOLID_DENSITY_KG_M3) -> float:
    """Engineering densification strain eps_D = 1 - 1.4 rho/rho_s (Gibson & Ashby)."""
    rel = density_kg_m3 / solid_density_kg_m3
    eps_d = 1.0 - 1.4 * rel
    if not 0.0 < eps_d < 1.0:
        raise MaterialError("density_kg_m3", density_kg_m3,
                            f"relative density below 1/1.4 of {solid_density_kg_m3:g} kg/m^3")
    return eps_d


def foam_curve(yield_pa: float, densification_strain: float, *,
               plateau_slope: float = FOAM_PLATEAU_SLOPE,
               exponent: float = FOAM_DENSIFICATION_EXPONENT,
               points: int = FOAM_TABLE_POINTS) -> HardeningCurve:
    """Build a foam hardening curve (see module docstring) from the yield stress (Pa)
    and the engineering densification strain (-)."""
    if not yield_pa > 0:
        raise MaterialError("yield_pa", yield_pa, "> 0 Pa")
    if not 0.0 < densification_strain < 1.0:
        raise MaterialError("densification_strain", densification_strain, "(0, 1)")
    ep_d = -math.log(1.0 - densification_strain)
    # Points cluster towards ep_D, where the curve bends.
    u = np.linspace(0.0, 1.0, points)
    ep = FOAM_TABLE_END * ep_d * (1.0 - (1.0 - u) ** 2)
    sig = yield_pa * (1.0 + plateau_slope * ep) / (1.0 - (ep / ep_d) ** exponent)
    return HardeningCurve(ep, sig)


def linear_curve(yield_pa: float, plastic_modulus_pa: float, max_strain: float = 1.0) -> HardeningCurve:
    """A two-point linear hardening curve sigma = sigma_y + H ep (H >= 0)."""
    return HardeningCurve(np.array([0.0, max_strain]),
                          np.array([yield_pa, yield_pa + plastic_modulus_pa * max_strain]))
