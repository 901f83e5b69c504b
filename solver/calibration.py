"""Least-squares calibration of the macro-element (solver/macro_element.py) to SPH probes.

Stages (scipy.optimize.least_squares, trust-region reflective, bounded, on log or
plain parameters):

1. each foam's backbone and elastic stiffness from its uniform rotation-locked push
   with the unload-reload loop (probe `u_weak_locked`, `u_strong_locked`):
   K, Q0, Q1, K1, KP against the subsidence history;
2. the sandwich's lever e, load sharing chi, tilt hardening K_c and rotation-centre
   depth D from the rotation-locked sandwich push (subsidence, holding moment) and
   the all-free one (subsidence, tilt, drift of the bottom centre);
3. all of them together on all four probes, from stages 1-2.

Not fitted (no probe constrains them; documented geometric estimates): the lever
along y (e x the footprint's aspect, 12/16), the lateral stiffness G sqrt(A) of a
rigid footing on a half-space of the mean foam (Poisson ~ 0), the torsion stiffness
K_h (a^2 + b^2) / 12, the friction radius hypot(a, b) / 3 and the foam-cage friction
0.15 (that of the SPH cage). The held-out probe `sandwich_xy_held` is only compared.

Residuals are per probe: each quantity's error over its probe's range (subsidence,
tilt, moment) or over 0.1 mm (drift), RMS over the samples.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from solver import macro_layout as L
from solver.calibration_probes import PROBES, ProbeResult
from solver.macro_quasistatic import push

#: Cage footprint (m): across the interface (x), along it (y).
CAGE_ACROSS_M, CAGE_ALONG_M = 16e-3, 12e-3
FRICTION = 0.15
#: Drift normalisation (m): a tenth of a millimetre.
DRIFT_SCALE_M = 1e-4
#: Samples of each probe used in the fit (evenly spaced).
FIT_SAMPLES = 60
FOAM_KEYS = ("stiffness_n_per_m", "q0_n", "q1_n", "k1_m", "kp_n_per_m")
SANDWICH_KEYS = ("lever_m", "mix", "tilt_hardening_nm_per_rad", "rotation_centre_depth_m")


def geometric_values(family: str) -> dict:
    """The unfitted entries (see the module docstring), SI."""
    from solver.materials import foam_pair
    weak, strong = foam_pair(family)
    g = 0.5 * (weak.shear_modulus_pa + strong.shear_modulus_pa)
    a, b = CAGE_ACROSS_M, CAGE_ALONG_M
    kh = g * math.sqrt(a * b)
    return {"lateral_stiffness_n_per_m": kh, "friction": FRICTION,
            "torsion_stiffness_nm_per_rad": kh * (a * a + b * b) / 12.0,
            "torsion_radius_m": math.hypot(a, b) / 3.0}


def pack(values: dict, weak_side: float = -1.0) -> np.ndarray:
    mpar = np.zeros(L.NPAR)
    for idx, key in L.PARAM_NAMES.items():
        mpar[idx] = values[key]
    mpar[L.P_SIDE] = weak_side
    return mpar


@dataclass
class ProbeData:
    """A probe's samples as the fit uses them (SI): force, subsidence, tilt about y
    (rotation-vector ry), moment My on the cage, drift x of the bottom centre."""

    name: str
    locked: tuple
    force: np.ndarray
    subsidence: np.ndarray
    ry: np.ndarray
    my: np.ndarray
    ux: np.ndarray

    @classmethod
    def of(cls, res: ProbeResult, samples: int = FIT_SAMPLES) -> "ProbeData":
        spec = next(p for p in PROBES if p.name == res.name)
        f = np.asarray(res.force_n)
        pose = np.asarray(res.pose)
        wr = np.asarray(res.wrench)
        # from first contact (the cage settles under its own weight) on
        i = np.linspace(0, f.size - 1, samples).round().astype(int)
        return cls(res.name, spec.locked, np.maximum(f[i], 0.0), -pose[i, 2], pose[i, 4],
                   wr[i, 4], pose[i, 0])


def simulate(mpar: np.ndarray, probe: ProbeData):
    """The element under the probe's force history and locks: PushResult."""
    return push(mpar, probe.force, probe.locked)


def probe_residual(mpar: np.ndarray, probe: ProbeData) -> np.ndarray:
    """Normalised residual vector of one probe (see the module docstring)."""
    r = simulate(mpar, probe)
    if r.done < probe.force.size:
        return np.full(3 * probe.force.size, 10.0)
    parts = [(r.subsidence_m - probe.subsidence) / max(np.abs(probe.subsidence).max(), 1e-5)]
    if probe.name.startswith("u_"):
        return parts[0]      # a uniform cube holds no moment: only its backbone counts
    if probe.locked[4]:
        parts.append((-r.wrench[:, 4] - (-probe.my)) / max(np.abs(probe.my).max(), 1e-3))
    else:
        parts.append((r.pose[:, 4] - probe.ry) / max(np.abs(probe.ry).max(), 1e-3))
    if not probe.locked[0]:
        parts.append((r.pose[:, 0] - probe.ux) / DRIFT_SCALE_M)
    return np.concatenate(parts)


def rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v * v)))


def _uniform(values: dict, foam: str) -> dict:
    """Values with both halves given foam `foam`'s backbone (a uniform cube)."""
    v = dict(values)
    for k in FOAM_KEYS:
        v[f"weak_{k}"] = v[f"strong_{k}"] = values[f"{foam}_{k}"]
    v["mix"] = 0.0
    return v


def initial_foam_guess(probe: ProbeData) -> list:
    """Start of stage 1 from the probe itself: initial slope, load at the knee."""
    f, w = probe.force, probe.subsidence
    lo = (f > 0.05 * f.max()) & (f < 0.25 * f.max()) & (np.arange(f.size) < np.argmax(f > 0.45 * f.max()))
    k0 = float(np.polyfit(w[lo], f[lo], 1)[0]) if lo.sum() >= 2 else f.max() / max(w.max(), 1e-4)
    k0 = max(k0, 1e5)
    return [k0, 0.3 * f.max(), 0.4 * f.max(), 3e-4, 0.2 * f.max() / max(w.max(), 1e-4)]


#: Stage-1 bounds (SI) of (K, Q0, Q1, K1, KP), in the log space they are fitted in.
FOAM_BOUNDS = ((1e5, 1.0, 1.0, 1e-6, 1.0), (1e10, 1e5, 1e5, 0.02, 1e9))


def fit_foam(values: dict, foam: str, probe: ProbeData) -> dict:
    from scipy.optimize import least_squares
    x0 = np.log(np.clip(initial_foam_guess(probe), FOAM_BOUNDS[0], FOAM_BOUNDS[1]))

    def res(x):
        v = dict(values)
        for k, val in zip(FOAM_KEYS, np.exp(x)):
            v[f"{foam}_{k}"] = val
        return probe_residual(pack(_uniform(v, foam)), probe)

    sol = least_squares(res, x0, bounds=(np.log(FOAM_BOUNDS[0]), np.log(FOAM_BOUNDS[1])),
                        x_scale=1.0, diff_step=1e-3, max_nfev=400)
    out = dict(values)
    for k, val in zip(FOAM_KEYS, np.exp(sol.x)):
        out[f"{foam}_{k}"] = float(val)
    return out


#: Stage-2 start and bounds of (e m, chi, K_c N.m/rad, D m).
SANDWICH_START = (0.25 * CAGE_ACROSS_M, 0.05, 1.0, 0.0)
SANDWICH_BOUNDS = ((1e-3, 0.0, 0.0, -0.02), (0.03, 0.45, 200.0, 0.02))


def _with_sandwich(values: dict, x) -> dict:
    v = dict(values)
    for k, val in zip(SANDWICH_KEYS, x):
        v[k] = float(val)
    v["lever_y_m"] = v["lever_m"] * CAGE_ALONG_M / CAGE_ACROSS_M
    return v


def fit_sandwich(values: dict, probes: list[ProbeData]) -> dict:
    from scipy.optimize import least_squares

    def res(x):
        mpar = pack(_with_sandwich(values, x))
        return np.concatenate([probe_residual(mpar, p) for p in probes])

    sol = least_squares(res, np.array(SANDWICH_START), bounds=SANDWICH_BOUNDS,
                        x_scale=np.array([1e-3, 0.05, 1.0, 1e-3]), diff_step=1e-3, max_nfev=300)
    return _with_sandwich(values, sol.x)


def fit_all(values: dict, foams: dict, sandwich: list[ProbeData]) -> dict:
    """Stage 3: everything on every fitted probe (log-parameters for the backbones)."""
    from scipy.optimize import least_squares
    keys = [f"{f}_{k}" for f in ("weak", "strong") for k in FOAM_KEYS]
    lo = list(np.log(FOAM_BOUNDS[0])) * 2 + list(SANDWICH_BOUNDS[0])
    hi = list(np.log(FOAM_BOUNDS[1])) * 2 + list(SANDWICH_BOUNDS[1])
    x0 = [math.log(values[k]) for k in keys] + [values[k] for k in SANDWICH_KEYS]
    x0 = np.clip(x0, np.array(lo) + 1e-9, np.array(hi) - 1e-9)

    def unpack(x):
        v = dict(values)
        for k, val in zip(keys, np.exp(x[:10])):
            v[k] = float(val)
        return _with_sandwich(v, x[10:])

    def res(x):
        v = unpack(x)
        parts = [probe_residual(pack(_uniform(v, f)), p) for f, p in foams.items()]
        mpar = pack(v)
        parts += [probe_residual(mpar, p) for p in sandwich]
        return np.concatenate(parts)

    sol = least_squares(res, x0, bounds=(lo, hi), diff_step=1e-3, max_nfev=200)
    return unpack(sol.x)


@dataclass
class Calibration:
    """A fit: parameter values (SI), per-probe residual (RMS of the normalised errors),
    the held-out probe's residual, and the probes' provenance."""

    material: str
    resolution: int
    values: dict
    residual: dict
    held_out: dict
    runs: list
    date: str

    def tables(self) -> dict:
        """The calibration file's TOML tables (solver/macro_element.py reads them)."""
        from solver.macro_element import FORMAT
        return {"format": FORMAT, "material": self.material, "weak_side": "negative_x",
                "provenance": {"source": "vivo-bench calibrate --from-sph",
                               "date": self.date, "resolution_per_edge": self.resolution,
                               "cube_edge_m": self.runs[0]["edge_m"] if self.runs else 0.0,
                               "runs": self.runs},
                "residual": {**{k: round(v, 5) for k, v in self.residual.items()},
                             **{f"held_out_{k}": round(v, 5) for k, v in self.held_out.items()}},
                "parameters": dict(self.values)}


def calibrate(results: dict[str, ProbeResult], joint: bool = True) -> Calibration:
    """Fit every stage to the probe results (name -> ProbeResult); SI throughout."""
    material = next(iter(results.values())).material
    resolution = next(iter(results.values())).resolution
    data = {n: ProbeData.of(r) for n, r in results.items()}
    values = geometric_values(material)
    values.update(dict(zip(SANDWICH_KEYS, SANDWICH_START)))
    values["lever_y_m"] = values["lever_m"] * CAGE_ALONG_M / CAGE_ACROSS_M
    for foam in ("weak", "strong"):
        values.update(dict(zip((f"{foam}_{k}" for k in FOAM_KEYS),
                               initial_foam_guess(data[f"u_{foam}_locked"]))))
        values = fit_foam(values, foam, data[f"u_{foam}_locked"])
    sandwich = [data["sandwich_locked"], data["sandwich_free"]]
    values = fit_sandwich(values, sandwich)
    foams = {"weak": data["u_weak_locked"], "strong": data["u_strong_locked"]}
    if joint:
        values = fit_all(values, foams, sandwich)
    residual = {f"u_{f}_locked": rms(probe_residual(pack(_uniform(values, f)), p))
                for f, p in foams.items()}
    mpar = pack(values)
    residual.update({p.name: rms(probe_residual(mpar, p)) for p in sandwich})
    held = {n: rms(probe_residual(mpar, data[n])) for n in data
            if not next(s for s in PROBES if s.name == n).fitted}
    runs = [{"probe": r.name, "particles": r.particles, "wall_s": round(r.wall_s, 1),
             "max_ke_ratio": r.max_ke_ratio, "date": r.date, "edge_m": r.edge_m,
             "peak_n": r.peak_n} for r in results.values()]
    return Calibration(material, resolution, values, residual, held, runs,
                       time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
