"""Failure of the crushable foam: a tension and shear criterion, off by default.

Criterion (principal stresses s1 >= s2 >= s3, tension positive), either of
- tension: s1 >= sigma_t (a tension cut-off);
- shear, Mohr-Coulomb, where a principal stress is tensile (s1 > 0):
  (s1 - s3) / 2 + (s1 + s3) / 2 sin(phi) >= tau_s, with tau_s the strength in pure
  shear (c cos phi) and sin(phi) = 2 tau_s / sigma_t - 1, so the line passes through
  uniaxial tension at sigma_t. Without principal tension the foam crushes (the
  plasticity's cap) and does not fail: the line, fitted to tension and shear, meets
  uniaxial compression at 2 tau_s / (1 - sin phi), only 2.2 and 1.15 times the 20 and
  30 PCF crush stresses, and without this gate the column under a cage failed at 3.3
  kN and the block collapsed (benchmarks/results/failure_cage_6_ungated).
A failed particle carries no tension; its pressure p (compression positive) follows
the foam's own response to the volumetric strain, and its deviatoric stress is
friction-like (solver/sph/stress.py): an elastic trial (2 G times the deviatoric
strain increments) returned radially onto sqrt(J2) <= mu p, a cohesionless
Drucker-Prager cone. In pure shear under pressure p (sqrt(J2) = tau) that is tau <=
mu p, the Mohr-Coulomb line with its cohesion lost. mu (`residual_friction`) is by
default the foam's own line's sin(phi) (0.54 for 20 PCF, 0.27 for 30 PCF from the
datasheet ratios): the cohesion-softening idealisation of a frictional solid, where
failure removes the cohesion and keeps the friction. That is a stated assumption,
not a measurement of crushed Sawbones debris (none was found); 0 gives the
compression-only particle of the first version, which let the column under the cage
flow out sideways (65 % of the particles failed at 4 kN,
benchmarks/results/failure_cage_6). Strengths come from the Sawbones datasheet's tensile and shear
strengths (solver/materials/literature.toml, [[strength]]), as ratios to its
compressive strength, applied to each preset's own uniaxial yield and scaled by
`scale` (the study's failure_strength factor).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .errors import MaterialError

#: How far (relative) a foam's density may lie from a datasheet grade's to take its
#: strength ratios.
DENSITY_MATCH = 0.1


@dataclass(frozen=True)
class FoamFailure:
    """Tensile strength and pure-shear strength (Pa) of the failure criterion."""

    tensile_pa: float
    shear_pa: float
    residual_friction: float | None = None   # mu of the failed foam (-); None: sin(phi)

    def __post_init__(self):
        t, s = self.tensile_pa, self.shear_pa
        mu = self.residual_friction
        if mu is not None and not (isinstance(mu, (int, float)) and math.isfinite(mu)
                                   and 0.0 <= mu < 1.0):
            raise MaterialError("failure residual_friction", mu, "in [0, 1) (sqrt(J2) <= mu p)")
        if not (math.isfinite(t) and t > 0.0):
            raise MaterialError("failure tensile_pa", t, "> 0 Pa")
        # sin(phi) in [0, 1): the Mohr-Coulomb line through uniaxial tension at sigma_t
        if not (math.isfinite(s) and 0.5 * t <= s < t):
            raise MaterialError("failure shear_pa", s,
                                f"in [tensile/2, tensile) = [{0.5 * t:g}, {t:g}) Pa")

    @property
    def sin_phi(self) -> float:
        return 2.0 * self.shear_pa / self.tensile_pa - 1.0

    @property
    def residual_mu(self) -> float:
        """The failed foam's friction mu (-): sqrt(J2) <= mu p."""
        return self.sin_phi if self.residual_friction is None else float(self.residual_friction)

    def uniaxial_compression_pa(self) -> float:
        """Where the shear line meets uniaxial compression (Pa, magnitude)."""
        return 2.0 * self.shear_pa / (1.0 - self.sin_phi)


def strength_table() -> list[dict]:
    """The [[strength]] entries of literature.toml, checked."""
    import tomllib
    from importlib import resources
    rows = tomllib.loads(resources.files("solver.materials").joinpath(
        "literature.toml").read_text()).get("strength", [])
    for i, r in enumerate(rows):
        for k in ("density_kg_m3", "compressive_mpa", "tensile_mpa", "shear_mpa"):
            if not (isinstance(r.get(k), (int, float)) and r[k] > 0):
                raise MaterialError(f"literature.toml strength[{i}].{k}", r.get(k), "> 0")
        if not r.get("source"):
            raise MaterialError(f"literature.toml strength[{i}].source", None, "a citation")
    return rows


def datasheet_failure(material, scale: float = 1.0) -> FoamFailure:
    """The failure strengths of `material` (a CrushableFoam): the datasheet grade of
    its density, its tensile / compressive and shear / compressive ratios times the
    material's uniaxial yield, times `scale`."""
    if not (math.isfinite(scale) and scale > 0.0):
        raise MaterialError("failure scale", scale, "> 0")
    rho = material.density_kg_m3
    rows = strength_table()
    best = min(rows, key=lambda r: abs(r["density_kg_m3"] - rho))
    if abs(best["density_kg_m3"] - rho) > DENSITY_MATCH * rho:
        raise MaterialError("density_kg_m3", rho, "within 10 % of a datasheet grade (" +
                            ", ".join(f"{r['density_kg_m3']:g}" for r in rows) + " kg/m^3)"
                            f" for the failure strengths of {material.name!r}")
    y = material.hardening.yield_pa * scale
    return FoamFailure(tensile_pa=y * best["tensile_mpa"] / best["compressive_mpa"],
                       shear_pa=y * best["shear_mpa"] / best["compressive_mpa"])


def with_failure(material, scale: float = 1.0):
    """`material` with the datasheet failure criterion (datasheet_failure)."""
    return replace(material, failure=datasheet_failure(material, scale))
