"""The factors of the sensitivity study: what each one is, its default, its study
range, what is physical, and how a set of values becomes the SPH cage ramp's input.

Values are in edge units (mm, or dimensionless `-`). A factor is one of:
- absolute: the same value for both foam halves (plastic Poisson ratio, friction);
- scale: a multiplier on each half's preset value (E, k, densification strain);
- level: one of a few discrete set-ups (block edge, interface layout).
Defaults are the shipped model's (solver/materials/presets.toml, the built hardening
curves of solver/materials/hardening.py, solver/sph/drivers.py); `None` as a default
means "as the preset has it" (each half its own value) or "off".

Ranges and why (a range is what the study sweeps, the physical bounds are what a
user may ask for):
- plateau slope h 0-0.6: the built curve's h = 0.2 is an assumption (README); 0 is a
  flat plateau, 0.6 three times the assumed rise.
- densification strain x 0.85-1.15: the Gibson-Ashby estimate 1 - 1.4 rho/rho_s is
  an estimate; +/-15 % of it.
- densification exponent m 2-8: how abruptly the plateau ends (4 assumed).
- yield contrast 1.5-2.5 (30 PCF over 20 PCF yield, their geometric mean kept): the
  literature's ratios are 1.85 (Issa et al. 2023), 2.14 (Sawbones datasheet), 2.48
  (Schulze et al. 2018) (source study, Table 4.1).
- k x 0.8-1.2, E x 0.8-1.3: E of 20 PCF in ASTM F1839-08 is 167.5-257.5 MPa, 0.84-1.29
  times CF-Issa's 200 MPa; k is a fitted value, +/-20 %.
- plastic Poisson ratio 0-0.45: the study took 0.339 / 0.36 from another source;
  associated flow gives 0.355 / 0.377; 0 is the classic crushable-foam value.
- cage-foam friction 0-0.3 (the issue's band), wall friction 0-0.3.
- tensile cut-off 0.1-1 times each half's uniaxial yield (tensile mean stress; off by
  default).
- failure strength x 0.5-1.5 of the Sawbones datasheet's tensile and shear strengths
  (as ratios to its compressive strength, on each half's yield; solver/materials/
  failure.py): the foam fails in tension or shear and keeps compression only; off by
  default.
- cage edge radius 0-1 mm (sharp by default; machined cages have 0.2-1 mm).
- BSJ joint friction mu_j 0.05-0.15 (the rig's 0.08 is an assumption for lubricated
  steel on steel, rig/config.py; the band of benchmarks/results/bsj_friction_band_
  macro.csv): only for the BSJ procedure (`--procedure bsj`); the solver's ramp and
  FC have no joint (PROCEDURE_ONLY).
- block edge 22.4 (tested) or 25.4 mm (the study's FE cube).
- interface layout: across (the interface at x = 0 under the cage's 16 mm length: the
  study's), along (at y = 0 under its 12 mm width); uniform (the weak foam only, no
  interface: a symmetric control) may be set, not swept.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from solver.materials import CrushableFoam, foam_curve, foam_pair
from solver.materials.failure import with_failure
from solver.materials.hardening import (FOAM_DENSIFICATION_EXPONENT, FOAM_PLATEAU_SLOPE,
                                        gibson_ashby_densification_strain)

from controllers.errors import ConfigError

#: Interface layouts: where the weak (20 PCF) half lies, as a unit vector in the
#: foam's top plane; None: no interface (the weak foam throughout).
LAYOUTS = {"across": (-1.0, 0.0), "along": (0.0, -1.0), "uniform": None}


class StudyError(ConfigError):
    """Bad study input (names the CLI flag or factor, the value and what is allowed)."""


@dataclass(frozen=True)
class Factor:
    name: str
    unit: str
    label: str                       # the words the figure uses
    kind: str                        # absolute | scale | level
    default: object                  # None: the preset's own values, or off
    lo: object = None                # study range (absolute / scale), edge units
    hi: object = None
    physical: tuple = (-math.inf, math.inf, False, False)   # lo, hi, lo_open, hi_open
    levels: tuple = ()               # swept levels of a level factor
    choices: tuple = ()              # levels a user may set (superset of levels)

    def check(self, value, flag: str) -> object:
        """`value` if physical for this factor, else StudyError naming `flag`."""
        if self.kind == "level":
            allowed = self.choices or self.levels
            for c in allowed:
                if (isinstance(c, str) and str(value) == c) or (
                        not isinstance(c, str) and _num(value) is not None
                        and abs(_num(value) - c) < 1e-9):
                    return c
            raise StudyError(flag, value, f"{self.name} one of "
                             + " | ".join(str(c) for c in allowed))
        v = _num(value)
        lo, hi, lo_open, hi_open = self.physical
        ok = v is not None and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
        if not ok:
            unit = {"x": "times the preset", "-": "(dimensionless)"}.get(self.unit, self.unit)
            raise StudyError(flag, value, f"{self.name} in {'(' if lo_open else '['}{lo:g}, "
                             f"{hi:g}{')' if hi_open else ']'} {unit} (physical)")
        return v


def _num(value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


FACTORS = {f.name: f for f in (
    Factor("plateau_slope", "-", "plateau slope h of the hardening curve (-)", "absolute",
           FOAM_PLATEAU_SLOPE, 0.0, 0.6, (0.0, 10.0, False, False)),
    Factor("densification_strain", "x", "densification strain (x Gibson-Ashby)", "scale",
           1.0, 0.85, 1.15, (0.0, 1.5, True, False)),
    Factor("densification_exponent", "-", "densification exponent m (-)", "absolute",
           FOAM_DENSIFICATION_EXPONENT, 2.0, 8.0, (1.0, 50.0, False, False)),
    Factor("yield_contrast", "-", "yield contrast 30/20 PCF (-)", "absolute", None, 1.5, 2.5,
           (1.0, 10.0, False, False)),
    Factor("k", "x", "yield-stress ratio k (x preset)", "scale", 1.0, 0.8, 1.2,
           (0.0, 3.0 / 0.933, False, True)),
    Factor("plastic_poisson", "-", "plastic Poisson ratio nu_p (-)", "absolute", None, 0.0,
           0.45, (-1.0, 0.5, True, True)),
    Factor("youngs_modulus", "x", "Young's modulus E (x preset)", "scale", 1.0, 0.8, 1.3,
           (0.0, 100.0, True, False)),
    Factor("cage_friction", "-", "cage-foam friction (-)", "absolute", 0.15, 0.0, 0.3,
           (0.0, 2.0, False, False)),
    Factor("wall_friction", "-", "wall-foam friction (-)", "absolute", 0.15, 0.0, 0.3,
           (0.0, 2.0, False, False)),
    Factor("tension_cutoff", "x", "tensile cut-off (x uniaxial yield; default off)", "absolute",
           None, 0.1, 1.0, (0.0, 100.0, True, False)),
    Factor("failure_strength", "x", "failure strength (x datasheet; default no failure)",
           "absolute", None, 0.5, 1.5, (0.0, 100.0, True, False)),
    Factor("cage_edge_radius", "mm", "cage edge radius (mm)", "absolute", 0.0, 0.0, 1.0,
           (0.0, 4.9, False, False)),
    Factor("joint_friction", "-", "BSJ joint friction mu_j (-)", "absolute", None, 0.05, 0.15,
           (0.0, 1.0, False, False)),
    Factor("block_edge", "mm", "block edge (mm)", "level", 22.4, levels=(22.4, 25.4)),
    Factor("layout", "", "interface layout", "level", "across", levels=("across", "along"),
           choices=tuple(LAYOUTS)),
)}

#: Factors that apply to some procedures only (protocols/study.py PROCEDURES): the
#: rest are the foam's and the cage's, the same in every procedure.
PROCEDURE_ONLY = {"joint_friction": ("bsj",)}

#: What the study cannot vary yet, and why (reported with every study).
NOT_VARIED = {
    "interface bonding": "the SPH halves are one continuum across the interface (no gap, "
                         "no sliding or opening there); a contact interface is not built",
    "foam failure, beyond the criterion": "failure_strength scales the datasheet's "
                    "strengths; the criterion's form (Mohr-Coulomb with a tension cut-off, "
                    "compression kept after failure) is fixed; no erosion",
    "measured hardening curves": "no published post-yield curve of Sawbones 20/30 PCF "
                                 "was found to carry over (README): the curve factors vary "
                                 "the built curve instead",
    "loading rate and foam anisotropy": "the foam model is rate-independent and isotropic",
}


def literature_table() -> list[dict]:
    """The published 20 / 30 PCF figures (solver/materials/literature.toml), checked:
    each entry's pcf, source, and (lo, hi) of E and yield in MPa."""
    import tomllib
    from importlib import resources
    data = tomllib.loads(resources.files("solver.materials").joinpath(
        "literature.toml").read_text())
    rows = data.get("foam", [])
    for i, r in enumerate(rows):
        if r.get("pcf") not in (20, 30) or not r.get("source"):
            raise StudyError(f"literature.toml foam[{i}]", r, "pcf 20 | 30 and a source")
        for k in ("youngs_modulus_mpa", "yield_mpa"):
            v = r.get(k)
            if not (isinstance(v, list) and len(v) == 2 and 0 < v[0] <= v[1]):
                raise StudyError(f"literature.toml foam[{i}].{k}", v, "[lo, hi] MPa, 0 < lo <= hi")
    return rows


def resolve_values(overrides: dict) -> dict:
    """Every factor's value (edge units): the defaults, with `overrides` applied (checked)."""
    vals = {}
    for name, f in FACTORS.items():
        vals[name] = f.default
    for name, v in overrides.items():
        vals[name] = FACTORS[name].check(v, "--set")
    return vals


@dataclass(frozen=True)
class CaseInput:
    """The SPH cage ramp's input for one set of factor values (SI)."""

    weak: CrushableFoam
    strong: CrushableFoam
    edge_m: float
    layout: str
    cage_friction: float
    wall_friction: float
    cage_edge_radius_m: float

    @property
    def weak_direction(self) -> np.ndarray:
        """Unit vector (x, y, 0) from the cage middle towards the weak half (for the
        tilt sign); the uniform block takes -x."""
        d = LAYOUTS[self.layout] or (-1.0, 0.0)
        return np.array([d[0], d[1], 0.0])


def _rebuilt(m: CrushableFoam, yield_pa: float, eps_scale: float, slope: float,
             exponent: float) -> CrushableFoam:
    eps_d = gibson_ashby_densification_strain(m.density_kg_m3) * eps_scale
    if not 0.0 < eps_d < 1.0:
        raise StudyError("densification_strain", eps_scale,
                         f"a scale keeping {m.name}'s densification strain below 1")
    return replace(m, hardening=foam_curve(yield_pa, eps_d, plateau_slope=slope,
                                           exponent=exponent))


def case_input(family: str, values: dict) -> CaseInput:
    """Materials and set-up of one study point. The curve factors rebuild each half's
    built curve (hardening.foam_curve) from its preset yield; a preset whose curve is
    not a built one (a measured table) is refused for those factors."""
    weak, strong = foam_pair(family)
    built = [foam_curve(m.hardening.yield_pa, gibson_ashby_densification_strain(m.density_kg_m3))
             for m in (weak, strong)]
    for m, c in zip((weak, strong), built):
        if not (c.stress_pa.shape == m.hardening.stress_pa.shape
                and np.allclose(c.stress_pa, m.hardening.stress_pa, rtol=1e-12)):
            raise StudyError("--material", family, "a family with built hardening curves "
                             f"({m.name} has its own table; the curve factors do not apply)")
    y20, y30 = weak.hardening.yield_pa, strong.hardening.yield_pa
    c = values["yield_contrast"]
    if c is not None:
        g = math.sqrt(y20 * y30)
        y20, y30 = g / math.sqrt(c), g * math.sqrt(c)
    out = []
    for m, y in ((weak, y20), (strong, y30)):
        m = _rebuilt(m, y, values["densification_strain"], values["plateau_slope"],
                     values["densification_exponent"])
        k = m.k * values["k"]
        if not 0.0 <= k < 3.0:
            raise StudyError("k", values["k"], f"a scale keeping {m.name}'s k in [0, 3)")
        nup = m.plastic_poisson_ratio if values["plastic_poisson"] is None else \
            values["plastic_poisson"]
        tc = values["tension_cutoff"]
        m = replace(m, name=f"{m.name} (study)", k=k, plastic_poisson_ratio=nup,
                    youngs_modulus_pa=m.youngs_modulus_pa * values["youngs_modulus"],
                    tension_cutoff_pa=None if tc is None else tc * y)
        if values["failure_strength"] is not None:
            m = with_failure(m, values["failure_strength"])
        out.append(m)
    return CaseInput(out[0], out[1], values["block_edge"] * 1e-3, values["layout"],
                     values["cage_friction"], values["wall_friction"],
                     values["cage_edge_radius"] * 1e-3)


def build_model(case: CaseInput, resolution: int):
    """The foam block of `case` (solver.sph.geometry.block): the weak half where
    LAYOUTS puts it, the strong half opposite; five walls at the wall friction."""
    from solver.sph.geometry import block
    size = (case.edge_m,) * 3
    d = LAYOUTS[case.layout]
    if d is None:
        return block(size, resolution, [case.weak], friction=case.wall_friction)
    dx, dy = d
    return block(size, resolution, [case.weak, case.strong], friction=case.wall_friction,
                 mat=lambda x: np.where(x[:, 0] * dx + x[:, 1] * dy > 0.0, 0, 1))
