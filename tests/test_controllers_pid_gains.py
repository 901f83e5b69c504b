"""PID law, gain-set validation and the linear analysis of the shipped gains."""
import math

import numpy as np
import pytest

from controllers.analysis import analyse, analyse_loop, axis_loop
from controllers.gains import (AXIS_ORDER, G_B, G_FF, G_KAW, G_KD, G_KI, G_KP, G_OUT, G_RATE, G_TF, NGAIN,
                               GainError, from_dict, load)
from controllers.loop_model import ServoModel
from controllers.pid import NPID, PID_I, bumpless, pid_step
from solver.factory import default_linear_stiffness

WN, ZETA, DT = 2 * math.pi * 20.0, 0.7, 1e-3


def gains(**kw):
    g = np.zeros(NGAIN)
    g[[G_TF, G_B, G_OUT, G_RATE, G_KAW]] = 0.002, 1.0, 1e9, 1e9, 0.0
    for k, v in kw.items():
        g[{"kp": G_KP, "ki": G_KI, "kd": G_KD, "b": G_B, "ff": G_FF, "out": G_OUT,
           "rate": G_RATE, "kaw": G_KAW}[k]] = v
    return g


def test_setpoint_weight_and_feed_forward():
    st = np.zeros(NPID)
    v = pid_step(gains(kp=2.0, b=0.5, ff=0.1), st, 10.0, 4.0, DT)
    assert v == pytest.approx(0.1 * 10 + 2.0 * (0.5 * 10 - 4.0))


def test_output_rate_limit_and_back_calculation_anti_windup():
    g = gains(ki=1.0, out=0.5, rate=10.0, kaw=50.0)
    st = np.zeros(NPID)
    vs = [pid_step(g, st, 1.0, 0.0, DT) for _ in range(5000)]
    assert max(vs) == pytest.approx(0.5)
    assert np.max(np.diff(vs)) <= 10.0 * DT + 1e-12
    # back-calculation holds the integrator near the limit: I -> out + ki e / kaw
    assert st[PID_I] == pytest.approx(0.5 + 1.0 / 50.0, rel=1e-3)
    st2 = np.zeros(NPID)
    for _ in range(5000):
        pid_step(gains(ki=1.0, out=0.5), st2, 1.0, 0.0, DT)
    assert st2[PID_I] == pytest.approx(5.0)          # without it the integrator winds up


def test_bumpless_preset_reproduces_the_output():
    g = gains(kp=0.3, ki=2.0, ff=1.0)
    st = np.zeros(NPID)
    bumpless(g, st, 0.2, 0.15, 0.7)
    assert pid_step(g, st, 0.2, 0.15, DT) == pytest.approx(0.7)   # I is updated after the output


def test_shipped_gains_load_and_bad_gain_sets_are_named(tmp_path):
    gs = load()
    assert gs.table.shape == (2, 6, NGAIN) and gs.name == "pre-calibrated servo response"
    d = gs.to_dict()
    for mode, ax, key, val, field in (("force", "SI", "ki", float("nan"), "force.SI.ki"),
                                      ("force", "FE", "kp", -1.0, "force.FE.kp"),
                                      ("displacement", "AP", "b", 2.0, "displacement.AP.b")):
        bad = {k: (dict(v) if isinstance(v, dict) else v) for k, v in d.items()}
        bad[mode] = {a: dict(t) for a, t in d[mode].items()}
        bad[mode][ax][key] = val
        with pytest.raises(GainError) as exc:
            from_dict(bad)
        assert exc.value.field == field
    p = tmp_path / "g.toml"
    p.write_text('name = "x"\n[force.XX]\nkp = 1.0\n')
    with pytest.raises(GainError, match="force.axis"):
        load(p)
    with pytest.raises(GainError, match="displacement"):
        from_dict({"name": "x", "force": d["force"]})      # no base: every mode required


def test_a_gains_file_may_set_only_some_axes_the_rest_are_shipped(tmp_path):
    shipped = load()
    p = tmp_path / "vl.toml"
    p.write_text('name = "VL only"\n[force.SI]\nkp = 1e-6\nki = 2e-5\nkd = 0.0\n'
                 'output_limit = 0.02\nrate_limit = 0.05\n')
    gs = load(p)
    si = AXIS_ORDER.index("SI")
    assert gs.name == "VL only"
    assert gs.table[1, si, G_KP] == 1e-6 and gs.table[1, si, G_KI] == 2e-5
    assert gs.table[1, si, G_TF] == 0.002                  # optional key: documented default
    rest = np.ones((2, 6), bool)
    rest[1, si] = False
    assert np.array_equal(gs.table[rest], shipped.table[rest])
    p.write_text('[force.SI]\nkp = 1e-6\n')                # a given axis needs its gains
    with pytest.raises(GainError, match="force.SI.ki"):
        load(p)


def test_shipped_gains_have_positive_margins_on_the_default_specimen():
    K = np.diag(default_linear_stiffness())
    res = analyse(load(), K, ServoModel(WN, ZETA, DT))
    for name, m in res.items():
        assert m.stable, name
        assert m.pm_deg > 45.0 and m.gain_margin > 2.0, (name, m)
    # the force loops cross over at 20-30 rad/s as the gain file states
    assert all(20.0 < 2 * math.pi * res[f"force.{a}"].wgc_hz < 30.0 for a in ("SI", "FE"))


def test_analysis_flags_the_gains_the_rig_finds_unstable():
    K = np.diag(default_linear_stiffness())
    gs = load().with_gain("force", "SI", "ki", 1e-4)
    m = analyse_loop(axis_loop(gs, "force", "SI", K[2], ServoModel(WN, ZETA, DT)))
    assert not m.stable and m.gain_margin < 1.0


def test_rate_limit_ramps_a_proportional_step_at_rate_times_dt():
    """kp = 1, a unit setpoint step: the unlimited output jumps to 1; a rate limit of
    10 /s lets it rise by exactly 10 x 1 ms per tick, up to the 0.05 output limit."""
    g = gains(kp=1.0, out=0.05, rate=10.0)
    st = np.zeros(NPID)
    vs = np.array([pid_step(g, st, 1.0, 0.0, DT) for _ in range(8)])
    np.testing.assert_allclose(vs, [0.01, 0.02, 0.03, 0.04, 0.05, 0.05, 0.05, 0.05], rtol=1e-12)
