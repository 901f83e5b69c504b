"""The hold relaxation of the chapter-3 indentation: what it is, and which force to compare.

    PYTHONPATH=. python benchmarks/indent_hold.py [--resolution 8] [--depth-mm 4]
        [--tip flat] [--variants default,no-damping,...] [--tag NAME]

Runs the Kulper staircase (2 mm increments, each ramp followed by a hold) to
--depth-mm with one change at a time, so each candidate cause of the force drop over
a hold can be seen on its own:

- default: the shipped pacing (indenter at 0.002 of the P-wave speed, particle
  damping 0.2 of critical, hold = 0.25 x ramp);
- no-damping: the mass-proportional particle damping off for the whole run;
- half-viscosity: Monaghan's alpha and beta halved;
- half-speed: the indenter at half the speed (ramp and hold twice as long);
- long-hold: holds four times as long (does the force settle, or keep falling?);
- skin-rebuild: the neighbour list rebuilt as soon as the skin bound is used up (the
  old rule), against the default's check of the fast particles: the same forces to
  round-off, and the rebuild count and wall time of each (issue 14's rebuild cost).

A drop that halves with the speed is a rate (viscous) force carried on the ramp; one
that follows the damping or the viscosity names which; one that goes on in a long
hold is the specimen still flowing (it was not in equilibrium at the end of the ramp).

Writes benchmarks/results/indent_hold_<tip>_<res>[_<tag>].csv (one row per variant
and increment, units in the header), a .png of force against time per variant and a
.json with the command, the machine's load and the wall times. The machine is shared:
wall times are as measured.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from solver.sph import drivers
from solver.sph.numerics import Numerics
from solver.sph.pacing import FIXED

OUT = Path(__file__).parent / "results"

VARIANTS = {
    "default": {},
    "no-damping": {"damping_ratio": 0.0},
    "half-viscosity": {"numerics": {"alpha": 0.5, "beta": 0.5}},
    "half-speed": {"speed_fraction": 0.5 * drivers.SPEED_FRACTION},
    "long-hold": {"hold_fraction": 4.0 * drivers.HOLD_FRACTION},
    "skin-rebuild": {"numerics": {"defer_rebuild": False}},
}


def run_variant(name: str, tip: str, resolution: int, depth_m: float) -> dict:
    spec = dict(VARIANTS[name])
    num = spec.pop("numerics", None)
    t0 = time.perf_counter()
    # the fixed pace: this study is about what that pace leaves in a hold
    r = drivers.indent(tip, resolution=resolution, max_depth=depth_m, pacing=FIXED,
                       numerics=Numerics.from_defaults(**num) if num else None, **spec)
    h = r.history.arrays()
    return {"name": name, "result": r, "wall_s": time.perf_counter() - t0,
            "time_s": h["time_s"], "force_n": h["force_n"], "depth_m": h["depth_m"],
            "ke_ratio": h["kinetic_j"] / np.maximum(h["internal_j"], 1e-300)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolution", type=int, default=8)
    ap.add_argument("--depth-mm", type=float, default=4.0)
    ap.add_argument("--tip", choices=drivers.TIPS, default="flat")
    ap.add_argument("--variants", default="default,no-damping,half-viscosity,half-speed,long-hold")
    ap.add_argument("--tag", default="")
    args = ap.parse_args(argv)
    names = [v for v in args.variants.split(",") if v]
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        ap.error(f"--variants: unknown {unknown[0]!r}; one of {', '.join(VARIANTS)}")
    steps = args.depth_mm / 2.0
    if not 2.0 <= args.depth_mm <= 10.0 or abs(steps - round(steps)) > 1e-9:
        ap.error(f"--depth-mm: {args.depth_mm} is not a multiple of 2 mm in [2, 10]")
    stem = f"indent_hold_{args.tip}_{args.resolution}" + (f"_{args.tag}" if args.tag else "")
    OUT.mkdir(exist_ok=True)
    rows, runs = [], []
    for name in names:
        run = run_variant(name, args.tip, args.resolution, args.depth_mm * 1e-3)
        runs.append(run)
        sim = run["result"].sim
        for inc in run["result"].increments:
            drop = 1.0 - inc["hold_force_n"] / inc["ramp_force_n"] if inc["ramp_force_n"] else 0.0
            rows.append({"variant": name, "depth_mm": inc["depth_mm"],
                         "ramp_force_n": inc["ramp_force_n"], "hold_force_n": inc["hold_force_n"],
                         "hold_drop_pct": 100.0 * drop,
                         "max_ke_ratio": run["result"].max_ke_ratio, "steps": sim.steps,
                         "rebuilds": sim.rebuilds, "wall_s": run["wall_s"]})
            print(json.dumps(rows[-1]), flush=True)
    units = {"variant": "-", "depth_mm": "mm", "ramp_force_n": "N", "hold_force_n": "N",
             "hold_drop_pct": "%", "max_ke_ratio": "-", "steps": "-", "rebuilds": "-",
             "wall_s": "s"}
    with open(OUT / f"{stem}.csv", "w", newline="") as fh:
        fh.write("# " + ", ".join(f"{k} [{u}]" for k, u in units.items()) + "\n")
        w = csv.DictWriter(fh, fieldnames=list(units))
        w.writeheader()
        w.writerows(rows)
    _plot(runs, OUT / f"{stem}.png", args)
    (OUT / f"{stem}.json").write_text(json.dumps({
        "command": " ".join([Path(sys.argv[0]).name] + (argv or sys.argv[1:])),
        "load_average": os.getloadavg(), "rows": rows,
        "note": "shared machine (four engineers): wall times as measured"}, indent=1))
    return 0


def _plot(runs, path, args) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=False)
    for run in runs:
        ax.plot(run["time_s"] * 1e3, run["force_n"], label=run["name"])
        ax2.plot(run["depth_m"] * 1e3, run["force_n"], label=run["name"])
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("indenter force (N)")
    ax.set_title(f"{args.tip} indent, {args.resolution} per 10 mm: ramps and holds")
    ax.legend()
    ax2.set_xlabel("indenter depth (mm)")
    ax2.set_ylabel("indenter force (N)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
