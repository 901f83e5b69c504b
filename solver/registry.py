"""The specimen registry: `register(name, builder)`, `make(name, ...)`, `names()`.

A builder is `builder(family, fixture, **options) -> solver.specimen.Specimen`;
a specimen module registers its own builder when imported, and solver/factory.py
imports every shipped specimen module, so `solver.factory.make` knows them all.
"""
from __future__ import annotations

from typing import Callable

from solver.errors import SpecimenError
from solver.fixtures import FixtureCoupling

_BUILDERS: dict[str, Callable] = {}


def register(name: str, builder: Callable) -> None:
    """Make `make(name, ...)` build a specimen with `builder(family, fixture, **options)`."""
    _BUILDERS[name] = builder


def names() -> tuple[str, ...]:
    return tuple(_BUILDERS)


def make(name: str, family: str = "CF-Issa", fixture: FixtureCoupling | None = None,
         **options):
    """A fresh specimen by registered name; options not for that builder are refused."""
    if name not in _BUILDERS:
        raise SpecimenError("specimen", name, " | ".join(_BUILDERS))
    return _BUILDERS[name](family, fixture or FixtureCoupling(), **options)


def no_options(name: str, options: dict) -> None:
    """Refuse options a builder does not take (None means not given)."""
    for k, v in options.items():
        if v is not None:
            raise SpecimenError(k, v, f"not set: the {name} specimen takes no such option")
