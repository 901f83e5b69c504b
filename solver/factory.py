"""Specimens by name: `make("winkler" | "linear", ...)`, the rig's one way to build one.

The Winkler bed solves its fixture coupling (FC weld or BSJ friction joint) inside;
the linear stand-in is a stiffness at the attachment point and has no fixture of its
own (the same K under either set-up), which is what controller analysis needs.
"""
from __future__ import annotations

import numpy as np

from solver.fixtures import FixtureCoupling
from solver.linear import LinearSpecimen
from solver.specimen import SpecimenError
from solver.winkler import build, load_params

SPECIMENS = ("winkler", "linear")
#: Small compression (m) at which the linear specimen's default stiffness is taken:
#: every Winkler column in contact, all of them elastic.
_LINEARISE_AT_M = 5e-6


def default_linear_stiffness(family: str = "CF-Issa") -> np.ndarray:
    """Elastic 6x6 tangent of the default Winkler specimen under the FC weld (symmetrised)."""
    w = build(family, FixtureCoupling(kind="fc"))
    w.respond(np.array([0.0, 0.0, -_LINEARISE_AT_M, 0.0, 0.0, 0.0]))
    K = w.tangent()
    return 0.5 * (K + K.T)


def make(name: str, family: str = "CF-Issa", fixture: FixtureCoupling | None = None,
         materials=None, winkler_overrides: dict | None = None):
    """A fresh specimen: the reduced Winkler bed (default) or the linear stand-in."""
    if name not in SPECIMENS:
        raise SpecimenError("specimen", name, " | ".join(SPECIMENS))
    if name == "linear":
        return LinearSpecimen(default_linear_stiffness(family))
    return build(family, fixture, load_params(overrides=winkler_overrides), materials)
