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

Residuals are per probe: each quantity's error (subsidence, tilt, moment) over its
SPH value plus a quarter of its range, the drift's over 0.5 mm; RMS over the samples.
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
#: Drift normalisation (m): half a millimetre (the free SPH cage's drift is a few
#: tenths of a millimetre and noisy: its lateral contact force swings by +/-50 N).
DRIFT_SCALE_M = 5e-4
#: Errors are taken over |SPH value| + this share of the probe's range, so the
#: small-load (elastic, pre-yield) part weighs as much as the large-load part.
RELATIVE_FLOOR = 0.25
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


def _scaled(model: np.ndarray, sph: np.ndarray, least: float) -> np.ndarray:
    """Errors over |SPH| + RELATIVE_FLOOR x the probe's range (at least `least`)."""
    span = max(float(np.abs(sph).max()), least)
    return (model - sph) / (np.abs(sph) + RELATIVE_FLOOR * span)


def probe_residual(mpar: np.ndarray, probe: ProbeData) -> np.ndarray:
    """Normalised residual vector of one probe (see the module docstring)."""
    r = simulate(mpar, probe)
    if r.done < probe.force.size:
        # An element that collapses short of the probe's peak: a large residual of the
        # same length as a full one (least squares differences the vectors).
        n_parts = 1 if probe.name.startswith("u_") else 2 + (not probe.locked[0])
        return np.full(n_parts * probe.force.size, 10.0)
    parts = [_scaled(r.subsidence_m, probe.subsidence, 1e-5)]
    if probe.name.startswith("u_"):
        return parts[0]      # a uniform cube holds no moment: only its backbone counts
    if probe.locked[4]:
        parts.append(_scaled(r.wrench[:, 4], probe.my, 1e-3))
    else:
        parts.append(_scaled(r.pose[:, 4], probe.ry, 1e-3))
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


def fit_sandwich(values: dict, probes: list[ProbeData], fit_mix: bool) -> dict:
    from scipy.optimize import least_squares
    lo, hi = np.array(SANDWICH_BOUNDS[0]), np.array(SANDWICH_BOUNDS[1])
    use = np.array([True, fit_mix, True, True])
    start = np.array([values[k] for k in SANDWICH_KEYS])

    def full(x):
        y = start.copy()
        y[use] = x
        return y

    def res(x):
        mpar = pack(_with_sandwich(values, full(x)))
        return np.concatenate([probe_residual(mpar, p) for p in probes])

    sol = least_squares(res, np.clip(start[use], lo[use], hi[use]), bounds=(lo[use], hi[use]),
                        x_scale=np.array([1e-3, 0.05, 1.0, 1e-3])[use], diff_step=1e-3,
                        max_nfev=300)
    return _with_sandwich(values, full(sol.x))


def fit_all(values: dict, foams: dict, sandwich: list[ProbeData], fit_mix: bool) -> dict:
    """Stage 3: everything on every fitted probe (log-parameters for the backbones)."""
    from scipy.optimize import least_squares
    keys = [f"{f}_{k}" for f in ("weak", "strong") for k in FOAM_KEYS]
    use = np.array([True, fit_mix, True, True])
    skeys = [k for k, u in zip(SANDWICH_KEYS, use) if u]
    lo = list(np.log(FOAM_BOUNDS[0])) * 2 + list(np.array(SANDWICH_BOUNDS[0])[use])
    hi = list(np.log(FOAM_BOUNDS[1])) * 2 + list(np.array(SANDWICH_BOUNDS[1])[use])
    x0 = [math.log(values[k]) for k in keys] + [values[k] for k in skeys]
    x0 = np.clip(x0, np.array(lo) + 1e-9, np.array(hi) - 1e-9)

    def unpack(x):
        v = dict(values)
        for k, val in zip(keys, np.exp(x[:10])):
            v[k] = float(val)
        for k, val in zip(skeys, x[10:]):
            v[k] = float(val)
        return _with_sandwich(v, [v[k] for k in SANDWICH_KEYS])

    def res(x):
        v = unpack(x)
        parts = [probe_residual(pack(_uniform(v, f)), p) for f, p in foams.items()]
        mpar = pack(v)
        parts += [probe_residual(mpar, p) for p in sandwich]
        return np.concatenate(parts)

    sol = least_squares(res, x0, bounds=(lo, hi), diff_step=1e-3, max_nfev=200)
    return unpack(sol.x)


#: Probes the fit cannot do without.
REQUIRED = ("sandwich_locked", "sandwich_free")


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


class FitFailed(RuntimeError):
    """The fitted element cannot follow a probe: raised before anything is written."""


def check_reach(values: dict, results: dict[str, ProbeResult]) -> None:
    """Every probe's whole force history, at every recorded sample (denser than the
    fit's FIT_SAMPLES), must be carried by the element with `values`; a fit whose
    element collapses short of a probe's peak would otherwise show as a good residual
    on the fit's samples and as missing figures later. FitFailed names the probe and
    the force (N) the element reached."""
    mpar = pack(values)
    for name, res in results.items():
        data = ProbeData.of(res, samples=len(res.force_n))
        m = pack(_uniform(values, name.split("_")[1])) if name.startswith("u_") else mpar
        r = simulate(m, data)
        if r.done < data.force.size:
            reached = float(data.force[:r.done].max()) if r.done else 0.0
            raise FitFailed(f"the fitted element carries probe {name} only to "
                            f"{reached / 1e3:.2f} kN of its {data.force.max() / 1e3:.2f} kN "
                            f"(it collapses: the fit is not usable)")


def calibrate(results: dict[str, ProbeResult], joint: bool = True) -> Calibration:
    """Fit the element to the probe results (name -> ProbeResult); SI throughout.

    The two sandwich probes are required. With both uniform probes the backbones are
    fitted to them first and the load sharing chi is fitted; without them the sandwich
    probes alone fix the backbones (the free push loads each half with half the force,
    so its subsidence and tilt give each backbone, the locked one their sum) and chi
    stays 0 (it would only trade against the backbones)."""
    from solver.errors import SpecimenError
    for name in REQUIRED:
        if name not in results:
            raise SpecimenError("probe", name, "a cached or run SPH probe (required by the fit)",
                                "calibration")
    material = next(iter(results.values())).material
    resolution = next(iter(results.values())).resolution
    data = {n: ProbeData.of(r) for n, r in results.items()}
    foams = {f: data[f"u_{f}_locked"] for f in ("weak", "strong") if f"u_{f}_locked" in data}
    fit_mix = len(foams) == 2
    values = geometric_values(material)
    values.update(dict(zip(SANDWICH_KEYS, SANDWICH_START)))
    if not fit_mix:
        values["mix"] = 0.0
    values["lever_y_m"] = values["lever_m"] * CAGE_ALONG_M / CAGE_ACROSS_M
    guess = initial_foam_guess(data["sandwich_locked"])
    for foam, scale in (("weak", 0.7), ("strong", 1.3)):
        values.update(dict(zip((f"{foam}_{k}" for k in FOAM_KEYS),
                               [g * (scale if i in (0, 1, 2, 4) else 1.0)
                                for i, g in enumerate(guess)])))
    for foam, probe in foams.items():
        values.update(dict(zip((f"{foam}_{k}" for k in FOAM_KEYS), initial_foam_guess(probe))))
        values = fit_foam(values, foam, probe)
    sandwich = [data[n] for n in REQUIRED]
    values = fit_sandwich(values, sandwich, fit_mix)
    if joint:
        values = fit_all(values, foams, sandwich, fit_mix)
    residual = {f"u_{f}_locked": rms(probe_residual(pack(_uniform(values, f)), p))
                for f, p in foams.items()}
    mpar = pack(values)
    residual.update({p.name: rms(probe_residual(mpar, p)) for p in sandwich})
    held = {}
    for n, p in data.items():
        if n in residual:
            continue
        if n.startswith("u_"):
            f = n.split("_")[1]
            held[n] = rms(probe_residual(pack(_uniform(values, f)), p))
        else:
            held[n] = rms(probe_residual(mpar, p))
    check_reach(values, results)
    runs = [{"probe": r.name, "particles": r.particles, "wall_s": round(r.wall_s, 1),
             "max_ke_ratio": r.max_ke_ratio, "date": r.date, "edge_m": r.edge_m,
             "peak_n": r.peak_n, "fitted": r.name in residual} for r in results.values()]
    return Calibration(material, resolution, values, residual, held, runs,
                       time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"no TOML form for {v!r}")


def dumps(tables: dict) -> str:
    """TOML text of the calibration tables (scalars, tables of scalars, one array of
    tables `provenance.runs`): the few forms this file uses, no general writer."""
    lines = []
    for k, v in tables.items():
        if not isinstance(v, dict):
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in tables.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            subs = []
            for kk, vv in v.items():
                if isinstance(vv, list):
                    subs.append((kk, vv))
                else:
                    lines.append(f"{kk} = {_toml_value(vv)}")
            for kk, rows in subs:
                for row in rows:
                    lines.append(f"\n[[{k}.{kk}]]")
                    lines.extend(f"{a} = {_toml_value(b)}" for a, b in row.items())
    return "\n".join(lines) + "\n"


def write(cal: Calibration, path) -> None:
    """Write the calibration file atomically (a temporary file renamed): never half-written."""
    from pathlib import Path
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(dumps(cal.tables()))
    tmp.replace(p)


def at_forces(force, values, forces_n):
    """Values (per sample) where the loading first reaches each force (N), by linear
    interpolation on the rising branch up to the first peak."""
    f = np.asarray(force)
    top = int(np.argmax(f >= f.max() - 1e-9))
    rising = np.maximum.accumulate(f[:top + 1])
    keep = np.concatenate([[True], np.diff(rising) > 0])
    return np.interp(forces_n, rising[keep], np.asarray(values)[:top + 1][keep])


def report(cal: Calibration, results: dict[str, ProbeResult],
           forces_n=(1000.0, 2000.0, 3000.0, 4000.0)) -> dict:
    """Residual per probe and, per sandwich probe and force, subsidence (mm) and tilt
    (deg) of the SPH and of the calibrated element."""
    mpar = pack(cal.values)
    table = []
    for name, res in results.items():
        if not name.startswith("sandwich"):
            continue
        data = ProbeData.of(res, samples=len(res.force_n))
        r = simulate(mpar, data)
        f = np.asarray(forces_n)
        cols = {"sph_subsidence_mm": at_forces(data.force, data.subsidence, f) * 1e3,
                "macro_subsidence_mm": at_forces(data.force, r.subsidence_m, f) * 1e3,
                "sph_tilt_deg": np.degrees(at_forces(data.force, np.abs(data.ry), f)),
                "macro_tilt_deg": np.degrees(at_forces(data.force, np.abs(r.pose[:, 4]), f)),
                "sph_moment_nm": at_forces(data.force, data.my, f),
                "macro_moment_nm": at_forces(data.force, r.wrench[:, 4], f)}
        for i, fn in enumerate(f):
            table.append({"probe": name, "force_kn": fn / 1e3,
                          **{k: float(v[i]) for k, v in cols.items()}})
    return {"material": cal.material, "resolution": cal.resolution,
            "residual": {**cal.residual, **{f"{k} (held out)": v for k, v in cal.held_out.items()}},
            "table": table, "parameters": cal.values}
