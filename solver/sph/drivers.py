"""Loading protocols driven directly by the solver.

- `indent`: the chapter-3 protocol (Kulper et al. 2018): a rigid flat or sharp
  5 mm indenter pushed into the 10 x 10 x 20 mm prism in 2 mm displacement
  increments, each followed by a hold, to 10 mm; five walls, friction 0.15.
- `cage_force_ramp`: the study's own FE set-up for the cage: a rigid cage on the
  foam sandwich, free to rotate, its bottom-face centre kept from translating in
  x and y, under a vertical force ramp.

Quasi-static pacing: the loading speed is a fraction of the specimen's effective
P-wave speed (Voigt average of its particles' moduli and densities) and the
particles are damped at `damping_ratio` of critical for the specimen's lowest
mode; both are documented defaults (numbers below), and the kinetic/internal
energy ratio is reported so a run can be checked. The indentation's pace is at most
that speed: by default (solver/sph/pacing.py) it slows down whenever the ratio rises
above a target.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from solver.materials.layout import P_G, P_K

from .bodies import cage, flat_punch, sharp_punch
from .errors import SimulationError, SPHInputError
from .geometry import Model, check_positive, foam_sandwich, indentation_prism
from .integrator import Simulation
from .numerics import Numerics
from .output import DepthSnapshot
from .pacing import PacedStaircase, Pacing
from .quasi_static import increment_energy, indenter_work

#: Indenter speed over the specimen's effective P-wave speed. 0.002 keeps the
#: confined-compression check within 2.4 % of the single-element curve.
SPEED_FRACTION = 0.002
#: Particle damping, fraction of critical for the lowest (fixed-free column) mode.
DAMPING_RATIO = 0.2
#: Default cage force ramp duration, in P-wave transits of the specimen height.
RAMP_TRANSITS = 300.0
#: Hold duration over ramp duration at each increment.
HOLD_FRACTION = 0.25
#: Depth below which the kinetic/internal ratio is not yet meaningful (fraction of a step).
KE_RATIO_FROM = 0.1
TIPS = ("flat", "sharp")


def effective_wave_speed(model: Model) -> float:
    """sqrt(<M> / <rho>) over the particles (m/s): the pace of the mixture's response."""
    par = model.table.par[model.particles.mat]
    modulus = float(np.mean(par[:, P_K] + 4.0 / 3.0 * par[:, P_G]))
    return math.sqrt(modulus / float(np.mean(model.particles.rho)))


def quasi_static_damping(model: Model, damping_ratio: float) -> float:
    """Damping (1/s) at `damping_ratio` of critical for the fixed-free column mode
    omega = pi c / (2 H), H the specimen height."""
    height = float(model.hi[2] - model.lo[2])
    return damping_ratio * math.pi * effective_wave_speed(model) / (2.0 * height)


@dataclass
class History:
    """Sampled histories of a driven run (SI; force compressive positive)."""

    time_s: list = field(default_factory=list)
    depth_m: list = field(default_factory=list)
    force_n: list = field(default_factory=list)
    wrench: list = field(default_factory=list)
    pose: list = field(default_factory=list)
    kinetic_j: list = field(default_factory=list)
    internal_j: list = field(default_factory=list)

    def record(self, sim: Simulation, body, depth: float, ref_point) -> None:
        w = body.wrench_about(ref_point)
        self.time_s.append(sim.t)
        self.depth_m.append(depth)
        self.force_n.append(float(w[2]))
        self.wrench.append(w)
        self.pose.append(body.pose())
        self.kinetic_j.append(sim.kinetic_j)
        self.internal_j.append(sim.internal_j)

    def arrays(self) -> dict:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


@dataclass
class RunResult:
    history: History
    sim: Simulation
    wall_s: float
    max_ke_ratio: float
    increments: list = field(default_factory=list)
    #: indentation only: the pacing used and its pace history (see `indent`)
    pacing: dict | None = None
    #: indentation only: field snapshots at the asked depths (output.DepthSnapshot)
    snapshots: list = field(default_factory=list)

    @property
    def peak_force_n(self) -> float:
        return float(max(self.history.force_n)) if self.history.force_n else 0.0


#: Share of each ramp, at its end, over which the loading force is averaged.
RAMP_END_SHARE = 0.25


def increment_forces(hist: History, depth_step: float, ramp_time: float,
                     hold_time: float, windows: list | None = None,
                     from_depth: float = 0.0) -> list[dict]:
    """Per staircase increment: depth (mm), the loading force (N, mean over the last
    RAMP_END_SHARE of the ramp), the force at the end of the hold (N) and the largest
    kinetic / internal energy ratio (-) over the increment (samples from `from_depth`, m);
    with the energies recorded, also the quasi-static test's figures of each increment
    (solver/sph/quasi_static.py: the largest kinetic energy, the indenter's work and the
    internal energy at its end, J, their ratios, -), over all its samples.

    windows: per increment [ramp start, ramp end, hold end] solver times (s), as a paced
    staircase records them (solver/sph/pacing.py); by default the fixed staircase's,
    ramps of ramp_time each followed by a hold of hold_time.

    The two forces differ by the rate-dependent part of the response (artificial
    viscosity in the shear zone round the indenter, damping): the hold force is the
    closer to quasi-static, the ramp force is what a fast test machine would read."""
    t = np.asarray(hist.time_s)
    f = np.asarray(hist.force_n)
    if windows is None:
        period = ramp_time + hold_time
        n = int(round(t[-1] / period)) if t.size else 0
        windows = [[k * period, k * period + ramp_time, (k + 1) * period] for k in range(n)]
    ke, ie = np.asarray(hist.kinetic_j), np.asarray(hist.internal_j)
    depth = np.asarray(hist.depth_m)
    work = indenter_work(depth, f)
    out = []
    n = len(windows)
    for k, w in enumerate(windows):
        if len(w) < 2:
            break
        start, end = w[0], w[1]
        stop = w[2] if len(w) > 2 else math.inf
        load = (t >= start + (1.0 - RAMP_END_SHARE) * (end - start)) & (t <= end)
        # the hold ends where the next ramp starts; the run's last sample ends the last
        held = np.flatnonzero(t < stop) if k < n - 1 else np.arange(t.size)
        if not load.any() or held.size == 0:
            break
        row = {"depth_mm": (k + 1) * depth_step * 1e3, "ramp_force_n": float(f[load].mean()),
               "hold_force_n": float(f[held[-1]]), "ramp_s": end - start}
        inside = (t >= start) & (t <= stop)
        if ke.size == t.size and depth.size == t.size:
            sel = inside & (depth >= from_depth) & (ie > 0.0)
            row["max_ke_ratio"] = float(np.max(ke[sel] / ie[sel])) if sel.any() else 0.0
            # the same over the increment's samples taken together: a one-sample burst
            # (a particle row meeting the punch) counts for its length, not its height
            row["mean_ke_ratio"] = float(ke[sel].mean() / ie[sel].mean()) if sel.any() else 0.0
            row.update(increment_energy(inside, depth, f, ke, ie, work).as_dict())
        out.append(row)
    return out


def _drive(sim: Simulation, hist: History, until, every: int, sample, on_sample) -> float:
    """Run to time `until` (s), or until `until()` is true (a callable, asked after each
    sample), sampling every `every` steps; returns the wall time (s).
    A SimulationError carries the history so far as `.history`."""
    finished = until if callable(until) else (lambda: sim.t >= until)
    t0 = time.perf_counter()
    try:
        while not finished():
            sim.run(every)
            sample()
            if on_sample is not None:
                on_sample(sim, hist)
    except SimulationError as err:
        err.history = hist
        raise
    return time.perf_counter() - t0


def _max_ke_ratio(hist: History, from_depth: float) -> float:
    ratios = [k / e for k, e, d in zip(hist.kinetic_j, hist.internal_j, hist.depth_m)
              if d >= from_depth and e > 0.0]
    return float(max(ratios)) if ratios else 0.0


def indentation_numerics(marrow_fraction: float, numerics: Numerics | None = None) -> Numerics:
    """The solver numerics of an indentation: `numerics` if given, else the defaults,
    with the volume momentum form for a marrow mix (marrow_fraction > 0; see `indent`)."""
    if numerics is not None:
        return numerics
    if marrow_fraction > 0.0:
        return Numerics.from_defaults(momentum_form="volume")
    return Numerics.from_defaults()


#: Depths (m) at which `indent` keeps the fields: the study's figure (0, 6 and 10 mm).
SNAPSHOT_DEPTHS = (0.0, 6e-3, 10e-3)


def indent(tip: str = "flat", material: str = "SB-CF-187", marrow_fraction: float = 0.0,
           seed: int = 0, resolution: int = 12, depth_step: float = 2e-3,
           max_depth: float = 10e-3, friction: float = 0.15, speed_fraction: float = SPEED_FRACTION,
           damping_ratio: float = DAMPING_RATIO, hold_fraction: float = HOLD_FRACTION,
           samples_per_step: int = 40, on_sample: Callable | None = None,
           numerics: Numerics | None = None, pacing: Pacing | None = None,
           snapshot_depths=None) -> RunResult:
    """Run the chapter-3 indentation protocol; depths in m, forces in N; `numerics`
    replaces the solver defaults (benchmarks/indent_hold.py varies the viscosity).
    A marrow mix (marrow_fraction > 0) runs with the volume momentum form unless
    `numerics` says otherwise: under the mass form the mix (marrow 1000 kg/m^3, bone
    about 300) has a mode that grows from round-off at rest (defaults.toml
    `momentum_form`, benchmarks/marrow_rest.py). The form used is sim.num.momentum_form.

    pacing (solver/sph/pacing.py; default: energy pacing at its default target): the
    indenter moves at `speed_fraction` of the P-wave speed or slower, slowing down when
    the kinetic / internal energy ratio rises above the target; pacing.FIXED is the
    fixed pace. Holds last hold_fraction of the unslowed ramp. The result's `pacing`
    holds the options, the smallest factor and the factor history; each increment its
    ramp's duration (s) and largest energy ratio.
    snapshot_depths (m, increasing, within max_depth; default SNAPSHOT_DEPTHS down to
    max_depth): the fields are kept (result's `snapshots`) when the indenter first
    reaches each depth (0: before the first step)."""
    if tip not in TIPS:
        raise SPHInputError("tip", tip, " | ".join(TIPS))
    depth_step = check_positive("depth_step", depth_step, "m")
    max_depth = check_positive("max_depth", max_depth, "m")
    if max_depth > 15e-3 or abs(max_depth / depth_step - round(max_depth / depth_step)) > 1e-9:
        raise SPHInputError("max_depth", max_depth, "a multiple of depth_step, <= 0.015 m")
    check_positive("speed_fraction", speed_fraction, "(of the P-wave speed)")
    pacing = Pacing() if pacing is None else pacing
    if snapshot_depths is None:
        snapshot_depths = [d for d in SNAPSHOT_DEPTHS if d <= max_depth + 1e-12]
    wanted = [float(d) for d in snapshot_depths]
    if any(not (0.0 <= d <= max_depth) for d in wanted) or wanted != sorted(set(wanted)):
        raise SPHInputError("snapshot_depths", snapshot_depths,
                            f"increasing depths in [0, max_depth = {max_depth:g}] m")
    model = indentation_prism(resolution, material, marrow_fraction, seed, friction=friction)
    speed = speed_fraction * effective_wave_speed(model)
    ramp = depth_step / speed
    from_depth = KE_RATIO_FROM * depth_step
    stair = PacedStaircase(depth_step, max_depth, ramp, hold_fraction * ramp, pacing, from_depth,
                           end_time=(max_depth / depth_step) * ramp * (1.0 + hold_fraction))
    make = flat_punch if tip == "flat" else sharp_punch
    body = make((0.0, 0.0, 0.0), friction=friction,
                path=lambda t: (np.array([0.0, 0.0, -stair.depth(t)]), np.eye(3)))
    numerics = indentation_numerics(marrow_fraction, numerics)
    sim = Simulation(model.particles, model.table, walls=model.walls, bodies=[body],
                     domain=model.domain, damping_per_s=quasi_static_damping(model, damping_ratio),
                     numerics=numerics)
    every = max(1, int(ramp / sim.dt / samples_per_step))
    hist = History()
    snaps = []

    def sample():
        depth = stair.depth(sim.t)
        hist.record(sim, body, depth, body.position)
        stair.update(sim.kinetic_j, sim.internal_j)
        while len(snaps) < len(wanted) and depth >= wanted[len(snaps)] - 1e-9 * depth_step:
            snaps.append(DepthSnapshot.of(sim, wanted[len(snaps)], body))

    if wanted and wanted[0] == 0.0:
        snaps.append(DepthSnapshot.of(sim, 0.0, body))
    wall = _drive(sim, hist, stair.done, every, sample, on_sample)
    factors = np.asarray(stair.factors).reshape(-1, 2)
    paced = {**pacing.as_dict(), "speed_fraction": speed_fraction,
             "speed_m_per_s": speed, "min_factor_used": float(factors[:, 1].min(initial=1.0)),
             "factor": factors[:, 1], "factor_time_s": factors[:, 0]}
    return RunResult(hist, sim, wall, _max_ke_ratio(hist, from_depth),
                     increment_forces(hist, depth_step, ramp, hold_fraction * ramp,
                                      stair.increment_windows(), from_depth), paced, snaps)


def cage_force_ramp(max_force: float = 1000.0, family: str = "CF-Issa", resolution: int = 16,
                    edge: float = 25.4e-3, weak_side: str = "-x", window=(0.0, 0.0),
                    friction: float = 0.15, ramp_time: float | None = None,
                    damping_ratio: float = DAMPING_RATIO, samples: int = 100,
                    on_sample: Callable | None = None,
                    locked=(True, True, False, False, False, False),
                    uniform: str | None = None, load_path=((0.0, 0.0), (1.0, 1.0)),
                    model: Model | None = None, cage_edge_radius: float = 0.0,
                    numerics: Numerics | None = None) -> RunResult:
    """Vertical force ramp (N, compressive) on a cage free to rotate on the foam sandwich.

    The cage (Ti-6Al-4V, 4430 kg/m^3, its real mass and box inertia about the bottom
    centre) rests on the top surface. `locked` (x, y, z, rx, ry, rz) names the degrees
    of freedom of its bottom-face centre that are held: by default x and y (the
    study's FE set-up), z and all rotations free; (False,) * 6 is the FC rig's
    zero-load condition, (True, True, False, True, True, True) a rotation-locked
    (BSJ-like, frictionless joint aside) loading. ramp_time defaults to 300 P-wave transits
    of the specimen height (a quasi-static pace: the KE ratio is reported).
    uniform: see `foam_sandwich`. load_path: (time / ramp_time, force / max_force)
    points, linear between, increasing times from (0, 0): the default is one ramp; an
    unload-reload loop reads e.g. ((0, 0), (0.5, 0.5), (0.7, 0.1), (1.6, 1)), the run
    lasting ramp_time times the last time.
    model: a prebuilt specimen (its own materials, layout and wall friction; `friction`
    then applies to the cage only) in place of family, resolution, edge, weak_side and
    uniform: the sensitivity study (protocols/study*.py) varies the foam this way.
    cage_edge_radius (m): the cage's edges rounded (0: sharp). numerics: the solver's
    (defaults if None)."""
    max_force = check_positive("max_force", max_force, "N")
    path = np.asarray(load_path, dtype=float)
    if (path.ndim != 2 or path.shape[1] != 2 or path.shape[0] < 2 or np.any(path[0] != 0.0)
            or np.any(np.diff(path[:, 0]) <= 0.0) or not np.all(np.isfinite(path))
            or np.any(np.abs(path[:, 1]) > 1.0)):
        raise SPHInputError("load_path", load_path,
                            "(time, force) fractions from (0, 0), times increasing, |force| <= 1")
    if model is None:
        model = foam_sandwich(resolution, family, edge, weak_side, uniform=uniform,
                              friction=friction)
    else:
        edge = float(model.hi[2] - model.lo[2])
    c = effective_wave_speed(model)
    ramp_time = RAMP_TRANSITS * edge / c if ramp_time is None else check_positive(
        "ramp_time", ramp_time, "s")
    duration = ramp_time * float(path[-1, 0])
    size = (16e-3, 12e-3, 10e-3)
    mass = 4430.0 * size[0] * size[1] * size[2]
    a, b, hgt = size
    inertia = mass / 12.0 * np.diag([b * b + 4 * hgt * hgt, a * a + 4 * hgt * hgt, a * a + b * b])
    body = cage((0.0, 0.0, 0.0), size=size, window=window, edge_radius=cage_edge_radius,
                friction=friction, motion="free",
                mass=mass, inertia=inertia, locked=tuple(bool(k) for k in locked),
                load=lambda t: (np.array([0.0, 0.0, -max_force * float(
                    np.interp(t / ramp_time, path[:, 0], path[:, 1]))]), np.zeros(3)))
    sim = Simulation(model.particles, model.table, walls=model.walls, bodies=[body],
                     domain=model.domain, damping_per_s=quasi_static_damping(model, damping_ratio),
                     numerics=numerics)
    every = max(1, int(duration / sim.dt / samples))
    hist = History()
    wall = _drive(sim, hist, duration, every,
                  lambda: hist.record(sim, body, -float(body.position[2]), body.position),
                  on_sample)
    return RunResult(hist, sim, wall, _max_ke_ratio(hist, 0.0))
