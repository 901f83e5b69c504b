"""The foam's failure option (solver/materials/failure.py, solver/sph/stress.py):
a single material point against the criterion's closed form, and a notched SPH bar
pulled apart (it fails at the notch root first and the force drops)."""
from dataclasses import fields, replace

import numpy as np
import pytest

from solver.materials import preset
from solver.materials.errors import MaterialError
from solver.materials.failure import FoamFailure, datasheet_failure, with_failure
from solver.materials.layout import NSTATE, S_FAILED
from solver.materials.table import MaterialTable


def _point(mat):
    """One material point of `mat` driven through the SPH stress update's failure
    option: step(deps) applies a strain increment (tensorial Voigt) and returns the
    stress (Pa) and whether the point has failed."""
    from solver.sph.stress import update_with_failure
    t = MaterialTable.of(mat)
    st = np.zeros(NSTATE)
    sig = np.zeros(6)
    out, a, b = np.zeros(6), np.zeros(6), np.zeros(6)

    def step(deps):
        update_with_failure(t.kinds[0], t.par[0], t.ceps[0], t.csig[0], t.cn[0], sig,
                            np.asarray(deps, dtype=float), st, out, a, b)
        sig[:] = out
        return sig.copy(), st[S_FAILED] > 0.0
    return step


def test_datasheet_strengths_and_the_mohr_coulomb_line():
    weak = preset("CF-Issa-20")
    f = datasheet_failure(weak)
    y = weak.hardening.yield_pa
    # Sawbones 20 PCF: tensile 5.6, shear 4.3 of compressive 8.4 MPa, on the preset's yield
    assert f.tensile_pa == pytest.approx(y * 5.6 / 8.4, rel=1e-12)
    assert f.shear_pa == pytest.approx(y * 4.3 / 8.4, rel=1e-12)
    # the line passes through uniaxial tension: (t/2)(1 + sin phi) = tau_s
    assert 0.5 * f.tensile_pa * (1.0 + f.sin_phi) == pytest.approx(f.shear_pa, rel=1e-12)
    # compression strengthens: the line meets uniaxial compression above the crush stress
    assert f.uniaxial_compression_pa() > 2.0 * y
    assert datasheet_failure(weak, 0.5).shear_pa == pytest.approx(0.5 * f.shear_pa, rel=1e-12)
    with pytest.raises(MaterialError, match="shear_pa"):
        FoamFailure(tensile_pa=5e6, shear_pa=2e6)          # sin(phi) < 0
    with pytest.raises(MaterialError, match="density_kg_m3"):
        datasheet_failure(replace(weak, density_kg_m3=100.0))
    assert preset("CF-Issa-20").failure is None            # off by default


def test_single_point_fails_in_pure_shear_at_the_shear_strength_then_keeps_compression():
    mat = with_failure(preset("CF-Issa-20"))
    g, k = mat.shear_modulus_pa, mat.bulk_modulus_pa
    tau_s = mat.failure.shear_pa
    step = _point(mat)
    # pure shear eps_xy: sigma_xy = 2 G eps_xy, principal +/- tau; the foam stays
    # elastic to tau_y = c sigma_c / sqrt 3 = 0.61 sigma_c > tau_s = 0.51 sigma_c, so
    # it fails in the increment that takes tau past tau_s
    d = tau_s / (2.0 * g) / 200.0
    taus = []
    for _ in range(400):
        s, failed = step([0, 0, 0, d, 0, 0])
        if failed:
            break
        taus.append(s[3])
    assert failed and taus[-1] < tau_s <= taus[-1] + 2.0 * g * d * (1.0 + 1e-9)
    assert np.all(s == 0.0)               # pure shear: no pressure left to carry
    # after failure: more shear carries nothing; volumetric compression is carried
    # as pressure (elastic, K tr), no deviator; opening carries no tension
    s, _ = step([0, 0, 0, d, 0, 0])
    assert np.all(s == 0.0)
    e = -1e-3
    s, _ = step([e, e, e, 0, 0, 0])
    assert s[:3] == pytest.approx(np.full(3, 3.0 * k * e), rel=1e-12)
    assert np.all(s[3:] == 0.0)
    # deviatoric increments under that pressure: friction-like, the elastic trial
    # (old deviator + 2 G dev(deps)) returned radially to sqrt(J2) <= mu p (a
    # cohesionless cone); the first stays inside it, the second (3x) reaches it
    mu = mat.failure.residual_mu
    assert mu == pytest.approx(mat.failure.sin_phi, rel=1e-12)
    inc = np.array([-e, 0.5 * e, 0.2 * e, d, -d, d])
    old = s.copy()
    for scale, inside in ((1.0, True), (3.0, False)):
        s, _ = step(scale * inc)
        p = -(old[:3].mean() + k * np.sum(scale * inc[:3]))
        dev = scale * inc
        dev[:3] -= dev[:3].mean()
        trial = old.copy()
        trial[:3] -= old[:3].mean()
        trial += 2.0 * g * dev
        j2 = np.sqrt(0.5 * np.sum(trial[:3] ** 2) + np.sum(trial[3:] ** 2))
        assert (j2 <= mu * p) == inside
        f = min(1.0, mu * p / j2)
        assert s[:3].mean() == pytest.approx(-p, rel=1e-12)
        assert s[:3] - s[:3].mean() == pytest.approx(f * trial[:3], rel=1e-9, abs=1e-6)
        assert s[3:] == pytest.approx(f * trial[3:], rel=1e-9)
        old = s.copy()
    s, _ = step([-4 * e, -4 * e, -4 * e, 0, 0, 0])
    assert np.all(s == 0.0)               # net tension: nothing


def test_failed_point_under_pressure_carries_shear_up_to_mu_p():
    # closed form of the residual: a failed point at pressure p, then pure shear
    # eps_xy: tau = 2 G eps_xy (elastic) up to mu p, then held there (it slides);
    # reversing the shear unloads elastically; mu = 0 is compression only
    for mu in (None, 0.3, 0.0):
        base = preset("CF-Issa-20")
        mat = replace(base, failure=replace(datasheet_failure(base), residual_friction=mu))
        g, k, ft = mat.shear_modulus_pa, mat.bulk_modulus_pa, mat.failure.tensile_pa
        step = _point(mat)
        d = ft / (3.0 * k) / 50.0
        for _ in range(60):                       # fail it in hydrostatic tension
            s, failed = step([d, d, d, 0, 0, 0])
            if failed:
                break
        assert failed and np.all(s == 0.0)
        e = -2e-3                                  # then compress: p = -3 K e (elastic)
        s, _ = step([e, e, e, 0, 0, 0])
        p = -s[0]
        assert p == pytest.approx(-3.0 * k * e, rel=1e-12)
        m = mat.failure.residual_mu
        dg = m * p / (2.0 * g) / 10.0 if m > 0 else 1e-5
        taus = [step([0, 0, 0, dg, 0, 0])[0][3] for _ in range(25)]
        if m == 0.0:
            assert np.all(np.array(taus) == 0.0)
            continue
        assert taus[:9] == pytest.approx([2.0 * g * dg * (i + 1) for i in range(9)], rel=1e-9)
        assert taus[12:] == pytest.approx([m * p] * 13, rel=1e-12)
        s, _ = step([0, 0, 0, -dg, 0, 0])         # unload: back down by 2 G dg
        assert s[3] == pytest.approx(m * p - 2.0 * g * dg, rel=1e-9)
        assert s[:3] == pytest.approx(np.full(3, -p), rel=1e-12)   # no dilatancy
    with pytest.raises(MaterialError, match="residual_friction"):
        replace(datasheet_failure(preset("CF-Issa-20")), residual_friction=1.0)


def test_single_point_crushes_in_compression_without_failing():
    # uniaxial strain in compression well past where the Mohr-Coulomb line meets
    # uniaxial compression: no principal stress is tensile, so the foam only crushes
    mat = with_failure(preset("CF-Issa-30"))
    step = _point(mat)
    m = mat.p_wave_modulus_pa
    d = -mat.failure.uniaxial_compression_pa() / m / 20.0
    for _ in range(400):
        s, failed = step([0, 0, d, 0, 0, 0])
    assert not failed and -s[2] > 1.5 * mat.failure.uniaxial_compression_pa()


def test_single_point_fails_in_hydrostatic_tension_at_the_tensile_strength():
    mat = with_failure(preset("CF-Issa-30"))
    k, ft = mat.bulk_modulus_pa, mat.failure.tensile_pa
    step = _point(mat)
    # equal principal stresses s = 3 K e: the shear line needs s sin(phi) >= tau_s,
    # beyond the tension cut-off for these ratios, so s1 = ft decides
    assert mat.failure.shear_pa / mat.failure.sin_phi > ft
    d = ft / (3.0 * k) / 100.0
    for i in range(200):
        s, failed = step([d, d, d, 0, 0, 0])
        if failed:
            break
    assert failed and i + 1 in (100, 101)       # 100 steps of ft / 100 (101: round-off)
    assert np.all(s == 0.0)
    # without the option the same path carries the tension on
    plain = _point(preset("CF-Issa-30"))
    for _ in range(150):
        s, failed = plain([d, d, d, 0, 0, 0])
    assert not failed and s[0] == pytest.approx(150 * 3.0 * k * d, rel=1e-9)


def _notched_bar(mat, strain_to=0.025):
    """A 4 x 2 x 6 mm bar (0.5 mm particles), a 1 mm notch cut 1 mm deep into one
    side at mid-height, its end two layers gripped and pulled apart at 20 P-wave
    transits. Returns the pull (m), the force (N, smoothed over a transit), the
    time-ordered positions of the first failed particles, the notch root (x, z)."""
    from solver.sph import Simulation
    from solver.sph.geometry import block
    from solver.sph.particles import Particles
    w, th, h, n = 4e-3, 2e-3, 6e-3, 8
    m = block((w, th, h), n, [mat], walls="none")
    dx, p = m.dx, m.particles
    zmid = -0.5 * h
    keep = ~((p.x[:, 0] < -0.5 * w + 2 * dx) & (np.abs(p.x[:, 2] - zmid) < dx))
    p = Particles(**{f.name: getattr(p, f.name)[keep].copy() for f in fields(p)})
    p.pid[:] = np.arange(p.n)
    top = p.x[:, 2] > -2 * dx
    bottom = p.x[:, 2] < -h + 2 * dx
    sim = Simulation(p, m.table, domain=(m.lo - 2e-3, m.hi + 2e-3))
    transit = h / mat.p_wave_speed_m_s()
    t_end = 20.0 * transit
    speed = strain_to * h / t_end
    rec, first = [], []

    def grip(s):
        rt, rb = top[s.p.pid], bottom[s.p.pid]
        g = rt | rb
        ramp = min(1.0, s.t / (2.0 * transit))         # no velocity step at the start
        ke0 = 0.5 * float(np.sum(s.p.mass[g, None] * s.p.v[g] ** 2))
        s.p.v[rt] = (0.0, 0.0, speed * ramp)
        s.p.v[rb] = 0.0
        ke1 = 0.5 * float(np.sum(s.p.mass[g, None] * s.p.v[g] ** 2))
        force = -float(np.sum(s.p.mass[rt] * s.acc[rt, 2]))
        # the grips' work is energy put in, for the solver's energy monitor
        s.energy_in_j += abs(force) * speed * ramp * s.dt + abs(ke1 - ke0)
        if not first and np.any(s.p.state[:, S_FAILED] > 0.0):
            first.append(s.p.x[s.p.state[:, S_FAILED] > 0.0].copy())
        rec.append((s.t, force))

    sim.run(int(t_end / sim.dt), grip)
    r = np.array(rec)
    k = max(1, int(transit / sim.dt))
    force = np.convolve(r[:, 1], np.ones(k) / k, mode="valid")
    pull = speed * r[k - 1:, 0]
    return pull, force, first, (-0.5 * w + 2 * dx, zmid), dx, (w - 2 * dx) * th


def test_notched_bar_fails_at_the_notch_root_and_lets_go():
    mat = with_failure(preset("CF-Issa-20"))
    pull, force, first, (xr, zr), dx, ligament = _notched_bar(mat)
    peak = int(np.argmax(force))
    # the notch concentrates the stress: the first particles to fail sit at its
    # root (within one spacing), and the bar lets go below the ligament's strength
    assert first and np.all(np.abs(first[0][:, 0] - xr) < dx)
    assert np.all(np.abs(first[0][:, 2] - zr) < dx)
    assert 0.2 * ligament * mat.failure.tensile_pa < force[peak] < ligament * mat.failure.tensile_pa
    # after the peak the crack runs through: the force falls to under a tenth
    assert pull[peak] < 0.8 * pull[-1] and np.mean(force[-20:]) < 0.1 * force[peak]
    # the same bar without the option keeps carrying load (no drop past its peak)
    pull0, force0, first0, *_ = _notched_bar(preset("CF-Issa-20"))
    assert not first0 and np.mean(force0[-20:]) > 0.9 * force0.max()
    assert force0.max() > force[peak]


def test_the_study_factor_sets_the_criterion_on_both_halves():
    from protocols.study_factors import StudyError, case_input, resolve_values
    off = case_input("CF-Issa", resolve_values({}))
    assert off.weak.failure is None and off.strong.failure is None
    on = case_input("CF-Issa", resolve_values({"failure_strength": 0.5}))
    for m in (on.weak, on.strong):
        assert m.failure.shear_pa == pytest.approx(0.5 * datasheet_failure(m).shear_pa, rel=1e-12)
    # 30 PCF is relatively weaker in shear (4.3 / 8.4 against 7.6 / 18)
    assert on.strong.failure.sin_phi < on.weak.failure.sin_phi
    with pytest.raises(StudyError, match="--set"):
        resolve_values({"failure_strength": 0})
