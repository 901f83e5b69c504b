"""The SPH specimen behind the seam: tangent proxy, re-solves, failures, and the rig runs."""
import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from protocols.analysis import Collector
from protocols.recording import documents, open_run, run_status
from protocols.sop import run_sop
from rig.layout import COLUMNS, REC_CAGE
from solver.codes import X_K, X_P0, X_W0
from solver.factory import make
from solver.fixtures import FixtureCoupling
from solver.sph.specimen import SphOptions

C = {n: i for i, n in enumerate(COLUMNS)}


def cli(*args):
    return subprocess.run([sys.executable, "-m", "protocols.cli", *args], capture_output=True,
                          text=True, timeout=900)


@pytest.mark.parametrize("args, flag, says", [
    (("--resolution", "3"), "--resolution", "[6, 256]"),
    (("--edge-mm", "30"), "--edge-mm", "22.4 | 25.4"),
    (("--resolution", "256"), "--resolution", "GiB available"),
    (("--momentum-form", "energy"), "--momentum-form", "mass | volume | consistent"),
])
def test_bad_sph_input_is_named_before_anything_is_allocated(args, flag, says):
    r = cli("run", "fc", "--specimen", "sph", *args)
    assert r.returncode == 2 and flag in r.stderr and says in r.stderr, r.stderr


def test_sph_options_with_another_specimen_are_refused():
    r = cli("run", "fc", "--resolution", "8")
    assert r.returncode == 2 and "--resolution" in r.stderr and "--specimen sph" in r.stderr


def test_momentum_form_with_another_specimen_is_refused():
    r = cli("run", "fc", "--momentum-form", "volume")
    assert r.returncode == 2 and "--momentum-form" in r.stderr and "--specimen sph" in r.stderr


def test_the_momentum_form_reaches_the_sph_and_its_record():
    """momentum_form is passed to the specimen's Simulation: the volume form's pair force
    differs from the mass form's only between particles of unequal mass, i.e. across the
    20/30 PCF interface (1.5x density), so the cage wrench 120 um deep changes, but by
    well under 1 % of the axial load (measured: Fx 2.4 N, Fz 0.6 N at 744 N)."""
    w = {}
    for form in ("mass", "volume", "consistent"):
        sp = make("sph", "CF-Issa", FixtureCoupling("fc"), resolution=6, momentum_form=form)
        w[form] = sp.respond(np.array([0.0, 0.0, -1.2e-4, 0.0, 0.0, 0.0]))
        assert sp.foam.sim.num.momentum_form == form
        assert sp.run_info()["momentum_form"] == form == sp.describe()["momentum_form"]
    d = np.abs(w["volume"] - w["mass"])
    assert d[0] > 1e-3 * w["mass"][2]                  # the option is not ignored
    assert np.all(d[:3] < 0.01 * w["mass"][2]) and np.all(d[3:] < 0.01 * w["mass"][2] * 8e-3)
    # the energy-consistent form reaches it too (a different answer everywhere: it is not
    # the mass form between equal masses)
    fz = w["consistent"][2]
    assert fz > 0.0 and abs(fz - w["mass"][2]) > 1e-3 * w["mass"][2]


def test_resolve_answers_the_sph_wrench_and_a_secant_tangent():
    """Outside the trust region the specimen re-solves: the wrench it then returns at the
    committed pose is the SPH's, and the secant update makes the tangent reproduce the
    last two SPH answers exactly (K s = -(w2 - w1))."""
    sp = make("sph", "CF-Issa", FixtureCoupling("fc"), resolution=6)
    foam = sp.foam
    w1 = sp.respond(np.array([0.0, 0.0, -6e-5, 0.0, 0.0, 0.0]))
    assert len(foam.records) == 1 and foam.sph_steps > 0
    assert w1 == pytest.approx(foam.records[-1].wrench, rel=1e-12)
    assert w1[2] > 0.0                     # compression pushes the rig up
    p2 = np.array([0.0, 0.0, -1.2e-4, 0.0, 0.0, 0.0])
    w2 = sp.respond(p2)
    b = sp.foam_block()
    K = b[X_K:X_K + 36].reshape(6, 6)
    assert b[X_P0:X_P0 + 6] == pytest.approx(p2) and b[X_W0:X_W0 + 6] == pytest.approx(w2)
    assert K @ (p2 - [0, 0, -6e-5, 0, 0, 0]) == pytest.approx(-(w2 - w1), rel=1e-9, abs=1e-9)
    # deeper is stiffer in compression: twice the depth, at least 1.5 x the force
    assert w2[2] > 1.5 * w1[2]
    info = sp.run_info()
    assert info["particles"] == 216 and info["resolves"] == 2 and info["max_ke_ratio"] < 0.05
    # each record says how far the pose had gone through the region that asked for it:
    # 60 um past the 50 um initial translation radius, no rotation
    r0, r1 = foam.records
    assert r0.trust_m == SphOptions().trust_m and r0.region_use[0] == pytest.approx(1.2)
    assert r0.region_use[1] == 0.0
    assert r1.region_use[0] == pytest.approx(6e-5 / r1.trust_m)


def test_sph_blow_up_stops_the_run_with_the_solvers_diagnosis(tmp_path):
    """A real blow-up (the SPH time step forced 30 x past its stable value at the first
    re-solve): the rig aborts and holds, the reason is the solver's diagnosis, and the
    file keeps every sample the run made."""
    out = tmp_path / "blow.h5"
    col = Collector()
    seen = {}

    def hook(engine):
        foam = engine.rig.m.specimen.foam
        seen["rig"] = engine.rig
        foam.sim.fixed_dt = 30.0 * foam.sim.dt

    s = run_sop("fc", specimen="sph", speedup=20.0, peak_n=200.0, out=out, subscribers=(col,),
                rig_options={"specimen_options": {"resolution": 6}}, engine_hook=hook)
    assert s["exit_status"] == "aborted"
    assert [e["name"] for e in s["events"]] == ["specimen_failed"]
    with open_run(out) as f:
        status = run_status(f)
        assert "SPH" in status["reason"] and "kinetic energy" in status["reason"]
        ev = documents(f, "events")[-1]
        assert "SPH step" in ev["diagnosis"]
        n_file = f["recorded"].shape[0]
    n_col = sum(len(b) for blocks in col.blocks.values() for b in blocks)
    assert n_file == n_col > 0
    assert (seen["rig"].m.modes() == 0).all()          # held: every axis in displacement


def test_secant_update_is_symmetric_positive_and_meets_the_secant_condition():
    """The BSJ cage's correlated step (x = -L th_y with z; L = 10 mm) and a lateral
    force change: the rank-one update this replaced put that change into dFx/dz and
    drove K_zz negative (the 8-per-edge BSJ abort, notes/bsj_sph_failure.md). The
    symmetric update meets K s = y exactly, is symmetric in lever-scaled coordinates
    and keeps every eigenvalue >= TANGENT_FLOOR x the largest."""
    from solver.sph.specimen import LEVER_M, TANGENT_FLOOR, initial_tangent, secant_update
    from solver.materials import foam_pair
    K0 = initial_tangent(*foam_pair("CF-Issa"), 22.4e-3)
    s = np.array([-1e-2 * 1e-3, 0.0, 1e-5, 0.0, 1e-3, 0.0])    # x = -L th_y, dz 10 um
    # -dW of a stiffer, coupled foam (symmetric positive definite, SI)
    Kt = K0 * 1.5
    Kt[0, 4] = Kt[4, 0] = -0.5 * np.sqrt(Kt[0, 0] * Kt[4, 4])
    y = Kt @ s
    K = secant_update(K0, s, y)
    assert K @ s == pytest.approx(y, rel=1e-9, abs=1e-9)
    d = np.array([1.0, 1.0, 1.0, LEVER_M, LEVER_M, LEVER_M])
    Ks = K / d[:, None] / d[None, :]
    assert Ks == pytest.approx(Ks.T, rel=1e-12, abs=1e-9 * np.abs(Ks).max())
    lam = np.linalg.eigvalsh(Ks)
    assert lam.min() >= TANGENT_FLOOR * lam.max() * (1 - 1e-9)
    # a softening step (force falls as the cage goes deeper) cannot make the axial
    # stiffness negative: the floor lifts that mode, the secant condition then gives way
    Kn = secant_update(K0, np.array([0, 0, -1e-5, 0, 0, 0.0]), np.array([0, 0, 30.0, 0, 0, 0]))
    assert Kn[2, 2] > 0.0 and np.linalg.eigvalsh(Kn / d[:, None] / d[None, :]).min() > 0.0


@pytest.mark.parametrize("pacing", [{"kinetic_damping": True}, {"settle_damping_ratio": 1.0},
                                    {"settle_window_transits": 1.0}, {"move_window": False}])
def test_hold_pacing_changes_how_fast_the_sph_settles_not_where(pacing):
    """Kinetic damping, critical hold damping, whole-transit windows or a settle test
    that does not start from the move's last window, against the defaults: the axial force after pushes to 60 and 120 um agrees within 4 % (the
    settle test's 1 % window-to-window change plus this coarse model's ~1 % contact
    noise, on both sides; measured here: at most 2.8 %)."""
    def forces(**kw):
        sp = make("sph", "CF-Issa", FixtureCoupling("fc"),
                  sph_options=SphOptions(resolution=6, **kw))
        return [sp.respond(np.array([0, 0, -d, 0, 0, 0.0]))[2] for d in (6e-5, 1.2e-4)]
    assert forces(**pacing) == pytest.approx(forces(), rel=0.04)


def test_a_settle_window_cap_bounds_the_hold_not_the_answer():
    """settle_max_windows = 3 (the hold's answer taken at the third half-transit window
    at the latest, benchmarks/results/sph_settle_cap_ab_s9.json): every re-solve holds
    at most 3 windows, and the axial force after pushes to 60 and 120 um is the default
    hold's within 4 % (as the pacing options above: the default stops at window 3 in
    the median, its answer there ~1 % from the long hold's, benchmarks/results/
    sph_hold_trace_8_s9.json)."""
    def forces(**kw):
        sp = make("sph", "CF-Issa", FixtureCoupling("fc"),
                  sph_options=SphOptions(resolution=6, **kw))
        f = [sp.respond(np.array([0, 0, -d, 0, 0, 0.0]))[2] for d in (6e-5, 1.2e-4)]
        return f, [r.windows for r in sp.foam.records]
    from solver.errors import SpecimenError
    from solver.sph.specimen import check_options
    with pytest.raises(SpecimenError) as exc:
        check_options(SphOptions(resolution=6, settle_max_windows=1))
    assert "sph.settle_max_windows" in str(exc.value) and ">= 2" in str(exc.value)
    (f3, w3), (f8, w8) = forces(settle_max_windows=3), forces()
    assert max(w3) <= 3 < max(w8)            # the cap is reached, and it bounds the hold
    assert f3 == pytest.approx(f8, rel=0.04)


def test_a_cage_clear_of_the_foam_is_answered_without_sph_time():
    """Lift-off and back (FC, 6 per edge): pressed 120 um in, the cage carries load;
    lifted 200 um above the surface the SPH re-solve finds no particle within its
    contact radius, and from then on poses that stay clear are answered zero with no
    SPH step (free flight); pressed back to 120 um the SPH answers again, and the
    foam, elastic at that depth, gives the first force within 3 % (contact noise of
    this coarse model ~1 %, and the lift's unload-reload)."""
    sp = make("sph", "CF-Issa", FixtureCoupling("fc"), resolution=6)
    foam = sp.foam
    down = np.array([0.0, 0.0, -1.2e-4, 0.0, 0.0, 0.0])
    w_in = sp.respond(down)
    assert w_in[2] > 10.0
    sp.respond(np.array([0.0, 0.0, 2e-4, 0.0, 0.0, 0.0]))
    assert foam._clearance(np.array([0.0, 0.0, 2e-4, 0, 0, 0])) > 0.0
    steps = foam.sph_steps
    for z, ry in ((3e-4, 0.0), (5e-4, 0.01), (8e-4, -0.02)):
        w = sp.respond(np.array([0.0, 0.0, z, 0.0, ry, 0.0]))
        assert np.all(w == 0.0)
    assert foam.sph_steps == steps and foam.records[-1].steps == 0
    w_back = sp.respond(down)
    assert foam.sph_steps > steps and foam.records[-1].steps > 0
    assert w_back[2] == pytest.approx(w_in[2], rel=0.03)
    assert np.abs(sp.foam_block()[X_K:X_K + 36]).max() > 0.0    # the in-contact tangent back


def test_spring_back_is_the_same_with_tolerances_on_the_peak_load():
    """Pressed 150 um in, then lifted to 100 and 50 um (elastic spring-back: the force
    falls): the settle tolerance on the peak load (the default) and on the current
    load give the same unloading forces within 2.5 % of the peak: each answer may
    stop within 1 % of the peak of settled (the peak-scaled test's bound), plus
    this coarse model's ~0.5 % contact noise."""
    def forces(**kw):
        sp = make("sph", "CF-Issa", FixtureCoupling("fc"),
                  sph_options=SphOptions(resolution=6, **kw))
        return np.array([sp.respond(np.array([0, 0, -d, 0, 0, 0.0]))[2]
                         for d in (1.5e-4, 1.0e-4, 5e-5)])
    peak, cur = forces(), forces(scale_from_peak=False)
    assert peak[0] == pytest.approx(cur[0], rel=1e-12)       # rising: the same test
    assert peak[1] < peak[0] and peak[2] < peak[1]            # it does unload
    assert np.abs(peak - cur).max() <= 0.025 * peak[0]


@pytest.mark.parametrize("grow_within_settle, jump_share, factor", [
    (False, 0.0075, 1.0), (True, 0.0075, 1.5),        # within the 1 % settle tolerance
    (False, 0.004, 1.5), (True, 0.004, 1.5),          # below a quarter of the 2 % tolerance
    (False, 0.03, 0.5), (True, 0.03, 0.5),            # past the jump tolerance: halves
])
def test_trust_region_sizing_by_the_wrench_jump(grow_within_settle, jump_share, factor):
    """The region's rule (jump_tolerance 2 %, settle_tolerance 1 % of the load): a jump
    past 2 % halves the translation and rotation radii, one below 0.5 % grows them by
    half; with grow_within_settle a jump within the SPH answer's own settle
    tolerance (0.5-1 %) grows them too, where the default keeps them."""
    from solver.codes import X_TRUST_R, X_TRUST_T
    sp = make("sph", "CF-Issa", FixtureCoupling("fc"),
              sph_options=SphOptions(resolution=6, grow_within_settle=grow_within_settle))
    foam, b = sp.foam, sp.foam.initial_state()
    t0, r0 = b[X_TRUST_T], b[X_TRUST_R]
    w = np.array([0.0, 0.0, 1000.0, 0.0, 0.0, 0.0])            # 1 kN: above the 50 N floor
    foam._size_region(b, np.array([0.0, 0.0, jump_share * 1000.0, 0.0, 0.0, 0.0]), w)
    assert b[X_TRUST_T] == pytest.approx(factor * t0) and b[X_TRUST_R] == pytest.approx(factor * r0)
    assert foam.sph_steps == 0


def test_a_bad_predictor_is_named():
    from solver.errors import SpecimenError
    from solver.sph.specimen import check_options
    with pytest.raises(SpecimenError) as exc:
        check_options(SphOptions(resolution=6, predictor="linear"))
    assert "sph.predictor" in str(exc.value) and "none | increment | rigid" in str(exc.value)


def test_the_particle_predictor_changes_how_fast_the_sph_settles_not_where():
    """Four 40 um pushes (FC, 6 per edge): the "rigid" predictor acts at every re-solve,
    the "increment" one from the third on (it needs two settled re-solves), at the
    move's own size (equal moves: scale 1); the axial forces agree with the foam
    started at rest within 4 % (as the hold pacings: the settle test's 1 % on both
    sides plus the coarse model's contact noise; measured at most 3.2 %, the rigid
    predictor's first push)."""
    def run(predictor):
        sp = make("sph", "CF-Issa", FixtureCoupling("fc"),
                  sph_options=SphOptions(resolution=6, predictor=predictor))
        f = [sp.respond(np.array([0, 0, -d, 0, 0, 0.0]))[2] for d in (4e-5, 8e-5, 1.2e-4, 1.6e-4)]
        return np.array(f), [r.predictor_scale for r in sp.foam.records]
    f0, s0 = run("none")
    assert s0 == [0.0] * 4
    for predictor, scales in (("rigid", [1.0] * 4), ("increment", [0.0, 0.0, 1.0, 1.0])):
        f, s = run(predictor)
        assert s == pytest.approx(scales, rel=1e-9)
        assert f == pytest.approx(f0, rel=0.04)


def test_the_force_region_floor_widens_only_the_region_not_the_answer():
    """`trust_force_floor_n` (FC, 6 per edge, a 4 um press: the toe, below the 50 N
    floor load): the floor leaves the SPH answer of that re-solve bit for bit the same
    and only keeps the force region at 7.5 N where the default's is its share of the
    50 N floor (0.05 x 50 N x the adapt factor: at most 3.75 N); a further press whose
    extrapolated force changes by 5 N (> 3.75 N, < 7.5 N, well inside the 50 um / 0.34
    deg region) is a re-solve by default and the tangent's answer with the floor."""
    from solver.codes import X_TRUST_F
    from solver.errors import SpecimenError
    from solver.sph.specimen import check_options
    with pytest.raises(SpecimenError) as exc:
        check_options(SphOptions(resolution=6, trust_force_floor_n=-1.0))
    assert "sph.trust_force_floor_n" in str(exc.value) and ">= 0 N" in str(exc.value)

    def pressed(floor):
        sp = make("sph", "CF-Issa", FixtureCoupling("fc"),
                  sph_options=SphOptions(resolution=6, trust_force_fraction=0.05,
                                         trust_force_floor_n=floor))
        w = sp.respond(np.array([0.0, 0.0, -4e-6, 0.0, 0.0, 0.0]))
        return sp, w
    (a, wa), (b, wb) = pressed(0.0), pressed(7.5)
    assert 0.0 < wa[2] < 50.0 and np.array_equal(wa, wb)
    assert a.foam_block()[X_TRUST_F] <= 3.75 and b.foam_block()[X_TRUST_F] == 7.5
    kzz = a.foam_block()[X_K + 6 * 2 + 2]
    deeper = np.array([0.0, 0.0, -4e-6 - 5.0 / kzz, 0.0, 0.0, 0.0])
    for sp, resolves in ((a, 2), (b, 1)):
        sp.respond(deeper)
        assert len(sp.foam.records) == resolves


def test_an_sph_run_plots_and_exports_as_any_other_run(tmp_path):
    """`run --specimen sph --out --plot`, then `export`, as a user runs them. The SPH
    options name the weak half "-x", where the rig's start document holds the side as
    -1; the figure and the export read that one (both used to stop with "invalid
    literal for int()" after a completed SPH run). The export's summary is the run's
    own (the same recorded rows through the same analysis: equal to print precision),
    and the FC cage tilts into the weak half (rotation > 0; 0.13 deg at 300 N)."""
    h5, png, out = tmp_path / "fc.h5", tmp_path / "fc.png", tmp_path / "csv"
    r = cli("run", "fc", "--specimen", "sph", "--resolution", "6", "--peak-n", "300",
            "--speedup", "10", "--out", str(h5), "--plot", str(png), "--json")
    assert r.returncode == 0, r.stderr
    run = json.loads(r.stdout)
    assert png.stat().st_size > 10_000 and run["rotation_deg"] > 0.0
    e = cli("export", str(h5), "--csv", str(out))
    assert e.returncode == 0, e.stderr
    with open(out / "fc_summary.csv") as f:
        row = next(csv.DictReader(f))
    assert row["specimen"] == "sph" and row["exit_status"] == "success"
    assert float(row["rotation_deg"]) == pytest.approx(run["rotation_deg"], rel=1e-5)
    assert float(row["axial_subsidence_mm"]) == pytest.approx(run["axial_subsidence_mm"], rel=1e-5)
