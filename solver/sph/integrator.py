"""The explicit solver: one `Simulation` advancing particles, walls and bodies in time.

A step (symplectic Euler, velocities at the start of the step drive the strain):
 1. rebuild the neighbour list (and re-sort by cell) only when a pair could be missing
    (neighbours.NeighbourList.needs_rebuild: the skin, then the fast particles);
 2. velocity gradient over real neighbours and wall ghosts (forces, ghosts);
 3. density, h, objective stress update, artificial stress (stress.update_particles);
 4. accelerations from stress, viscosity, artificial stress (forces.accelerations);
 5. wall and body contacts, summed into wrenches (walls, bodies);
 6. v <- (v + dt a) / (1 + c dt) with mass-proportional damping c (1/s), x <- x + dt v;
    bodies move; the next time step and the monitor's flags come out of the same pass.
Quasi-static runs use `damping_per_s` and, through the geometry builders, mass
scaling (a density factor): both change only how fast equilibrium is reached.
"""
from __future__ import annotations

import math
from contextlib import contextmanager

import numba
import numpy as np
from numba import njit, prange

from solver.materials import MaterialTable

from . import bodies as bodies_mod
from . import neighbours
from . import walls as walls_mod
from .errors import SimulationError, SPHInputError
from .forces import (NVG, accelerations, consistent_rows, finish_gradient, ghost_accelerations,
                     gradient_pairs, gradient_sums, spacing)
from .ghosts import Ghosts, mirror_consistent, mirror_kinematics, mirror_stress
from .monitor import check_step
from .numerics import Numerics
from .particles import Particles
from .reduce import NCHUNK, chunk_bounds
from .stress import update_particles

#: Below this many particles a step runs on one thread: the parallel launches cost
#: more than they save, and far more when another process holds a core.
SERIAL_BELOW = 4096

#: Per-chunk outputs of `advance`.
A_DISP2, A_KE, A_DT, A_NONFINITE, A_ESCAPED, A_HMAX, A_FASTEST = range(7)


@njit(cache=True, parallel=True)
def advance(x, v, acc, mass, h, csound, x_ref, dt, damp, lo, hi, wave_den_a, wave_den_b,
            cfl, nchunk, out):
    """Damped symplectic-Euler update of every particle plus per-chunk reductions
    (out[c]: max displacement^2 since x_ref, kinetic energy J, min wave time step s,
    first non-finite row, first escaped row, max h m, row of the smallest time step)."""
    n = x.shape[0]
    f = 1.0 / (1.0 + damp * dt)
    for c in prange(nchunk):
        lo_i, hi_i = chunk_bounds(n, nchunk, c)
        d2max = 0.0
        ke = 0.0
        dtmin = 1e300
        bad = -1
        esc = -1
        hmax = 0.0
        fastest = lo_i
        for i in range(lo_i, hi_i):
            vv = 0.0
            dd = 0.0
            for k in range(3):
                vk = (v[i, k] + dt * acc[i, k]) * f
                v[i, k] = vk
                x[i, k] += dt * vk
                vv += vk * vk
                dk = x[i, k] - x_ref[i, k]
                dd += dk * dk
            if not (vv < 1e300 and abs(x[i, 0]) + abs(x[i, 1]) + abs(x[i, 2]) < 1e300):
                if bad < 0:
                    bad = i
                continue
            if esc < 0 and (x[i, 0] < lo[0] or x[i, 1] < lo[1] or x[i, 2] < lo[2]
                            or x[i, 0] > hi[0] or x[i, 1] > hi[1] or x[i, 2] > hi[2]):
                esc = i
            d2max = max(d2max, dd)
            ke += 0.5 * mass[i] * vv
            hmax = max(hmax, h[i])
            dti = cfl * h[i] / (csound[i] * wave_den_a + math.sqrt(vv) * wave_den_b)
            if dti < dtmin:
                dtmin = dti
                fastest = i
        out[c, A_DISP2] = d2max
        out[c, A_KE] = ke
        out[c, A_DT] = dtmin
        out[c, A_NONFINITE] = bad
        out[c, A_ESCAPED] = esc
        out[c, A_HMAX] = hmax
        out[c, A_FASTEST] = fastest


class Simulation:
    """Particles + material table + walls + rigid bodies, advanced by `step`/`run`.

    domain: (lo, hi) box (m) the particles must stay in (grown by the escape margin);
    damping_per_s: mass-proportional damping (1/s); dt: a fixed time step (s)
    instead of the stable estimate (for studies; the monitor still watches)."""

    def __init__(self, particles: Particles, table: MaterialTable, *, walls=(), bodies=(),
                 domain=None, numerics: Numerics | None = None, damping_per_s: float = 0.0,
                 dt: float | None = None):
        self.p = particles
        self.table = table
        self.num = numerics or Numerics.from_defaults()
        self.walls = list(walls)
        self.bodies = list(bodies)
        if not (damping_per_s >= 0.0 and math.isfinite(damping_per_s)):
            raise SPHInputError("damping_per_s", damping_per_s, ">= 0 1/s")
        if dt is not None and not (dt > 0.0 and math.isfinite(dt)):
            raise SPHInputError("dt", dt, "> 0 s or None")
        if particles.n < 1:
            raise SPHInputError("particles", particles.n, ">= 1")
        if int(particles.mat.max()) >= len(table.materials) or int(particles.mat.min()) < 0:
            raise SPHInputError("particles.mat", int(particles.mat.max()),
                                f"0..{len(table.materials) - 1}")
        self.damping_per_s = float(damping_per_s)
        self.fixed_dt = dt
        lo, hi = (particles.x.min(axis=0), particles.x.max(axis=0)) if domain is None else domain
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        grow = self.num.escape_margin_factor * (hi - lo).max()
        self.lo, self.hi = lo - grow, hi + grow
        self.t = 0.0
        self.steps = 0
        self.rebuilds = 0
        self.energy_in_j = 0.0
        self.kinetic_j = 0.0
        n = particles.n
        self.L = np.zeros((n, 9))
        self.gsum = np.zeros((n, NVG))
        self.aw = np.zeros((n, len(self.walls), 3))
        self.srho2 = np.zeros((n, 6))
        self.rstress = np.zeros((n, 6))
        self.has_r = np.zeros(n, dtype=np.bool_)
        self.acc = np.zeros((n, 3))
        # the energy-consistent form's rows (forces.consistent_rows), made each step
        nc = n if self.num.consistent_form else 0
        self.sbw = np.zeros((nc, 9))
        self.wv = np.zeros(nc)
        self.csound = self._sound_speed()
        self._bad = np.full(NCHUNK, -1, dtype=np.int64)
        self._adv = np.zeros((NCHUNK, 7))
        self._wbuf = np.zeros((NCHUNK, max(1, len(self.walls)), 4))
        self._bbuf = np.zeros((NCHUNK, max(1, len(self.bodies)), bodies_mod.NSUM))
        self.wall_force = np.zeros((len(self.walls), 3))
        self._wall_key = None
        self.nl = None
        self._held = False
        self._rebuild()
        self.kinetic_j = float(0.5 * np.sum(self.p.mass[:, None] * self.p.v ** 2))
        self.energy_in_j = self.kinetic_j
        self.dt_contact = self._contact_dt()
        self.dt = self.fixed_dt or min(self._wave_dt(), self.dt_contact)
        self.dt_initial = self.dt
        self._checkpoint()

    # -- estimates -----------------------------------------------------------
    def _p_modulus(self) -> np.ndarray:
        from solver.materials.layout import P_G, P_K
        par = self.table.par[self.p.mat]
        return par[:, P_K] + 4.0 / 3.0 * par[:, P_G]

    def _sound_speed(self) -> np.ndarray:
        return np.sqrt(self._p_modulus() / self.p.rho)

    def _wave_dt(self) -> float:
        vmag = np.linalg.norm(self.p.v, axis=1)
        den = self.csound * (1 + 0.6 * self.num.alpha) + vmag * (1 + 1.2 * self.num.beta)
        return float(self.num.cfl * np.min(self.p.h / den))

    def _contact_dt(self) -> float:
        if not self.walls and not self.bodies:
            return math.inf
        k = self.num.contact_stiffness_factor * self._p_modulus() * self.p.dx0
        return float(self.num.contact_cfl * np.min(np.sqrt(self.p.mass / k)))

    # -- neighbour list ------------------------------------------------------
    def _rebuild(self) -> None:
        skin = self.num.skin_factor * float(self.p.dx0.min())
        order, self.nl = neighbours.build(self.p.x, float(self.p.h.max()), skin)
        self.p.permute(order)
        for name in ("L", "gsum", "aw", "srho2", "rstress", "has_r", "acc", "csound"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[order]))
        self.rebuilds += 1
        self._pack_walls()
        self._wall_ref = self._packed_walls[0].copy()
        wp, wn, _, _ = self._packed_walls
        self.ghosts = Ghosts.select(self.p.x, wp, wn, self.nl.cutoff,
                                    edges=self.num.consistent_form)
        self._mirror_kinematics()
        self.gstart, self.gindex = neighbours.cross_pairs(self.p.x, self.ghosts.x, self.nl.cutoff)
        # the ghost passes visit only the rows next to a wall: a pass over all rows
        # would put most of the work on the thread that holds the bottom layers
        self.ghost_rows = np.flatnonzero(np.diff(self.gstart))
        self.aw[:] = 0.0

    def _pack_walls(self) -> None:
        """`_packed_walls` = walls_mod.pack(self.walls), packed again only when a wall's
        point, normal, velocity or friction changed (the specimen's five walls never
        do: packing them anew cost ~25 us a step, 1-2 % of a step at 512 particles)."""
        key = tuple((w.point.tobytes(), w.normal.tobytes(), w.velocity.tobytes(), w.friction)
                    for w in self.walls)
        if key != self._wall_key:
            self._packed_walls = walls_mod.pack(self.walls)
            self._wall_key = key

    def _mirror_kinematics(self) -> None:
        p, g = self.p, self.ghosts
        if g.n == 0:
            return
        wp, wn, wv, _ = self._packed_walls
        mirror_kinematics(p.x, p.v, p.mass, p.rho, p.h, p.dx0, wp, wn, wv, g.parent, g.wall,
                          g.x, g.v, g.mass, g.rho, g.h, g.dx0, g.wall2, g.wall3)

    def _wall_shift(self) -> float:
        """Largest wall displacement (m) since the last rebuild (ghosts move twice as much)."""
        if not self.walls:
            return 0.0
        return float(np.abs(self._packed_walls[0] - self._wall_ref).max()) * 2.0

    # -- the step ------------------------------------------------------------
    def update_stress(self, dt: float) -> None:
        """Velocity gradient, density, h and stress of every particle over dt (s)."""
        with self.threads():
            self._update_stress(dt)

    def _update_stress(self, dt: float) -> None:
        p, t, g = self.p, self.table, self.ghosts
        self._pack_walls()
        self._mirror_kinematics()
        consistent = self.num.consistent_form
        vol = p.mass / p.rho
        # the consistent form sums the velocity gradient with the momentum equation's
        # kernel gradient, whose partner its pair force is
        gradient_pairs(p.x, p.v, p.h, vol, self.nl, self.gsum, consistent)
        if g.n:
            gradient_sums(p.x, p.v, p.h, g.x, g.v, g.mass / g.rho, g.h, self.ghost_rows,
                          self.gstart, self.gindex, False, self.gsum, True if consistent else None)
        finish_gradient(self.gsum, self.num.kernel_correction, self.L)
        update_particles(self.L, dt, p.rho, p.rho0, p.h0, p.h, p.mass, p.sig, p.state, p.mat,
                         p.eint, t.kinds, t.par, t.ceps, t.csig, t.cn, self.num.artificial_stress,
                         self.num.max_density_ratio,
                         self.srho2, self.rstress, self.has_r, self.csound, NCHUNK, self._bad)
        if g.n:
            mirror_stress(self.srho2, self.rstress, self.has_r, self.csound, self._packed_walls[1],
                          g.parent, g.wall, g.srho2, g.rstress, g.has_r, g.csound, g.wall2,
                          g.wall3)
        if consistent:
            # the volumes and B the velocity gradient was summed with, the stress just made
            consistent_rows(self.gsum, self.num.kernel_correction, p.sig, vol, p.mass, self.sbw,
                            self.wv)
            if g.n:
                mirror_consistent(self.sbw, self.wv, self._packed_walls[1], g.parent, g.wall,
                                  g.wall2, g.wall3, g.sbw, g.wv)

    def _pair_forces(self) -> None:
        """The SPH accelerations (m/s^2): acc over the real pairs, aw (n, nwall, 3) over
        each wall's ghosts; no contact."""
        p, num = self.p, self.num
        rows = (self.sbw, self.wv) if num.consistent_form else None
        accelerations(p.x, p.v, p.mass, p.rho, p.h, spacing(p.dx0, p.h, p.h0), self.srho2,
                      self.rstress, self.has_r, self.csound, self.nl, num.alpha, num.beta,
                      num.artificial_stress_exponent, self.acc, num.volume_form, rows)
        if self.walls:
            g = self.ghosts
            ghost_accelerations(p.x, p.v, p.mass, p.rho, p.h, self.srho2, self.csound, g.x,
                                g.v, g.mass, g.rho, g.h, g.srho2, g.csound, g.wall,
                                self.ghost_rows, self.gstart, self.gindex, num.alpha, num.beta,
                                num.volume_form, self.aw, None if rows is None else
                                (*rows, g.sbw, g.wv, g.wall2, g.wall3, self._packed_walls[1]))

    def _forces(self, dt: float) -> None:
        p, num = self.p, self.num
        self._pair_forces()
        power = 0.0
        if self.walls:
            wp, wn, wv, wmu = self._packed_walls
            walls_mod.wall_contacts(p.x, p.v, p.mass, p.dx0, p.mat, self.table.par, self.aw,
                                    wp, wn, wv, wmu, num.contact_stiffness_factor,
                                    num.contact_damping_ratio, num.friction_stop_fraction, dt,
                                    NCHUNK, self.acc, self._wbuf,
                                    walls_mod.CONSISTENT_RADIUS_FACTOR
                                    if num.consistent_form else 1.0)
            sums = self._wbuf.sum(axis=0)
            self.wall_force = sums[: len(self.walls), :3].copy()
            power += float(sums[: len(self.walls), 3].sum())
        if self.bodies:
            packed = bodies_mod.pack(self.bodies)
            bodies_mod.body_contacts(p.x, p.v, p.mass, p.dx0, p.mat, self.table.par,
                                     *packed, num.contact_stiffness_factor,
                                     num.contact_damping_ratio, num.friction_stop_fraction, dt,
                                     NCHUNK, self.acc, self._bbuf)
            sums = self._bbuf.sum(axis=0)
            for b, body in enumerate(self.bodies):
                body.contact = sums[b].copy()
                power += float(sums[b, 6])
        self.energy_in_j += power * dt

    @contextmanager
    def threads(self):
        """One thread for small particle counts (SERIAL_BELOW), else as set. Threads are
        only switched when needed: set_num_threads takes a process lock (~1 ms)."""
        if self.p.n >= SERIAL_BELOW:
            yield
            return
        if self._held:
            # a caller holds this context across many steps (the rig's re-solve): the
            # steps inside need no thread query (~10 us each)
            yield
            return
        prev = numba.get_num_threads()
        self._held = True
        try:
            if prev == 1:
                # already serial (NUMBA_NUM_THREADS=1): two lock round trips a step saved
                yield
                return
            numba.set_num_threads(1)
            try:
                yield
            finally:
                numba.set_num_threads(prev)
        finally:
            self._held = False

    def step(self) -> None:
        """Advance by one time step; raises SimulationError (state rolled back) on failure."""
        if self._held:
            self._step()
            return
        with self.threads():
            self._step()

    def _step(self) -> None:
        p, num = self.p, self.num
        dt = self.dt
        self._update_stress(dt)
        self._forces(dt)
        advance(p.x, p.v, self.acc, p.mass, p.h, self.csound, self.nl.x_ref, dt,
                self.damping_per_s, self.lo, self.hi, 1 + 0.6 * num.alpha, 1 + 1.2 * num.beta,
                num.cfl, NCHUNK, self._adv)
        for body in self.bodies:
            body.advance(self.t, dt, self.damping_per_s)
        for wall in self.walls:
            if wall.velocity.any():     # a fixed wall keeps its point (and its packing)
                wall.point = wall.point + dt * wall.velocity
        self.t += dt
        self.steps += 1
        a = self._adv
        self.kinetic_j = float(a[:, A_KE].sum())
        wave_dt = float(a[:, A_DT].min())
        self.dt = self.fixed_dt or min(wave_dt, self.dt_contact)
        fastest = int(a[int(np.argmin(a[:, A_DT])), A_FASTEST])
        fail = check_step(num, p.pid, self._bad, a[:, A_NONFINITE].astype(np.int64),
                          a[:, A_ESCAPED].astype(np.int64), self.kinetic_j, self.energy_in_j,
                          wave_dt if self.fixed_dt else self.dt, self.dt_initial, fastest)
        if fail is not None:
            bad_step = self.steps
            good = self._restore()
            raise SimulationError(bad_step, fail.particle, fail.quantity, fail.detail, good)
        shift = self._wall_shift()
        max_disp = math.sqrt(float(a[:, A_DISP2].max())) + shift
        # the list may refresh the fast particles' rows in place instead (neighbours.py)
        check = (p.x, self._packed_walls[:2]) if num.defer_rebuild else (None, None)
        if self.nl.needs_rebuild(float(a[:, A_HMAX].max()), max_disp, *check, shift):
            self._rebuild()
        if self.steps % num.checkpoint_every == 0:
            self._checkpoint()

    def run(self, steps: int, callback=None, every: int = 1) -> None:
        """`steps` steps; `callback(sim)` after every `every` steps."""
        if int(steps) != steps or steps < 0:
            raise SPHInputError("steps", steps, "an integer >= 0")
        for k in range(int(steps)):
            self.step()
            if callback is not None and (k + 1) % every == 0:
                callback(self)

    # -- energies ------------------------------------------------------------
    @property
    def internal_j(self) -> float:
        """Work done by the stresses on the particles (J): elastic plus plastic."""
        return float(self.p.eint.sum())

    def ke_ratio(self) -> float:
        """Kinetic over internal energy (-): small in a quasi-static run."""
        ie = self.internal_j
        return self.kinetic_j / ie if ie > 0.0 else math.inf if self.kinetic_j > 0 else 0.0

    def momentum(self) -> np.ndarray:
        return (self.p.mass[:, None] * self.p.v).sum(axis=0)

    # -- checkpoints ---------------------------------------------------------
    def _checkpoint(self) -> None:
        self._good = (self.p.copy(), self.t, self.steps, self.energy_in_j, self.kinetic_j, self.dt,
                      [(b.position.copy(), b.rotation.copy(), b.velocity.copy(), b.omega.copy(),
                        b.contact.copy()) for b in self.bodies])

    def _restore(self) -> int:
        parts, self.t, self.steps, self.energy_in_j, self.kinetic_j, self.dt, bstate = self._good
        good_step = self.steps
        self.p = parts.copy()
        for b, (pos, rot, vel, om, con) in zip(self.bodies, bstate):
            b.position, b.rotation, b.velocity, b.omega, b.contact = pos, rot, vel, om, con
        self.nl = None
        self._rebuild()
        self.csound = self._sound_speed()
        return good_step
