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
    features: "CurveFeatures | None" = None     # what the data say (E, toe, knee, noise)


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


@dataclass
class CurveFeatures:
    """What a uniaxial curve itself says, before any fit (SI).

    modulus_pa: the elastic slope, the steepest straight stretch before the knee (a
    sliding least-squares line, as the test standards define the modulus); toe_strain:
    where that line crosses zero stress (the seating toe a lab curve starts with; 0 when
    there is none); yield_pa / yield_strain: the stress where the elastic line meets the start of the plateau and the
    strain there; noise_pa: the scatter of the points about the line."""
    modulus_pa: float
    toe_strain: float
    yield_pa: float
    yield_strain: float
    noise_pa: float


def _window_line(e: np.ndarray, s: np.ndarray) -> tuple[float, float, float]:
    """Least-squares line s = a e + b: (a, b, residual standard deviation)."""
    a, b = np.polyfit(e, s, 1)
    res = s - (a * e + b)
    return float(a), float(b), float(np.sqrt(np.sum(res ** 2) / max(e.size - 2, 1)))


def curve_features(eps: np.ndarray, sig: np.ndarray) -> CurveFeatures:
    """Elastic slope, toe, knee and noise of a uniaxial curve (strain increasing)."""
    n = eps.size
    w = int(min(max(4, n // 20), max(3, n // 3)))
    best = None
    for i in range(0, n - w + 1):
        a, b, sd = _window_line(eps[i:i + w], sig[i:i + w])
        if best is None or a > best[0]:
            best = (a, b, sd, i)
        elif a < 0.3 * best[0]:
            break            # past the knee: the plateau (or densification later) is not elastic
    E, b, sd, i0 = best
    if not E > 0.0:
        raise MaterialError("curve", "no rising part", "a curve whose stress first rises "
                            "linearly with strain (compression positive)")
    toe = max(-b / E, 0.0)
    noise = max(sd, 1e-4 * float(np.max(sig)))
    line = E * (eps - toe)
    dev = line - sig
    off = dev > np.maximum(3.0 * noise, 0.02 * np.abs(line))
    iy = n - 1
    for j in range(i0 + w - 1, n - 1):
        if off[j] and off[j + 1]:
            iy = max(j - 1, 0)
            break
    # second pass: the line through the whole straight stretch (toe end to knee), whose
    # slope has less scatter than the steepest short window's (the max of many noisy
    # slopes is biased high)
    thr = np.maximum(3.0 * noise, 0.02 * np.abs(line))
    j0 = i0
    while j0 > 0 and abs(dev[j0 - 1]) <= thr[j0 - 1] and line[j0 - 1] > 0.0:
        j0 -= 1
    if iy - j0 + 1 > w:
        E, b, sd = _window_line(eps[j0:iy + 1], sig[j0:iy + 1])
        toe = max(-b / E, 0.0)
        noise = max(sd, 1e-4 * float(np.max(sig)))
    # the yield stress: where the elastic line meets the start of the plateau (the
    # median of the first points past the knee, robust to the noise)
    past = sig[iy + 1:iy + 1 + max(3, w // 2)]
    y = float(np.median(past)) if past.size else float(sig[iy])
    return CurveFeatures(float(E), float(toe), y, toe + y / E, float(noise))


def _knots(ep: np.ndarray, s: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Knot plastic strains (first at 0) spread over the data's range, and the median
    data stress round each knot (a noise-robust start)."""
    top = float(ep[-1])
    if not top > 0.0:
        return np.array([0.0, 1e-3]), np.array([s[0], s[-1]])
    k = np.linspace(0.0, top, max(count, 2))
    edges = np.concatenate([[-np.inf], 0.5 * (k[1:] + k[:-1]), [np.inf]])
    start = np.array([np.median(s[(ep >= lo) & (ep < hi)]) if ((ep >= lo) & (ep < hi)).any()
                      else np.nan for lo, hi in zip(edges[:-1], edges[1:])])
    good = np.isfinite(start)
    start = np.interp(k, k[good], start[good])
    return k, start


def fit_uniaxial(strain: np.ndarray, stress_pa: np.ndarray, like: CrushableFoam, *,
                 knots: int = 16, target_r2: float = 0.9999) -> FitResult:
    """Fit E and the hardening curve of `like` (k, nu, nu_p, density kept) to data.

    Rows at zero strain (a lab export's first row, (0, 0)) are dropped; a seating toe is
    removed by shifting the strain origin to where the elastic line crosses zero stress
    (`features.toe_strain`, the points before it left out of the fit). Start: E from the
    elastic slope, knots from the plastic strains ep = eps - sigma / E past the knee.
    Least squares on (log E, knot stresses) within bounds (E within a factor 2 of the
    slope, knot stresses within 0.1-10 times the data's range), the elastic points
    weighted so that they count as much as the plateau's (else the many plateau points
    buy a fit whose E is far from the slope)."""
    eps = np.asarray(strain, dtype=float)
    sig = np.asarray(stress_pa, dtype=float)
    if eps.shape != sig.shape or eps.ndim != 1:
        raise MaterialError("curve", f"{eps.shape} strains, {sig.shape} stresses",
                            "two columns of the same length")
    if not (np.isfinite(eps).all() and np.isfinite(sig).all()):
        i = int(np.argmax(~(np.isfinite(eps) & np.isfinite(sig))))
        raise MaterialError(f"curve row {i + 1}", (eps[i], sig[i]), "finite numbers")
    if (eps < 0).any() or (sig < 0).any():
        i = int(np.argmax((eps < 0) | (sig < 0)))
        raise MaterialError(f"curve row {i + 1}", (float(eps[i]), float(sig[i])),
                            "strain >= 0 and stress >= 0 (compression positive)")
    keep = eps > 0.0
    eps, sig = eps[keep], sig[keep]
    if eps.size < 5:
        raise MaterialError("curve.points", eps.size, ">= 5 rows at strain > 0")
    if (np.diff(eps) <= 0).any():
        i = int(np.argmax(np.diff(eps) <= 0)) + 1
        raise MaterialError(f"curve.strain[{i}]", eps[i], "strictly increasing")
    feat = curve_features(eps, sig)
    use = eps > feat.toe_strain
    e, s = eps[use] - feat.toe_strain, sig[use]
    if e.size < 5:
        raise MaterialError("curve.points", e.size, ">= 5 rows past the toe")
    E0 = feat.modulus_pa
    post = e > feat.yield_strain - feat.toe_strain
    ep = np.maximum.accumulate(np.maximum(e[post] - s[post] / E0, 0.0))
    n_knots = int(min(knots, max(2, post.sum() // 4)))
    ep_k, s_k = _knots(ep, s[post], n_knots) if post.any() else _knots(np.zeros(1), s[-1:], 2)

    scale = float(s.max())          # knot stresses are fitted in units of the data's peak

    def build(x):
        E = float(np.exp(x[0]))
        curve = HardeningCurve(ep_k, x[1:] * scale)
        return replace(like, name=f"fit-{like.name}", youngs_modulus_pa=E, hardening=curve,
                       source="single-element fit")

    n_el = max(int((~post).sum()), 1)
    weight = np.where(post, 1.0, np.sqrt(max(post.sum(), 1) / n_el))

    def residual(x):
        return weight * (uniaxial_response(build(x), e) - s) / scale

    lo = np.concatenate([[np.log(0.5 * E0)], np.full(s_k.size, 0.1 * max(feat.yield_pa / scale, 1e-3))])
    hi = np.concatenate([[np.log(2.0 * E0)], np.full(s_k.size, 10.0)])
    x0 = np.clip(np.concatenate([[np.log(E0)], s_k / scale]), lo + 1e-9, hi - 1e-9)
    sol = least_squares(residual, x0, bounds=(lo, hi), method="trf", x_scale=0.1,
                        diff_step=1e-6, xtol=1e-12, ftol=1e-12, gtol=1e-12,
                        max_nfev=40 * x0.size)
    mat = build(sol.x)
    fit = uniaxial_response(mat, e)
    r2, rmse = r2_rmse(s, fit)
    return FitResult(mat, r2, rmse, e + feat.toe_strain, s, fit, feat)


def fit_csv(path: str | Path, like: CrushableFoam, **kw) -> FitResult:
    """Fit a CSV of (strain, stress_mpa) uniaxial compression data; see fit_uniaxial."""
    eps, s_mpa = read_two_column_csv(path, "strain", "stress_mpa")
    return fit_uniaxial(eps, s_mpa * 1e6, like, **kw)
