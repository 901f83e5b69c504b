"""The one compiled entry point for every specimen: `respond(kind, par, state, pose, wrench)`.

The rig's tick loop calls this each tick with the handle `Specimen.kernel()` gives
(solver/specimen.py); layouts and codes: solver/codes.py. It applies the specimen's
fixture coupling (par[P_FIXTURE]) around its foam model (`kind`, dispatched in
solver/foams.py), so a new foam model touches neither this file nor the rig.
"""
from __future__ import annotations

from numba import njit

from solver.ball_joint import respond_bsj
from solver.codes import FIXTURE_JOINT, P_FIXTURE, S_CAGE
from solver.foams import foam_wrench


@njit(cache=True, inline="always")
def respond(kind, par, state, pose, wrench):
    """Wrench on the rig (N, N.m) at the attachment point for rig `pose` (m, rad);
    commits the step into `state` (its committed cage pose at S_CAGE). Returns a
    STATUS_* code."""
    if int(par[P_FIXTURE]) == FIXTURE_JOINT:
        return respond_bsj(kind, par, state, pose, wrench)
    # FC weld: the cage pose is the rig pose, the foam wrench goes straight to the rig
    status = foam_wrench(kind, par, state, pose, True, wrench)
    for k in range(6):
        state[S_CAGE + k] = pose[k]
    return status
