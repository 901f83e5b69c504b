"""Issue 14's four validation cases under one momentum form (before/after the
energy-consistent form, `momentum_form = "consistent"`, solver/sph/forces.py).

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/sph_consistent_form.py \
        mass|volume|consistent CASE[,CASE...] [--indent-depth-mm 2] [--punch-per-edge 12,16] \
        [--wall-radius-factor F] [--opt KEY=VALUE] [--tag NAME]

CASE:
- confined: the 6^3 foam block in six frictionless walls against the single-element
  confined curve (tests/test_sph_confined.py: stress error at 2-30 % strain, tolerance 5 %);
- punch: the elastic flat punch's stiffness against the half-space, quarter model at
  12 and 16 per edge (tests/test_sph_punch.py: tolerance 15 %, error falling with N;
  --punch-per-edge for others);
- cage: the free cage's tilt into the weaker foam, 6 per edge, 1500 N
  (tests/test_sph_cage.py: tilt below -0.5 deg, Fz within 5 %, moment below 5 % of
  F times the half-footprint, KE/IE below 0.1), and the rotation-locked ramp's moment;
- indent: the slow flat indentation, SB-CF-187 at 8 per 10 mm, the indenter at 0.0005
  of the P-wave speed (a quarter of the default pace), the fixed pace, to
  --indent-depth-mm (2: its first increment): loading and hold force, the quasi-static
  test's largest KE over the indenter's work, and IE over the indenter's work.

Writes benchmarks/results/sph_consistent_<form>_<case>[_<tag>].json with the command,
the commit, the machine's load and the wall time.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from solver.sph import drivers  # noqa: E402
from solver.sph import walls as walls_mod  # noqa: E402
from solver.sph.numerics import MOMENTUM_FORMS, Numerics  # noqa: E402
from solver.sph.pacing import FIXED  # noqa: E402

OUT = Path(__file__).parent / "results"
#: The slow indentation's pace over the P-wave speed (a quarter of drivers.SPEED_FRACTION).
SLOW_PACE = 0.0005


def case_confined(num: Numerics, args) -> dict:
    from test_sph_confined import TARGETS, confined_errors
    errors, ke = confined_errors(num)
    return {"strain": list(TARGETS), "stress_error": errors,
            "max_abs_stress_error": max(abs(e) for e in errors), "tolerance": 0.05,
            "final_ke_ie": ke}


def case_punch(num: Numerics, args) -> dict:
    from test_sph_punch import punch_errors
    res = tuple(int(n) for n in args.punch_per_edge.split(","))
    err = punch_errors(num, res)
    return {"per_edge": list(res), "stiffness_error": err, "tolerance": 0.15,
            "converging": bool(np.all(np.diff(np.abs(err)) < 0.0))}


def _tilt_about_y_deg(body) -> float:
    R = body.rotation
    return math.degrees(math.atan2(R[0, 2], R[2, 2]))


def case_cage(num: Numerics, args) -> dict:
    kw = dict(max_force=1500.0, family="CF-Issa", resolution=6, edge=22.4e-3, samples=10,
              numerics=num)
    free = drivers.cage_force_ramp(locked=(False,) * 6, **kw)
    locked = drivers.cage_force_ramp(locked=(True, True, False, True, True, True), **kw)
    wf = np.asarray(free.history.arrays()["wrench"][-1])
    wl = np.asarray(locked.history.arrays()["wrench"][-1])
    return {"tilt_deg": _tilt_about_y_deg(free.sim.bodies[0]), "tilt_limit_deg": -0.5,
            "free_fz_n": float(wf[2]), "free_my_nm": float(wf[4]),
            "my_limit_nm": 0.05 * 1500.0 * 6e-3, "free_max_ke_ratio": free.max_ke_ratio,
            "free_sink_mm": -1e3 * float(free.sim.bodies[0].position[2]),
            "locked_my_nm": float(wl[4]),
            "locked_sink_mm": -1e3 * float(locked.sim.bodies[0].position[2]),
            "free_internal_j": free.sim.internal_j, "free_work_j": _cage_work(free),
            # the solver's own integral of the boundary power (walls and cage, per step)
            "free_energy_in_j": free.sim.energy_in_j,
            "steps": free.sim.steps + locked.sim.steps}


def _cage_work(r) -> float:
    """The load's work on the cage (J): its force integrated over its sink, from the
    samples (trapezoids; the foam's IE is to be compared with it)."""
    from solver.sph.quasi_static import indenter_work
    h = r.history.arrays()
    return float(indenter_work(h["depth_m"], h["force_n"])[-1])


def case_indent(num: Numerics, args) -> dict:
    depth = args.indent_depth_mm * 1e-3
    r = drivers.indent("flat", resolution=8, max_depth=depth, speed_fraction=SLOW_PACE,
                       pacing=FIXED, numerics=num, snapshot_depths=[])
    keep = ("depth_mm", "ramp_force_n", "hold_force_n", "max_ke_ratio", "ke_work_ratio",
            "work_j", "internal_j", "max_kinetic_j")
    inc = [{k: row.get(k) for k in keep} for row in r.increments]
    for row in inc:
        row["internal_work_ratio"] = row["internal_j"] / row["work_j"]
    h = r.history.arrays()
    # the hold's force through it (the increment's hold force is its last sample)
    t, f, d = h["time_s"], h["force_n"], h["depth_m"]
    for row in inc:
        # the hold: the samples at the increment's depth (the next ramp goes deeper)
        held = np.abs(d - row["depth_mm"] * 1e-3) <= 1e-9 * row["depth_mm"] * 1e-3
        if held.any():
            ft = f[held]
            row["hold_trace_n"] = [float(x) for x in ft[:: max(1, ft.size // 10)]]
            row["hold_mean_last_quarter_n"] = float(ft[-max(1, ft.size // 4):].mean())
    from solver.sph.quasi_static import indenter_work
    w = indenter_work(h["depth_m"], h["force_n"])
    sel = w > 0.02 * w[-1]
    return {"tip": "flat", "per_10_mm": 8, "speed_fraction": SLOW_PACE, "pacing": "fixed",
            "increments": inc, "peak_force_n": r.peak_force_n, "steps": r.sim.steps,
            # the solver's own integral of the boundary power (walls and indenter, per step)
            "energy_in_j": r.sim.energy_in_j, "internal_j": r.sim.internal_j,
            "kinetic_j": r.sim.kinetic_j,
            "ie_over_work_range": [float((h["internal_j"][sel] / w[sel]).min()),
                                   float((h["internal_j"][sel] / w[sel]).max())]}


CASES = {"confined": case_confined, "punch": case_punch, "cage": case_cage,
         "indent": case_indent}


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                              capture_output=True, text=True).stdout.strip()
    except OSError:
        return "?"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("form", choices=MOMENTUM_FORMS)
    ap.add_argument("cases")
    ap.add_argument("--indent-depth-mm", type=float, default=2.0)
    ap.add_argument("--tag", default="")
    ap.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                    help="a solver numerics override (defaults.toml key), repeatable")
    ap.add_argument("--punch-per-edge", default="12,16",
                    help="the punch case's resolutions (the test's: 12,16)")
    ap.add_argument("--wall-radius-factor", type=float, default=None,
                    help="the consistent form's wall penalty radius over the contact radius "
                         "(solver/sph/walls.py CONSISTENT_RADIUS_FACTOR; an ablation)")
    args = ap.parse_args(argv)
    if args.wall_radius_factor is not None:
        if not 0.0 < args.wall_radius_factor <= 1.0:
            ap.error(f"--wall-radius-factor {args.wall_radius_factor}: must be in (0, 1]")
        walls_mod.CONSISTENT_RADIUS_FACTOR = args.wall_radius_factor
    names = [c for c in args.cases.split(",") if c]
    bad = [c for c in names if c not in CASES]
    if bad:
        ap.error(f"unknown case {bad[0]!r}: one of {', '.join(CASES)}")
    opts = {}
    for item in args.opt:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--opt {item!r}: KEY=VALUE")
        opts[key] = json.loads(value) if value not in ("true", "false") else value == "true"
    num = Numerics.from_defaults(momentum_form=args.form, **opts)
    OUT.mkdir(exist_ok=True)
    for name in names:
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        res = CASES[name](num, args)
        res.update({"case": name, "momentum_form": args.form, "numerics_overrides": opts,
                    "wall_radius_factor": walls_mod.CONSISTENT_RADIUS_FACTOR,
                    "wall_s": time.perf_counter() - t0,
                    "load_start": load0, "load_end": os.getloadavg()[0], "commit": _commit(),
                    "threads": os.environ.get("NUMBA_NUM_THREADS", "default"),
                    "command": "python benchmarks/sph_consistent_form.py " + " ".join(
                        argv if argv is not None else sys.argv[1:])})
        tag = f"_{args.tag}" if args.tag else ""
        path = OUT / f"sph_consistent_{args.form}_{name}{tag}.json"
        path.write_text(json.dumps(res, indent=1, default=float) + "\n")
        print(json.dumps(res, default=float), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
