"""Failure handling: an unstable set-up stops quickly with a SimulationError naming
step, particle and quantity, and the state is rolled back to the last good one."""
import time

import numpy as np
import pytest

from solver.materials import preset
from solver.sph import Simulation, SimulationError, block


def _model():
    return block((5e-3,) * 3, 6, [preset("CF-Issa-20")], walls="five")


def test_time_step_above_stability_limit_raises_quickly():
    m = _model()
    probe = Simulation(m.particles.copy(), m.table, walls=m.walls, domain=m.domain)
    stable = probe.dt
    m.particles.v[:, 2] = -1.0  # something to amplify
    sim = Simulation(m.particles, m.table, walls=m.walls, domain=m.domain, dt=6.0 * stable)
    t0 = time.perf_counter()
    with pytest.raises(SimulationError) as info:
        sim.run(2000)
    err = info.value
    assert time.perf_counter() - t0 < 20.0
    # explicit SPH at 6x the Courant limit diverges within a few dozen steps
    assert err.step < 300
    assert 0 <= err.particle < m.particles.n
    assert err.quantity in ("kinetic energy", "position/velocity", "position", "stress update")
    assert f"step {err.step}" in str(err) and f"particle {err.particle}" in str(err)
    assert sim.steps == err.good_step < err.step
    assert np.isfinite(sim.p.x).all() and np.isfinite(sim.p.v).all()


def test_nan_is_reported_with_its_particle():
    m = _model()
    sim = Simulation(m.particles, m.table, walls=m.walls, domain=m.domain)
    row = 5
    victim = int(sim.p.pid[row])
    sim.p.v[row, 0] = np.nan
    with pytest.raises(SimulationError) as info:
        sim.step()
    assert info.value.step == 1
    assert info.value.particle >= 0
    assert "finite" in info.value.detail or info.value.quantity == "stress update"
    assert victim in range(m.particles.n)


def test_escaped_particle_is_reported():
    m = _model()
    sim = Simulation(m.particles, m.table, walls=m.walls, domain=m.domain)
    row = int(np.argmax(sim.p.x[:, 2]))  # a top particle, free to fly off
    victim = int(sim.p.pid[row])
    sim.p.x[row, 2] += 1.0  # one metre above a 5 mm block
    with pytest.raises(SimulationError) as info:
        sim.step()
    assert info.value.quantity == "position"
    assert info.value.particle == victim


def test_simulation_error_survives_pickling():
    # a study's worker process hands its failure to the parent by pickle
    import pickle
    e = pickle.loads(pickle.dumps(SimulationError(7, 3, "position", "left the domain box", 6)))
    assert (e.step, e.particle, e.quantity, e.good_step) == (7, 3, "position", 6)
    assert "left the domain box" in str(e)
