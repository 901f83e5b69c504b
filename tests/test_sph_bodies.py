"""Rigid-body motions and shapes, without particles (exact kinematics)."""
import numpy as np
import pytest

from solver.sph import cage, flat_punch, sharp_punch
from solver.sph.shapes import shape_sdf


def test_free_body_under_constant_force_with_locked_axes():
    body = cage((0, 0, 0), motion="free", mass=2.0, inertia=np.eye(3) * 1e-3,
                locked=(True, True, False, False, False, False),
                load=lambda t: (np.array([5.0, 5.0, -4.0]), np.array([0.0, 2e-3, 0.0])))
    dt, n = 1e-4, 1000
    for k in range(n):
        body.advance(k * dt, dt)
    t = n * dt
    assert body.velocity[0] == 0.0 and body.velocity[1] == 0.0
    assert np.isclose(body.velocity[2], -4.0 / 2.0 * t, rtol=1e-12)
    # symplectic Euler: z_n = a dt^2 n (n + 1) / 2
    assert np.isclose(body.position[2], -2.0 * dt * dt * n * (n + 1) / 2, rtol=1e-12)
    # rotation about y at omega = M t / I (gyroscopic term vanishes for one axis)
    assert np.isclose(body.omega[1], 2e-3 / 1e-3 * t, rtol=1e-9)


def test_spring_body_settles_on_driven_pose():
    target = np.array([1e-3, -2e-3, 0.5e-3])
    rot = np.array([[np.cos(0.1), 0, np.sin(0.1)], [0, 1, 0], [-np.sin(0.1), 0, np.cos(0.1)]])
    m, inertia, k, kr = 0.01, 1e-6, 1e4, 10.0
    body = flat_punch((0, 0, 0), motion="spring", mass=m, inertia=np.eye(3) * inertia,
                      path=lambda t: (target if t > 0 else np.zeros(3), rot if t > 0 else np.eye(3)),
                      spring_stiffness=np.array([k] * 3 + [kr] * 3),
                      spring_damping=np.array([2 * np.sqrt(k * m)] * 3 + [2 * np.sqrt(kr * inertia)] * 3))
    dt = 1e-5
    for s in range(20000):
        body.advance(s * dt + dt, dt)
    assert np.abs(body.position - target).max() < 1e-9
    assert np.abs(body.rotation - rot).max() < 1e-8


def test_shape_distances():
    c = cage((0, 0, 0), window=(6e-3, 4e-3))
    d, *n = shape_sdf(c.shape, c.par, 0.0, 5e-3, 12e-3)   # 2 mm above the top face, over the wall
    assert np.isclose(d, 2e-3) and np.allclose(n, (0, 0, 1))
    d, *n = shape_sdf(c.shape, c.par, 0.0, 0.5e-3, 5e-3)  # in the window, 1.5 mm from its +y wall
    assert np.isclose(d, 1.5e-3) and np.allclose(n, (0, -1, 0))  # the body's normal faces the hole
    f = flat_punch((0, 0, 0))
    d, *n = shape_sdf(f.shape, f.par, 0.0, 0.0, -1e-3)
    assert np.isclose(d, 1e-3) and np.allclose(n, (0, 0, -1))
    s = sharp_punch((0, 0, 0))
    half = np.radians(27.5)
    assert np.isclose(s.par[2], 2.5e-3 / np.tan(half))       # cone height ~4.8 mm
    d, *n = shape_sdf(s.shape, s.par, 1e-3 * np.cos(half), 0.0, -1e-3 * np.sin(half))
    assert np.isclose(d, 1e-3)                                # 1 mm from the tip, along the axis-normal


def test_increment_forces_of_a_staircase_history():
    """Loading force = mean over the ramp's last quarter, hold force = the last
    sample of the hold, one entry per increment (a synthetic history, exact)."""
    from solver.sph.drivers import History, increment_forces

    ramp, hold, step = 1.0, 0.25, 2e-3
    h = History()
    for t in np.arange(0.0, 2.5 + 1e-9, 0.05):
        k = min(int(t // 1.25), 1)
        local = t - k * 1.25
        h.time_s.append(t)
        # force rises linearly during each ramp (100 N per increment), relaxes by 20 N in the hold
        h.force_n.append(100.0 * (k + min(local / ramp, 1.0)) - (20.0 if local > ramp else 0.0))
    inc = increment_forces(h, step, ramp, hold)
    assert [i["depth_mm"] for i in inc] == [2.0, 4.0]
    # samples at local 0.75, 0.80, ..., 1.00 of the ramp: mean of 75..100 N is 87.5 N
    assert inc[0]["ramp_force_n"] == pytest.approx(87.5)
    assert inc[0]["hold_force_n"] == pytest.approx(80.0)
    assert inc[1]["ramp_force_n"] == pytest.approx(187.5)
    assert inc[1]["hold_force_n"] == pytest.approx(180.0)
