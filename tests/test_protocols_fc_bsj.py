"""FC and BSJ SOP runs on the default reduced specimen: the behaviour the lab sees."""
import json

import numpy as np
import pytest

from protocols.run_engine import COLUMNS
from rig_runs import sop

C = {n: i for i, n in enumerate(COLUMNS)}
PEAK = 4000.0


def ramp_rows(col):
    return np.vstack(col.blocks["ramp"])


def test_fc_vl_follows_the_ramp_to_4kn():
    """An integral force loop on a ramp lags by rate / (ki k_t), k_t the specimen's
    tangent stiffness: the default specimen (macro-element) yields and densifies, so
    its lag grows from ~0.8 N (elastic, 5.2 MN/m) to ~6 N (0.7 MN/m), which is what a
    lab sees on a crushing specimen with fixed gains. Checked band by band against
    the shipped VL ki and the SOP's ramp rate; the peak hold still settles within 2 N."""
    from controllers.gains import load
    from rig.waveform import SOP_CYCLE_FREQUENCY_HZ
    s, col = sop("fc")
    assert s["exit_status"] == "success" and s["events"] == []
    assert s["peak_force_n"] == pytest.approx(PEAK, abs=2.0)
    rec = ramp_rows(col)
    sp, fz, z = rec[:, C["setpoint_SI"]], rec[:, C["load_Fz_n"]], rec[:, C["pose_SI"]]
    err = sp - fz
    ki = load().to_dict()["force"]["SI"]["ki"]                   # m / (N s)
    rate = (PEAK - 10.0) * SOP_CYCLE_FREQUENCY_HZ                # N/s (pre-load 10 N)
    steady = 0
    for lo in np.arange(250.0, PEAK - 250.0, 250.0):
        m = (sp >= lo) & (sp < lo + 250.0)
        e = err[m]
        q1, q3 = np.percentile(e, [25, 75])
        if q3 - q1 > 0.1 * np.median(e):
            continue                   # a yield transition inside the band: no one k_t
        k_t = -np.polyfit(z[m], fz[m], 1)[0]                     # N/m, from the record
        assert np.median(e) * k_t == pytest.approx(rate / ki, rel=0.05)
        steady += 1
    assert steady >= 8
    # the transitions (stiffness drops) open the lag briefly, never to 2.5 % of the peak
    assert np.abs(err).max() < 0.025 * PEAK


def test_fc_off_axis_loads_stay_within_the_maintainers_bounds():
    """Shipped gains, lab speed: 1.4 N in-plane, 0.05 N.m IE, 0.2 N.m FE and AA."""
    off = sop("fc")[0]["offaxis_max"]
    assert off["fx_n"] < 1.4 and off["fy_n"] < 1.4
    assert off["mz_nm"] < 0.05
    assert off["mx_nm"] < 0.2 and off["my_nm"] < 0.2


def test_fc_cage_rotates_into_the_weaker_foam_whichever_side_it_is(tmp_path_factory):
    """The shipped calibration with its 20 PCF half moved to x > 0 (the file's
    weak_side): the same rotation into the weak foam, the FE angle of opposite sign."""
    from solver.macro_element import shipped_path
    flipped = tmp_path_factory.mktemp("cal") / "flipped.toml"
    text = shipped_path("CF-Issa").read_text()
    assert 'weak_side = "negative_x"' in text
    flipped.write_text(text.replace('weak_side = "negative_x"', 'weak_side = "positive_x"'))
    s, col = sop("fc", 10.0)
    s2, col2 = sop("fc", 10.0, rig_options=json.dumps(
        {"specimen_options": {"calibration": str(flipped)}}))
    assert s["rotation_deg"] > 1.0 and s2["rotation_deg"] > 1.0
    # the cage's FE angle itself flips sign with the side of the 20 PCF half
    fe = [np.vstack(c.blocks["peak"])[-1, C["cage_FE"]] for c in (col, col2)]
    assert fe[0] < 0.0 < fe[1]
    assert s["rotation_deg"] == pytest.approx(s2["rotation_deg"], abs=0.02)


def test_bsj_other_axes_hold_position_and_joint_limits_the_moment():
    s, col = sop("bsj")
    assert s["exit_status"] == "success"
    rec = ramp_rows(col)
    for ax in ("AP", "ML"):
        assert np.abs(rec[:, C[f"pose_{ax}"]]).max() < 1e-6          # < 1 um
    for ax in ("AA", "FE", "IE"):
        assert np.abs(rec[:, C[f"pose_{ax}"]]).max() < 2e-5          # < 0.001 deg
    mu, r = 0.08, 0.0127
    # the rig's FE moment is the joint's friction torque: |M| <= mu |F| r, |F| with the
    # lateral force the foam puts on the tilting cage; 0.01 N.m is 2.5 sigma of the
    # load cell's tick noise on My (rig.toml)
    peak = np.vstack(col.blocks["peak"])[-1]
    f = np.hypot(peak[C["load_Fx_n"]], peak[C["load_Fz_n"]])
    assert s["offaxis_max"]["my_nm"] <= mu * f * r + 0.01


def test_bsj_joint_position_sets_how_far_the_cage_can_tilt():
    """Joint at the implant (default, 10 mm): the cage tilts by a fraction of a degree;
    the study's 12.7 cm pushrod pivot locks it by geometry (a tilt needs 2.2 mm of cage
    sliding per degree), ASTM's 38 cm even more; all well below FC. The position is
    in the run metadata."""
    implant = sop("bsj")[0]
    pushrod, astm = (sop("bsj", rig_options=json.dumps({"joint_position": p}))[0]
                     for p in ("pushrod", "astm"))
    fc = sop("fc")[0]
    assert 0.1 < implant["rotation_deg"] < 0.2 * fc["rotation_deg"]
    # locked by the lever, the cage's residual tilt (a few 1e-3 deg) takes the sign of
    # the foam's small lateral-tilt coupling, not of the weak side: compare how far
    # it goes (the largest |tilt| over the run)
    reach = [r["max_rotation_deg"] for r in (implant, pushrod, astm)]
    assert reach[0] > 20 * reach[1] and reach[1] > reach[2] > 0.0
    # a tilt moves the cage bottom against the foam: the rig reads that as Fx
    assert implant["offaxis_max"]["fx_n"] > 3 * pushrod["offaxis_max"]["fx_n"]


def test_bsj_rotation_falls_with_joint_friction():
    """At the implant the joint friction decides the tilt: 0.05 -> 0.15 locks it."""
    rot = [sop("bsj", 10.0, rig_options=json.dumps({"joint_friction": mu}))[0]["rotation_deg"]
           for mu in (0.0, 0.05, 0.15)]
    assert rot[0] > rot[1] > 10 * rot[2] > 0.0


def test_fc_shows_more_rotation_and_more_subsidence_than_bsj():
    fc, bsj = sop("fc")[0], sop("bsj")[0]
    assert fc["rotation_deg"] > 10 * max(bsj["rotation_deg"], 0.01)
    # the tilt crushes the weak side further: >= 2 % more axial subsidence (the speed-up
    # and tick tolerances below are 0.3 %), both in the millimetre range
    assert fc["axial_subsidence_mm"] > 1.02 * bsj["axial_subsidence_mm"] > 1.0


@pytest.mark.parametrize("setup", ["fc", "bsj"])
def test_results_do_not_depend_on_speedup(setup):
    """Rate-independent specimen: speed-ups 1, 10, 100 agree within 0.3 % in subsidence
    and 0.02 deg in rotation (the peak hold settles VL within 2 N each time)."""
    runs = [sop(setup, x)[0] for x in (1.0, 10.0, 100.0)]
    base = runs[0]
    for r in runs[1:]:
        assert r["axial_subsidence_mm"] == pytest.approx(base["axial_subsidence_mm"], rel=3e-3)
        assert r["rotation_deg"] == pytest.approx(base["rotation_deg"], abs=0.02)
        assert r["peak_force_n"] == pytest.approx(base["peak_force_n"], abs=4.0)


def test_results_do_not_depend_on_the_control_tick():
    a, b = sop("fc", 10.0)[0], sop("fc", 10.0, tick_s=5e-4)[0]
    assert b["sim_s"] > 0 and b["tick_s"] == 5e-4
    assert b["axial_subsidence_mm"] == pytest.approx(a["axial_subsidence_mm"], rel=3e-3)
    assert b["rotation_deg"] == pytest.approx(a["rotation_deg"], abs=0.02)
