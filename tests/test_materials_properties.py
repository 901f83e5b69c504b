"""Property-based checks of the crushable-foam return map (hypothesis)."""
import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from solver.materials import CrushableFoam, MaterialTable, foam_curve
from solver.materials.kernels import yield_function
from solver.materials.layout import S_EBAR, S_WP, ST_ELASTIC, ST_PLASTIC
from solver.materials.single_element import compliance

foams = st.builds(
    lambda E, nu, k, nup_frac, sy, eps_d: CrushableFoam(
        name="h", youngs_modulus_pa=E, poisson_ratio=nu, density_kg_m3=400.0, k=k,
        hardening=foam_curve(sy, eps_d),
        plastic_poisson_ratio=-0.9 + nup_frac * 1.4),
    E=st.floats(20e6, 2e9), nu=st.floats(-0.5, 0.49), k=st.floats(0.0, 2.9),
    nup_frac=st.floats(0.0, 1.0), sy=st.floats(1e6, 30e6), eps_d=st.floats(0.3, 0.9))
increments = st.lists(st.lists(st.floats(-0.05, 0.05), min_size=6, max_size=6),
                      min_size=1, max_size=6)


def _run(m, incs):
    t = MaterialTable.of(m)
    args = (t.kinds[0], t.par[0], t.ceps[0], t.csig[0], t.cn[0])
    sig = np.zeros((1, 6))
    state = t.new_state(1)
    history = []
    for d in incs:
        before = (sig.copy(), state.copy())
        sig, status = t.update([0], sig, np.array([d], dtype=float), state)
        history.append((before, np.array(d), sig.copy(), state.copy(), int(status[0])))
    return t, args, history


def _surface_scale(m, ebar):
    return math.sqrt(1 + m.alpha ** 2 / 9) * float(m.hardening.stress_at(ebar))


@given(m=foams, incs=increments)
def test_never_outside_the_surface(m, incs):
    _, args, hist = _run(m, incs)
    for _, _, sig, state, status in hist:
        f = yield_function(*args, sig[0], state[0])
        assert status in (ST_ELASTIC, ST_PLASTIC)
        assert f <= 1e-8 * _surface_scale(m, state[0, S_EBAR])


@given(m=foams, incs=increments)
def test_plastic_dissipation_is_non_negative(m, incs):
    S = compliance(m)
    _, _, hist = _run(m, incs)
    for (sig0, st0), d, sig, state, _ in hist:
        dep = d - S @ (sig[0] - sig0[0])          # plastic strain increment
        weights = np.array([1, 1, 1, 2, 2, 2])  # tensorial Voigt double contraction
        diss = float(np.sum(weights * sig[0] * dep))
        scale = _surface_scale(m, state[0, S_EBAR]) * (np.abs(d).sum() + 1e-12)
        assert diss >= -1e-7 * scale
        assert state[0, S_WP] >= st0[0, S_WP]
        assert state[0, S_EBAR] >= st0[0, S_EBAR]


@given(m=foams, incs=increments, lam=st.floats(1e-4, 0.5))
def test_elastic_unloading_is_elastic(m, incs, lam):
    t, args, hist = _run(m, incs)
    S = compliance(m)
    for _, _, sig, state, status in hist:
        if status != ST_PLASTIC:
            continue
        # Moving the stress towards the origin stays inside a convex surface that
        # contains it: the step must be purely elastic and leave the state alone.
        deps = -lam * (S @ sig[0])
        st1 = state.copy()
        out, code = t.update([0], sig, deps[None, :], st1)
        assert code[0] == ST_ELASTIC
        assert st1[0, S_EBAR] == state[0, S_EBAR]
        np.testing.assert_allclose(out[0], (1 - lam) * sig[0],
                                   atol=1e-9 * _surface_scale(m, state[0, S_EBAR]))
