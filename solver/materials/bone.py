"""Human trabecular bone by bone mineral density (BMD, g/cc), thesis chapter 3.

Power laws (Soltanihafshejani et al. 2021, thesis Table 3.1):
    E = 2131 BMD^1.128 MPa, nu = 0.16, nu_p = (3 - k^2) / 6,
    k = 1.63 BMD^(+0.162).
The thesis prints the k exponent as -0.162, but its own Table 3.2 values for BMD
0.026, 0.062, 0.102 and 0.187 follow +0.162 (to 0.003), so + is the default and
`k_exponent_sign=-1` gives the printed law. Valid range: 0.026-0.207 g/cc.

Assumptions (not in the study), used for SPH masses and the hardening curve:
- apparent density rho_app = BMD / 0.6 (ash fraction of about 0.6 of the apparent
  mass), tissue density 2000 kg/m^3, so rho_rel = rho_app / 2000;
- compressive yield at a strain of 0.84 % (Kopperdahl & Keaveny 1998), i.e.
  sigma_y = 0.0084 E;
- densification at the Gibson-Ashby strain 1 - 1.4 rho_rel, with the foam curve shape.
"""
from __future__ import annotations

from .crushable_foam import CrushableFoam, associated_plastic_poisson
from .errors import MaterialError, require_range
from .hardening import foam_curve, gibson_ashby_densification_strain

BMD_RANGE_G_CC = (0.026, 0.207)
BONE_POISSON = 0.16
BONE_YIELD_STRAIN = 0.0084
ASH_FRACTION = 0.6
TISSUE_DENSITY_KG_M3 = 2000.0


def bone_modulus_pa(bmd_g_cc: float) -> float:
    """E = 2131 BMD^1.128 MPa, returned in Pa."""
    return 2131.0e6 * bmd_g_cc ** 1.128


def bone_k(bmd_g_cc: float, k_exponent_sign: int = +1) -> float:
    """k = 1.63 BMD^(sign * 0.162); see the module docstring for the sign."""
    if k_exponent_sign not in (-1, 1):
        raise MaterialError("k_exponent_sign", k_exponent_sign, "+1 or -1")
    return 1.63 * bmd_g_cc ** (k_exponent_sign * 0.162)


def bone_apparent_density_kg_m3(bmd_g_cc: float) -> float:
    return 1000.0 * bmd_g_cc / ASH_FRACTION


def bone_material(name: str, bmd_g_cc: float, youngs_modulus_pa: float, k: float,
                  plastic_poisson_ratio: float | None = None,
                  poisson_ratio: float = BONE_POISSON, source: str = "") -> CrushableFoam:
    """A crushable-foam bone material with the assumed density and hardening curve."""
    require_range("bmd_g_cc", bmd_g_cc, 0.0, 1.0, lo_open=True, context=f"material {name!r}")
    rho = bone_apparent_density_kg_m3(bmd_g_cc)
    eps_d = gibson_ashby_densification_strain(rho, TISSUE_DENSITY_KG_M3)
    curve = foam_curve(BONE_YIELD_STRAIN * youngs_modulus_pa, eps_d)
    return CrushableFoam(name=name, youngs_modulus_pa=youngs_modulus_pa,
                         poisson_ratio=poisson_ratio, density_kg_m3=rho, source=source,
                         k=k, hardening=curve, plastic_poisson_ratio=plastic_poisson_ratio)


def bone_from_bmd(bmd_g_cc: float, k_exponent_sign: int = +1) -> CrushableFoam:
    """Bone of any BMD within the power laws' range, by the power laws alone."""
    lo, hi = BMD_RANGE_G_CC
    require_range("bmd_g_cc", bmd_g_cc, lo, hi, context="bone power law")
    k = bone_k(bmd_g_cc, k_exponent_sign)
    return bone_material(f"bone-BMD-{bmd_g_cc:g}", bmd_g_cc, bone_modulus_pa(bmd_g_cc), k,
                         associated_plastic_poisson(k),
                         source=f"power laws, k exponent {k_exponent_sign * 0.162:+g}")
