"""Rigid bodies in contact with the particles: the cage and the two indenters.

Each body has a shape (shapes.py) in its own frame, a pose (origin position, m,
and rotation matrix body -> world), a velocity and an angular velocity (world
frame, rad/s), and a motion:
- prescribed: `path(t) -> (position, rotation)` (none: fixed); velocities follow by
  differences;
- free: mass (kg), inertia about the origin (kg m^2, body frame), an applied
  wrench `load(t) -> (force N, moment N m about the origin)`, optional locked
  degrees of freedom (world frame: x, y, z, rx, ry, rz);
- spring: free, plus a 6-DOF spring-damper to a driven pose `path(t)`.
In a quasi-static run the inertia only sets how fast the body settles, so the
origin carries the mass and the inertia is taken about it (translation and
rotation are not coupled through an offset centre of mass).
Per step, the contact wrench the particles exert on the body (force, moment
about the origin) is summed; `wrench_about(point)` moves it to any point.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numba import njit, prange

from solver.materials.layout import P_G, P_K

from .contact import contact_force, particle_radius, penalty_constants
from .errors import SPHInputError
from .reduce import chunk_bounds
from .shapes import BOX, CONE_CYLINDER, CYLINDER, shape_sdf

#: Contact sums per body: force (3), moment about the origin (3), power into the
#: particles (1), sum of normal-force magnitudes (1).
NSUM = 8
MOTIONS = ("prescribed", "free", "spring")


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation_exp(rv: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (rad), Rodrigues."""
    th = float(np.linalg.norm(rv))
    if th < 1e-14:
        return np.eye(3) + skew(rv)
    k = skew(rv / th)
    return np.eye(3) + np.sin(th) * k + (1.0 - np.cos(th)) * (k @ k)


def rotation_log(r: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of a rotation matrix (angles below pi)."""
    c = np.clip(0.5 * (np.trace(r) - 1.0), -1.0, 1.0)
    th = float(np.arccos(c))
    vee = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if th < 1e-8:
        return vee
    return vee * th / np.sin(th)


@dataclass
class RigidBody:
    """A rigid body (see the module docstring). Lengths m, angles rad, SI throughout."""

    name: str
    shape: int
    par: np.ndarray
    position: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    friction: float = 0.15
    motion: str = "prescribed"
    path: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None
    mass: float = 1.0
    inertia: np.ndarray = field(default_factory=lambda: np.eye(3))
    load: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None
    locked: tuple[bool, ...] = (False,) * 6
    spring_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(6))
    spring_damping: np.ndarray = field(default_factory=lambda: np.zeros(6))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    omega: np.ndarray = field(default_factory=lambda: np.zeros(3))
    contact: np.ndarray = field(default_factory=lambda: np.zeros(NSUM))

    def __post_init__(self):
        if self.motion not in MOTIONS:
            raise SPHInputError(f"{self.name}.motion", self.motion, " | ".join(MOTIONS))
        if self.motion == "spring" and self.path is None:
            raise SPHInputError(f"{self.name}.path", None, "a driven pose path for spring motion")
        if not (0.0 <= self.friction <= 10.0):
            raise SPHInputError(f"{self.name}.friction", self.friction, "[0, 10]")
        if self.motion != "prescribed" and not self.mass > 0.0:
            raise SPHInputError(f"{self.name}.mass", self.mass, "> 0 kg")
        self.par = np.asarray(self.par, dtype=float)
        self.position = np.asarray(self.position, dtype=float).copy()
        self.rotation = np.asarray(self.rotation, dtype=float).copy()
        self.inertia = np.asarray(self.inertia, dtype=float)
        self.spring_stiffness = np.asarray(self.spring_stiffness, dtype=float)
        self.spring_damping = np.asarray(self.spring_damping, dtype=float)
        if self.path is not None:
            p, r = self.path(0.0)
            self.position, self.rotation = np.array(p, dtype=float), np.array(r, dtype=float)
        elif self.motion == "prescribed":
            fixed = (self.position.copy(), self.rotation.copy())
            self.path = lambda t: fixed  # a prescribed body without a path stays put

    # -- results -------------------------------------------------------------
    @property
    def force(self) -> np.ndarray:
        """Contact force of the particles on the body (N, world)."""
        return self.contact[0:3]

    def wrench_about(self, point) -> np.ndarray:
        """Contact wrench (Fx, Fy, Fz N, Mx, My, Mz N m) about a world point (m)."""
        c = self.contact
        a0, a1, a2 = (self.position - np.asarray(point, dtype=float)).tolist()
        f0, f1, f2 = float(c[0]), float(c[1]), float(c[2])
        # the cross product written out (np.cross costs ~10 us a call, and the rig's
        # re-solve takes one per SPH step of its hold windows); the same arithmetic
        return np.array([f0, f1, f2, c[3] + (a1 * f2 - a2 * f1), c[4] + (a2 * f0 - a0 * f2),
                         c[5] + (a0 * f1 - a1 * f0)])

    def pose(self) -> np.ndarray:
        """(x, y, z m, rotation vector rx, ry, rz rad) of the body origin."""
        return np.concatenate([self.position, rotation_log(self.rotation)])

    # -- motion --------------------------------------------------------------
    def advance(self, t: float, dt: float, damping_per_s: float = 0.0) -> None:
        """Move the body from time t to t + dt with the current contact sums; a free or
        spring body's velocities are damped like the particles' (quasi-static runs)."""
        if self.motion == "prescribed":
            p, r = self.path(t + dt)
            p = np.asarray(p, dtype=float)
            r = np.asarray(r, dtype=float)
            self.velocity = (p - self.position) / dt
            self.omega = rotation_log(r @ self.rotation.T) / dt
            self.position, self.rotation = p, r
            return
        f = self.contact[0:3].copy()
        m = self.contact[3:6].copy()
        if self.load is not None:
            fa, ma = self.load(t)
            f += np.asarray(fa, dtype=float)
            m += np.asarray(ma, dtype=float)
        if self.motion == "spring":
            f, m = f + self._spring(t)[0], m + self._spring(t)[1]
        lock = np.asarray(self.locked, dtype=bool)
        iw = self.rotation @ self.inertia @ self.rotation.T
        self.velocity = self.velocity + dt * f / self.mass
        self.velocity[lock[:3]] = 0.0
        gyro = np.cross(self.omega, iw @ self.omega)
        self.omega = self.omega + dt * np.linalg.solve(iw, m - gyro)
        self.omega[lock[3:]] = 0.0
        self.velocity /= 1.0 + damping_per_s * dt
        self.omega /= 1.0 + damping_per_s * dt
        self.position = self.position + dt * self.velocity
        self.rotation = rotation_exp(dt * self.omega) @ self.rotation

    def _spring(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Spring-damper wrench (N, N m) pulling the body to the driven pose path(t)."""
        pd, rd = self.path(t)
        k, c = self.spring_stiffness, self.spring_damping
        f = -k[:3] * (self.position - np.asarray(pd)) - c[:3] * self.velocity
        m = -k[3:] * rotation_log(self.rotation @ np.asarray(rd).T) - c[3:] * self.omega
        return f, m


def cage(position, size=(16e-3, 12e-3, 10e-3), window=(0.0, 0.0), edge_radius: float = 0.0,
         **kw) -> RigidBody:
    """Interbody cage: box footprint size[0] x size[1], height size[2] (m), optional
    through graft window (m, full sizes; 0 = none), edges and corners rounded to
    `edge_radius` (m; 0 = sharp). Origin: centre of the bottom face."""
    bx, by, bz = (0.5 * s for s in size)
    wx, wy = (0.5 * s for s in window)
    if any(not s > 0.0 for s in size) or wx >= bx or wy >= by or wx < 0 or wy < 0:
        raise SPHInputError("cage.size/window", (size, window),
                            "positive sizes, window inside the footprint")
    if not 0.0 <= edge_radius < min(bx - wx, by - wy, bz):
        raise SPHInputError("cage.edge_radius", edge_radius,
                            f"[0, {min(bx - wx, by - wy, bz):g}) m (below the half wall)")
    bound = float(np.sqrt(bx * bx + by * by + (2 * bz) ** 2))
    return RigidBody(name=kw.pop("name", "cage"), shape=BOX,
                     par=np.array([bx, by, bz, wx, wy, edge_radius, 0, bound]),
                     position=position, **kw)


#: Indenter length (m): longer than the prism is tall plus the deepest indentation,
#: so the indenter's far end never meets the specimen. (A 10 mm flat punch driven
#: 10 mm deep brought its back face level with the top surface, and the particles
#: piled up around it pressed on that face: a spurious force jump at 10 mm.)
INDENTER_LENGTH = 40e-3


def flat_punch(position, diameter=5e-3, length=INDENTER_LENGTH, **kw) -> RigidBody:
    """Flat indenter: cylinder of `diameter` (m); origin at the centre of its flat face."""
    a = 0.5 * diameter
    if not (a > 0.0 and length > 0.0):
        raise SPHInputError("flat_punch.diameter", diameter, "> 0 m")
    bound = float(np.hypot(a, length))
    return RigidBody(name=kw.pop("name", "flat"), shape=CYLINDER,
                     par=np.array([a, length, 0, 0, 0, 0, 0, bound]), position=position, **kw)


def sharp_punch(position, diameter=5e-3, cone_angle_deg=55.0, length=INDENTER_LENGTH,
                **kw) -> RigidBody:
    """Sharp indenter: cylinder of `diameter` (m) ending in a cone of included angle
    `cone_angle_deg` (a 55 deg cone on 5 mm is 4.8 mm tall); origin at the tip."""
    a = 0.5 * diameter
    if not (0.0 < cone_angle_deg < 180.0):
        raise SPHInputError("sharp_punch.cone_angle_deg", cone_angle_deg, "(0, 180)")
    hc = a / np.tan(np.radians(0.5 * cone_angle_deg))
    if not (a > 0.0 and length > hc):
        raise SPHInputError("sharp_punch.length", length, f"> cone height {hc:g} m")
    bound = float(np.hypot(a, length))
    return RigidBody(name=kw.pop("name", "sharp"), shape=CONE_CYLINDER,
                     par=np.array([a, length, hc, 0, 0, 0, 0, bound]), position=position, **kw)


def pack(bodies: list[RigidBody]):
    """Arrays of a body list for `body_contacts`."""
    nb = len(bodies)
    kinds = np.array([b.shape for b in bodies], dtype=np.int64)
    par = np.array([b.par for b in bodies]) if nb else np.zeros((0, 8))
    pos = np.array([b.position for b in bodies]) if nb else np.zeros((0, 3))
    rot = np.array([b.rotation for b in bodies]) if nb else np.zeros((0, 3, 3))
    vel = np.array([b.velocity for b in bodies]) if nb else np.zeros((0, 3))
    om = np.array([b.omega for b in bodies]) if nb else np.zeros((0, 3))
    mu = np.array([b.friction for b in bodies], dtype=float)
    return kinds, par, pos, rot, vel, om, mu


@njit(cache=True, parallel=True)
def body_contacts(x, v, mass, dx0, mat, par, bkind, bpar, bpos, brot, bvel, bom, bmu,
                  k_factor, zeta, eta, dt, nchunk, acc, buf):
    """Add body contact accelerations to acc; buf[c, b] = NSUM contact sums of chunk c."""
    n = x.shape[0]
    nb = bkind.shape[0]
    for c in prange(nchunk):
        lo, hi = chunk_bounds(n, nchunk, c)
        for b in range(nb):
            for k in range(NSUM):
                buf[c, b, k] = 0.0
        for i in range(lo, hi):
            r = particle_radius(dx0[i])
            for b in range(nb):
                d0 = x[i, 0] - bpos[b, 0]
                d1 = x[i, 1] - bpos[b, 1]
                d2 = x[i, 2] - bpos[b, 2]
                if d0 * d0 + d1 * d1 + d2 * d2 > (bpar[b, 7] + r) ** 2:
                    continue
                # body frame: p = R^T d
                p0 = brot[b, 0, 0] * d0 + brot[b, 1, 0] * d1 + brot[b, 2, 0] * d2
                p1 = brot[b, 0, 1] * d0 + brot[b, 1, 1] * d1 + brot[b, 2, 1] * d2
                p2 = brot[b, 0, 2] * d0 + brot[b, 1, 2] * d1 + brot[b, 2, 2] * d2
                phi, m0, m1, m2 = shape_sdf(bkind[b], bpar[b], p0, p1, p2)
                g = r - phi
                if g <= 0.0:
                    continue
                n0 = brot[b, 0, 0] * m0 + brot[b, 0, 1] * m1 + brot[b, 0, 2] * m2
                n1 = brot[b, 1, 0] * m0 + brot[b, 1, 1] * m1 + brot[b, 1, 2] * m2
                n2 = brot[b, 2, 0] * m0 + brot[b, 2, 1] * m1 + brot[b, 2, 2] * m2
                # surface velocity at the particle: v_b + omega x d
                s0 = bvel[b, 0] + bom[b, 1] * d2 - bom[b, 2] * d1
                s1 = bvel[b, 1] + bom[b, 2] * d0 - bom[b, 0] * d2
                s2 = bvel[b, 2] + bom[b, 0] * d1 - bom[b, 1] * d0
                m = mass[i]
                mid = mat[i]
                kc, cc = penalty_constants(k_factor, zeta,
                                           par[mid, P_K] + 4.0 / 3.0 * par[mid, P_G], dx0[i], m)
                f0, f1, f2, fn = contact_force(g, 0.0, n0, n1, n2, v[i, 0] - s0, v[i, 1] - s1,
                                               v[i, 2] - s2, kc, cc, bmu[b], m, dt, eta)
                acc[i, 0] += f0 / m
                acc[i, 1] += f1 / m
                acc[i, 2] += f2 / m
                buf[c, b, 0] -= f0
                buf[c, b, 1] -= f1
                buf[c, b, 2] -= f2
                buf[c, b, 3] -= d1 * f2 - d2 * f1
                buf[c, b, 4] -= d2 * f0 - d0 * f2
                buf[c, b, 5] -= d0 * f1 - d1 * f0
                buf[c, b, 6] += f0 * s0 + f1 * s1 + f2 * s2
                buf[c, b, 7] += fn
