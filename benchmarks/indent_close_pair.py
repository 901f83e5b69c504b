"""Close particle pairs in an indentation's first increment, and what blows them apart.

    PYTHONPATH=. python benchmarks/indent_close_pair.py TIP:RESOLUTION [--depth 1.99]
        [--marrow-fraction F --seed S] [--opt KEY=VALUE ...]
        [--fork-us T0:T1 --variant NAME[:KEY=VALUE,...] ...] [--tag NAME]

Runs `drivers.indent` (default pacing, SB-CF-187, all bone unless --marrow-fraction)
to `--depth` mm and records
at every sample the closest pair (its distance over the initial spacing dx0 and over
h_ij, its particles' ids and densities), how many particles have a neighbour closer
than dx0 / 2 and than 0.3 dx0, and how many pairs sit inside the kernel's inflection
point (q = r / h_ij < 1/2, where the Wendland C2 gradient peaks), next to the kinetic
energy, the indenter's work and force, and the time step.

With --fork-us T0:T1 the run is cut at the first sample past T0 (solver time, us), the
particles closer than 0.3 dx0 there are described (stress, density, whether they carry
an artificial stress, and each neighbour that does), and each --variant continues a deep
copy of that state to T1 with its numerics overrides (e.g. `cfl015:cfl=0.15`,
`noas:artificial_stress=0`; a bare NAME continues unchanged), reporting its largest
kinetic energy and closest pair: whether a smaller time step, or no artificial stress,
stops a burst that starts from the same state.

A run the solver stops (SimulationError) is kept with its samples and the diagnosis
(`stopped`); `max_kinetic_over_work_at_cut` is the largest kinetic energy over the
indenter's work at the last sample, the quasi-static test's ratio for a cut increment.

Writes benchmarks/results/indent_close_pair[_<tag>].json (units in every key). The
machine is shared: wall times are as measured, with the load average.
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
from solver.sph.errors import SimulationError
from solver.sph.kernel import w as kernel_w
from solver.sph.numerics import Numerics

sys.path.insert(0, str(Path(__file__).parent))
from indent_contact_burst import numerics_overrides  # noqa: E402

OUT = Path(__file__).parent / "results"


class Stop(Exception):
    """Raised by the hook: the run is cut there."""


def closest(p) -> dict:
    """The closest pair and the counts of close neighbours (see the module doc)."""
    tree = cKDTree(p.x)
    d, k = tree.query(p.x, k=2)
    r = d[:, 1] / p.dx0
    i = int(np.argmin(r))
    j = int(k[i, 1])
    hij = 0.5 * (p.h[i] + p.h[j])
    pairs = tree.query_pairs(float(p.h.max()), output_type="ndarray")
    a, b = pairs[:, 0], pairs[:, 1]
    q = np.linalg.norm(p.x[a] - p.x[b], axis=1) * 2.0 / (p.h[a] + p.h[b])
    return {"closest_over_dx0": float(r[i]), "closest_over_h": float(d[i, 1] / hij),
            "closest_pid": [int(p.pid[i]), int(p.pid[j])],
            "closest_density_kg_m3": [float(p.rho[i]), float(p.rho[j])],
            "n_nearer_than_half_dx0": int((r < 0.5).sum()), "n_nearer_than_0.3_dx0":
            int((r < 0.3).sum()), "pairs_inside_inflection": int((q < 0.5).sum())}


def principal_mpa(s) -> list:
    m = np.array([[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]])
    return (np.linalg.eigvalsh(m) / 1e6).round(4).tolist()


def describe_cluster(sim) -> list:
    """The particles closer than 0.3 dx0 to another, and their neighbours that carry an
    artificial stress, with f^4 = (W(q) / W(q_d))^4 under the initial spacing (q_d = dx0
    / h_ij) and under the current one (q_d = dx0 h / (h0 h_ij))."""
    p = sim.p
    d, _ = cKDTree(p.x).query(p.x, k=2)
    rows = []
    with_r = np.flatnonzero(sim.has_r)
    for i in np.flatnonzero(d[:, 1] / p.dx0 < 0.3):
        nb = []
        for j in with_r:
            hij = 0.5 * (p.h[i] + p.h[j])
            q = float(np.linalg.norm(p.x[i] - p.x[j]) / hij)
            if q >= 2.0 or i == j:
                continue
            qd0 = 0.5 * (p.dx0[i] + p.dx0[j]) / hij
            qd1 = 0.5 * (p.dx0[i] * p.h[i] / p.h0[i] + p.dx0[j] * p.h[j] / p.h0[j]) / hij
            nb.append({"pid": int(p.pid[j]), "q": q, "density_kg_m3": float(p.rho[j]),
                       "principal_stress_mpa": principal_mpa(p.sig[j]),
                       "f4_initial_spacing": float((kernel_w(q, 1.0) / kernel_w(qd0, 1.0)) ** 4),
                       "f4_current_spacing": float((kernel_w(q, 1.0) / kernel_w(qd1, 1.0)) ** 4)})
        rows.append({"pid": int(p.pid[i]), "position_mm": (p.x[i] * 1e3).round(4).tolist(),
                     "density_kg_m3": float(p.rho[i]), "h_mm": float(p.h[i] * 1e3),
                     "has_artificial_stress": bool(sim.has_r[i]),
                     "principal_stress_mpa": principal_mpa(p.sig[i]),
                     "neighbours_with_artificial_stress": nb})
    return rows


def run_variant(base, overrides: dict, t1: float) -> dict:
    s = copy.deepcopy(base)
    if overrides:
        s.num = s.num.with_(**overrides)
        s.dt = min(s.dt, s._wave_dt())
    steps0 = s.steps
    ke_max, r_min, err = 0.0, np.inf, None
    t0 = time.perf_counter()
    try:
        while s.t < t1:
            s.step()
            ke_max = max(ke_max, s.kinetic_j)
            if (s.steps - steps0) % 5 == 0:
                r_min = min(r_min, closest(s.p)["closest_over_dx0"])
    except Exception as e:          # a stopped run is a result here, reported
        err = f"{type(e).__name__}: {e}"[:400]
    return {"overrides": overrides, "steps": s.steps - steps0, "to_time_us": s.t * 1e6,
            "max_kinetic_j": ke_max, "closest_over_dx0_min": float(r_min),
            "indenter_work_j": s.energy_in_j, "error": err, "wall_s": time.perf_counter() - t0}


class Recorder:
    def __init__(self, stop_m: float, fork=None, variants=None):
        self.stop_m = stop_m
        self.fork = fork
        self.variants = variants or {}
        self.rows = []
        self.forked = None

    def __call__(self, sim, hist) -> None:
        row = {"time_us": sim.t * 1e6, "depth_mm": hist.depth_m[-1] * 1e3,
               "force_n": hist.force_n[-1], "kinetic_j": sim.kinetic_j,
               "indenter_work_j": sim.energy_in_j, "dt_ns": sim.dt * 1e9, "steps": sim.steps}
        row.update(closest(sim.p))
        self.rows.append(row)
        if self.fork is not None and sim.t >= self.fork[0]:
            base = copy.deepcopy(sim)
            self.forked = {"at_time_us": sim.t * 1e6, "cluster": describe_cluster(sim),
                           "variants": {name: run_variant(base, ov, self.fork[1])
                                        for name, ov in self.variants.items()}}
            raise Stop
        if hist.depth_m[-1] >= self.stop_m:
            raise Stop


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", help="TIP:RESOLUTION, e.g. flat:8")
    ap.add_argument("--depth", type=float, default=1.99, help="mm, (0, 2]: cut there")
    ap.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                    help="a numerics override for the whole run (solver/sph/defaults.toml)")
    ap.add_argument("--fork-us", default=None, metavar="T0:T1")
    ap.add_argument("--variant", action="append", default=[], metavar="NAME[:KEY=VALUE,...]")
    ap.add_argument("--marrow-fraction", type=float, default=0.0, help="in [0, 1)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tag", default="")
    a = ap.parse_args(argv)
    if not 0.0 <= a.marrow_fraction < 1.0:
        ap.error(f"--marrow-fraction: {a.marrow_fraction} (allowed: [0, 1))")
    tip, _, n = a.case.partition(":")
    if tip not in drivers.TIPS or not n.isdigit():
        ap.error(f"case {a.case!r}: TIP:RESOLUTION with TIP in {drivers.TIPS}")
    if not 0.0 < a.depth <= 2.0:
        ap.error(f"--depth: {a.depth} (allowed: (0, 2] mm)")
    opts = numerics_overrides(a.opt, ap, "--opt")
    fork = None
    if a.fork_us is not None:
        try:
            fork = tuple(float(v) * 1e-6 for v in a.fork_us.split(":"))
        except ValueError:
            fork = ()
        if len(fork) != 2 or not 0.0 <= fork[0] < fork[1]:
            ap.error(f"--fork-us: {a.fork_us!r} (allowed: T0:T1 with 0 <= T0 < T1, us)")
    variants = {}
    for v in a.variant:
        name, _, ov = v.partition(":")
        variants[name] = numerics_overrides(list(filter(None, ov.split(","))), ap, "--variant")
    rec = Recorder(a.depth * 1e-3, fork, variants)
    stopped = None
    t0 = time.perf_counter()
    try:
        drivers.indent(tip, resolution=int(n), marrow_fraction=a.marrow_fraction, seed=a.seed,
                       max_depth=2e-3, on_sample=rec,
                       snapshot_depths=[],
                       numerics=drivers.indentation_numerics(a.marrow_fraction).with_(**opts)
                       if opts else None)
    except Stop:
        pass
    except SimulationError as err:      # the run's stop is the result: kept with its samples
        stopped = str(err)
    out = {"command": "benchmarks/indent_close_pair.py " + " ".join(
               argv if argv is not None else sys.argv[1:]),
           "tip": tip, "resolution": int(n), "marrow_fraction": a.marrow_fraction,
           "seed": a.seed, "numerics_overrides": opts,
           "wall_s": time.perf_counter() - t0, "load_1min": os.getloadavg()[0],
           "max_kinetic_over_work_past_0.2mm": max(
               (r["kinetic_j"] / r["indenter_work_j"] for r in rec.rows
                if r["depth_mm"] >= 0.2 and r["indenter_work_j"] > 0), default=None),
           "max_kinetic_over_work_at_cut": (max(r["kinetic_j"] for r in rec.rows)
                                            / rec.rows[-1]["indenter_work_j"])
           if rec.rows and rec.rows[-1]["indenter_work_j"] > 0 else None,
           "stopped": stopped, "samples": rec.rows}
    if rec.forked is not None:
        out["fork"] = rec.forked
    path = OUT / f"indent_close_pair{'_' + a.tag if a.tag else ''}.json"
    path.write_text(json.dumps(out, indent=1))
    print(f"{path}: {out['wall_s']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
