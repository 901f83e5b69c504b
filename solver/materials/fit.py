"""Automatic single-element fit of a crushable-foam material to a uniaxial curve.

The study tuned E and the sampled hardening points by hand until a single-element
uniaxial run matched each input curve (R^2 >= 0.9999). This does it with
scipy.optimize.least_squares:

1. E from a least-squares line through the origin over the initial linear part
   (points below `elastic_fraction` of the peak stress, at least three);
2. hardening knots at plastic strains ep = eps - sigma / E of the post-yield data,
   thinned to at most `knots` points (yield first); the starting knot stresses are
   the data stresses there;
3. least squares on (log E, knot stresses) of the single-element response at the
   data strains against the data stresses, until R^2 >= `target_r2` or it stops.

The CSV has columns (strain, stress_mpa), compression positive, in the solver's
strain measure (true strain; convert engineering data first).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from .crushable_foam import CrushableFoam
from .errors import MaterialError
from .hardening import HardeningCurve, read_two_column_csv
from .single_element import UNIAXIAL_STRESS_FREE, drive_strain_path


@dataclass
class FitResult:
    material: CrushableFoam
    r2: float
    rmse_pa: float
    strain: np.ndarray
    stress_data_pa: np.ndarray
    stress_fit_pa: np.ndarray


def r2_rmse(y: np.ndarray, yhat: np.ndarray) -> tuple[float, float]:
    """Coefficient of determination and root-mean-square error of yhat against y."""
    res = y - yhat
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res ** 2)) / ss_tot if ss_tot > 0 else float("nan")
    return r2, float(np.sqrt(np.mean(res ** 2)))


def uniaxial_response(material, strain: np.ndarray) -> np.ndarray:
    """Single-element uniaxial compressive stress (Pa) at the given strains (increasing)."""
    hist = np.zeros((strain.size + 1, 6))
    hist[1:, 2] = -strain
    res = drive_strain_path(material, hist, UNIAXIAL_STRESS_FREE)
    return res.stress_pa[1:]


def input_curve_response(material) -> tuple[np.ndarray, np.ndarray]:
    """The uniaxial curve a material was given, as (total strain, stress Pa) samples:
    elastic line to yield, then eps = ep + sigma / E at the hardening points and at
    the midpoints between them (which checks the interpolation too). An elastic
    material is checked along its line to 10 % strain; a failing one up to (not at)
    its failure strain."""
    E = material.youngs_modulus_pa
    curve = material.input_curve()
    if curve is None:
        eps = np.linspace(0.0, 0.1, 21)[1:]
        return eps, E * eps
    el = np.linspace(0.0, curve.yield_pa / E, 12)[1:]
    ep = curve.plastic_strain
    ep = np.sort(np.concatenate([ep[1:], 0.5 * (ep[1:] + ep[:-1])]))
    failure = getattr(material, "failure_strain", None)
    if failure:
        ep = ep[ep < failure * (1.0 - 1e-6)]
    sp = curve.stress_at(ep)
    return np.concatenate([el, ep + sp / E]), np.concatenate([E * el, sp])


def check(material) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:
    """Single-element uniaxial run against the material's own input curve:
    returns (R^2, RMSE Pa, strain, input stress Pa, single-element stress Pa)."""
    eps, sig = input_curve_response(material)
    sim = uniaxial_response(material, eps)
    r2, rmse = r2_rmse(sig, sim)
    return r2, rmse, eps, sig, sim


def _initial_modulus(eps: np.ndarray, sig: np.ndarray, elastic_fraction: float) -> float:
    sel = sig <= elastic_fraction * sig.max()
    if sel.sum() < 3:
        sel = np.zeros_like(sig, dtype=bool)
        sel[:3] = True
    e, s = eps[sel], sig[sel]
    return float(np.dot(e, s) / np.dot(e, e))


def _yield_index(eps: np.ndarray, sig: np.ndarray, E: float) -> int:
    """First data point whose stress falls 2 % below the elastic line (robust to
    percent-level noise in measured curves)."""
    dev = E * eps - sig
    idx = np.flatnonzero(dev > 2e-2 * np.maximum(sig, 1e-300))
    return int(idx[0]) if idx.size else sig.size - 1


def fit_uniaxial(strain: np.ndarray, stress_pa: np.ndarray, like: CrushableFoam, *,
                 knots: int = 24, elastic_fraction: float = 0.3,
                 target_r2: float = 0.9999) -> FitResult:
    """Fit E and the hardening curve of `like` (k, nu, nu_p, density kept) to data."""
    eps = np.asarray(strain, dtype=float)
    sig = np.asarray(stress_pa, dtype=float)
    if eps.size < 5:
        raise MaterialError("curve.points", eps.size, ">= 5 (strain, stress) rows")
    if (np.diff(eps) <= 0).any():
        i = int(np.argmax(np.diff(eps) <= 0)) + 1
        raise MaterialError(f"curve.strain[{i}]", eps[i], "strictly increasing")
    if (eps <= 0).any() or (sig < 0).any():
        raise MaterialError("curve", "non-positive strain or negative stress",
                            "compression-positive strain > 0 and stress >= 0")
    E0 = _initial_modulus(eps, sig, elastic_fraction)
    iy = _yield_index(eps, sig, E0)
    iy = max(iy - 1, 0)
    ep = np.maximum.accumulate(np.maximum(eps[iy:] - sig[iy:] / E0, 0.0))
    keep = np.concatenate([[True], np.diff(ep) > 1e-9])
    ep_k, s_k = ep[keep], sig[iy:][keep]
    if ep_k.size > knots:
        sel = np.unique(np.round(np.linspace(0, ep_k.size - 1, knots)).astype(int))
        ep_k, s_k = ep_k[sel], s_k[sel]
    if ep_k.size < 2:
        ep_k = np.array([0.0, max(eps[-1], 1e-3)])
        s_k = np.array([sig[iy], sig[-1]])
    ep_k[0] = 0.0

    def build(x):
        E = float(np.exp(x[0]))
        curve = HardeningCurve(ep_k, np.maximum(x[1:], 1.0))
        return replace(like, name=f"fit-{like.name}", youngs_modulus_pa=E, hardening=curve,
                       source="single-element fit")

    scale = float(sig.max())

    def residual(x):
        return (uniaxial_response(build(x), eps) - sig) / scale

    x0 = np.concatenate([[np.log(E0)], s_k])
    xs = np.concatenate([[0.1], np.full(s_k.size, scale * 0.1)])
    sol = least_squares(residual, x0, x_scale=xs, method="trf", xtol=1e-12, ftol=1e-12,
                        gtol=1e-12, max_nfev=60 * x0.size)
    mat = build(sol.x)
    fit = uniaxial_response(mat, eps)
    r2, rmse = r2_rmse(sig, fit)
    return FitResult(mat, r2, rmse, eps, sig, fit)


def fit_csv(path: str | Path, like: CrushableFoam, **kw) -> FitResult:
    """Fit a CSV of (strain, stress_mpa) uniaxial compression data; see fit_uniaxial."""
    eps, s_mpa = read_two_column_csv(path, "strain", "stress_mpa")
    return fit_uniaxial(eps, s_mpa * 1e6, like, **kw)
