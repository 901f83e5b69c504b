"""Single-element (material-point) driver: prescribed strain paths, mixed control.

Strain is the accumulated small-strain (rate-form, logarithmic) measure; each step
applies a strain increment. Components may be stress-controlled (held at zero
stress) instead, solved by Newton on the stress-free components with a
finite-difference Jacobian. Named paths compress along z:

- `uniaxial`: eps_zz prescribed, sigma_xx = sigma_yy = 0 (uniaxial stress);
- `confined`: eps_zz prescribed, all other strains zero (uniaxial strain);
- `hydrostatic`: eps_xx = eps_yy = eps_zz prescribed (each normal strain equals S);
- `shear`: simple shear, engineering gamma_xy = S.

The reported `strain` and `stress` are the path's own measure, compression positive:
axial strain and -sigma_zz for the compressive paths, gamma_xy and sigma_xy for
shear. `first_yield_pa` is the reported stress where the plastic strain first
becomes non-zero, found exactly inside the yielding step (elasticity is linear
along a step, so the crossing fraction of the trial is solved by bisection).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Material
from .errors import MaterialError, require_range
from .kernels import update_point, yield_function
from .layout import NSTATE, S_EBAR, S_WP
from .table import MaterialTable

PATHS = ("uniaxial", "confined", "hydrostatic", "shear")
UNIAXIAL_STRESS_FREE = np.array([True, True, False, False, False, False])
_NONE_FREE = np.zeros(6, dtype=bool)


@dataclass
class SingleElementResult:
    """Histories of a single-element run; index 0 is the unloaded start."""

    path: str
    strain: np.ndarray            # reported strain (-), compression positive
    stress_pa: np.ndarray         # reported stress (Pa), compression positive
    plastic_strain: np.ndarray    # equivalent plastic strain (-)
    strain_tensor: np.ndarray     # (n+1, 6) total strain, tensorial Voigt, tension positive
    stress_tensor: np.ndarray     # (n+1, 6) stress (Pa), tension positive
    plastic_strain_tensor: np.ndarray  # (n+1, 6) eps - C^-1 sigma
    plastic_work_j_m3: np.ndarray
    first_yield_pa: float | None


def compliance(material: Material) -> np.ndarray:
    """6x6 elastic compliance in tensorial Voigt (eps = S sigma)."""
    E, nu = material.youngs_modulus_pa, material.poisson_ratio
    S = np.zeros((6, 6))
    S[:3, :3] = -nu / E
    np.fill_diagonal(S[:3, :3], 1.0 / E)
    for i in range(3, 6):
        S[i, i] = 1.0 / (2.0 * material.shear_modulus_pa)
    return S


def path_history(path: str, strain: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Total-strain history (steps+1, 6) and the stress-free mask of a named path."""
    if path not in PATHS:
        raise MaterialError("path", path, " | ".join(PATHS))
    require_range("strain", strain, 0.0, 2.0, lo_open=True, context="single element")
    if int(steps) != steps or steps < 1:
        raise MaterialError("steps", steps, "an integer >= 1")
    t = np.linspace(0.0, strain, int(steps) + 1)
    hist = np.zeros((t.size, 6))
    if path in ("uniaxial", "confined"):
        hist[:, 2] = -t
    elif path == "hydrostatic":
        hist[:, :3] = -t[:, None]
    else:
        hist[:, 3] = 0.5 * t
    return hist, (UNIAXIAL_STRESS_FREE if path == "uniaxial" else _NONE_FREE)


class _Point:
    """One material point of a packed table, stepped from Python."""

    def __init__(self, material: Material):
        self.table = MaterialTable.of(material)
        t = self.table
        self.args = (t.kinds[0], t.par[0], t.ceps[0], t.csig[0], t.cn[0])
        self.state = np.zeros(NSTATE)
        self.stress = np.zeros(6)

    def trial(self, deps: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        st = self.state.copy()
        out = np.empty(6)
        code = update_point(*self.args, self.stress, deps, st, out)
        return out, st, code

    def yield_value(self, stress: np.ndarray) -> float:
        return yield_function(*self.args, stress, self.state)


def _solve_step(pt: _Point, deps_known: np.ndarray, free: np.ndarray, guess: np.ndarray,
                scale_pa: float):
    """Strain increment whose free components give zero stress there."""
    deps = deps_known.copy()
    deps[free] = guess[free]
    out, st, code = pt.trial(deps)
    if not free.any():
        return deps, out, st, code
    idx = np.flatnonzero(free)
    h = 1e-9
    for _ in range(50):
        r = out[idx]
        if np.max(np.abs(r)) <= 1e-11 * scale_pa:
            break
        J = np.empty((idx.size, idx.size))
        for j, c in enumerate(idx):
            d2 = deps.copy()
            d2[c] += h
            J[:, j] = (pt.trial(d2)[0][idx] - r) / h
        deps[idx] -= np.linalg.solve(J, r)
        out, st, code = pt.trial(deps)
    else:
        raise MaterialError("single element", "mixed control", "a converging Newton solve")
    return deps, out, st, code


def _elastic_mixed_increment(C: np.ndarray, deps_known: np.ndarray,
                             free: np.ndarray) -> np.ndarray:
    """The strain increment an elastic point takes under the same mixed control."""
    deps = deps_known.copy()
    if free.any():
        f, k = free, ~free
        deps[f] = -np.linalg.solve(C[np.ix_(f, f)], C[np.ix_(f, k)] @ deps_known[k])
    return deps


def _crossing_fraction(pt: _Point, stress_trial: np.ndarray) -> float:
    """Fraction t of an elastic trial step where the yield function crosses zero."""
    lo, hi = 0.0, 1.0
    d = stress_trial - pt.stress
    if pt.yield_value(pt.stress) >= 0.0:
        return 0.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if pt.yield_value(pt.stress + mid * d) > 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def drive_strain_path(material: Material, strain_history: np.ndarray,
                      stress_free: np.ndarray | None = None,
                      report: tuple[int, float] = (2, -1.0)) -> SingleElementResult:
    """Drive one material point along a total-strain history (n+1, 6).

    `stress_free`: mask of components held at zero stress (their strain is solved).
    `report`: (component, sign) of the reported scalar strain and stress."""
    hist = np.asarray(strain_history, dtype=float)
    if hist.ndim != 2 or hist.shape[1] != 6 or hist.shape[0] < 2:
        raise MaterialError("strain_history.shape", hist.shape, "(n + 1, 6) with n >= 1")
    if not np.isfinite(hist).all():
        raise MaterialError("strain_history", "NaN/inf", "finite strains")
    free = _NONE_FREE if stress_free is None else np.asarray(stress_free, dtype=bool)
    comp, sign = report
    pt = _Point(material)
    S = compliance(material)
    n = hist.shape[0]
    eps = np.zeros((n, 6))
    sig = np.zeros((n, 6))
    ebar = np.zeros(n)
    wp = np.zeros(n)
    eps[0] = hist[0]
    first_yield = None
    scale = material.youngs_modulus_pa
    guess = np.zeros(6)
    C = np.linalg.inv(S)
    for i in range(1, n):
        deps_known = hist[i] - hist[i - 1]
        deps, out, st, _ = _solve_step(pt, deps_known, free, guess, scale)
        if first_yield is None and st[S_EBAR] > 0.0:
            ctrial = pt.stress + C @ _elastic_mixed_increment(C, deps_known, free)
            t = _crossing_fraction(pt, ctrial)
            first_yield = sign * (pt.stress[comp] + t * (ctrial[comp] - pt.stress[comp]))
        pt.stress, pt.state = out, st
        guess = deps
        eps[i] = eps[i - 1] + deps
        sig[i] = out
        ebar[i] = st[S_EBAR]
        wp[i] = st[S_WP]
    eps_p = eps - sig @ S.T
    return SingleElementResult(path="custom", strain=sign * eps[:, comp] * (2.0 if comp >= 3 else 1.0),
                               stress_pa=sign * sig[:, comp], plastic_strain=ebar,
                               strain_tensor=eps, stress_tensor=sig,
                               plastic_strain_tensor=eps_p, plastic_work_j_m3=wp,
                               first_yield_pa=first_yield)


def drive(material: Material, path: str, strain: float, steps: int = 200) -> SingleElementResult:
    """Run a named path to `strain` (compression or gamma magnitude) in `steps` increments."""
    hist, free = path_history(path, strain, steps)
    report = (3, 1.0) if path == "shear" else (2, -1.0)
    res = drive_strain_path(material, hist, free, report)
    res.path = path
    return res
