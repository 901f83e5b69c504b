"""The rig-driven SPH specimen against the solver's direct quasi-static ramp (slow).

Resolution 6 per edge (216 particles) to 600 N: small enough for CI, and the
comparison is like for like (the same particles on both sides)."""
from functools import lru_cache

import numpy as np
import pytest

from protocols.analysis import Collector
from protocols.sop import run_sop
from rig.layout import COLUMNS, REC_CAGE
from solver.sph.specimen import SphOptions

C = {n: i for i, n in enumerate(COLUMNS)}
RES, PEAK = 6, 600.0


@lru_cache(maxsize=None)
def _run(setup="fc", res=RES, peak=PEAK, options: SphOptions | None = None, speedup=20.0):
    """SOP on the SPH specimen (speed-up 20 unless said): (summary, collector)."""
    col = Collector()
    opts = {"sph_options": options} if options is not None else {"resolution": res}
    s = run_sop(setup, specimen="sph", speedup=speedup, peak_n=peak, subscribers=(col,),
                rig_options={"specimen_options": opts})
    return s, col


def _curve(col):
    """(Fz N, cage descent m, cage FE rad) along ramp and peak, relative to the reference."""
    rec = np.vstack(col.blocks["ramp"] + col.blocks["peak"])
    ref = np.asarray(col.snapshots["reference"]["cage_pose"])
    return rec[:, C["load_Fz_n"]], -(rec[:, REC_CAGE + 2] - ref[2]), rec[:, REC_CAGE + 4] - ref[4]


def _at(curve, f):
    fz, z, ry = curve
    k = int(np.argmin(np.abs(fz - f)))
    return z[k], ry[k]


@pytest.mark.slow
def test_rig_driven_fc_matches_the_direct_quasi_static_sph_ramp():
    """The rig (FC: five axes at zero load) on the SPH specimen against the solver's own
    cage force ramp with every degree of freedom free (the same load path and particles,
    22.4 mm sandwich): descent within 3 % + 1 um, tilt within 5 % + 0.01 deg at 150,
    300, 450 and 550 N. Measured here at 800 N: within 1.1 % and 0.003 deg everywhere;
    the margin covers the direct ramp's own dynamics (it loads continuously, kinetic
    over internal energy up to 0.4 early on; the rig re-solves at rest) and the contact
    noise of this coarse model (~1 % of Fz)."""
    from solver.sph.drivers import cage_force_ramp
    s, col = _run()
    assert s["exit_status"] == "success" and s["resolves"] > 10 and s["max_ke_ratio"] < 0.05
    d = cage_force_ramp(PEAK, "CF-Issa", RES, 22.4e-3, "-x", locked=(False,) * 6, samples=200)
    h = d.history.arrays()
    dfz, dz, dry = h["force_n"], -h["pose"][:, 2], h["pose"][:, 4]
    j0 = int(np.argmax(dfz >= 10.0))                 # the rig's reference: after the 10 N pre-load
    rig = _curve(col)
    for f in (150.0, 300.0, 450.0, 550.0):
        j = int(np.argmax(dfz >= f))
        z, ry = _at(rig, f)
        assert z == pytest.approx(dz[j] - dz[j0], rel=0.03, abs=1e-6), f
        assert np.degrees(ry) == pytest.approx(np.degrees(dry[j] - dry[j0]), rel=0.05, abs=0.01), f


@pytest.mark.slow
def test_two_trust_region_sizes_give_the_same_curve():
    """The default region (50 um / 15 % of the load at first, then sized by the wrench
    jumps within 10-200 um / up to 40 %) and a fixed one twice the default's start
    (100 um / 30 %): descent within 3 % + 1 um and tilt within
    5 % + 0.01 deg at 200 and 500 N (the contact noise of this coarse model plus the
    secant tangent's error over the larger region), with fewer re-solves."""
    big = SphOptions(resolution=RES, trust_m=100e-6, trust_rad=100e-6 / 8e-3, adapt=False,
                     trust_force_fraction=0.3)
    (a, ca), (b, cb) = _run(), _run(options=big)
    assert b["resolves"] < a["resolves"]
    for f in (200.0, 500.0):
        (za, ra), (zb, rb) = _at(_curve(ca), f), _at(_curve(cb), f)
        assert zb == pytest.approx(za, rel=0.03, abs=1e-6), f
        assert np.degrees(rb) == pytest.approx(np.degrees(ra), rel=0.05, abs=0.01), f


@pytest.mark.slow
def test_fc_tilts_and_subsides_more_than_bsj_on_the_sph_specimen():
    """Same SPH sandwich, same load: the FC weld lets the cage tilt into the 20 PCF half;
    the BSJ joint at the implant (mu_j 0.08) holds it back."""
    fc, bsj = _run()[0], _run("bsj")[0]
    assert bsj["exit_status"] == "success"
    assert fc["rotation_deg"] > 2.0 * max(bsj["rotation_deg"], 0.0) and fc["rotation_deg"] > 0.1
    assert fc["axial_subsidence_mm"] > bsj["axial_subsidence_mm"] > 0.0


@pytest.mark.slow
def test_bsj_follows_the_tilt_snap_when_the_joint_slips():
    """BSJ at 8 per edge, the SOP at its own pace: at 2.23 kN the foam's moment about the
    ball reaches the joint's friction torque mu_j |F| r with a tangent that pushes on,
    so no static tilt is near the level one (the joint solve aborted here: 'no cage
    tilt balances'; at speed-up 20 or a 3 kN peak the path misses that point). The
    kernel follows the snap in trust-region steps, each re-solved by the SPH, and the
    whole SOP completes; at the peak the joint carries at most its friction torque, and
    the cage has tilted well past the stick range (P_J_STICK = 1e-4 rad)."""
    s, col = _run("bsj", res=8, peak=4000.0, speedup=1.0)
    assert s["exit_status"] == "success", s.get("events")
    rec = np.vstack(col.blocks["peak"])
    f = np.linalg.norm(rec[:, [C["load_Fx_n"], C["load_Fy_n"], C["load_Fz_n"]]], axis=1)
    m = np.hypot(rec[:, C["load_Mx_nm"]], rec[:, C["load_My_nm"]])
    cap = 0.08 * f * 0.0127                   # mu_j (rig default) x |F| x ball radius
    assert np.all(m <= cap * 1.02 + 0.05)     # + the load cell's noise (N.m)
    _, _, ry = _curve(col)
    assert abs(ry[-1]) > np.radians(0.5)


def test_a_bounded_cost_run_stopped_by_sigterm_keeps_every_resolve_and_tick(tmp_path):
    """benchmarks/sph_cost.py (FC, 6 per edge) as the 32-per-edge cost run is made: a
    SIGTERM after its third re-solve ends it as interrupted (exit 5, no traceback); the
    .jsonl holds a row for each re-solve the summary counts, with its steps adding up
    to the summary's SPH steps, and the HDF5 file every 1 kHz tick up to the stop."""
    import json
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    h5 = tmp_path / "fc6.h5"
    p = subprocess.Popen([sys.executable, str(root / "benchmarks" / "sph_cost.py"), "fc", "6",
                          "--out-h5", str(h5), "--results", str(tmp_path), "--tag", "t"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=root)
    log = tmp_path / "sph_cost_fc_6_t.jsonl"
    t0 = time.monotonic()
    while p.poll() is None and time.monotonic() - t0 < 300:
        if log.exists() and len(log.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    assert p.poll() is None, p.communicate()
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 5 and "Traceback" not in err, err
    res = json.loads((tmp_path / "sph_cost_fc_6_t.json").read_text())
    rows = [json.loads(ln) for ln in log.read_text().splitlines()]
    s = res["summary"]
    assert s["exit_status"] == "interrupted" and s["reason"] == "SIGTERM received"
    assert len(rows) == s["resolves"] >= 3
    assert sum(r["steps"] for r in rows) == s["sph_steps"] == rows[-1]["sph_steps"]
    f = res["h5"]
    assert f["status"][0]["exit_status"] == "interrupted"
    assert f["raw_rows"] == round(f["status"][0]["rig_time_s"] * 1000.0)
    assert f["raw_last_time_s"] == pytest.approx(f["status"][0]["rig_time_s"], abs=1.5e-3)


def test_the_same_answer_verdict_uses_the_trust_region_tolerance():
    """benchmarks/sph_ab_compare.py: a variant is the same answer when every 1-4 kN
    point is within 3 % + 1 um (subsidence) and 5 % + 0.01 deg (rotation) of the base:
    2.00 -> 2.06 mm (3 % + 1 um = 0.061 mm) passes, 2.062 mm does not; 10 -> 10.5 deg
    (0.51 deg allowed) passes, 10.52 does not; a point the variant never reached fails."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from sph_ab_compare import compare

    def run(sub4, rot4, steps, last="4kN"):
        at = {p: {"subsidence_mm": 0.5 * k, "rotation_deg": 2.5 * k}
              for k, p in enumerate(("1kN", "2kN", "3kN", "4kN"), 1) if p <= last}
        if "4kN" in at:
            at["4kN"] = {"subsidence_mm": sub4, "rotation_deg": rot4}
        return {"at": at, "summary": {"sph_steps": steps, "resolves": 10}, "sph_wall_s": 1.0,
                "rotation_steepens_at_n": 2000.0}
    base = run(2.0, 10.0, 1000)
    ok = compare(base, run(2.06, 10.5, 900))
    assert ok["same_answer"] and ok["steps_change_pct"] == pytest.approx(-10.0)
    assert not compare(base, run(2.062, 10.0, 900))["same_answer"]
    assert not compare(base, run(2.0, 10.52, 900))["same_answer"]
    assert not compare(base, run(2.0, 10.0, 900, last="3kN"))["same_answer"]


def test_the_momentum_condition_refuses_a_hold_stop_at_the_turning_point():
    """benchmarks/sph_hold_trace.py's stop rules on a made-up hold at 1 kN: windows 2 and
    3 agree within 1 % (10 N), so the default test stops at window 3, but the foam still
    carries momentum there (omega |P| = 75 N, 7.5 % of the load); the momentum condition
    at 3 % waits for window 4, where the momentum has died down (0.75 N)."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from sph_hold_trace import default_stop, momentum_stop
    omega = 75_000.0

    def win(fz, pz):
        return {"w": [0.0, 0.0, fz, 0.0, 0.0, 0.0], "P0": [0.0, 0.0, pz], "P1": [0.0, 0.0, pz],
                "duration_s": 1e-5, "ke_ratio": 1e-4}
    ws = [win(900.0, 3e-3), win(1020.0, 2e-3), win(1025.0, 1e-3), win(1024.0, 1e-5),
          win(1000.0, 0.0)]
    assert default_stop(ws) == 3
    assert momentum_stop(ws, omega, 0.03) == 4
    assert momentum_stop(ws, omega, 0.10) == 3


def test_the_hold_extrapolations_find_their_own_sequences_limits():
    """benchmarks/sph_hold_trace.py's extrapolated limits, exact where their model is:
    Aitken's on a geometric sequence (each change a quarter of the last, the settle
    test's assumption), and the column-mode fit on window means of a pure ring-down
    F(t) = 1000 N + 80 N exp(-7 476 t) cos(74 380 t + 0.7), the hold's own decay and
    frequency at 8 per edge; Aitken's is off on the ring-down (it is no geometric
    sequence), by more than the settle test's 1 %, at the fourth window."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from sph_hold_trace import aitken, extrapolated_stop, mode_fit

    def win(fz, T=1.05e-5):
        return {"w": [0.0, 0.0, fz, 0.0, 0.0, 0.0], "duration_s": T}
    geo = [win(1000.0 - 64.0 * 0.25 ** k) for k in range(5)]
    assert aitken(geo, 2)[2] == pytest.approx(1000.0, rel=1e-12)
    decay, omega, T = 7476.0, 74380.0, 1.05e-5

    def ring_mean(k):
        t = np.linspace(k * T, (k + 1) * T, 2001)
        return 1000.0 + 80.0 * float(np.mean(np.exp(-decay * t) * np.cos(omega * t + 0.7)))
    ring = [win(ring_mean(k)) for k in range(8)]
    assert mode_fit(ring, 3, omega, decay)[2] == pytest.approx(1000.0, abs=0.05)
    k, w = extrapolated_stop(ring, lambda ws, k: mode_fit(ws, k, omega, decay), 0)
    assert k == 4 and w[2] == pytest.approx(1000.0, abs=0.05)
    assert abs(aitken(ring, 3)[2] - 1000.0) > 10.0
