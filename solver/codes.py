"""The specimen seam: kind and status codes and every packed index, with units (a leaf).

This module imports nothing from the project, so every specimen, fixture coupling,
the compiled dispatch (solver/dispatch.py) and the rig's tick loop can import it
without a circle.

How a specimen plugs in (a newcomer needs only this page)
--------------------------------------------------------
A specimen is a *foam model* wrapped in a *fixture coupling* (solver/specimen.py,
`Specimen(foam, fixture)`):

- The foam model answers "the wrench (N, N.m) the foam exerts on the rigid cage at
  its bottom-face centre, for a cage pose (m, rad; bottom-face centre relative to
  its zero-load position on the foam surface)". Compiled side: one numba function
  `foam_<name>(par, po, state, so, cage_pose, commit, w) -> status` over the whole
  packed arrays with the foam's own offsets `po` (into par) and `so` (into state);
  it may change its state only when `commit` is true, and it must allocate nothing
  (the tick loop is compiled without numba's runtime, rig/tick_loop.py: scratch
  lives in the state block). Host side: an object with
  `kind` (a FOAM_* code below), `parameters()` (its 1-D float64 par block),
  `initial_state()` (its 1-D float64 state block), `fields_of(state_block)`,
  `describe()`, `weak_side` and, if it ever returns STATUS_RESOLVE,
  `resolve(state_block, cage_pose)`, which re-solves it outside the tick loop.
- The fixture coupling (FIXTURE_WELD = FC indenter, FIXTURE_JOINT = BSJ
  ball-and-socket) turns the rig pose into the cage pose and the foam wrench into
  the wrench on the rig, with its own parameters (P_J_*) and state (S_J_*). It
  works for any foam model: it calls the foam only through the dispatch.

To add a foam model: give it a FOAM_* code here, its kernel in its own module,
one branch in `solver.foams.foam_wrench`, and register a builder by name
(`solver.registry.register(name, builder)`, builder(family, fixture, **options) ->
Specimen) in the module that defines it; solver/factory.py imports that module so
`make(name, ...)` finds it. A model solved outside the tick loop (SPH) needs no
kernel of its own: it uses FOAM_PROXY (solver/proxy.py) and writes the X_* block in
its `resolve`. No rig file changes: the rig sees
`Specimen.respond / tangent / state / resolve` and the compiled handle
`Specimen.kernel() -> (kind, par, state)` its tick loop passes to
`solver.dispatch.respond(kind, par, state, pose, wrench) -> status`.

Statuses: STATUS_OK; STATUS_RESOLVE (the host must call `Specimen.resolve()` before
the next tick, e.g. an SPH tangent proxy whose pose left its trust region: the
wrench returned is the extrapolation); STATUS_FAILED (the specimen could not
equilibrate: the rig aborts and holds).

Axis order of every pose and wrench 6-array: x (AP), y (ML), z (SI), rx (AA),
ry (FE), rz (IE) (rig/axes.py names them); SI units: m and rad, N and N.m.
"""
from __future__ import annotations

# ---------------------------------------------------------------- statuses
STATUS_OK = 0
STATUS_RESOLVE = 1
STATUS_FAILED = 2

# ---------------------------------------------------------------- kinds
#: Foam-model codes (the `kind` argument of the compiled dispatch).
FOAM_LINEAR = 0       # constant 6x6 stiffness (solver/linear.py)
FOAM_WINKLER = 1      # reduced Winkler bed (solver/winkler.py)
FOAM_PROXY = 2        # tangent proxy of a host-solved model, e.g. SPH (solver/proxy.py)
FOAM_MACRO = 3        # macro-element calibrated to SPH (solver/macro_element.py; its
                      # block's layout: solver/macro_layout.py)
FOAM_NAMES = ("linear", "winkler", "proxy", "macro")

#: Fixture-coupling codes (par[P_FIXTURE]).
FIXTURE_WELD = 0      # FC indenter welded to the cage top: cage pose = rig pose
FIXTURE_JOINT = 1     # BSJ ball-and-socket friction joint
FIXTURE_NAMES = ("fc", "bsj")

# ---------------------------------------------------------------- par header
# The packed parameter vector `par` (float64) of a Specimen: this header, then the
# foam's own block from par[P_FOAM_PAR].
P_FIXTURE = 0         # fixture code (FIXTURE_*)
P_FOAM_PAR = 1        # offset of the foam's parameter block in par (index)
P_FOAM_STATE = 2      # offset of the foam's state block in state (index)
P_J_HEIGHT = 3        # BSJ: joint centre above the cage's bottom-face centre (m)
P_J_MU = 4            # BSJ: joint friction coefficient mu_j (1)
P_J_RADIUS = 5        # BSJ: ball radius r, friction torque |tau| <= mu_j |F| r (m)
P_J_STICK = 6         # BSJ: stick-slip regularisation angle (rad)
P_SCRATCH = 7         # offset of the fixture's scratch in state (index): the end of the
                      # live state (header + foam block). BSJ: the joint solve's trial
                      # foam wrench (6) and cage pose (6), then a copy of the live state
                      # it puts back between trials (solver/ball_joint.py), so the kernel
                      # allocates nothing; FC: none (the state ends there)
NP_HEAD = 8

# ---------------------------------------------------------------- state header
# The packed state vector `state` (float64), owned by the kernel: this header, then
# the foam's own block from state[par[P_FOAM_STATE]].
S_CAGE = 0            # committed cage pose, bottom-face centre (6: m, rad)
S_J_PHI = 6           # BSJ: cage tilt relative to the pushrod about x, y (2: rad)
S_J_SLIP = 8          # BSJ: slipped part of that tilt (2: rad)
S_J_STEP = 10         # BSJ: last tick's change of that tilt (2: rad), the predictor
S_J_JAC = 12          # BSJ: d(foam moment about the joint)/d(tilt) (4, row-major: N.m/rad),
                      # carried from tick to tick (solver/ball_joint.py)
S_J_JOK = 16          # BSJ: 1 while S_J_JAC holds an estimate, 0 before the first contact
S_J_FAIL = 17         # BSJ: moment residual left when the joint solve failed (2: N.m, and
                      # the limit it exceeded, N.m); 0 while it never failed
NS_HEAD = 19
#: BSJ scratch entries (offsets from state[par[P_SCRATCH]]): trial foam wrench, trial
#: cage pose, then the copy of the live state.
SC_WF = 0
SC_CP = 6
SC_COPY = 12

# ---------------------------------------------------------------- foam blocks
# Linear foam block (offsets from its par block; state block empty).
L_K = 0               # 36: stiffness row-major (N/m, N/rad, N.m/m, N.m/rad)
L_POSE0 = 36          # 6: pose of zero wrench (m, rad)
NL_PAR = 42

# Winkler foam block (offsets from its par block): scalars, then the column rows
# (x m, y m, area m^2, material 0|1) at W_COLS, then the two envelope tables (Pa at
# true strain j * W_DEPS, material-major) at W_ENV.
W_H = 0               # foam depth (m)
W_M0, W_M1 = 1, 2     # confined (P-wave) moduli of the 20 / 30 PCF halves (Pa)
W_KLAT = 3            # lateral stick stiffness (N/m)
W_MU = 4              # foam-implant friction (1)
W_PSIDE = 5           # passive side pressure per m of embedment (Pa)
W_EDGE = 6            # edge length carrying the side pressure (m)
W_KT = 7              # torsional stick stiffness (N.m/rad)
W_REQ = 8             # friction radius of the footprint (m)
W_KP = 9              # Pasternak rotational stiffness (N.m/rad)
W_MPCAP = 10          # Pasternak moment cap per newton of axial load (m)
W_DEPS = 11           # envelope strain step (1)
W_NENV = 12           # envelope samples per material (count)
W_NCOL = 13           # columns (count)
W_COLS = 14           # offset of the column rows (4 per column) in the block
W_ENV = 15            # offset of the envelope tables in the block
NW_HEAD = 16
NW_COL = 4            # floats per column row
# Winkler state block (offsets from its state block).
WS_SLIP = 0           # lateral slip x, y (m) and torsion slip (rad) (3)
WS_PSLIP = 3          # Pasternak plastic rotation about x, y (2: rad)
WS_COL = 5            # per column: unloaded true strain eps_u (ncol)

# Tangent-proxy foam state block (host-written at each resolve; offsets from its
# state block). The kernel extrapolates w = W0 - K (cage pose - P0) and asks for a
# re-solve when |cage pose - P0| leaves the trust region.
X_P0 = 0              # 6: committed (solved) cage pose (m, rad)
X_W0 = 6              # 6: wrench of the foam on the cage there (N, N.m)
X_K = 12              # 36: tangent stiffness -dW/dpose row-major (SI)
X_TRUST_T = 48        # trust radius in translation (m)
X_TRUST_R = 49        # trust radius in rotation (rad)
X_LAST = 50           # 6: the last cage pose the kernel was asked for (m, rad)
X_FAILED = 56         # 1 once the host solve failed (the kernel then returns STATUS_FAILED)
X_TRUST_F = 57        # trust radius in force: |F - W0[0:3]| (N); 0 = none
NX_STATE = 58
