"""The chapter-3 bone-marrow specimens: what the random mix is, and the spread it causes.

    PYTHONPATH=. python benchmarks/marrow_study.py [--resolutions 6,8] [--seeds 4]
        [--cases flat:0.82,sharp:0.72] [--tag NAME] [--connectivity-only] [--no-reference] [--summary-only]

Two parts, each a table in benchmarks/results/ (units in the header, the command on
the first line):

1. marrow_connectivity[_tag].csv (no SPH): for the study's bone shares (18 % and
   28 %) and 6-50 particles per 10 mm (50 is the study's 0.2 mm grid), over seeds, how
   the bone particles of `indentation_prism` hang together by contact (face
   neighbours) and within the SPH kernel's support (solver/sph/mixing.py).
2. marrow_indent[_tag].csv: the Kulper protocol (2 mm increments with holds, to
   10 mm) on each case (tip : marrow fraction) at each resolution for `--seeds` seeds,
   and on the all-bone prism (SB-CF-187) as the reference: loading and hold force per
   increment, the peak, the quasi-static test's figure per increment (largest KE over
   the indenter's work at the increment's end, solver/sph/quasi_static.py), the sample
   kinetic / internal energy ratios, the slowest pace, SPH steps and wall time. The
   runs go seed by seed, every case per seed, the all-bone references last (none with
   --no-reference). Rows are written as each run ends, and a rerun skips the runs
   already in the table. A run the solver stops (SimulationError) is listed under
   `failed` in marrow_indent[_tag].json with its diagnosis and depth reached, and the
   study goes on (a rerun does not retry it). Each run's histories (time, depth, force, kinetic and internal
   energy, pace) and its particles' positions and materials at 0, 6 and 10 mm go to
   marrow_runs[_tag]/TIP_FRACTION_RES_sSEED.json (SI, unit in each key), so a test or
   a contact check can be made afterwards (benchmarks/marrow_contact.py).
   marrow_indent[_tag]_spread.csv: per case and increment the loading and hold
   force's median, min and max over the seeds, and the peak's.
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

from benchmarks.indent_pacing import increment_rows
from benchmarks.results_csv import write_rows
from solver.sph import drivers
from solver.sph.errors import SimulationError
from solver.sph.geometry import indentation_prism
from solver.sph.mixing import SC_SITE_THRESHOLD, connectivity
from solver.sph.numerics import Numerics
from solver.sph.quasi_static import increment_energy, indenter_work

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
                "hold_force_n": "N", "increment_ke_work_ratio": "-", "increment_max_ke_ratio": "-",
                "increment_mean_ke_ratio": "-", "ramp_s": "s", "peak_force_n": "N",
                "max_ke_ratio": "-", "min_pace_factor": "-", "sph_steps": "-", "wall_s": "s",
                "load_1min": "-"}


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
    """benchmarks/results_csv.py's table: the units in the made-by line, plain column names."""
    unit_text = ", ".join(f"{k} {u}" for k, u in units.items())
    write_rows(path, f"{made_by}; units: {unit_text}",
               [{k: r.get(k, "") for k in units} for r in rows])


def read_csv(path: Path) -> list[dict]:
    """The rows of a table written by write_csv (or by the older writer, whose header
    carried the units as "name (unit)"), as strings."""
    if not path.exists():
        return []
    with path.open() as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    rd = csv.reader(lines)
    head = [h.rsplit(" (", 1)[0] for h in next(rd)]
    return [dict(zip(head, r)) for r in rd]


def indent_runs(cases, resolutions, seeds, reference=True):
    """(tip, marrow fraction, resolution, seed): at each resolution seed by seed, every
    case per seed, then (with `reference`) the all-bone prism (fraction 0, seed 0) under
    each tip: the study's runs first and the cases side by side, so a queue cut short by
    the clock has every case at as many seeds as it could."""
    out = []
    for n in resolutions:
        out += [(tip, f, n, s) for s in range(seeds) for tip, f in cases]
    if reference:
        out += [(tip, 0.0, n, 0) for n in resolutions for tip in sorted({t for t, _ in cases})]
    return out


def run_record(r, tip: str, f: float, n: int, seed: int, wall: float) -> dict:
    """One run's sampled history and its 10 mm field snapshot (positions, material), SI
    with the unit in each key, so a quasi-static test or a contact check can be
    evaluated afterwards without rerunning."""
    h = r.history
    rec = {"tip": tip, "marrow_fraction": f, "resolution": n, "seed": seed, "wall_s": wall,
           "time_s": list(map(float, h.time_s)), "depth_m": list(map(float, h.depth_m)),
           "force_n": list(map(float, h.force_n)), "kinetic_j": list(map(float, h.kinetic_j)),
           "internal_j": list(map(float, h.internal_j)),
           "pace_factor": [float(v) for v in r.pacing["factor"]],
           "pace_factor_time_s": [float(v) for v in r.pacing["factor_time_s"]],
           "increments": r.increments, "snapshots": []}
    for sn in r.snapshots:
        b = sn.body
        rec["snapshots"].append({
            "depth_m": sn.depth_m, "time_s": sn.time_s, "spacing_m": sn.spacing_m,
            "position_m": np.round(sn.fields["position"], 9).tolist(),
            "material_id": sn.fields["material_id"].astype(int).tolist(),
            "body_position_m": None if b is None else np.asarray(b.position).tolist()})
    return rec


def record_ke_work_ratios(rec: dict, depth_step: float = 2e-3) -> list[float]:
    """Each increment's quasi-static figure (solver/sph/quasi_static.py) from a run record's
    histories: a sample belongs to the increment whose ramp its depth lies on (depth in
    (k, k + 1] steps), its hold included, since the depth only grows."""
    d = np.asarray(rec["depth_m"])
    k = np.clip(np.ceil(d / depth_step - 1e-9).astype(int) - 1, 0, None)
    w = indenter_work(d, rec["force_n"])
    return [increment_energy(k == i, d, rec["force_n"], rec["kinetic_j"], rec["internal_j"],
                             w).ke_work_ratio for i in range(int(k.max()) + 1)]


SPREAD_UNITS = {"tip": "-", "marrow_fraction": "-", "resolution": "per 10 mm", "seeds": "-",
                "depth_mm": "mm", "ramp_force_median_n": "N", "ramp_force_min_n": "N",
                "ramp_force_max_n": "N", "hold_force_median_n": "N", "hold_force_min_n": "N",
                "hold_force_max_n": "N", "ke_work_ratio_max": "-", "sample_ke_ratio_max": "-"}


def spread_rows(rows: list[dict], runs_dir: Path) -> list[dict]:
    """Per case (tip, marrow fraction, resolution) and increment, over its seeds: the
    loading and hold force's median, min and max (N) and the largest quasi-static figure
    and sample KE/IE (-); then a row per case with depth_mm "peak" for the peak force.
    The quasi-static figure comes from the run records' histories, so runs made before
    the table had that column count too."""
    by_case: dict = {}
    for r in rows:
        key = (r["tip"], float(r["marrow_fraction"]), int(r["resolution"]))
        by_case.setdefault(key, []).append(r)
    out = []
    for (tip, f, n), rs in sorted(by_case.items()):
        seeds = sorted({int(r["seed"]) for r in rs})
        qs = {}
        for s in seeds:
            path = runs_dir / f"{tip}_{f:g}_{n}_s{s}.json"
            if path.exists():
                qs[s] = record_ke_work_ratios(json.loads(path.read_text()))
        depths = sorted({float(r["depth_mm"]) for r in rs})
        for i, dep in enumerate(depths):
            at = [r for r in rs if float(r["depth_mm"]) == dep]
            ramp = np.array([float(r["ramp_force_n"]) for r in at])
            hold = np.array([float(r["hold_force_n"]) for r in at])
            kw = [q[i] for q in qs.values() if i < len(q)]
            out.append({"tip": tip, "marrow_fraction": f, "resolution": n, "seeds": len(at),
                        "depth_mm": dep, "ramp_force_median_n": float(np.median(ramp)),
                        "ramp_force_min_n": float(ramp.min()), "ramp_force_max_n": float(ramp.max()),
                        "hold_force_median_n": float(np.median(hold)),
                        "hold_force_min_n": float(hold.min()), "hold_force_max_n": float(hold.max()),
                        "ke_work_ratio_max": max(kw) if kw else "",
                        "sample_ke_ratio_max": max(float(r["increment_max_ke_ratio"]) for r in at
                                                   if r.get("increment_max_ke_ratio", "") != "")})
        peak = np.array([float(next(r for r in rs if int(r["seed"]) == s)["peak_force_n"])
                         for s in seeds])
        out.append({"tip": tip, "marrow_fraction": f, "resolution": n, "seeds": len(seeds),
                    "depth_mm": "peak", "ramp_force_median_n": float(np.median(peak)),
                    "ramp_force_min_n": float(peak.min()), "ramp_force_max_n": float(peak.max()),
                    "hold_force_median_n": "", "hold_force_min_n": "", "hold_force_max_n": "",
                    "ke_work_ratio_max": max((max(q) for q in qs.values()), default=""),
                    "sample_ke_ratio_max": max(float(r["max_ke_ratio"]) for r in rs)})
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
    ap.add_argument("--summary-only", action="store_true",
                    help="run nothing: the figure and the spread table from the table so far")
    ap.add_argument("--no-reference", action="store_true",
                    help="skip the all-bone prism's runs (made last otherwise)")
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
    if not a.summary_only:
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
    runs_dir = OUT / f"marrow_runs{tag}"
    meta_path = OUT / f"marrow_indent{tag}.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {"runs": []}
    if not rows:        # a fresh table: the runs listed are gone, the failures stay known
        meta = {"runs": [], "failed": meta.get("failed", [])}
    # a run the solver stopped is kept in the JSON with its diagnosis, not retried
    done |= {(r["tip"], r["marrow_fraction"], r["resolution"], r["seed"])
             for r in meta.get("failed", [])}
    todo = [r for r in indent_runs(cases, resolutions, a.seeds, not a.no_reference)
            if r not in done and not a.summary_only]
    meta.update({"command": cmd, "bone": BONE, "pacing": drivers.Pacing().as_dict(),
                 "histories": str(runs_dir.relative_to(OUT.parent.parent))})
    for k, (tip, f, n, seed) in enumerate(todo):
        t0 = time.perf_counter()
        try:
            r = drivers.indent(tip, BONE, f, seed, resolution=n)
        except SimulationError as err:
            # the solver's diagnosis and how far the run got, so the spread table's
            # missing seed is explained in the data, and the study goes on
            h = getattr(err, "history", None)
            depth = float(h.depth_m[-1]) if h is not None and len(h.depth_m) else 0.0
            meta.setdefault("failed", []).append(
                {"tip": tip, "marrow_fraction": f, "resolution": n, "seed": seed,
                 "diagnosis": str(err), "depth_reached_m": depth,
                 "wall_s": time.perf_counter() - t0, "load_1min": os.getloadavg()[0]})
            meta_path.write_text(json.dumps(meta, indent=1))
            print(f"[{k + 1}/{len(todo)}] {tip} marrow {f} res {n} seed {seed}: stopped by the "
                  f"solver at {depth * 1e3:.2f} mm: {err}", file=sys.stderr, flush=True)
            continue
        wall = time.perf_counter() - t0
        load = os.getloadavg()[0]
        mats = r.sim.p.mat
        share = float(np.mean(mats == 0))
        rows += increment_rows(r, {"tip": tip, "marrow_fraction": f, "bone_share": share,
                                   "resolution": n, "seed": seed, "particles": int(mats.size)},
                               wall, load)
        write_csv(table, cmd, INDENT_UNITS, rows)
        runs_dir.mkdir(exist_ok=True)
        (runs_dir / f"{tip}_{f:g}_{n}_s{seed}.json").write_text(
            json.dumps(run_record(r, tip, f, n, seed, wall)))
        meta["runs"].append({"tip": tip, "marrow_fraction": f, "resolution": n, "seed": seed,
                             "wall_s": wall, "load_1min": load, "peak_force_n": r.peak_force_n,
                             "momentum_form": r.sim.num.momentum_form,
                             "min_pace_factor": r.pacing["min_factor_used"]})
        meta_path.write_text(json.dumps(meta, indent=1))
        print(f"[{k + 1}/{len(todo)}] {tip} marrow {f} res {n} seed {seed}: peak "
              f"{r.peak_force_n:.0f} N, {wall:.0f} s", file=sys.stderr, flush=True)
    if rows:
        figure(rows, OUT / f"marrow_indent{tag}.png")
        write_csv(OUT / f"marrow_indent{tag}_spread.csv",
                  f"{cmd} (over seeds; the row with depth_mm 'peak' gives the peak force in the "
                  f"ramp_force columns)", SPREAD_UNITS, spread_rows(rows, runs_dir))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
