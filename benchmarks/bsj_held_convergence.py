"""The BSJ load path in displacement control across resolutions: does the foam's collapse
under the cage, and the tilt against the cage's descent, converge where force control
snaps through?

Each resolution is `bsj_friction_band.held_path` (CF-Issa, 22.4 mm, BSJ at the implant,
mu_j 0.08, the rig's other five axes held exactly, SI stepped down 4 um at a time until
Fz reaches the peak), its JSON kept as <out>/held_<N>.json with the whole curve.

    .venv/bin/python benchmarks/bsj_held_convergence.py [--resolutions 8,12,16,20]
        [--peak-n 4000] [--reuse] [--summary-only] [--out-dir DIR]

`--reuse` takes a resolution's JSON when it is there; `--summary-only` runs nothing and
draws the resolutions whose JSON is there. Ctrl-C or SIGTERM stops the running path with
its curve so far written (`exit_status` "stopped"), runs no further one, and draws.

Writes <out>/bsj_held_convergence.csv (one row a resolution: the collapse, i.e. the
deepest fall of Fz below its running peak, with the peak's force and cage descent; the
tilt at 1-4 kN first reached and at fixed cage descents) and the figure
docs/bsj_held_convergence.png (with --out-dir: beside the CSV): Fz and rotation against
the cage's descent, rotation against Fz, one line a resolution; where the rig's
force-controlled run of the same case is there (sph_band_<N>/ or RIG_RUNS), it is drawn
dashed in the same colour.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from protocols.run_plots import plt
from solver.errors import SpecimenError
from solver.sph.specimen import SphOptions, check_options

import sph_study
from bsj_friction_band import DEFAULT_FRICTION, ROOT, _floats, held_path
from results_csv import write_rows

RESOLUTIONS = (8, 12, 16, 20)
#: Cage descents (mm) at which the tilt is read, first reached: below, at and past the
#: collapse (the rig runs' 4 kN subsidence is 2.06-2.34 mm).
DESCENTS_MM = (0.5, 1.0, 1.5, 2.0)
FORCES_N = (1000.0, 2000.0, 3000.0, 4000.0)
#: The rig's force-controlled BSJ runs (mu_j 0.08, implant) where no sph_band_<N>/ has
#: one: the convergence study's (README, "BSJ's tilt ... 8 / 12 / 16 / 20 / 24 per edge").
RIG_RUNS = {20: "sph_bsj_20_s7.json", 24: "sph_bsj_24_s8.json"}


def first_reached(x, level: float) -> int | None:
    """Index of the first sample of `x` at or above `level` (None if never)."""
    hit = np.flatnonzero(np.asarray(x) >= level)
    return int(hit[0]) if hit.size else None


def collapse(fz, sub) -> dict:
    """The deepest fall of Fz (N) below its running peak on the descent path: the peak
    before it (force, cage descent mm), the valley (force, descent) and the fall (N)."""
    fz = np.asarray(fz)
    fall = np.maximum.accumulate(fz) - fz
    i = int(np.argmax(fall))
    j = int(np.argmax(fz[:i + 1]))
    return {"peak_n": float(fz[j]), "peak_descent_mm": float(sub[j]),
            "valley_n": float(fz[i]), "valley_descent_mm": float(sub[i]),
            "fall_n": float(fall[i])}


def summary_row(res: int, d: dict) -> dict:
    cu = d["curve"]
    fz, sub, rot = (np.asarray(cu[k]) for k in ("fz_n", "subsidence_mm", "rotation_deg"))
    c = collapse(fz, sub)
    row = {"resolution": res, "particles": d["summary"]["particles"],
           "exit_status": d["summary"]["exit_status"],
           "collapse_peak_kn": c["peak_n"] / 1e3,
           "collapse_peak_descent_mm": c["peak_descent_mm"],
           "collapse_valley_kn": c["valley_n"] / 1e3,
           "collapse_valley_descent_mm": c["valley_descent_mm"],
           "collapse_fall_kn": c["fall_n"] / 1e3}
    for k in [k for k in row if k.startswith("collapse_")]:   # blank where Fz never fell
        row[k] = round(row[k], 4) if c["fall_n"] > 0.0 else ""
    for f in FORCES_N:
        k = first_reached(fz, f)
        row[f"subsidence_at_{f / 1e3:g}kn_mm"] = "" if k is None else round(float(sub[k]), 4)
        row[f"rotation_at_{f / 1e3:g}kn_deg"] = "" if k is None else round(float(rot[k]), 4)
    for z in DESCENTS_MM:
        k = first_reached(sub, z)
        row[f"fz_at_{z:g}mm_kn"] = "" if k is None else round(float(fz[k]) / 1e3, 4)
        row[f"rotation_at_{z:g}mm_deg"] = "" if k is None else round(float(rot[k]), 4)
    row.update({"sph_steps": d["summary"]["sph_steps"], "resolves": d["summary"]["resolves"],
                "sph_wall_s": round(float(d["sph_wall_s"]), 1), "code": d.get("code", "")})
    return row


def figure(done, png: Path, folder: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.2), constrained_layout=True)
    colours = plt.cm.viridis(np.linspace(0.0, 0.85, max(len(done), 1)))
    for (res, d), col in zip(done, colours):
        cu = d["curve"]
        f = np.asarray(cu["fz_n"]) / 1e3
        z, r = np.asarray(cu["subsidence_mm"]), np.asarray(cu["rotation_deg"])
        lab = f"{res} per edge, SI held-path (displacement control)"
        axes[0].plot(z, f, color=col, lw=1.4, label=lab)
        axes[1].plot(z, r, color=col, lw=1.4, label=lab)
        axes[2].plot(f, r, color=col, lw=1.4, label=lab)
        rig = folder / f"sph_band_{res}" / f"bsj_mu{DEFAULT_FRICTION:.2f}_implant.json"
        if not rig.exists() and res in RIG_RUNS:
            rig = folder / RIG_RUNS[res]
        if rig.exists():
            rc = json.loads(rig.read_text())["curve"]
            rf = np.asarray(rc["fz_n"]) / 1e3
            style = dict(color=col, lw=0.9, ls="--", label=f"{res} per edge, rig (force control)")
            axes[0].plot(rc["subsidence_mm"], rf, **style)
            axes[1].plot(rc["subsidence_mm"], rc["rotation_deg"], **style)
            axes[2].plot(rf, rc["rotation_deg"], **style)
    labels = [("Cage descent (mm)", "Axial force Fz (kN)"),
              ("Cage descent (mm)", "Rotation into the 20 PCF foam (deg)"),
              ("Axial force Fz (kN)", "Rotation into the 20 PCF foam (deg)")]
    for a, (xl, yl) in zip(axes, labels):
        a.set_xlabel(xl)
        a.set_ylabel(yl)
        a.grid(alpha=0.3)
        a.set_xlim(left=0.0)
    axes[0].legend(fontsize=7, frameon=False)
    fig.suptitle(f"BSJ (mu_j {DEFAULT_FRICTION:.2f}, joint at the implant) across resolutions: "
                 "SI in displacement control, the rig's other axes held exactly (SPH, "
                 "CF-Issa, 22.4 mm)", fontsize=10)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resolutions", type=_floats, default=RESOLUTIONS,
                    help="particles per edge, comma-separated (8,12,16,20)")
    ap.add_argument("--peak-n", type=float, default=4000.0, help="peak force (N, 4000)")
    ap.add_argument("--reuse", action="store_true", help="take a resolution's JSON when there")
    ap.add_argument("--summary-only", action="store_true",
                    help="run nothing; draw and tabulate the JSONs that are there")
    ap.add_argument("--out-dir", default=None, help="CSV and figure here, the runs in its "
                    "bsj_held_convergence/ (benchmarks/results, the figure in docs/)")
    a = ap.parse_args(argv)
    res_list = []
    for r in a.resolutions:
        if r != int(r):
            ap.error(f"--resolutions {r:g}: whole particles per edge")
        try:
            check_options(SphOptions(resolution=int(r)))
        except SpecimenError as exc:
            ap.error(f"--resolutions {int(r)}: {exc}")
        res_list.append(int(r))
    if not a.peak_n > 0.0:
        ap.error(f"--peak-n {a.peak_n:g}: a force > 0 N")
    folder = Path(a.out_dir) if a.out_dir else ROOT / "benchmarks" / "results"
    runs = folder / "bsj_held_convergence"
    runs.mkdir(parents=True, exist_ok=True)
    done, stopped = [], False
    for res in res_list:
        path = runs / f"held_{res}.json"
        if not (a.summary_only or stopped or (a.reuse and path.exists())):
            print(f"held: {res} per edge ...", file=sys.stderr, flush=True)
            d = held_path(["bsj", str(res), "--no-return", "--peak-n", f"{a.peak_n:g}",
                           "--joint-friction", f"{DEFAULT_FRICTION:g}", "--joint-position",
                           "implant"], path)
            stopped = d["summary"]["exit_status"] == "stopped"   # no further resolution
        if path.exists():
            done.append((res, json.loads(path.read_text())))
    if not done:
        print("held: no resolution's JSON: nothing to draw", file=sys.stderr)
        return 1
    rows = [summary_row(res, d) for res, d in done]
    out = write_rows(folder / "bsj_held_convergence.csv",
                     ".venv/bin/python benchmarks/bsj_held_convergence.py --resolutions "
                     f"{','.join(str(r) for r, _ in done)} (CF-Issa, 22.4 mm, BSJ mu_j "
                     f"{DEFAULT_FRICTION:g} at the implant, SI stepped 4 um, the rig's other "
                     "axes held exactly; cage descent and rotation from the 10 N pre-load "
                     "step, rotation positive into the 20 PCF foam; collapse = the deepest "
                     "fall of Fz below its running peak; figures first reached; assembled by "
                     f"{sph_study.code_version()}, each run's code in its JSON)", rows)
    png = (folder if a.out_dir else ROOT / "docs") / "bsj_held_convergence.png"
    figure(done, png, folder)
    print(out, png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
