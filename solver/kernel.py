"""One compiled entry point for every specimen: `respond(kind, fpar, cols, env, state, pose, wrench)`.

The rig's tick loop calls this each tick; it dispatches on the specimen's kind code
(solver/linear.py, solver/winkler.py with its FC or BSJ coupling). A new specimen
adds a kind here. Returns a status code of solver/specimen.py.
"""
from __future__ import annotations

from numba import njit

from solver.ball_joint import respond_bsj
from solver.linear import respond_linear
from solver.specimen import KIND_LINEAR, KIND_WINKLER_BSJ
from solver.winkler import foam_wrench


@njit(cache=True)
def respond(kind, fpar, cols, env, state, pose, wrench):
    """Wrench on the rig (N, N.m) at the attachment point for `pose` (m, rad); commits."""
    if kind == KIND_LINEAR:
        return respond_linear(fpar, state, pose, wrench)
    if kind == KIND_WINKLER_BSJ:
        return respond_bsj(fpar, cols, env, state, pose, wrench)
    # FC weld: the cage pose is the rig pose, the foam wrench goes straight to the rig
    foam_wrench(fpar, cols, env, state, pose, True, wrench)
    return 0

