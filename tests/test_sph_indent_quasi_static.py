"""The indentation's quasi-static test (solver/sph/quasi_static.py) on built histories:
a first-contact spike of the sample ratio passes, a kinetic energy that rises with the
ramp fails, and so does a burst that is large against the increment's work."""
import numpy as np
import pytest

from solver.sph import drivers
from solver.sph.quasi_static import QUASI_STATIC_LIMIT, indenter_work, verdict

STEP, RAMP, HOLD = 2e-3, 1e-3, 0.25e-3          # m, s, s: one increment of the staircase
N_RAMP, N_HOLD = 40, 10                          # samples, as `indent` takes them
CONTACT = 0.65e-3                                # m: where the sharp tip at 12 first touches


def staircase(increments: int = 1):
    """Sample times (s) and depths (m) of `increments` ramps and holds."""
    t, d = [], []
    for k in range(increments):
        t0 = k * (RAMP + HOLD)
        for i in range(1, N_RAMP + 1):
            t.append(t0 + RAMP * i / N_RAMP)
            d.append(STEP * (k + i / N_RAMP))
        for i in range(1, N_HOLD + 1):
            t.append(t0 + RAMP + HOLD * i / N_HOLD)
            d.append(STEP * (k + 1))
    return np.array(t), np.array(d)


def history(t, d, force, kinetic, internal) -> drivers.History:
    h = drivers.History()
    h.time_s, h.depth_m, h.force_n = list(t), list(d), list(force)
    h.kinetic_j, h.internal_j = list(kinetic), list(internal)
    return h


def contact_force(d):
    """A cone-like force (N): none before CONTACT, then growing as the depth past it
    to the power 1.5, 5 N at 2 mm (the sharp tip's first increment at 12 per 10 mm)."""
    return 5.0 * (np.clip(d - CONTACT, 0.0, None) / (STEP - CONTACT)) ** 1.5


def increments(h):
    return drivers.increment_forces(h, STEP, RAMP, HOLD, from_depth=drivers.KE_RATIO_FROM * STEP)


def test_the_indenters_work_is_the_force_integrated_over_the_depth():
    d = np.linspace(0.0, 2e-3, 41)
    w = indenter_work(d, 3e4 * d)                 # a linear spring: W = k d^2 / 2 exactly
    assert w == pytest.approx(0.5 * 3e4 * d ** 2, rel=1e-12, abs=1e-15)
    assert indenter_work([], []).size == 0


def test_a_first_contact_spike_of_the_sample_ratio_passes():
    """At the contact sample the internal energy is a sliver (the work of the last
    sample interval) and a few particles set moving make KE / IE = 0.6, as the sharp tip
    at 12 per 10 mm did (0.568); the kinetic energy itself stays a small share of the
    increment's work, so the increment is quasi-static."""
    t, d = staircase()
    f = contact_force(d)
    w = indenter_work(d, f)
    ie = 0.9 * w                                   # stored: the rest went into damping
    ke = 1e-3 * w                                  # inertia of a slow pace: 0.1 %
    first = int(np.flatnonzero(f > 0)[0])
    ke[first] = 0.6 * ie[first]
    inc = increments(history(t, d, f, ke, ie))
    assert inc[0]["max_ke_ratio"] == pytest.approx(0.6)          # the old test: fails
    assert inc[0]["max_ke_ratio"] > QUASI_STATIC_LIMIT
    # the largest KE is the ramp's end's 1e-3 W (the spike is 0.6 x a sliver of work)
    assert inc[0]["ke_work_ratio"] == pytest.approx(1e-3, rel=1e-9)
    assert inc[0]["work_j"] == pytest.approx(w[-1])
    assert inc[0]["max_kinetic_depth_mm"] == pytest.approx(2.0)
    assert verdict(inc)["quasi_static"]


def test_a_kinetic_energy_rising_with_the_ramp_fails():
    """Too fast a pace: the kinetic energy a tenth of the work all through the ramp
    (sample ratio 0.1 / 0.9 everywhere) is a tenth of it at the ramp's end: fails."""
    t, d = staircase()
    f = contact_force(d)
    w = indenter_work(d, f)
    ie, ke = 0.9 * w, 0.1 * w
    ramp = np.arange(t.size) < N_RAMP
    ke[~ramp] = 0.1 * w[~ramp] * np.exp(-np.arange(N_HOLD))    # the hold damps it
    inc = increments(history(t, d, f, ke, ie))
    assert inc[0]["ke_work_ratio"] == pytest.approx(0.1, rel=1e-9)
    v = verdict(inc)
    assert not v["quasi_static"] and v["worst_increment_depth_mm"] == pytest.approx(2.0)


def test_a_burst_large_against_the_increments_work_fails_and_is_named():
    """Two increments; in the second, one sample near the ramp's end carries a kinetic
    energy of 30 % of the work done by then (the four-particle spike of the flat run at
    8 per 10 mm reached 49 %): the second increment fails, the first passes."""
    t, d = staircase(2)
    f = 40.0 * d / STEP                           # N: a linear, punch-like force
    w = indenter_work(d, f)
    ie, ke = 0.9 * w, 1e-3 * w
    k = N_RAMP + N_HOLD + N_RAMP - 3               # the second ramp, three samples short
    ke[k] = 0.3 * w[k]
    inc = increments(history(t, d, f, ke, ie))
    assert [i["depth_mm"] for i in inc] == pytest.approx([2.0, 4.0])
    assert inc[0]["ke_work_ratio"] < QUASI_STATIC_LIMIT
    assert inc[1]["ke_work_ratio"] == pytest.approx(0.3 * w[k] / w[-1], rel=1e-9)
    assert inc[1]["ke_internal_ratio"] == pytest.approx(0.3 * w[k] / (0.9 * w[-1]), rel=1e-9)
    v = verdict(inc)
    assert not v["quasi_static"] and v["worst_increment_depth_mm"] == pytest.approx(4.0)
    assert v["ke_work_ratio_max"] == inc[1]["ke_work_ratio"]


def test_no_increment_is_no_verdict():
    v = verdict([])
    assert not v["quasi_static"] and np.isnan(v["ke_work_ratio_max"])
