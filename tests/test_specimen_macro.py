"""Macro-element closed forms: backbone, symmetry, energy, V-M coupling, finite tilt."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from solver import macro_layout as L
from solver.calibration import geometric_values, pack
from solver.macro_element import backbone, initial_state, macro_wrench
from solver.macro_quasistatic import push

LOCKED = (True, True, False, True, True, True)
FREE = (False,) * 6

#: A plausible sandwich (the scale of the CF-Issa probes), not a calibration.
VALUES = dict(geometric_values("CF-Issa"),
              weak_stiffness_n_per_m=4e6, weak_q0_n=1500.0, weak_q1_n=1000.0, weak_k1_m=5e-4,
              weak_kp_n_per_m=3e5, strong_stiffness_n_per_m=8e6, strong_q0_n=3000.0,
              strong_q1_n=1500.0, strong_k1_m=5e-4, strong_kp_n_per_m=6e5,
              lever_m=6e-3, lever_y_m=4.5e-3, mix=0.1, tilt_hardening_nm_per_rad=5.0,
              rotation_centre_depth_m=3e-3)


def uniform(values, foam="weak"):
    v = dict(values)
    for k in ("stiffness_n_per_m", "q0_n", "q1_n", "k1_m", "kp_n_per_m"):
        v[f"weak_{k}"] = v[f"strong_{k}"] = values[f"{foam}_{k}"]
    return v


def backbone_q(v, foam, kappa):
    return (v[f"{foam}_q0_n"] + v[f"{foam}_q1_n"] * (1 - math.exp(-kappa / v[f"{foam}_k1_m"]))
            + v[f"{foam}_kp_n_per_m"] * kappa)


@pytest.mark.parametrize("foam", ["weak", "strong"])
def test_uniform_push_reproduces_its_backbone(foam):
    """Uniform foam, vertical push: w = P / K below Q0, then w = P / K + kappa with
    Q(kappa) = P (the backbone inverted), to 0.1 um: the kernel's corrector pass runs
    only above 1e-6 of the load off the surface (4 mN at 4 kN over the backbone's
    slope, >= KP = 3e5 N/m, is 1.3e-8 m per step, carried to the next)."""
    v = uniform(VALUES, foam)
    forces = np.linspace(0.0, 4000.0, 81)
    r = push(pack(v), forces, FREE)
    assert r.done == forces.size
    K = v[f"{foam}_stiffness_n_per_m"]
    for p, w in zip(forces[1:], r.subsidence_m[1:]):
        kap = 0.0 if p <= v[f"{foam}_q0_n"] else brentq(
            lambda k: backbone_q(v, foam, k) - p, 0.0, 0.1, xtol=1e-14)
        assert w == pytest.approx(p / K + kap, rel=0.0, abs=1e-7)


def test_symmetric_specimen_never_tilts():
    """Both halves of one foam, centred load, every DOF free: no tilt, no drift (below
    1e-9 m or rad: the driver's Newton stops at 1e-7 of the load, leaving round-off of
    order 1e-11 in the free DOFs)."""
    r = push(pack(uniform(VALUES, "weak")), np.linspace(0.0, 4000.0, 41), FREE)
    assert r.done == 41
    assert np.abs(r.pose[:, [0, 1, 3, 4, 5]]).max() < 1e-9


def test_sandwich_tilts_into_weak_half_once_it_yields():
    """Weak half at x < 0: ry < 0 (the -x edge goes down), small until the weak half's
    quarter loads reach Q0 / 4 each (P = 2 Q0_weak / (1 - ...)), large after."""
    r = push(pack(VALUES), np.linspace(0.0, 4000.0, 81), FREE)
    ry = r.pose[:, 4]
    assert np.all(ry[1:] < 0.0)
    assert abs(math.degrees(ry[-1])) > 5.0 * abs(math.degrees(ry[20]))   # 1 kN vs 4 kN


def test_elastic_vm_coupling_closed_form():
    """Rotation-locked small push: V = (k_w + k_s) w and the holding moment on the cage
    My = -sigma e (k_w - k_s) w, k the halves' stiffness mixed by chi (closed form)."""
    v = VALUES
    chi = v["mix"]
    kw = 0.5 * ((1 - chi) * v["weak_stiffness_n_per_m"] + chi * v["strong_stiffness_n_per_m"])
    ks = 0.5 * ((1 - chi) * v["strong_stiffness_n_per_m"] + chi * v["weak_stiffness_n_per_m"])
    w = 2e-5
    wr = np.zeros(6)
    macro_wrench(pack(v), initial_state(), np.array([0, 0, -w, 0, 0, 0.0]), False, wr)
    assert wr[2] == pytest.approx((kw + ks) * w, rel=1e-12)
    assert wr[4] == pytest.approx(-(-1.0) * v["lever_m"] * (kw - ks) * w, rel=1e-12)


def test_finite_tilt_compresses_by_the_sine():
    """A 25 deg tilt about y, elastic: each quarter's load k_j (w + x_j sin 25 deg)."""
    v = dict(VALUES, weak_q0_n=1e5, strong_q0_n=1e5)   # stays elastic
    th = math.radians(25.0)
    w = 1e-3
    wr = np.zeros(6)
    macro_wrench(pack(v), initial_state(), np.array([0, 0, -w, 0, th, 0.0]), False, wr)
    e = v["lever_m"]
    # the weak quarters at x = -e lift off (w - e sin th < 0), the strong ones at +e
    ks = 0.25 * (0.9 * v["strong_stiffness_n_per_m"] + 0.1 * v["weak_stiffness_n_per_m"])
    vs = 2 * ks * (w + e * math.sin(th))
    assert w - e * math.sin(th) < 0.0
    assert wr[2] == pytest.approx(vs, rel=1e-12)
    # moment of the foam on the cage about y (world): -e vs through the tilted arm cos th
    assert wr[4] == pytest.approx(-e * vs * math.cos(th), rel=1e-12)


def _work_in(r, forces):
    """Work the load did on the specimen (J): trapezoid of the applied load over the
    pose increments (single tilt plane, so rotation-vector increments are spins)."""
    load = np.zeros((forces.size, 6))
    load[:, 2] = -forces          # the load pushes the cage down
    dq = np.diff(r.pose, axis=0)
    return float(np.sum(0.5 * (load[1:] + load[:-1]) * dq))


def test_closed_load_cycle_dissipates_never_creates():
    """Load to 4 kN, unload to 0, reload to 3 kN, unload to 0 (all free): the work put
    in equals the dissipation plus what the tilt hardening stores, and both are >= 0.
    (Ends at 1 N, not 0: an unloaded cage's pose is not defined.)"""
    f = np.concatenate([np.linspace(0, 4000, 400), np.linspace(4000, 1, 400)[1:],
                        np.linspace(1, 3000, 300)[1:], np.linspace(3000, 1, 300)[1:]])
    mpar = pack(VALUES)
    r = push(mpar, f, FREE, substeps=1)
    assert r.done == f.size
    win = _work_in(r, f)
    diss = r.state[L.S_DISS]
    kap = r.state[L.S_KAPPA:L.S_KAPPA + L.NPATCH]
    x = np.array(L.PATCH_SX) * -1.0 * VALUES["lever_m"]
    syp = float(np.sum(x * kap) / np.sum(x * x))
    stored = 0.5 * VALUES["tilt_hardening_nm_per_rad"] * syp * syp
    assert diss > 0.0 and win > 0.0
    assert win == pytest.approx(diss + stored, rel=0.01)


def test_unloaded_specimen_carries_nothing_and_lifts_off():
    wr = np.zeros(6)
    macro_wrench(pack(VALUES), initial_state(), np.array([0, 0, 1e-3, 0, 0, 0.0]), False, wr)
    assert np.all(wr == 0.0)


def test_backbone_mixing():
    m = pack(VALUES)
    qw, _ = backbone(m, 0, 1e-3)
    assert qw == pytest.approx(0.9 * backbone_q(VALUES, "weak", 1e-3)
                               + 0.1 * backbone_q(VALUES, "strong", 1e-3), rel=1e-12)


# ---------------------------------------------------------------- calibration files

def _tables(**changes):
    from solver.calibration import Calibration
    t = Calibration("CF-Issa", 8, dict(VALUES), {}, {}, [], "2026-12-16T00:00:00Z").tables()
    t.update(changes)
    return t


def _load(tmp_path, tables, material="CF-Issa"):
    from solver.calibration import dumps
    from solver.macro_element import load_params
    p = tmp_path / "reduced.toml"
    p.write_text(dumps(tables))
    return load_params(material, p)


def test_calibration_file_round_trips(tmp_path):
    p = _load(tmp_path, _tables())
    assert p.values == pytest.approx(VALUES)
    assert p.provenance["resolution_per_edge"] == 8


@pytest.mark.parametrize("changes, field, allowed", [
    ({"material": "CF-Schulze"}, "material", "CF-Issa"),
    ({"format": 2}, "format", "newer"),
    ({"format": "1"}, "format", "integer"),
    ({"weak_side": "left"}, "weak_side", "negative_x"),
])
def test_calibration_file_header_errors_name_field_value_allowed(tmp_path, changes, field, allowed):
    from solver.errors import SpecimenError
    with pytest.raises(SpecimenError) as exc:
        _load(tmp_path, _tables(**changes))
    assert exc.value.field == field
    assert allowed in exc.value.allowed
    assert repr(changes[field]) in str(exc.value)


def test_calibration_file_missing_parameter(tmp_path):
    from solver.errors import SpecimenError
    t = _tables()
    del t["parameters"]["lever_m"]
    with pytest.raises(SpecimenError) as exc:
        _load(tmp_path, t)
    assert exc.value.field == "parameters.lever_m" and exc.value.value == "missing"
    assert "[0.0001, 0.05]" in exc.value.allowed


@pytest.mark.parametrize("text, field", [("nan", "parameters.weak_q0_n"),
                                          ("inf", "parameters.weak_q0_n"),
                                          ("-5.0", "parameters.weak_q0_n")])
def test_calibration_file_non_finite_or_out_of_range(tmp_path, text, field):
    from solver.calibration import dumps
    from solver.errors import SpecimenError
    from solver.macro_element import load_params
    body = dumps(_tables()).replace("weak_q0_n = 1500.0", f"weak_q0_n = {text}")
    p = tmp_path / "reduced.toml"
    p.write_text(body)
    with pytest.raises(SpecimenError) as exc:
        load_params("CF-Issa", p)
    assert exc.value.field == field and "finite" in exc.value.allowed


@pytest.mark.parametrize("material", ["CF-Issa", "CF-Schulze"])
def test_the_backbone_floor_never_exceeds_the_backbone(material):
    """The kernel skips a patch's exp when its load is below `_backbone_floor` (its
    yield cannot be reached there): the floor must lie at or below Q at every plastic
    settlement, for each foam of both shipped sets, and within 30 % of it near kappa
    = 0 and far past K1 (x / (1 + x) against 1 - exp(-x)), so that it does skip."""
    from solver.macro_element import _backbone_floor, load_params
    mpar = load_params(material).packed()
    for m in (0, 1):
        for kappa in np.concatenate([[0.0], np.geomspace(1e-9, 0.02, 400)]):
            q, _ = backbone(mpar, m, kappa)
            lo = _backbone_floor(mpar, m, kappa, 0)
            assert lo <= q * (1 + 1e-15)
            if kappa < 1e-6 or kappa > 0.01:
                assert lo >= 0.7 * q


def test_closed_form_consistency_solve_agrees_with_a_general_solve():
    """The kernel's active-set solve (`_solve_active`: Sherman-Morrison-Woodbury on the
    diagonal plus rank-two consistency matrix) against numpy's LU solve of the same
    active block, on random states spanning the element's scales and far past them
    (patch stiffness 1e4 to 1e8 N/m, tilt stiffness g 0 to 1e5 N.m/rad, levers 0.1 to
    50 mm, random active sets). SMW's round-off is the LU solve's (eps x the block's
    condition) times up to the square of the size of its 2 x 2 capacitance matrix
    C = I + g U^T D^-1 U, |C| ~ 1 + g c^2 / k: its determinant and x = D^-1 (r - g U z)
    each cancel about |C|. That is large only where the tilt coupling swamps the
    patches' own stiffness, far from the calibrated sets (|C| < 1.6 for both shipped
    sets, checked here). So: the forward error within 20 eps cond(A) |C|^2 and the
    backward error |A x - r| within 20 eps |C|^2 |A| |x|; inactive increments exactly
    0; the returned tilt increments z = (c_y . x, c_x . x)."""
    from solver.macro_element import _solve_active, load_params
    for material in ("CF-Issa", "CF-Schulze"):
        p = load_params(material).packed()
        g = p[L.P_KC] + p[L.P_KH] * p[L.P_DEPTH] ** 2
        c2 = (4 * p[L.P_LEVER]) ** -2 + (4 * p[L.P_LEVER_Y]) ** -2
        k = min(p[L.FOAM0 + f * L.NFOAM + L.B_K] for f in (0, 1)) / 4
        assert 1 + L.NPATCH * g * c2 / k < 1.6
    rng = np.random.default_rng(9)
    n = L.NPATCH
    eps = np.finfo(float).eps
    sx, sy = np.array(L.PATCH_SX), np.array(L.PATCH_SY)
    checked = 0
    for trial in range(400):
        st = initial_state()
        e, ey = 10 ** rng.uniform(-4, np.log10(0.05), 2)
        side = rng.choice([-1.0, 1.0])
        cy = sx * side * e / (4 * e * e)
        cx = -sy * ey / (4 * ey * ey)
        dg = 10 ** rng.uniform(4, 8, n)
        r = rng.normal(size=n) * dg * 1e-5
        act = rng.random(n) < 0.7
        g = 0.0 if trial % 10 == 0 else 10 ** rng.uniform(-3, 5)
        st[L.W_CY:L.W_CY + n] = cy
        st[L.W_CX:L.W_CX + n] = cx
        st[L.W_DG:L.W_DG + n] = dg
        st[L.W_R:L.W_R + n] = r
        st[L.W_ACT:L.W_ACT + n] = np.where(act, 1.0, rng.choice([0.0, -1.0], n))
        st[L.W_DK:L.W_DK + n] = np.nan          # every entry must be written
        z1, z2 = _solve_active(st, 0, g)
        x = st[L.W_DK:L.W_DK + n]
        assert np.all(x[~act] == 0.0)
        s = np.flatnonzero(act)
        if s.size == 0:
            assert z1 == 0.0 and z2 == 0.0
            continue
        u = np.stack([cy[s], cx[s]], axis=1)
        ass = np.diag(dg[s]) + g * u @ u.T
        ref = np.linalg.solve(ass, r[s])
        cap = np.linalg.norm(np.eye(2) + g * u.T @ (u / dg[s, None]), 2) ** 2
        assert (np.linalg.norm(x[s] - ref)
                <= 20 * eps * np.linalg.cond(ass) * cap * np.linalg.norm(ref))
        assert (np.linalg.norm(ass @ x[s] - r[s])
                <= 20 * eps * cap * np.linalg.norm(ass, 2) * np.linalg.norm(x[s]))
        tol = 20 * eps * cap
        assert z1 == pytest.approx(cy @ x, rel=tol, abs=tol * np.abs(cy) @ np.abs(x))
        assert z2 == pytest.approx(cx @ x, rel=tol, abs=tol * np.abs(cx) @ np.abs(x))
        checked += 1
    assert checked > 300


@pytest.mark.parametrize("material", ["CF-Issa", "CF-Schulze"])
def test_the_backbone_floor_decides_only_when_an_exp_is_taken(material, monkeypatch):
    """The floor skip changes no number: the compiled kernel (patches below the floor
    skip their exp until a flow solve needs them) against the same kernel run as
    Python with the skip off (a floor of -inf: every patch's backbone evaluated every
    pass), along an FC-like load path (a push to 3 mm with a tilt into the weak half
    to 12 deg, a lateral drift and a twist, then an unload and a reload past it):
    the wrench, the status and the committed state to the bit at every step (the
    scratch differs: a skipped patch's residual is not written). CF-Schulze mixes its
    foams (chi > 0: both terms of the floor), CF-Issa not."""
    import solver.macro_element as me
    mpar = me.load_params(material).packed()
    helpers = ("backbone", "elastic_stiffness", "_yield_residual", "_solve_active",
               "_plastic_tilts")
    n = 240
    t = np.concatenate([np.linspace(0.0, 1.0, n), np.linspace(1.0, 0.6, n // 4),
                        np.linspace(0.6, 1.15, n // 2)])
    poses = np.zeros((t.size, 6))
    poses[:, 0] = 2e-4 * np.sin(3.0 * t)
    poses[:, 1] = -1e-4 * t
    poses[:, 2] = -3e-3 * t
    poses[:, 4] = -math.radians(12.0) * t ** 2
    poses[:, 5] = 0.02 * t
    runs = []
    for compiled in (True, False):
        if not compiled:            # all of it as Python: nothing to compile
            for name in helpers:
                monkeypatch.setattr(me, name, getattr(me, name).py_func)
            monkeypatch.setattr(me, "_backbone_floor", lambda mpar, m, kappa, po: -math.inf)
        st = initial_state()
        w = np.zeros(6)
        out = []
        for cp in poses:
            status = (me.macro_wrench(mpar, st, cp, True, w) if compiled
                      else me._wrench.py_func(mpar, 0, st, 0, cp, True, w))
            out.append((status, w.tobytes(), st[:L.W_D].tobytes()))
        runs.append(out)
    assert runs[0] == runs[1]
    assert runs[0][-1][0] == 0
    kappa = np.frombuffer(runs[0][-1][2])[L.S_KAPPA:L.S_KAPPA + L.NPATCH]
    assert kappa.max() > 1e-3             # the path crushes: the flow solves ran


def test_a_non_finite_response_is_refused_and_commits_nothing():
    """numba's numpy error model (no division checks, so a zero divisor gives inf or
    NaN, no exception) leaves the kernel's guards to catch a non-finite pose or
    result: each returns status 2 and leaves the committed state as it was (a NaN
    subsidence used to pass as out of contact, and be committed)."""
    mpar = pack(VALUES)
    st = initial_state()
    w = np.zeros(6)
    assert macro_wrench(mpar, st, np.array([0.0, 0.0, -2e-3, 0.0, -0.05, 0.0]), True, w) == 0
    committed = st[:L.W_D].copy()
    for bad in ([0.0, 0.0, np.nan, 0.0, 0.0, 0.0], [0.0, 0.0, -2e-3, np.inf, 0.0, 0.0],
                [0.0, 0.0, -1e300, 0.0, 1e300, 0.0]):
        assert macro_wrench(mpar, st, np.array(bad), True, w) == 2
        assert st[:L.W_D].tobytes() == committed.tobytes()


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_patch_levers_and_stiffnesses_are_the_per_patch_quotients_to_the_bit(side):
    """_wrench writes each patch's lever factors as a sign times one quotient per axis
    and each foam's quarter stiffness once (exact for signs +/-1): to the bit the
    per-patch forms x_j / (4 e^2), -y_j / (4 e_y^2), K(m_j) / 4, for levers and
    stiffnesses of every magnitude (random, so round-off of each form is exercised)."""
    rng = np.random.default_rng(9)
    w = np.zeros(6)
    cp = np.array([0.0, 0.0, -1e-4, 0.0, 0.0, 0.0])
    for _ in range(200):
        v = dict(VALUES, lever_m=rng.uniform(1e-4, 2e-2), lever_y_m=rng.uniform(1e-4, 2e-2),
                 weak_stiffness_n_per_m=rng.uniform(1e5, 1e8),
                 strong_stiffness_n_per_m=rng.uniform(1e5, 1e8), mix=rng.uniform(0.0, 0.5))
        mpar = pack(v)
        mpar[L.P_SIDE] = side
        st = initial_state()
        assert macro_wrench(mpar, st, cp, False, w) == 0
        e, ey = mpar[L.P_LEVER], mpar[L.P_LEVER_Y]
        for j in range(L.NPATCH):
            x = L.PATCH_SX[j] * side * e
            y = L.PATCH_SY[j] * ey
            m = L.PATCH_FOAM[j]
            chi = mpar[L.P_MIX]
            k = ((1.0 - chi) * mpar[L.FOAM0 + m * L.NFOAM + L.B_K]
                 + chi * mpar[L.FOAM0 + (1 - m) * L.NFOAM + L.B_K])
            assert st[L.W_CY + j] == x / (4.0 * e * e)
            assert st[L.W_CX + j] == -y / (4.0 * ey * ey)
            assert st[L.W_K + j] == 0.25 * k
