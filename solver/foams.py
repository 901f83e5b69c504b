"""The compiled foam dispatch: `foam_wrench(kind, par, state, cage_pose, commit, w)`.

One branch per foam-model code of solver/codes.py; the fixture couplings
(solver/dispatch.py, solver/ball_joint.py) reach any foam only through this.
"""
from __future__ import annotations

from numba import njit

from solver.codes import (FOAM_LINEAR, FOAM_MACRO, FOAM_PROXY, FOAM_WINKLER, P_FOAM_PAR,
                          P_FOAM_STATE, STATUS_FAILED)
from solver.linear import foam_linear
from solver.macro_element import foam_macro
from solver.proxy import foam_proxy
from solver.winkler import foam_winkler


@njit(cache=True, inline="always")
def foam_wrench(kind, par, state, cp, commit, w):
    """Wrench (N, N.m) of foam `kind` on the cage at its bottom-face centre for cage
    pose cp (m, rad); commits the foam's path-dependent state when `commit`."""
    po = int(par[P_FOAM_PAR])
    so = int(par[P_FOAM_STATE])
    if kind == FOAM_WINKLER:
        return foam_winkler(par, po, state, so, cp, commit, w)
    if kind == FOAM_MACRO:
        return foam_macro(par, po, state, so, cp, commit, w)
    if kind == FOAM_LINEAR:
        return foam_linear(par, po, state, so, cp, commit, w)
    if kind == FOAM_PROXY:
        return foam_proxy(par, po, state, so, cp, commit, w)
    return STATUS_FAILED
