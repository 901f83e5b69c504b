"""MaterialTable: several materials packed into arrays for compiled kernels."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Material
from .errors import MaterialError
from .kernels import update_points
from .layout import MAX_CURVE_POINTS, NPAR, NSTATE


@dataclass
class MaterialTable:
    """Packed material rows; material id i is `materials[i]`.

    Arrays: kinds (nmat,) int64, par (nmat, NPAR), ceps/csig (nmat, npts) hardening
    tables (plastic strain, Pa), cn (nmat,) int64 table lengths."""

    materials: tuple[Material, ...]
    kinds: np.ndarray
    par: np.ndarray
    ceps: np.ndarray
    csig: np.ndarray
    cn: np.ndarray

    @classmethod
    def of(cls, *materials: Material) -> "MaterialTable":
        if not materials:
            raise MaterialError("materials", (), "at least one material")
        curves = [m.input_curve() for m in materials]
        npts = max([c.plastic_strain.size if c is not None else 1 for c in curves])
        if npts > MAX_CURVE_POINTS:
            raise MaterialError("hardening.points", npts, f"<= {MAX_CURVE_POINTS}")
        nmat = len(materials)
        kinds = np.array([m.kind for m in materials], dtype=np.int64)
        par = np.zeros((nmat, NPAR))
        ceps = np.zeros((nmat, npts))
        csig = np.zeros((nmat, npts))
        cn = np.ones(nmat, dtype=np.int64)
        for i, (m, c) in enumerate(zip(materials, curves)):
            par[i] = m.packed_row()
            if c is not None:
                n = c.plastic_strain.size
                ceps[i, :n] = c.plastic_strain
                csig[i, :n] = c.stress_pa
                ceps[i, n:] = c.plastic_strain[-1]
                csig[i, n:] = c.stress_pa[-1]
                cn[i] = n
            else:
                csig[i, 0] = np.inf
        return cls(tuple(materials), kinds, par, ceps, csig, cn)

    def new_state(self, npoints: int) -> np.ndarray:
        return np.zeros((npoints, NSTATE))

    def update(self, mat_id: np.ndarray, sig: np.ndarray, deps: np.ndarray,
               state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parallel stress update of points (see kernels.update_points); returns
        (new stress (n, 6) Pa, status (n,) int64). `state` is updated in place."""
        sig = np.ascontiguousarray(sig, dtype=float)
        out = np.empty_like(sig)
        status = np.empty(sig.shape[0], dtype=np.int64)
        update_points(self.kinds, self.par, self.ceps, self.csig, self.cn,
                      np.ascontiguousarray(mat_id, dtype=np.int64), sig,
                      np.ascontiguousarray(deps, dtype=float), state, out, status)
        return out, status
