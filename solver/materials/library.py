"""Materials as data: the shipped presets (presets.toml), user TOML files and foam pairs.

A material entry (TOML table) has `model` = crushable_foam | bone_crushable_foam |
linear_elastic | plastic_kinematic and keys with labelled units (`*_mpa`,
`density_kg_m3`, `bmd_g_cc`). A crushable foam takes its hardening curve from
`hardening_csv` (plastic_strain, stress_mpa), from inline arrays
`hardening_plastic_strain` + `hardening_stress_mpa`, or builds one from `yield_mpa`
and its density (hardening.foam_curve). Unknown keys are errors.
"""
from __future__ import annotations

import tomllib
from functools import lru_cache
from importlib import resources
from pathlib import Path

from .base import Material
from .bone import bone_material
from .crushable_foam import CrushableFoam
from .elastic import LinearElastic
from .errors import MaterialError, read_toml, require_finite
from .hardening import (PU_SOLID_DENSITY_KG_M3, HardeningCurve, foam_curve,
                        gibson_ashby_densification_strain)
from .plastic_kinematic import PlasticKinematic

_COMMON = {"model", "source", "youngs_modulus_mpa", "poisson_ratio", "density_kg_m3"}
_KEYS = {
    "crushable_foam": _COMMON | {"k", "plastic_poisson_ratio", "yield_mpa", "hardening_csv",
                                 "hardening_plastic_strain", "hardening_stress_mpa",
                                 "tension_cutoff_mpa", "solid_density_kg_m3"},
    "bone_crushable_foam": (_COMMON - {"density_kg_m3"}) | {"bmd_g_cc", "k",
                                                            "plastic_poisson_ratio"},
    "linear_elastic": _COMMON,
    "plastic_kinematic": _COMMON | {"yield_mpa", "tangent_modulus_mpa", "failure_strain"},
}

#: Foam families for the two-density sandwich: family -> (20 PCF preset, 30 PCF preset).
FOAM_FAMILIES = {"CF-Issa": ("CF-Issa-20", "CF-Issa-30"),
                 "CF-Schulze": ("CF-Schulze-20", "CF-Schulze-30")}


def _num(d: dict, key: str, ctx: str, default=None):
    if key not in d:
        if default is None:
            raise MaterialError(key, "missing", "a number", ctx)
        return default
    return require_finite(key, d[key], ctx)


def _foam_hardening(d: dict, ctx: str, base: Path | None) -> HardeningCurve:
    if "hardening_csv" in d:
        path = Path(d["hardening_csv"])
        if base is not None and not path.is_absolute():
            path = base / path
        return HardeningCurve.from_csv(path)
    if "hardening_plastic_strain" in d or "hardening_stress_mpa" in d:
        ep = d.get("hardening_plastic_strain", [])
        s = d.get("hardening_stress_mpa", [])
        try:
            return HardeningCurve([float(x) for x in ep], [float(x) * 1e6 for x in s])
        except (TypeError, ValueError):
            raise MaterialError("hardening_stress_mpa", s, "arrays of numbers", ctx) from None
    rho = _num(d, "density_kg_m3", ctx)
    rho_s = _num(d, "solid_density_kg_m3", ctx, PU_SOLID_DENSITY_KG_M3)
    return foam_curve(_num(d, "yield_mpa", ctx) * 1e6,
                      gibson_ashby_densification_strain(rho, rho_s))


def material_from_dict(name: str, d: dict, base: Path | None = None) -> Material:
    """Build and validate one material from a TOML table (see module docstring)."""
    ctx = f"material {name!r}"
    model = d.get("model")
    if model not in _KEYS:
        raise MaterialError("model", model, " | ".join(sorted(_KEYS)), ctx)
    unknown = sorted(set(d) - _KEYS[model])
    if unknown:
        raise MaterialError(unknown[0], d[unknown[0]], "one of " + ", ".join(sorted(_KEYS[model])), ctx)
    E = _num(d, "youngs_modulus_mpa", ctx) * 1e6
    nu = _num(d, "poisson_ratio", ctx)
    src = str(d.get("source", ""))
    if model == "bone_crushable_foam":
        return bone_material(name, _num(d, "bmd_g_cc", ctx), E, _num(d, "k", ctx),
                             d.get("plastic_poisson_ratio"), nu, src)
    rho = _num(d, "density_kg_m3", ctx)
    if model == "linear_elastic":
        return LinearElastic(name=name, youngs_modulus_pa=E, poisson_ratio=nu,
                             density_kg_m3=rho, source=src)
    if model == "plastic_kinematic":
        ef = d.get("failure_strain")
        return PlasticKinematic(name=name, youngs_modulus_pa=E, poisson_ratio=nu,
                                density_kg_m3=rho, source=src,
                                yield_pa=_num(d, "yield_mpa", ctx) * 1e6,
                                tangent_modulus_pa=_num(d, "tangent_modulus_mpa", ctx, 0.0) * 1e6,
                                failure_strain=None if ef is None else require_finite(
                                    "failure_strain", ef, ctx))
    tcut = d.get("tension_cutoff_mpa")
    return CrushableFoam(name=name, youngs_modulus_pa=E, poisson_ratio=nu, density_kg_m3=rho,
                         source=src, k=_num(d, "k", ctx),
                         plastic_poisson_ratio=d.get("plastic_poisson_ratio"),
                         hardening=_foam_hardening(d, ctx, base),
                         tension_cutoff_pa=None if tcut is None else require_finite(
                             "tension_cutoff_mpa", tcut, ctx) * 1e6)


@lru_cache(maxsize=1)
def _preset_tables() -> dict:
    text = resources.files(__package__).joinpath("presets.toml").read_text()
    return tomllib.loads(text)


def preset_names() -> list[str]:
    return list(_preset_tables())


@lru_cache(maxsize=None)
def preset(name: str) -> Material:
    """A shipped preset by name (see presets.toml); MaterialError lists the names."""
    tables = _preset_tables()
    if name not in tables:
        raise MaterialError("material", name, "one of " + ", ".join(tables))
    return material_from_dict(name, tables[name])


def load_toml(path: str | Path) -> dict[str, Material]:
    """Every material table of a user TOML file, validated; names are the table keys."""
    p = Path(path)
    data = read_toml(p, "toml")
    return {name: material_from_dict(name, d, p.parent) for name, d in data.items()}


def resolve(name_or_path: str) -> Material:
    """A preset name, or `FILE.toml` (its only material) or `FILE.toml:NAME`."""
    if ".toml" in name_or_path:
        path, _, key = name_or_path.partition(".toml")
        mats = load_toml(path + ".toml")
        key = key.lstrip(":")
        if key:
            if key not in mats:
                raise MaterialError("material", key, "one of " + ", ".join(mats))
            return mats[key]
        if len(mats) != 1:
            raise MaterialError("material", name_or_path, "FILE.toml:NAME when the file holds several")
        return next(iter(mats.values()))
    return preset(name_or_path)


def foam_pair(family: str) -> tuple[Material, Material]:
    """(20 PCF, 30 PCF) materials of a foam family, e.g. `CF-Issa`."""
    if family not in FOAM_FAMILIES:
        raise MaterialError("material", family, "one of " + ", ".join(FOAM_FAMILIES))
    weak, strong = FOAM_FAMILIES[family]
    return preset(weak), preset(strong)


def foam_to_toml(material: CrushableFoam) -> str:
    """A crushable foam as a TOML table that `load_toml` reads back to the same material."""
    c = material.hardening
    lines = [
        f'["{material.name}"]',
        'model = "crushable_foam"',
        f'source = "{material.source}"',
        f"youngs_modulus_mpa = {material.youngs_modulus_pa / 1e6!r}",
        f"poisson_ratio = {material.poisson_ratio!r}",
        f"k = {material.k!r}",
        f"plastic_poisson_ratio = {material.plastic_poisson_ratio!r}",
        f"density_kg_m3 = {material.density_kg_m3!r}",
        "hardening_plastic_strain = [" + ", ".join(repr(float(x)) for x in c.plastic_strain) + "]",
        "hardening_stress_mpa = [" + ", ".join(repr(float(x) / 1e6) for x in c.stress_pa) + "]",
    ]
    if material.tension_cutoff_pa is not None:
        lines.append(f"tension_cutoff_mpa = {material.tension_cutoff_pa / 1e6!r}")
    return "\n".join(lines) + "\n"
