"""What grows in the sharp tip's first increment on the bone-marrow mix.

    PYTHONPATH=. python benchmarks/indent_marrow_growth.py [--tip sharp] [--resolution 6]
        [--marrow-fraction 0.72] [--seed 2] [--depth 2] [--fork-mm D --fork-us T]
        [--variant NAME[:KEY=VALUE,...] ...] [--tag NAME]

Runs `drivers.indent` (its defaults: volume momentum form for a mix, energy pacing) to
`--depth` mm (the first increment at most) and at every sample records where the
kinetic energy sits: its split between bone (material 0) and marrow (1), between the
particles touching the indenter (signed distance below the contact radius) and the rest,
and the TOP particles carrying the most, each with its material, initial and current
position (radius from the indenter's axis, depth below the top face), distance to the
indenter over its contact radius, speed, density over its reference, pressure, von
Mises and largest principal stress, whether it carries an artificial stress, and its
nearest neighbour (q = r / h_ij, material, and the cosine between their velocities:
-1 is a pair swinging against each other, +1 a pair carried together).

With --fork-mm D the run is cut at the first sample past D mm and each --variant
continues a deep copy of that state for --fork-us of solver time, the indenter moving
on at the pace it had there (`frozen`: held still) with numerics overrides
(solver/sph/defaults.toml keys; `momentum_form=mass`, `kernel_correction=0`,
`artificial_stress=0`, `cfl=0.15`; a bare NAME continues unchanged), recording the
kinetic energy every --fork-us / 20 and its growth rate (ln KE per ms of solver time,
fitted over the second half): a mode that grows at the same rate per unit time at half
the Courant number is not a time-step instability; one that grows with the indenter
held is not fed by the indenter.

A run the solver stops (SimulationError) is kept with its samples and the diagnosis.
Writes benchmarks/results/indent_marrow_growth[_<tag>].json (SI or the unit in each key).
The machine is shared: wall times are as measured, with the load average.
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from solver.sph import drivers
from solver.sph.contact import particle_radius
from solver.sph.errors import SimulationError
from solver.sph.geometry import indentation_prism

sys.path.insert(0, str(Path(__file__).parent))
from indent_contact_burst import body_distance  # noqa: E402

OUT = Path(__file__).parent / "results"
TOP = 8
BONE, MARROW = 0, 1


class Stop(Exception):
    """Raised by the hook: the run is cut there."""


def stress_figures(s: np.ndarray) -> tuple:
    """Pressure, von Mises and largest principal stress (MPa; tension positive) of
    Voigt stresses s (n, 6: xx, yy, zz, xy, yz, zx)."""
    p = -(s[:, 0] + s[:, 1] + s[:, 2]) / 3.0
    dev = s[:, :3] + p[:, None]
    vm = np.sqrt(1.5 * (np.sum(dev ** 2, axis=1) + 2.0 * np.sum(s[:, 3:] ** 2, axis=1)))
    m = np.zeros((s.shape[0], 3, 3))
    m[:, 0, 0], m[:, 1, 1], m[:, 2, 2] = s[:, 0], s[:, 1], s[:, 2]
    m[:, 0, 1] = m[:, 1, 0] = s[:, 3]
    m[:, 1, 2] = m[:, 2, 1] = s[:, 4]
    m[:, 0, 2] = m[:, 2, 0] = s[:, 5]
    return p / 1e6, vm / 1e6, np.linalg.eigvalsh(m)[:, 2] / 1e6


def where_ke(sim, x0: np.ndarray, top_z: float) -> dict:
    """One sample's account of the kinetic energy (see the module doc)."""
    p = sim.p
    body = sim.bodies[0]
    ke = 0.5 * p.mass * np.sum(p.v ** 2, axis=1)
    total = float(ke.sum())
    phi = body_distance(body, p.x)
    rad = np.array([particle_radius(d) for d in p.dx0])
    touch = phi < rad
    tree = cKDTree(p.x)
    d, k = tree.query(p.x, k=2)
    nb = k[:, 1]
    q = d[:, 1] * 2.0 / (p.h + p.h[nb])
    top = np.argsort(ke)[::-1][:TOP]
    pr, vm, s1 = stress_figures(p.sig[top])
    rows = []
    for n, i in enumerate(top):
        j = nb[i]
        vi, vj = p.v[i], p.v[j]
        cos = float(vi @ vj / (np.linalg.norm(vi) * np.linalg.norm(vj) + 1e-300))
        rows.append({
            "pid": int(p.pid[i]), "material": int(p.mat[i]),
            "ke_share": float(ke[i] / total) if total > 0 else 0.0,
            "initial_position_mm": (x0[p.pid[i]] * 1e3).round(3).tolist(),
            "radius_from_axis_mm": float(np.hypot(p.x[i, 0], p.x[i, 1]) * 1e3),
            "depth_below_top_mm": float((top_z - p.x[i, 2]) * 1e3),
            "distance_over_contact_radius": float(phi[i] / rad[i]),
            "speed_m_per_s": float(np.linalg.norm(vi)),
            "density_ratio": float(p.rho[i] / p.rho0[i]),
            "pressure_mpa": float(pr[n]), "von_mises_mpa": float(vm[n]),
            "max_principal_mpa": float(s1[n]),
            "artificial_stress": bool(sim.has_r[i]),
            "nearest": {"pid": int(p.pid[j]), "material": int(p.mat[j]), "q": float(q[i]),
                        "velocity_cosine": cos}})
    mat = p.mat
    return {"kinetic_j": total, "internal_j": sim.internal_j,
            "indenter_work_j": sim.energy_in_j,
            "ke_marrow_share": float(ke[mat == MARROW].sum() / total) if total > 0 else 0.0,
            "ke_touching_share": float(ke[touch].sum() / total) if total > 0 else 0.0,
            "touching": int(touch.sum()), "touching_marrow": int((touch & (mat == MARROW)).sum()),
            "top_ke_share": float(ke[top].sum() / total) if total > 0 else 0.0,
            "min_q": float(q.min()), "marrow_in_tension":
            int((stress_figures(p.sig[mat == MARROW])[2] > 0.0).sum()),
            "top": rows}


def growth_rate(t_s: np.ndarray, ke: np.ndarray) -> float | None:
    """ln(KE) per ms of solver time, least squares over the second half of the points."""
    h = len(t_s) // 2
    t, e = t_s[h:], ke[h:]
    ok = e > 0
    if ok.sum() < 3:
        return None
    return float(np.polyfit(t[ok] * 1e3, np.log(e[ok]), 1)[0])


def run_variant(base, name: str, overrides: dict, rate_m_s: float, span_s: float) -> dict:
    """Continue a deep copy of `base` for span_s with the indenter moving on at rate_m_s
    (0 for `frozen`) and the numerics overrides (see the module doc)."""
    s = copy.deepcopy(base)
    if overrides:
        s.num = s.num.with_(**overrides)
        s.dt = min(s.dt, s._wave_dt())
    body = s.bodies[0]
    t0, x0, rot = s.t, np.array(body.position, dtype=float), np.array(body.rotation)
    rate = 0.0 if name == "frozen" else rate_m_s
    body.path = lambda t: (x0 + np.array([0.0, 0.0, -rate * (t - t0)]), rot)
    steps0, t_end = s.steps, t0 + span_s
    ts, kes, err = [0.0], [s.kinetic_j], None
    wall = time.perf_counter()
    try:
        while s.t < t_end:
            s.step()
            if s.t - t0 >= len(ts) * span_s / 20:
                ts.append(s.t - t0)
                kes.append(s.kinetic_j)
    except SimulationError as e:       # a stop is a result here: reported
        err = str(e)[:400]
    return {"overrides": overrides, "indenter_rate_m_per_s": rate, "steps": s.steps - steps0,
            "time_us": [t * 1e6 for t in ts], "kinetic_j": kes,
            "growth_per_ms": growth_rate(np.array(ts), np.array(kes)),
            "stopped": err, "wall_s": time.perf_counter() - wall}


class Recorder:
    def __init__(self, x0, top_z, stop_m, fork_m=None, variants=None, span_s=0.0):
        self.x0, self.top_z, self.stop_m = x0, top_z, stop_m
        self.fork_m, self.variants, self.span_s = fork_m, variants or {}, span_s
        self.rows, self.forked = [], None

    def __call__(self, sim, hist) -> None:
        row = {"time_us": sim.t * 1e6, "depth_mm": hist.depth_m[-1] * 1e3,
               "force_n": hist.force_n[-1], "steps": sim.steps, "dt_ns": sim.dt * 1e9}
        row.update(where_ke(sim, self.x0, self.top_z))
        self.rows.append(row)
        if self.fork_m is not None and hist.depth_m[-1] >= self.fork_m and len(hist.depth_m) > 1:
            rate = ((hist.depth_m[-1] - hist.depth_m[-2])
                    / (hist.time_s[-1] - hist.time_s[-2]))
            base = copy.deepcopy(sim)
            self.forked = {"at_time_us": sim.t * 1e6, "at_depth_mm": hist.depth_m[-1] * 1e3,
                           "indenter_rate_m_per_s": rate,
                           "variants": {n: run_variant(base, n, ov, rate, self.span_s)
                                        for n, ov in self.variants.items()}}
            raise Stop
        if hist.depth_m[-1] >= self.stop_m:
            raise Stop


def parse_variant(text: str, ap) -> tuple:
    name, _, ov = text.partition(":")
    out = {}
    for item in filter(None, ov.split(",")):
        key, _, val = item.partition("=")
        if key == "momentum_form":
            out[key] = val
        elif key == "kernel_correction":
            out[key] = val not in ("0", "false", "False")
        else:
            try:
                out[key] = float(val)
            except ValueError:
                ap.error(f"--variant: {text!r}: {key} needs a number, got {val!r}")
    return name, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tip", default="sharp", choices=drivers.TIPS)
    ap.add_argument("--resolution", type=int, default=6)
    ap.add_argument("--marrow-fraction", type=float, default=0.72)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--depth", type=float, default=2.0, help="mm, (0, 2]: cut there")
    ap.add_argument("--fork-mm", type=float, default=None)
    ap.add_argument("--fork-us", type=float, default=300.0)
    ap.add_argument("--variant", action="append", default=[])
    ap.add_argument("--tag", default="")
    a = ap.parse_args(argv)
    if not 0.0 <= a.marrow_fraction < 1.0:
        ap.error(f"--marrow-fraction: {a.marrow_fraction} (allowed: [0, 1))")
    if not 0.0 < a.depth <= 2.0:
        ap.error(f"--depth: {a.depth} (allowed: (0, 2] mm)")
    if a.fork_mm is not None and not (0.0 < a.fork_mm < a.depth and a.fork_us > 0.0):
        ap.error(f"--fork-mm: {a.fork_mm} (allowed: (0, --depth) mm, with --fork-us > 0)")
    variants = dict(parse_variant(v, ap) for v in a.variant)
    model = indentation_prism(a.resolution, "SB-CF-187", a.marrow_fraction, a.seed)
    x0 = model.particles.x.copy()
    rec = Recorder(x0, float(model.hi[2]), a.depth * 1e-3 * (1 - 1e-9),
                   None if a.fork_mm is None else a.fork_mm * 1e-3, variants, a.fork_us * 1e-6)
    stopped = None
    t0 = time.perf_counter()
    try:
        drivers.indent(a.tip, resolution=a.resolution, marrow_fraction=a.marrow_fraction,
                       seed=a.seed, max_depth=2e-3, on_sample=rec, snapshot_depths=[])
    except Stop:
        pass
    except SimulationError as err:
        stopped = str(err)
    out = {"command": "benchmarks/indent_marrow_growth.py " + " ".join(
               argv if argv is not None else sys.argv[1:]),
           "tip": a.tip, "resolution": a.resolution, "marrow_fraction": a.marrow_fraction,
           "seed": a.seed, "materials": {"0": "SB-CF-187 bone", "1": "marrow"},
           "wall_s": time.perf_counter() - t0, "load_1min": os.getloadavg()[0],
           "stopped": stopped, "samples": rec.rows}
    if rec.forked is not None:
        out["fork"] = rec.forked
    path = OUT / f"indent_marrow_growth{'_' + a.tag if a.tag else ''}.json"
    path.write_text(json.dumps(out, indent=1))
    print(f"{path}: {out['wall_s']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
