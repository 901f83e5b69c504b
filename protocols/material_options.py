"""The foam-pair options every front-end that runs the SOP shares (`run`, `compare`, the console).

    --material CF-Issa | CF-Schulze | PAIR.toml      the pair (shipped family, case-insensitive,
                                                     or a TOML file holding both halves)
    --weak-material NAME | FILE.toml[:NAME]          the 20 PCF (weaker) half alone
    --strong-material NAME | FILE.toml[:NAME]        the 30 PCF (stronger) half alone

A half given alone replaces that half of `--material`'s pair. A pair file holds exactly
two crushable foams; the one with the lower initial yield stress is the weaker half.
Every material is read and validated as `vivo-bench material show` reads it
(solver.materials.resolve); an error names the flag, the value and what is allowed.
`add_material_options(parser)` adds the flags, `foam_choice(args)` resolves them.
"""
from __future__ import annotations

from dataclasses import dataclass

from solver.materials import FOAM_FAMILIES, CrushableFoam, MaterialError, load_toml, resolve

DEFAULT_FAMILY = "CF-Issa"


@dataclass(frozen=True)
class FoamChoice:
    """The foam pair a run uses.

    family: the shipped family the choice starts from (labels, and the linear stand-in's
    stiffness, which is the family's); materials: (weak, strong) when a file or a single
    half was given, else None (the family's presets); label: what the summary prints."""
    family: str
    materials: tuple | None
    label: str


def add_material_options(p, default: str = DEFAULT_FAMILY) -> None:
    families = " | ".join(FOAM_FAMILIES)
    p.add_argument("--material", default=default, metavar="FAMILY|PAIR.toml",
                   help=f"foam pair: a shipped family ({families}; case-insensitive) or a TOML "
                        f"file with the two crushable foams, the weaker one (lower yield) being "
                        f"the 20 PCF half (default: {default})")
    p.add_argument("--weak-material", default=None, metavar="NAME|FILE.toml[:NAME]",
                   help="the 20 PCF (weaker) half only: a preset or a material TOML, e.g. one "
                        "`vivo-bench material fit` wrote (default: the pair's)")
    p.add_argument("--strong-material", default=None, metavar="NAME|FILE.toml[:NAME]",
                   help="the 30 PCF (stronger) half only (default: the pair's)")


def _foam(flag: str, value: str):
    try:
        m = resolve(value)
    except MaterialError as exc:
        raise MaterialError(exc.field, exc.value, exc.allowed, context=flag) from None
    if not isinstance(m, CrushableFoam):
        raise MaterialError(flag, value, f"a crushable foam (this is {type(m).__name__})")
    return m


def _family(value: str) -> str | None:
    for name in FOAM_FAMILIES:
        if name.lower() == value.lower():
            return name
    return None


def _pair_file(value: str) -> tuple:
    try:
        mats = list(load_toml(value).values())
    except MaterialError as exc:
        raise MaterialError(exc.field, exc.value, exc.allowed, context="--material") from None
    if len(mats) != 2 or not all(isinstance(m, CrushableFoam) for m in mats):
        raise MaterialError("--material", value, "a TOML file with exactly two crushable foams "
                            "(for one half use --weak-material / --strong-material)")
    weak, strong = sorted(mats, key=lambda m: m.hardening.yield_pa)
    return weak, strong


def foam_choice(material: str = DEFAULT_FAMILY, weak: str | None = None,
                strong: str | None = None) -> FoamChoice:
    """Resolve the three options (values as typed) into a FoamChoice; MaterialError if bad."""
    family = _family(material)
    if family is None and material.lower().endswith(".toml"):
        pair = _pair_file(material)
        family = DEFAULT_FAMILY
    elif family is None:
        raise MaterialError("--material", material,
                            " | ".join(FOAM_FAMILIES) + " | PAIR.toml (a file with both halves)")
    else:
        pair = None
    if pair is None and weak is None and strong is None:
        return FoamChoice(family, None, family)
    if pair is None:
        from solver.materials import foam_pair
        pair = foam_pair(family)
    w = _foam("--weak-material", weak) if weak is not None else pair[0]
    s = _foam("--strong-material", strong) if strong is not None else pair[1]
    if w.hardening.yield_pa >= s.hardening.yield_pa:
        raise MaterialError("--weak-material", w.name,
                            f"a foam weaker than the strong half {s.name} (initial yield "
                            f"{w.hardening.yield_pa / 1e6:.3g} MPa >= "
                            f"{s.hardening.yield_pa / 1e6:.3g} MPa)")
    return FoamChoice(family, (w, s), f"{w.name}/{s.name}")


def foam_choice_from_args(args) -> FoamChoice:
    """foam_choice() of an argparse namespace built with add_material_options()."""
    return foam_choice(args.material, args.weak_material, args.strong_material)
