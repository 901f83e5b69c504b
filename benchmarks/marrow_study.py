"""The chapter-3 bone-marrow specimens: what the random mix is, and the spread it causes.

    PYTHONPATH=. python benchmarks/marrow_study.py [--resolutions 6,8] [--seeds 4]
        [--cases flat:0.82,sharp:0.72] [--tag NAME] [--connectivity-only]

Two parts, each a table in benchmarks/results/ (units in the header, the command on
the first line):

1. marrow_connectivity[_tag].csv (no SPH): for the study's bone shares (18 % and
   28 %) and 6-50 particles per 10 mm (50 is the study's 0.2 mm grid), over seeds, how
   the bone particles of `indentation_prism` hang together by contact (face
   neighbours) and within the SPH kernel's support (solver/sph/mixing.py).
2. marrow_indent[_tag].csv: the Kulper protocol (2 mm increments with holds, to
   10 mm) on each case (tip : marrow fraction) at each resolution for `--seeds` seeds,
   and on the all-bone prism (SB-CF-187) as the reference: loading and hold force per
   increment, the peak, the kinetic / internal energy ratio, SPH steps and wall time.
   Rows are written as each run ends, and a rerun skips the runs already in the table.
   A figure marrow_indent[_tag].png draws the loading force (mean over each ramp's
   last quarter) against depth, one line per seed, the all-bone prism for comparison, one panel per tip and resolution.

The machine is shared: wall times are as measured, the load is in the JSON.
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
from solver.sph.geometry import indentation_prism
from solver.sph.mixing import SC_SITE_THRESHOLD, connectivity
from solver.sph.numerics import Numerics

OUT = Path(__file__).parent / "results"
BONE = "SB-CF-187"
CONNECTIVITY_RESOLUTIONS = (6, 8, 12, 16, 24, 50)
CONNECTIVITY_BONE = (0.18, 0.28)

CONN_UNITS = {"bone_share_target": "-", "resolution": "per 10 mm", "seed": "-",
              "particles": "-", "dx_mm": "mm", "scale": "-", "radius_dx": "dx",
              "bone_share": "-", "largest_cluster_share": "-", "spans": "-",
              "bone_neighbours": "-"}
INDENT_UNITS = {"tip": "-", "marrow_fraction": "-", "bone_share": "-", "resolution": "per 10 mm",
                "seed": "-", "particles": "-", "depth_mm": "mm", "ramp_force_n": "N",
                "hold_force_n": "N", "peak_force_n": "N", "max_ke_ratio": "-",
                "sph_steps": "-", "wall_s": "s"}


def connectivity_rows(seeds: int) -> list[dict]:
    h2 = 2.0 * Numerics.from_defaults().h_factor        # kernel support, in dx
    rows = []
    for bone in CONNECTIVITY_BONE:
        for n in CONNECTIVITY_RESOLUTIONS:
            for seed in range(seeds if n < 50 else 1):
                m = indentation_prism(n, BONE, 1.0 - bone, seed)
                is_bone = m.particles.mat == 0
                for scale, radius in (("contact", 1.0), ("kernel", h2)):
                    c = connectivity(m.particles.x, is_bone, m.dx, radius)
                    rows.append({"bone_share_target": bone, "resolution": n, "seed": seed,
                                 "particles": int(is_bone.size), "dx_mm": m.dx * 1e3,
                                 "scale": scale, "radius_dx": radius,
                                 "bone_share": c.bone_share,
                                 "largest_cluster_share": c.largest_share,
                                 "spans": int(c.spans), "bone_neighbours": c.neighbours})
    return rows


def write_csv(path: Path, made_by: str, units: dict, rows: list[dict]) -> None:
    with path.open("w", newline="") as fh:
        fh.write(f"# made by: {made_by}\n")
        w = csv.writer(fh)
        w.writerow([f"{k} ({u})" for k, u in units.items()])
        for r in rows:
            w.writerow([r[k] for k in units])


def read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    rd = csv.reader(lines)
    head = [h.rsplit(" (", 1)[0] for h in next(rd)]
    return [dict(zip(head, r)) for r in rd]


def indent_runs(cases, resolutions, seeds):
    """(tip, marrow fraction, resolution, seed): the all-bone reference (fraction 0,
    seed 0) first at each resolution, then each case's seeds."""
    out = []
    for n in resolutions:
        for tip in sorted({t for t, _ in cases}):
            out.append((tip, 0.0, n, 0))
        for tip, f in cases:
            out += [(tip, f, n, s) for s in range(seeds)]
    return out


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tips = sorted({r["tip"] for r in rows})
    res = sorted({int(r["resolution"]) for r in rows})
    fig, axes = plt.subplots(len(res), len(tips), figsize=(5.2 * len(tips), 3.8 * len(res)),
                             squeeze=False)
    for i, n in enumerate(res):
        for j, tip in enumerate(tips):
            ax = axes[i][j]
            sel = [r for r in rows if r["tip"] == tip and int(r["resolution"]) == n]
            runs = sorted({(float(r["marrow_fraction"]), int(r["seed"])) for r in sel})
            for f, s in runs:
                pts = [r for r in sel if float(r["marrow_fraction"]) == f and int(r["seed"]) == s]
                d = [0.0] + [float(r["depth_mm"]) for r in pts]
                fl = [0.0] + [float(r["ramp_force_n"]) for r in pts]
                if f == 0.0:
                    ax.plot(d, fl, "ko-", lw=2, label="all bone (SB-CF-187)")
                else:
                    ax.plot(d, fl, "o-", lw=1, ms=3, alpha=0.8,
                            label=f"{100 * (1 - f):.0f} % bone, seed {s}")
            ax.set_xlabel("indenter depth (mm)")
            ax.set_ylabel("loading force (N)")
            ax.set_title(f"{tip} tip, {n} particles per 10 mm")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", default="6,8")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--cases", default="flat:0.82,sharp:0.72",
                    help="tip:marrow_fraction pairs (the study's 18 %% and 28 %% bone)")
    ap.add_argument("--tag", default="")
    ap.add_argument("--connectivity-only", action="store_true")
    a = ap.parse_args(argv)
    cmd = "benchmarks/marrow_study.py " + " ".join(argv if argv is not None else sys.argv[1:])
    tag = f"_{a.tag}" if a.tag else ""
    resolutions = [int(v) for v in a.resolutions.split(",")]
    cases = []
    for c in a.cases.split(","):
        tip, f = c.split(":")
        if tip not in drivers.TIPS or not 0.0 < float(f) < 1.0:
            ap.error(f"--cases: {c!r} is not tip:fraction with tip in {drivers.TIPS} and "
                     f"the marrow fraction in (0, 1)")
        cases.append((tip, float(f)))
    if a.seeds < 1:
        ap.error(f"--seeds: {a.seeds} (allowed: >= 1)")
    OUT.mkdir(exist_ok=True)
    conn = connectivity_rows(a.seeds)
    write_csv(OUT / f"marrow_connectivity{tag}.csv",
              f"{cmd} (simple-cubic site threshold {SC_SITE_THRESHOLD})", CONN_UNITS, conn)
    print(f"connectivity: {len(conn)} rows", file=sys.stderr)
    if a.connectivity_only:
        return 0
    table = OUT / f"marrow_indent{tag}.csv"
    rows = read_csv(table)
    done = {(r["tip"], float(r["marrow_fraction"]), int(r["resolution"]), int(r["seed"]))
            for r in rows}
    todo = [r for r in indent_runs(cases, resolutions, a.seeds) if r not in done]
    meta = {"command": cmd, "bone": BONE, "load_average": [], "runs": [],
            "pacing": drivers.Pacing().as_dict()}
    for k, (tip, f, n, seed) in enumerate(todo):
        t0 = time.perf_counter()
        r = drivers.indent(tip, BONE, f, seed, resolution=n)
        wall = time.perf_counter() - t0
        mats = r.sim.p.mat
        share = float(np.mean(mats == 0))
        for inc in r.increments:
            rows.append({"tip": tip, "marrow_fraction": f, "bone_share": share, "resolution": n,
                         "seed": seed, "particles": int(mats.size),
                         "depth_mm": inc["depth_mm"], "ramp_force_n": inc["ramp_force_n"],
                         "hold_force_n": inc["hold_force_n"], "peak_force_n": r.peak_force_n,
                         "max_ke_ratio": r.max_ke_ratio, "sph_steps": r.sim.steps,
                         "wall_s": wall})
        write_csv(table, cmd, INDENT_UNITS, rows)
        meta["load_average"].append(os.getloadavg()[0])
        meta["runs"].append({"tip": tip, "marrow_fraction": f, "resolution": n, "seed": seed,
                             "wall_s": wall, "peak_force_n": r.peak_force_n,
                             "min_pace_factor": r.pacing["min_factor_used"]})
        print(f"[{k + 1}/{len(todo)}] {tip} marrow {f} res {n} seed {seed}: peak "
              f"{r.peak_force_n:.0f} N, {wall:.0f} s", file=sys.stderr, flush=True)
    if rows:
        figure(rows, OUT / f"marrow_indent{tag}.png")
        (OUT / f"marrow_indent{tag}.json").write_text(json.dumps(meta, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
