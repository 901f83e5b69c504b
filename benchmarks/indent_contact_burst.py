"""Where the kinetic energy of an indentation's first increment sits, sample by sample.

    PYTHONPATH=. python benchmarks/indent_contact_burst.py TIP:RESOLUTION [...]
        [--depth 2] [--tag NAME] [--trace-ms T0:T1] [--opt KEY=VALUE ...]

Runs `drivers.indent` (the default energy pacing, all-bone SB-CF-187) to `--depth` mm
(one increment by default: the run is the full run's first increment to the bit,
since the pace depends on the samples so far only) and at every sample records the
kinetic energy KE, the internal energy IE, the indenter's work W (sim.energy_in_j), the
force, the number of particles touching the indenter (signed distance below the
contact radius) and how many of them touch it for the first time, and the KE carried
by the five particles with the most: their initial lattice position, their signed
distance to the indenter and their velocity. A one-sample KE/IE spike is then either
a set of particles that met the indenter at that sample (a lattice ring under a cone
or a punch edge) or something else.

With --trace-ms T0:T1 (solver time, ms) the run is stepped one step at a time from the
first sample past T0 to T1 and each step logs the time step, the kinetic energy and the
five particles with the most: speed, position, density and smoothing length, and their
largest mutual distance (a cluster of particles closing up shows there); the run is
cut at T1.

Writes benchmarks/results/indent_contact_burst[_<tag>].json (units in every key).
The machine is shared: wall times are as measured, with the load average.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from solver.sph import drivers
from solver.sph.contact import particle_radius
from solver.sph.numerics import Numerics
from solver.sph.shapes import shape_sdf

OUT = Path(__file__).parent / "results"
TOP = 5


def body_distance(body, x: np.ndarray) -> np.ndarray:
    """Signed distance (m) of points x (n, 3; world frame) to the rigid body's surface."""
    d = (x - body.position) @ body.rotation         # body frame: p = R^T d
    return np.array([shape_sdf(body.shape, body.par, *p)[0] for p in d])


class Stop(Exception):
    """Raised by the hook at the asked depth: the run is cut there."""


class Recorder:
    """The on_sample hook of `drivers.indent`: one row per sample (see the module doc),
    cutting the run (Stop) once the indenter is `stop_m` deep."""

    def __init__(self, x0: np.ndarray, stop_m: float, trace_s=None):
        self.x0 = x0                                # initial positions, original order (m)
        self.stop_m = stop_m
        self.trace_s = trace_s                      # (t0, t1) solver time (s) or None
        self.trace = []
        self.steps = 0
        self.rows = []
        self.touched = np.zeros(x0.shape[0], dtype=bool)

    def __call__(self, sim, hist) -> None:
        p = sim.p
        body = sim.bodies[0]
        ke = 0.5 * p.mass * np.sum(p.v ** 2, axis=1)
        phi = body_distance(body, p.x)
        r = np.array([particle_radius(d) for d in p.dx0])
        touch = np.zeros_like(self.touched)
        touch[p.pid] = phi < r
        new = touch & ~self.touched
        self.touched |= touch
        top = np.argsort(ke)[::-1][:TOP]
        total = float(ke.sum())
        self.rows.append({
            "time_ms": sim.t * 1e3, "depth_mm": hist.depth_m[-1] * 1e3,
            "force_n": hist.force_n[-1], "kinetic_j": sim.kinetic_j,
            "internal_j": sim.internal_j, "indenter_work_j": sim.energy_in_j,
            "ke_ratio": sim.kinetic_j / sim.internal_j if sim.internal_j > 0 else None,
            "touching": int(touch.sum()), "touching_first_time": int(new.sum()),
            "top_ke_share": float(ke[top].sum() / total) if total > 0 else 0.0,
            "top": [{"pid": int(p.pid[i]), "ke_share": float(ke[i] / total) if total > 0 else 0.0,
                     "initial_position_mm": (self.x0[p.pid[i]] * 1e3).round(4).tolist(),
                     "signed_distance_over_radius": float(phi[i] / r[i]),
                     "velocity_m_per_s": p.v[i].round(6).tolist()} for i in top]})
        self.steps = sim.steps
        if self.trace_s is not None and sim.t >= self.trace_s[0]:
            self.step_through(sim)
        if hist.depth_m[-1] >= self.stop_m:
            raise Stop

    def step_through(self, sim) -> None:
        """Step to trace_s[1] one step at a time, logging each (see the module doc)."""
        p = sim.p
        while sim.t < self.trace_s[1]:
            sim.step()
            ke = 0.5 * p.mass * np.sum(p.v ** 2, axis=1)
            top = np.argsort(ke)[::-1][:TOP]
            xt = p.x[top]
            spread = float(np.max(np.linalg.norm(xt[:, None] - xt[None], axis=2)))
            self.trace.append({
                "time_us": sim.t * 1e6, "dt_ns": sim.dt * 1e9, "kinetic_j": float(ke.sum()),
                "top_pid": p.pid[top].tolist(),
                "top_speed_m_per_s": np.linalg.norm(p.v[top], axis=1).round(4).tolist(),
                "top_position_mm": (xt * 1e3).round(4).tolist(),
                "top_density_kg_m3": p.rho[top].round(2).tolist(),
                "top_h_mm": (p.h[top] * 1e3).round(4).tolist(),
                "top_spread_mm": spread * 1e3})
        raise Stop


def run(tip: str, resolution: int, depth_mm: float, trace_ms=None, opts=None) -> dict:
    from solver.sph.geometry import indentation_prism
    x0 = indentation_prism(resolution, "SB-CF-187").particles.x.copy()
    stop = depth_mm * 1e-3
    rec = Recorder(x0, stop * (1.0 - 1e-9) if stop < 2e-3 else np.inf,
                   None if trace_ms is None else (trace_ms[0] * 1e-3, trace_ms[1] * 1e-3))
    t0 = time.perf_counter()
    out = {"tip": tip, "resolution": resolution, "depth_mm": depth_mm,
           "particles": int(x0.shape[0]), "dx_mm": 10.0 / resolution,
           "numerics_overrides": opts or {}}
    try:
        # whole increments run through (their hold included); a depth short of the
        # first increment's 2 mm is cut by the hook
        r = drivers.indent(tip, resolution=resolution,
                           max_depth=max(2e-3, 2e-3 * round(stop / 2e-3)),
                           on_sample=rec, snapshot_depths=[],
                           numerics=Numerics.from_defaults(**opts) if opts else None)
        out.update({"min_pace_factor": r.pacing["min_factor_used"], "increments": r.increments})
    except Stop:
        out["cut_at_depth_mm"] = rec.rows[-1]["depth_mm"]
    out.update({"sph_steps": rec.steps, "wall_s": time.perf_counter() - t0,
                "load_1min": os.getloadavg()[0], "samples": rec.rows})
    if trace_ms is not None:
        out.update({"trace_ms": list(trace_ms), "trace": rec.trace})
    return out


def numerics_overrides(items, ap, flag: str) -> dict:
    """KEY=VALUE solver numerics overrides (solver/sph/defaults.toml) as a dict, each
    checked by Numerics; a bad one is `ap.error` naming `flag` and the item."""
    opts = {}
    for o in items:
        key, _, val = o.partition("=")
        try:
            opts[key] = float(val)
            Numerics.from_defaults(**opts)
        except (ValueError, TypeError) as err:
            ap.error(f"{flag}: {o!r}: {err}")
    return opts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="+", help="TIP:RESOLUTION, e.g. sharp:12 flat:8")
    ap.add_argument("--depth", type=float, default=2.0, help="mm, (0, 10]")
    ap.add_argument("--tag", default="")
    ap.add_argument("--trace-ms", default=None, metavar="T0:T1",
                    help="step one step at a time between these solver times (ms)")
    ap.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                    help="a solver numerics override (solver/sph/defaults.toml), e.g. cfl=0.15")
    a = ap.parse_args(argv)
    opts = numerics_overrides(a.opt, ap, "--opt")
    trace = None
    if a.trace_ms is not None:
        try:
            trace = tuple(float(v) for v in a.trace_ms.split(":"))
        except ValueError:
            trace = ()
        if len(trace) != 2 or not 0.0 <= trace[0] < trace[1]:
            ap.error(f"--trace-ms: {a.trace_ms!r} (allowed: T0:T1 with 0 <= T0 < T1, ms)")
    if not 0.0 < a.depth <= 10.0:
        ap.error(f"--depth: {a.depth} (allowed: (0, 10] mm)")
    cases = []
    for c in a.cases:
        tip, _, n = c.partition(":")
        if tip not in drivers.TIPS or not n.isdigit():
            ap.error(f"case {c!r}: TIP:RESOLUTION with TIP in {drivers.TIPS}")
        cases.append((tip, int(n)))
    cmd = "benchmarks/indent_contact_burst.py " + " ".join(argv if argv is not None else sys.argv[1:])
    out = {"command": cmd, "runs": []}
    path = OUT / f"indent_contact_burst{'_' + a.tag if a.tag else ''}.json"
    for tip, n in cases:
        out["runs"].append(run(tip, n, a.depth, trace, opts))
        path.write_text(json.dumps(out, indent=1))
        print(f"{tip} {n}: {out['runs'][-1]['wall_s']:.0f} s", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
