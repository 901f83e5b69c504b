"""Throughput of a full SPH step: a foam block under a flat indenter.

The case is the issue's: a CF-Issa-20 cube (edge 25.4 mm, `resolution`
particles per edge) in five walls, the 5 mm flat punch pressing into its top at a
quasi-static rate, so a step includes everything a production step does: the
amortised neighbour rebuilds, both pair passes, the wall ghosts, the crushable-foam
update, contact and integration. Timing starts after a warm-up that compiles
the kernels and lets the punch reach the foam.
"""
from __future__ import annotations

import statistics
import time

import numba
import numpy as np

from solver.materials import preset

from .bodies import flat_punch
from .errors import SPHInputError
from .geometry import block
from .integrator import SERIAL_BELOW, Simulation

#: Punch speed as a fraction of the foam's P-wave speed (quasi-static).
PUNCH_SPEED_FRACTION = 0.002


def indenter_case(resolution: int) -> Simulation:
    """The benchmark simulation at `resolution` particles per edge."""
    mat = preset("CF-Issa-20")
    edge = 25.4e-3
    m = block((edge,) * 3, resolution, [mat], walls="five")
    speed = PUNCH_SPEED_FRACTION * mat.p_wave_speed_m_s()
    # the punch face starts on the top surface (z = 0), touching the top particles
    punch = flat_punch((0.0, 0.0, 0.0), path=lambda t: (np.array([0.0, 0.0, -speed * t]),
                                                         np.eye(3)))
    return Simulation(m.particles, m.table, walls=m.walls, bodies=[punch], domain=m.domain,
                      damping_per_s=0.2 * np.pi * mat.p_wave_speed_m_s() / (2 * edge))


def measure(resolution: int = 32, steps: int = 100, threads: int | None = None,
            repeats: int = 3, warmup: int = 100) -> dict:
    """Median throughput of `repeats` runs of `steps` steps on `threads` threads."""
    if int(steps) != steps or steps < 1:
        raise SPHInputError("steps", steps, "an integer >= 1")
    if int(repeats) != repeats or repeats < 1:
        raise SPHInputError("repeats", repeats, "an integer >= 1")
    max_threads = numba.config.NUMBA_NUM_THREADS
    threads = max_threads if threads is None else threads
    if int(threads) != threads or not 1 <= threads <= max_threads:
        raise SPHInputError("threads", threads, f"an integer in [1, {max_threads}]")
    numba.set_num_threads(int(threads))
    sim = indenter_case(resolution)
    sim.run(warmup)
    walls = []
    rebuilds = []
    for _ in range(repeats):
        r0 = sim.rebuilds
        t0 = time.perf_counter()
        sim.run(int(steps))
        walls.append(time.perf_counter() - t0)
        rebuilds.append(sim.rebuilds - r0)
    wall = statistics.median(walls)
    n = sim.p.n
    used = 1 if n < SERIAL_BELOW else int(threads)
    return {"particles": n, "steps": int(steps), "threads": used,
            "particle_steps_per_s": n * steps / wall, "wall_s": wall,
            "repeats": int(repeats), "wall_s_all": walls, "rebuilds_per_run": rebuilds,
            "mean_neighbours": sim.nl.mean_neighbours}
