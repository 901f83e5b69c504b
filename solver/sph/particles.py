"""Particle state as a structure of arrays (SI: m, m/s, kg, kg/m^3, Pa)."""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from solver.materials.layout import NSTATE


@dataclass
class Particles:
    """All per-particle arrays; row i of every array is particle i.

    `pid` is the particle's original index: the solver reorders rows by cell for
    memory locality, outputs and error messages use `pid`."""

    x: np.ndarray          # (n, 3) position, m
    v: np.ndarray          # (n, 3) velocity, m/s
    mass: np.ndarray       # (n,) kg (includes any mass scaling)
    rho: np.ndarray        # (n,) current density, kg/m^3
    rho0: np.ndarray       # (n,) reference density, kg/m^3
    h0: np.ndarray         # (n,) reference smoothing length, m
    h: np.ndarray          # (n,) current smoothing length, m
    dx0: np.ndarray        # (n,) initial particle spacing, m
    sig: np.ndarray        # (n, 6) Cauchy stress, Voigt (xx, yy, zz, xy, yz, zx), Pa
    state: np.ndarray      # (n, NSTATE) material state (solver.materials.layout)
    mat: np.ndarray        # (n,) int64 material id into the MaterialTable
    pid: np.ndarray        # (n,) int64 original index
    eint: np.ndarray       # (n,) internal (stress) work done on the particle, J

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @classmethod
    def create(cls, x: np.ndarray, dx: float, mat: np.ndarray, density_kg_m3: np.ndarray,
               h_factor: float) -> "Particles":
        """Particles on a lattice of spacing `dx` (m), each of volume dx^3, at rest."""
        n = x.shape[0]
        rho = np.ascontiguousarray(density_kg_m3, dtype=float).copy()
        h0 = np.full(n, h_factor * dx)
        return cls(x=np.ascontiguousarray(x, dtype=float).copy(), v=np.zeros((n, 3)),
                   mass=rho * dx ** 3, rho=rho, rho0=rho.copy(), h0=h0, h=h0.copy(),
                   dx0=np.full(n, float(dx)), sig=np.zeros((n, 6)),
                   state=np.zeros((n, NSTATE)), mat=np.ascontiguousarray(mat, dtype=np.int64),
                   pid=np.arange(n, dtype=np.int64), eint=np.zeros(n))

    def permute(self, order: np.ndarray) -> None:
        """Reorder every row by `order` (a permutation of 0..n-1)."""
        for f in fields(self):
            setattr(self, f.name, np.ascontiguousarray(getattr(self, f.name)[order]))

    def copy(self) -> "Particles":
        return Particles(**{f.name: getattr(self, f.name).copy() for f in fields(self)})

    def restore(self, other: "Particles") -> None:
        """Overwrite every array with `other`'s (same n)."""
        for f in fields(self):
            setattr(self, f.name, getattr(other, f.name).copy())

    def in_original_order(self, name: str) -> np.ndarray:
        """Array `name` with rows in original particle order."""
        out = np.empty_like(getattr(self, name))
        out[self.pid] = getattr(self, name)
        return out
