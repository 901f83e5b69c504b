"""The linear prediction of the stability boundary against the nonlinear time simulation.

The gain margin of the VL force loop (discrete loop model, linear specimen's tangent
after the pre-load) predicts the factor on the whole VL controller at which the loop
goes unstable. The rig finds it with its oscillation detector in short SOP runs
(linear specimen, the ramp to 100 N at 100x): bisection on the factor to 0.5 %.
Tolerance 1.5 % (found: 0.1 %): three times the bisection's resolution; just above
the boundary the oscillation grows by a fraction of a percent per period and the
detector trips only once it passes 22.5 N and the servo's limits hold it in a
limit cycle, so the observed boundary may sit slightly above the linear one.
"""
from controllers.analysis import analyse_loop, axis_loop
from controllers.gains import G_KD, G_KI, G_KP, GainSet, load
from protocols.sop import run_sop
from protocols.tuning_runs import operating_point


def scaled(gs, factor):
    t = gs.table.copy()
    t[1, 2, [G_KP, G_KI, G_KD]] *= factor
    return GainSet(f"VL x {factor:.4g}", t)


def unstable(gs) -> bool:
    s = run_sop("fc", specimen="linear", gains=gs, peak_n=100.0, speedup=100.0)
    return any(e["name"] == "unstable" for e in s["events"])


def test_gain_margin_predicts_where_the_rig_goes_unstable():
    gs = load()
    op = operating_point("fc", "linear", gains=gs)
    m = analyse_loop(axis_loop(gs, "force", "SI", op.axis_stiffness("SI"), op.servo))
    predicted = m.gain_margin
    assert 5.0 < predicted < 50.0
    lo, hi = 0.8 * predicted, 1.25 * predicted
    assert not unstable(scaled(gs, lo)) and unstable(scaled(gs, hi))
    while hi / lo > 1.005:
        mid = (lo * hi) ** 0.5
        if unstable(scaled(gs, mid)):
            hi = mid
        else:
            lo = mid
    observed = (lo * hi) ** 0.5
    assert abs(observed / predicted - 1.0) < 0.015, (observed, predicted)
