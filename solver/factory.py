"""Specimens by name: `make(name, ...)`, the rig's one way to build one.

A specimen module registers its builder with `solver.registry.register(name,
builder)` (re-exported here); the builder takes `(family, fixture, **options)` and
returns a `solver.specimen.Specimen`. This module imports every shipped specimen
module so they are all registered. Shipped:

- `macro`: the macro-element calibrated to SPH
  (solver/macro_element.py) in the given fixture coupling; option `calibration`: a
  calibration file of the family (default: the shipped solver/macro_<family>.toml);
- `winkler`: the reduced Winkler bed in the given fixture coupling (FC weld or BSJ);
- `linear`: a stiffness at the attachment point, always welded (the same K under
  either set-up), which is what controller analysis needs;
- `sph`: the SPH foam sandwich and cage behind a tangent proxy (solver/sph/specimen.py),
  registered when that module is imported (this module imports it last).
"""
from __future__ import annotations

import numpy as np

from solver.fixtures import FixtureCoupling
from solver.linear import LinearFoam
from solver.registry import make as _make
from solver.registry import names, no_options, register
from solver.errors import SpecimenError
from solver.macro_element import build_foam as build_macro
from solver.specimen import Specimen
from solver.winkler import WinklerParams, build_foam, load_params
import solver.sph.specimen  # noqa: F401  (registers "sph")

#: Small compression (m) at which the linear specimen's default stiffness is taken:
#: every Winkler column in contact, all of them elastic.
_LINEARISE_AT_M = 5e-6


def winkler(family: str = "CF-Issa", fixture: FixtureCoupling | None = None,
            params: WinklerParams | None = None, materials=None) -> Specimen:
    """The Winkler bed of a foam family (or an explicit (20 PCF, 30 PCF) pair) in a fixture."""
    return Specimen(build_foam(family, params, materials), fixture or FixtureCoupling())


def default_linear_stiffness(family: str = "CF-Issa") -> np.ndarray:
    """Elastic 6x6 tangent of the default Winkler specimen under the FC weld (symmetrised)."""
    w = winkler(family, FixtureCoupling(kind="fc"))
    w.respond(np.array([0.0, 0.0, -_LINEARISE_AT_M, 0.0, 0.0, 0.0]))
    K = w.tangent()
    return 0.5 * (K + K.T)


def _winkler(family, fixture, materials=None, winkler_overrides=None, **options):
    no_options("winkler", options)
    return winkler(family, fixture, load_params(overrides=winkler_overrides), materials)


def _linear(family, fixture, materials=None, winkler_overrides=None, **options):
    no_options("linear", options)
    return Specimen(LinearFoam(default_linear_stiffness(family)), FixtureCoupling("fc"))


def _macro(family, fixture, materials=None, winkler_overrides=None, calibration=None,
           **options):
    no_options("macro", options)
    if materials is not None:
        raise SpecimenError("materials", materials, "not set: the macro-element is calibrated "
                            "per foam family (vivo-bench calibrate --from-sph)")
    if winkler_overrides is not None:
        raise SpecimenError("winkler_overrides", winkler_overrides,
                            "not set: they apply to the winkler specimen only")
    return Specimen(build_macro(family, calibration), fixture or FixtureCoupling())


register("macro", _macro)
register("winkler", _winkler)
register("linear", _linear)


def make(name: str, family: str = "CF-Issa", fixture: FixtureCoupling | None = None,
         materials=None, winkler_overrides: dict | None = None, **options):
    """A fresh specimen by registered name (solver/registry.py)."""
    return _make(name, family, fixture, materials=materials, winkler_overrides=winkler_overrides,
                 **options)


#: The specimen `run`, `compare` and everything built on them use unless told: the
#: macro-element calibrated to SPH (its FC/BSJ answer has the SPH's structure).
DEFAULT = "macro"
#: Registered names at import (the CLI's choices).
SPECIMENS = names()
__all__ = ["make", "register", "names", "winkler", "default_linear_stiffness", "SPECIMENS"]
