"""The specimen's tangent for loop analysis: the loading branch at a yielding state, and
the rig's tangent taken at the rig's own pose (its tick loop commits through the
kernel, not Specimen.respond)."""
import math

import numpy as np
import pytest

from controllers.gains import load
from protocols.tuning_runs import VL_LOADING, operating_point
from solver.factory import winkler
from solver.fixtures import FixtureCoupling
from solver.winkler import ENVELOPE_STEPS, ENVELOPE_STRAIN


def crushed(d_m: float, steps: int = 60):
    """A fresh FC-welded Winkler bed pressed uniformly (no tilt) to d (m), committed in
    small steps along the loading path."""
    sp = winkler("CF-Issa", FixtureCoupling(kind="fc"))
    for s in np.linspace(0.0, d_m, steps + 1)[1:]:
        sp.respond(np.array([0.0, 0.0, -s, 0.0, 0.0, 0.0]))
    return sp


def column_tangents(sp, d_m: float):
    """Closed form of dFz/dd at uniform compression d: sum over the columns of A_i x
    (the stress slope of its branch) x d(eps)/dd, eps = ln(H / (H - d)) so
    d(eps)/dd = 1 / (H - d). Loading: a column on its envelope follows the table's
    slope forward of eps (piecewise linear, step W_DEPS); one below it the elastic M.
    Unloading: every column the elastic M (sigma = M (eps - eps_u))."""
    foam = sp.foam
    H = foam.params.foam_depth_m
    eps = math.log(H / (H - d_m))
    deps = ENVELOPE_STRAIN / ENVELOPE_STEPS               # the envelope table's grid
    j = int(eps / deps)
    mats = foam.cols[:, 3].astype(int)
    area = foam.cols[:, 2]
    M = np.array([m.p_wave_modulus_pa for m in foam.materials])[mats]
    eps_u = foam.fields_of(sp.foam_block())["column_unloaded_strain"]
    on_env = eps_u > 0.0                                  # crushed: on the envelope now
    slope = (foam.env[mats, j + 1] - foam.env[mats, j]) / deps
    loading = np.sum(area * np.where(on_env, slope, M)) / (H - d_m)
    unloading = np.sum(area * M) / (H - d_m)
    return loading, unloading, on_env


def test_loading_branch_tangent_at_a_yielding_state_matches_the_closed_form():
    d = 3e-3                                      # 3 mm: both halves crushing (13 % strain)
    sp = crushed(d)
    loading, unloading, on_env = column_tangents(sp, d)
    assert on_env.all()
    K_load = sp.tangent(loading=VL_LOADING)
    K_central = sp.tangent()
    assert K_load[2, 2] == pytest.approx(loading, rel=1e-4)
    # the crushed foam is far softer loading on than unloading (plateau vs elastic M)
    assert loading < 0.2 * unloading
    # central differences average the two branches: the figure loop analysis must not use
    assert K_central[2, 2] == pytest.approx(0.5 * (loading + unloading), rel=1e-4)
    # one-sided the other way is the unloading branch
    assert sp.tangent(loading=-VL_LOADING)[2, 2] == pytest.approx(unloading, rel=1e-4)
    with pytest.raises(ValueError, match="pose/loading"):
        sp.tangent(loading=[0.0, 1.0])


def test_the_rig_takes_the_tangent_at_its_own_pose():
    """After the SOP's pre-load (10 N, ~2 um) the bed is elastic in compression: the
    tangent is sum(M A) / H. Taken at a stale pose 0 it would straddle contact (half
    of it) - what the rig's tangent was before it passed its pose."""
    op = operating_point("fc", "winkler", "CF-Issa", load(), None, 10.0)
    sp = winkler("CF-Issa", FixtureCoupling(kind="fc"))
    _, elastic, _ = column_tangents(sp, 0.0)
    assert op.stiffness[2, 2] == pytest.approx(elastic, rel=2e-3)
    # and on the loading path at 4 kN the foam yields: far softer than elastic
    peak = operating_point("fc", "winkler", "CF-Issa", load(), 4000.0, 10.0)
    assert 0.0 < peak.stiffness[2, 2] < 0.3 * elastic
