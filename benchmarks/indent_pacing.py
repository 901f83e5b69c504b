"""The chapter-3 staircase under the fixed pace and under the energy pacing, side by side.

    PYTHONPATH=. python benchmarks/indent_pacing.py CASE [CASE ...] [--tag NAME]
        [--ke-target 0.03] [--fields]

CASE is tip:resolution:marrow_fraction:seed:pacing, e.g. flat:8:0:0:energy or
sharp:12:0:0:fixed (pacing fixed | energy). Each run goes through
`solver.sph.drivers.indent` as `vivo-bench indent` does (marrow mixes under the
volume momentum form). Per increment it records the loading and hold forces, the
largest kinetic / internal energy ratio and the ramp's duration; per run the peak, the
smallest pace factor, SPH steps and wall time.

Writes benchmarks/results/indent_pacing[_<tag>].csv (one row per run and increment,
units in the header's comment line) and .json (the command, the machine's load after
each run, each run's pace history), rewritten after every run so a long queue keeps
what it finished. With --fields also indent_pacing[_<tag>]_<case>.png, the density and
plastic-strain sections at 0, 6 and 10 mm. The machine is shared: wall times are as
measured, with the load average next to them.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.results_csv import write_rows
from solver.sph import drivers, output
from solver.sph.pacing import FIXED, PACINGS, Pacing

OUT = Path(__file__).parent / "results"
UNITS = ("tip -, resolution per 10 mm, marrow_fraction -, seed -, pacing -, ke_target -, "
         "depth mm, ramp_force N, hold_force N, increment_ke_work_ratio -, increment_max_ke_ratio -, "
         "increment_mean_ke_ratio -, "
         "ramp_s s, "
         "peak_force N, max_ke_ratio -, min_pace_factor -, sph_steps -, wall s, load_1min -")


def parse_case(text: str) -> tuple:
    parts = text.split(":")
    try:
        tip, res, frac, seed, pacing = parts
        res, frac, seed = int(res), float(frac), int(seed)
    except ValueError:
        raise SystemExit(f"indent_pacing.py: CASE {text!r} is not "
                         f"tip:resolution:marrow_fraction:seed:pacing") from None
    if tip not in drivers.TIPS or pacing not in PACINGS or res < 1 or not 0.0 <= frac < 1.0:
        raise SystemExit(f"indent_pacing.py: CASE {text!r}: tip in {drivers.TIPS}, resolution "
                         f">= 1, marrow fraction in [0, 1), pacing in {PACINGS}")
    return tip, res, frac, seed, pacing


def increment_rows(r, base: dict, wall: float, load: float) -> list[dict]:
    """One table row per increment of an indentation result `r` (drivers.RunResult):
    `base`'s columns, then the increment's forces (N), its quasi-static figures (-:
    solver/sph/quasi_static.py, and the sample KE/IE), and the run's."""
    return [{**base, "depth_mm": inc["depth_mm"], "ramp_force_n": inc["ramp_force_n"],
             "hold_force_n": inc["hold_force_n"],
             "increment_ke_work_ratio": inc.get("ke_work_ratio", ""),
             "increment_max_ke_ratio": inc.get("max_ke_ratio", ""),
             "increment_mean_ke_ratio": inc.get("mean_ke_ratio", ""),
             "ramp_s": inc["ramp_s"], "peak_force_n": r.peak_force_n,
             "max_ke_ratio": r.max_ke_ratio, "min_pace_factor": r.pacing["min_factor_used"],
             "sph_steps": r.sim.steps, "wall_s": wall, "load_1min": load}
            for inc in r.increments]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("cases", nargs="+", metavar="CASE")
    ap.add_argument("--tag", default="")
    ap.add_argument("--ke-target", type=float, default=Pacing().ke_target)
    ap.add_argument("--fields", action="store_true")
    a = ap.parse_args(argv)
    cases = [parse_case(c) for c in a.cases]
    energy = Pacing(ke_target=a.ke_target)
    stem = "indent_pacing" + (f"_{a.tag}" if a.tag else "")
    cmd = "benchmarks/indent_pacing.py " + " ".join(argv if argv is not None else sys.argv[1:])
    OUT.mkdir(exist_ok=True)
    rows, runs = [], []
    for tip, res, frac, seed, mode in cases:
        pacing = energy if mode == "energy" else FIXED
        t0 = time.perf_counter()
        r = drivers.indent(tip, "SB-CF-187", frac, seed, resolution=res, pacing=pacing)
        wall = time.perf_counter() - t0
        load = os.getloadavg()[0]
        name = f"{tip}_{res}_{frac:g}_{seed}_{mode}"
        base = {"tip": tip, "resolution": res, "marrow_fraction": frac, "seed": seed,
                "pacing": mode, "ke_target": pacing.ke_target if mode == "energy" else ""}
        rows += increment_rows(r, base, wall, load)
        runs.append({**base, "name": name, "momentum_form": r.sim.num.momentum_form,
                     "peak_force_n": r.peak_force_n, "max_ke_ratio": r.max_ke_ratio,
                     "sph_steps": r.sim.steps, "wall_s": wall, "load_1min_after": load,
                     "particles": r.sim.p.n, "increments": r.increments,
                     "pacing": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                                for k, v in r.pacing.items()}})
        write_rows(OUT / f"{stem}.csv", f"{cmd}; units: {UNITS}", rows)
        (OUT / f"{stem}.json").write_text(json.dumps({"command": cmd, "runs": runs}, indent=1))
        if a.fields:
            output.plot_depth_sections(
                r.snapshots, OUT / f"{stem}_{name}.png",
                title=f"{tip} tip, {res} per 10 mm, marrow {frac:g}, {mode} pacing")
        print(f"{name}: peak {r.peak_force_n:.1f} N, max KE/IE {r.max_ke_ratio:.3g}, "
              f"min factor {r.pacing['min_factor_used']:.3g}, {r.sim.steps} steps, {wall:.0f} s "
              f"(load {load:.1f})", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
