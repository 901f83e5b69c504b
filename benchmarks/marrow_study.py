"""The chapter-3 bone-marrow specimens: what the random mix is, and the spread it causes.

    PYTHONPATH=. python benchmarks/marrow_study.py [--resolutions 6,8] [--seeds 4]
        [--cases flat:0.82,sharp:0.72,flat:0:SB-MPK] [--tag NAME] [--reuse-from TAG]
        [--connectivity-only] [--no-reference] [--summary-only]

Two parts, each a table in benchmarks/results/ (units in the header, the command on
the first line):

1. marrow_connectivity[_tag].csv (no SPH): for the study's bone shares (18 % and
   28 %) and 6-50 particles per 10 mm (50 is the study's 0.2 mm grid), over seeds, how
   the bone particles of `indentation_prism` hang together by contact (face
   neighbours) and within the SPH kernel's support (solver/sph/mixing.py).
2. marrow_indent[_tag].csv: the Kulper protocol (2 mm increments with holds, to
   10 mm) on each case (tip : marrow fraction [: bone material], SB-CF-187 unless
   named; fraction 0 is the all-bone prism of that material, run for seed 0 only since
   it draws nothing) at each resolution for `--seeds` seeds, and on the all-bone prism
   (SB-CF-187) as the reference: loading and hold force per
   increment, the peak, the quasi-static test's figure per increment (largest KE over
   the indenter's work at the increment's end, solver/sph/quasi_static.py), the sample
   kinetic / internal energy ratios, the slowest pace, SPH steps and wall time. The
   runs go seed by seed, every case per seed, the all-bone references last (none with
   --no-reference). Rows are written as each run ends, and a rerun skips the runs
   already in the table. A run the solver stops (SimulationError) is listed under
   `failed` in marrow_indent[_tag].json with its diagnosis and depth reached, and the
   study goes on (a rerun does not retry it). `--reuse-from TAG` copies into this
   table the runs of marrow_indent_TAG.csv (rows and run records) that this study
   would make, listed under `reused` in the JSON, so a seed study can be completed
   without rerunning the seeds an earlier table holds. Each run's histories (time,
   depth, force, kinetic and internal energy, pace) and its particles' positions,
   materials, densities and plastic strains at 0, 6 and 10 mm go to
   marrow_runs[_tag]/TIP_FRACTION_RES_sSEED.json (SB-CF-187;
   TIP_MATERIAL_FRACTION_RES_sSEED.json for another bone; SI, unit in each key), so a
   test or a contact check can be made afterwards (benchmarks/marrow_contact.py).
   marrow_indent[_tag]_spread.csv: per case and increment the loading and hold
   force's median, min and max over the seeds, and the peak's.
   A figure marrow_indent[_tag].png draws the loading force (mean over each ramp's
   last quarter) against depth, one line per run (material, bone share, seed), one
   panel per tip and resolution.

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
from solver.materials.library import preset_names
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
INDENT_UNITS = {"tip": "-", "material": "-", "marrow_fraction": "-", "bone_share": "-", "resolution": "per 10 mm",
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


CASE_FORMS = "tip:marrow_fraction or tip:marrow_fraction:MATERIAL"


def bone_materials() -> list[str]:
    """The presets a prism can be made of: every shipped one but the marrow, which is
    the mix's filler and no bone specimen on its own."""
    return [m for m in preset_names() if m != "marrow"]


def parse_cases(text: str) -> list[tuple[str, float, str]]:
    """`--cases` as (tip, marrow fraction, material) triples: comma-separated
    tip:fraction[:MATERIAL], the material SB-CF-187 unless named, fraction in [0, 1)
    (0: the all-bone prism of that material). ValueError names the flag, the case and
    the allowed forms."""
    out = []
    for c in text.split(","):
        parts = c.strip().split(":")
        try:
            if len(parts) not in (2, 3):
                raise ValueError
            f = float(parts[1])
        except ValueError:
            raise ValueError(f"--cases: {c!r} is not {CASE_FORMS}") from None
        tip, material = parts[0], parts[2] if len(parts) == 3 else BONE
        if tip not in drivers.TIPS:
            raise ValueError(f"--cases: {c!r}: tip {tip!r} is not one of {', '.join(drivers.TIPS)}")
        if not 0.0 <= f < 1.0:      # also refuses NaN
            raise ValueError(f"--cases: {c!r}: marrow fraction {parts[1]} is outside [0, 1) "
                             f"(0: the all-bone prism)")
        if material not in bone_materials():
            raise ValueError(f"--cases: {c!r}: material {material!r} is not one of "
                             f"{', '.join(bone_materials())}")
        out.append((tip, f, material))
    return out


def indent_runs(cases, resolutions, seeds, reference=True):
    """(tip, material, marrow fraction, resolution, seed): at each resolution seed by
    seed, every case per seed (an all-bone case, fraction 0, at seed 0 only: it draws
    nothing), then (with `reference`) the SB-CF-187 all-bone prism under each tip: the
    study's runs first and the cases side by side, so a queue cut short by the clock
    has every case at as many seeds as it could. Each run once, in that order."""
    out = []
    for n in resolutions:
        out += [(tip, m, f, n, s) for s in range(seeds) for tip, f, m in cases
                if f > 0.0 or s == 0]
    if reference:
        out += [(tip, BONE, 0.0, n, 0) for n in resolutions
                for tip in sorted({c[0] for c in cases})]
    return list(dict.fromkeys(out))


def row_material(r: dict) -> str:
    """A row's bone material: tables written before the column existed are SB-CF-187."""
    return r.get("material") or BONE


def run_key(r: dict) -> tuple:
    """(tip, material, marrow fraction, resolution, seed) of a table row or JSON entry."""
    return (r["tip"], row_material(r), float(r["marrow_fraction"]), int(r["resolution"]),
            int(r["seed"]))


def run_name(tip: str, material: str, f: float, n: int, seed: int) -> str:
    """A run record's file name; SB-CF-187 runs keep the name they had before the
    material was a case's field, so the older tables' records are still found."""
    mat = "" if material == BONE else f"{material}_"
    return f"{tip}_{mat}{f:g}_{n}_s{seed}.json"


def run_record(r, tip: str, material: str, f: float, n: int, seed: int, wall: float) -> dict:
    """One run's sampled history and its field snapshots (positions, material, density,
    plastic strain), SI with the unit in each key, so a quasi-static test or a contact check can be
    evaluated afterwards without rerunning."""
    h = r.history
    rec = {"tip": tip, "material": material, "marrow_fraction": f, "resolution": n, "seed": seed, "wall_s": wall,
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
            # the study's cross-section fields; the plastic strain also says which points
            # of a material with a failure strain (SB-MPK) have failed
            "density_kg_m3": np.round(sn.fields["density"], 6).tolist(),
            "plastic_strain": np.round(sn.fields["plastic_strain"], 9).tolist(),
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


SPREAD_UNITS = {"tip": "-", "material": "-", "marrow_fraction": "-", "resolution": "per 10 mm", "seeds": "-",
                "depth_mm": "mm", "ramp_force_median_n": "N", "ramp_force_min_n": "N",
                "ramp_force_max_n": "N", "hold_force_median_n": "N", "hold_force_min_n": "N",
                "hold_force_max_n": "N", "ke_work_ratio_max": "-", "sample_ke_ratio_max": "-"}


def spread_rows(rows: list[dict], runs_dir: Path) -> list[dict]:
    """Per case (tip, material, marrow fraction, resolution) and increment, over its seeds: the
    loading and hold force's median, min and max (N) and the largest quasi-static figure
    and sample KE/IE (-); then a row per case with depth_mm "peak" for the peak force.
    The quasi-static figure comes from the run records' histories, so runs made before
    the table had that column count too."""
    by_case: dict = {}
    for r in rows:
        by_case.setdefault(run_key(r)[:4], []).append(r)
    out = []
    for (tip, mat, f, n), rs in sorted(by_case.items()):
        seeds = sorted({int(r["seed"]) for r in rs})
        qs = {}
        for s in seeds:
            path = runs_dir / run_name(tip, mat, f, n, s)
            if path.exists():
                qs[s] = record_ke_work_ratios(json.loads(path.read_text()))
        depths = sorted({float(r["depth_mm"]) for r in rs})
        for i, dep in enumerate(depths):
            at = [r for r in rs if float(r["depth_mm"]) == dep]
            ramp = np.array([float(r["ramp_force_n"]) for r in at])
            hold = np.array([float(r["hold_force_n"]) for r in at])
            kw = [q[i] for q in qs.values() if i < len(q)]
            out.append({"tip": tip, "material": mat, "marrow_fraction": f, "resolution": n,
                        "seeds": len(at),
                        "depth_mm": dep, "ramp_force_median_n": float(np.median(ramp)),
                        "ramp_force_min_n": float(ramp.min()), "ramp_force_max_n": float(ramp.max()),
                        "hold_force_median_n": float(np.median(hold)),
                        "hold_force_min_n": float(hold.min()), "hold_force_max_n": float(hold.max()),
                        "ke_work_ratio_max": max(kw) if kw else "",
                        "sample_ke_ratio_max": max(float(r["increment_max_ke_ratio"]) for r in at
                                                   if r.get("increment_max_ke_ratio", "") != "")})
        peak = np.array([float(next(r for r in rs if int(r["seed"]) == s)["peak_force_n"])
                         for s in seeds])
        out.append({"tip": tip, "material": mat, "marrow_fraction": f, "resolution": n,
                    "seeds": len(seeds),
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
            # the all-bone prisms in the presets' order (by BMD, then SB-MPK), then the mixes
            order = {m: i for i, m in enumerate(preset_names())}
            runs = sorted({run_key(r)[1:3] + (int(r["seed"]),) for r in sel},
                          key=lambda k: (k[1] > 0.0, order.get(k[0], len(order)), k[1], k[2]))
            all_bone = [m for m, f, _ in runs if f == 0.0]
            for mat, f, s in runs:
                pts = [r for r in sel if run_key(r)[1:3] == (mat, f) and int(r["seed"]) == s]
                d = [0.0] + [float(r["depth_mm"]) for r in pts]
                fl = [0.0] + [float(r["ramp_force_n"]) for r in pts]
                if f == 0.0 and all_bone == [BONE]:     # the mixes' reference alone: black
                    ax.plot(d, fl, "ko-", lw=2, label=f"all bone ({mat})")
                elif f == 0.0:
                    ax.plot(d, fl, "o-", lw=2, ms=4, label=f"all bone ({mat})")
                else:
                    ax.plot(d, fl, "o-", lw=1, ms=3, alpha=0.8,
                            label=f"{100 * (1 - f):.0f} % bone ({mat}), seed {s}")
            ax.set_xlabel("indenter depth (mm)")
            ax.set_ylabel("loading force (N)")
            ax.set_title(f"{tip} tip, {n} particles per 10 mm")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def reuse_runs(source_tag: str, have: set, wanted: list, runs_dir: Path, meta: dict) -> list[dict]:
    """The rows of marrow_indent_SOURCE_TAG.csv for the runs in `wanted` that this table
    lacks (`have`), each with its run record copied into `runs_dir`; each is listed
    under meta["reused"] with its source, so the table says which runs it did not make."""
    src_rows = read_csv(OUT / f"marrow_indent_{source_tag}.csv")
    src_meta_path = OUT / f"marrow_indent_{source_tag}.json"
    src_meta = json.loads(src_meta_path.read_text()) if src_meta_path.exists() else {}
    keys = [k for k in wanted if k not in have and any(run_key(r) == k for r in src_rows)]
    out = []
    for key in keys:
        out += [{**r, "material": row_material(r)} for r in src_rows if run_key(r) == key]
        record = OUT / f"marrow_runs_{source_tag}" / run_name(*key)
        if record.exists():
            runs_dir.mkdir(exist_ok=True)
            (runs_dir / record.name).write_bytes(record.read_bytes())
        meta.setdefault("reused", []).append(
            {**dict(zip(("tip", "material", "marrow_fraction", "resolution", "seed"), key)),
             "from": f"marrow_indent_{source_tag}.csv", "from_command": src_meta.get("command")})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", default="6,8")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--cases", default="flat:0.82,sharp:0.72",
                    help="comma-separated tip:marrow_fraction[:MATERIAL] (the study's 18 %% "
                         "and 28 %% bone by default; fraction 0: the all-bone prism; material "
                         "SB-CF-187 unless named)")
    ap.add_argument("--tag", default="")
    ap.add_argument("--reuse-from", metavar="TAG", default=None,
                    help="copy the runs this study would make from marrow_indent_TAG.csv "
                         "(rows and run records) instead of rerunning them")
    ap.add_argument("--connectivity-only", action="store_true")
    ap.add_argument("--summary-only", action="store_true",
                    help="run nothing: the figure and the spread table from the table so far")
    ap.add_argument("--no-reference", action="store_true",
                    help="skip the all-bone prism's runs (made last otherwise)")
    a = ap.parse_args(argv)
    cmd = "benchmarks/marrow_study.py " + " ".join(argv if argv is not None else sys.argv[1:])
    tag = f"_{a.tag}" if a.tag else ""
    resolutions = [int(v) for v in a.resolutions.split(",")]
    try:
        cases = parse_cases(a.cases)
    except ValueError as err:
        ap.error(str(err))
    if a.seeds < 1:
        ap.error(f"--seeds: {a.seeds} (allowed: >= 1)")
    source = OUT / f"marrow_indent_{a.reuse_from}.csv"
    if a.reuse_from is not None and (a.reuse_from == a.tag or not source.exists()):
        ap.error(f"--reuse-from: {a.reuse_from!r} names no other table ({source} "
                 f"{'is this one' if a.reuse_from == a.tag else 'does not exist'})")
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
    runs_dir = OUT / f"marrow_runs{tag}"
    meta_path = OUT / f"marrow_indent{tag}.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {"runs": []}
    if not rows:        # a fresh table: the runs listed are gone, the failures stay known
        meta = {"runs": [], "failed": meta.get("failed", [])}
    wanted = indent_runs(cases, resolutions, a.seeds, not a.no_reference)
    if a.reuse_from is not None and not a.summary_only:
        reused = reuse_runs(a.reuse_from, {run_key(r) for r in rows}, wanted, runs_dir, meta)
        if reused:
            rows += reused
            write_csv(table, cmd, INDENT_UNITS, rows)
            meta_path.write_text(json.dumps(meta, indent=1))
    # a run the solver stopped is kept in the JSON with its diagnosis, not retried
    done = {run_key(r) for r in rows} | {run_key(r) for r in meta.get("failed", [])}
    todo = [r for r in wanted if r not in done and not a.summary_only]
    meta.update({"command": cmd, "bone": BONE, "pacing": drivers.Pacing().as_dict(),
                 "histories": str(runs_dir.relative_to(OUT.parent.parent))})
    for k, (tip, mat, f, n, seed) in enumerate(todo):
        t0 = time.perf_counter()
        try:
            r = drivers.indent(tip, mat, f, seed, resolution=n)
        except SimulationError as err:
            # the solver's diagnosis and how far the run got, so the spread table's
            # missing seed is explained in the data, and the study goes on
            h = getattr(err, "history", None)
            depth = float(h.depth_m[-1]) if h is not None and len(h.depth_m) else 0.0
            meta.setdefault("failed", []).append(
                {"tip": tip, "material": mat, "marrow_fraction": f, "resolution": n,
                 "seed": seed, "diagnosis": str(err), "depth_reached_m": depth,
                 "wall_s": time.perf_counter() - t0, "load_1min": os.getloadavg()[0]})
            meta_path.write_text(json.dumps(meta, indent=1))
            print(f"[{k + 1}/{len(todo)}] {tip} {mat} marrow {f} res {n} seed {seed}: stopped by the "
                  f"solver at {depth * 1e3:.2f} mm: {err}", file=sys.stderr, flush=True)
            continue
        wall = time.perf_counter() - t0
        load = os.getloadavg()[0]
        mats = r.sim.p.mat
        share = float(np.mean(mats == 0))
        rows += increment_rows(r, {"tip": tip, "material": mat, "marrow_fraction": f,
                                   "bone_share": share,
                                   "resolution": n, "seed": seed, "particles": int(mats.size)},
                               wall, load)
        write_csv(table, cmd, INDENT_UNITS, rows)
        runs_dir.mkdir(exist_ok=True)
        (runs_dir / run_name(tip, mat, f, n, seed)).write_text(
            json.dumps(run_record(r, tip, mat, f, n, seed, wall)))
        meta["runs"].append({"tip": tip, "material": mat, "marrow_fraction": f,
                             "resolution": n, "seed": seed,
                             "wall_s": wall, "load_1min": load, "peak_force_n": r.peak_force_n,
                             "momentum_form": r.sim.num.momentum_form,
                             "min_pace_factor": r.pacing["min_factor_used"]})
        meta_path.write_text(json.dumps(meta, indent=1))
        print(f"[{k + 1}/{len(todo)}] {tip} {mat} marrow {f} res {n} seed {seed}: peak "
              f"{r.peak_force_n:.0f} N, {wall:.0f} s", file=sys.stderr, flush=True)
    if rows:
        figure(rows, OUT / f"marrow_indent{tag}.png")
        write_csv(OUT / f"marrow_indent{tag}_spread.csv",
                  f"{cmd} (over seeds; the row with depth_mm 'peak' gives the peak force in the "
                  f"ramp_force columns)", SPREAD_UNITS, spread_rows(rows, runs_dir))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
