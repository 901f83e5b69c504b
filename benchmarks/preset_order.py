"""How the chapter-3 homogeneous bone presets order under the Kulper protocol, per resolution.

    PYTHONPATH=. python benchmarks/preset_order.py [--tags s10,s10_r8,s10_r12] [--out preset_order_s10]

Reads the all-bone runs (marrow fraction 0) of benchmarks/results/marrow_indent_TAG.csv
(benchmarks/marrow_study.py) and sets each preset's forces beside its inputs: BMD,
Young's modulus E, k, the uniaxial yield sigma_c (bone: 0.0084 E, solver/materials/bone.py)
and, for the crushable foam, the hydrostatic yield p_c = sigma_c / k. Runs nothing.

Writes benchmarks/results/OUT.csv (per tip, preset and resolution: the 10 mm loading and
hold force, the peak, the peak over E, the largest KE/W of any increment; units in the
first line with the command) and OUT.png (peak force against BMD, one line per
resolution, SB-MPK, which has no BMD, as a marker at the panel's right; and the peak
over E, one panel per tip).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmarks.marrow_study import read_csv, row_material, write_csv
from benchmarks.results_csv import save_figure
from solver.materials.library import _preset_tables, preset

OUT = Path(__file__).parent / "results"
UNITS = {"tip": "-", "material": "-", "bmd_g_cc": "g/cc", "youngs_modulus_mpa": "MPa",
         "k": "-", "yield_mpa": "MPa", "hydrostatic_yield_mpa": "MPa",
         "resolution": "per 10 mm", "load_10mm_n": "N", "hold_10mm_n": "N", "peak_force_n": "N",
         "peak_over_e_n_per_mpa": "N/MPa", "max_ke_work_ratio": "-", "source": "-"}


def material_inputs(name: str) -> dict:
    """BMD (g/cc; blank where the preset has none), E (MPa), k, sigma_c and p_c (MPa)."""
    m = preset(name)
    k = getattr(m, "k", None)
    pc = getattr(m, "hydrostatic_yield_pa", None)
    return {"bmd_g_cc": _preset_tables()[name].get("bmd_g_cc", ""),
            "youngs_modulus_mpa": m.youngs_modulus_pa / 1e6, "k": "" if k is None else k,
            "yield_mpa": m.input_curve().yield_pa / 1e6,
            "hydrostatic_yield_mpa": "" if pc is None else pc / 1e6}


def order_rows(tags: list[str]) -> list[dict]:
    out = []
    for tag in tags:
        rows = [r for r in read_csv(OUT / f"marrow_indent_{tag}.csv")
                if float(r["marrow_fraction"]) == 0.0]
        runs: dict = {}
        for r in rows:
            runs.setdefault((r["tip"], row_material(r), int(r["resolution"])), []).append(r)
        for (tip, mat, n), rs in runs.items():
            last = max(rs, key=lambda r: float(r["depth_mm"]))
            inputs = material_inputs(mat)
            peak = float(rs[0]["peak_force_n"])
            out.append({"tip": tip, "material": mat, **inputs, "resolution": n,
                        "load_10mm_n": float(last["ramp_force_n"]),
                        "hold_10mm_n": float(last["hold_force_n"]), "peak_force_n": peak,
                        "peak_over_e_n_per_mpa": peak / inputs["youngs_modulus_mpa"],
                        "max_ke_work_ratio": max(float(r["increment_ke_work_ratio"]) for r in rs),
                        "source": f"marrow_indent_{tag}.csv"})
    return out


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tips = sorted({r["tip"] for r in rows})
    res = sorted({r["resolution"] for r in rows})
    fig, axes = plt.subplots(2, len(tips), figsize=(5.6 * len(tips), 7.4), squeeze=False)
    for j, tip in enumerate(tips):
        for n in res:
            sel = [r for r in rows if r["tip"] == tip and r["resolution"] == n]
            cf = sorted((r for r in sel if r["bmd_g_cc"] != ""), key=lambda r: r["bmd_g_cc"])
            bmd = [r["bmd_g_cc"] for r in cf]
            line, = axes[0][j].plot(bmd, [r["peak_force_n"] for r in cf], "o-",
                                    label=f"SB-CF presets, {n} per 10 mm")
            axes[1][j].plot(bmd, [r["peak_over_e_n_per_mpa"] for r in cf], "o-",
                            color=line.get_color(), label=f"{n} per 10 mm")
            for r in sel:
                if r["bmd_g_cc"] == "":          # SB-MPK: beside the BMD axis' end
                    axes[0][j].plot([0.225], [r["peak_force_n"]], "s", color=line.get_color(),
                                    label=f"{r['material']}, {n} per 10 mm")
        axes[0][j].set_title(f"{tip} tip: peak force (SB-MPK drawn at 0.225)")
        axes[0][j].set_ylabel("peak indenter force (N)")
        axes[1][j].set_title(f"{tip} tip: peak force over Young's modulus")
        axes[1][j].set_ylabel("peak force / E (N/MPa)")
        for ax in axes[:, j]:
            ax.set_xlabel("bone mineral density, BMD (g/cc)")
    save_figure(fig, axes, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tags", default="s10,s10_r8,s10_r12")
    ap.add_argument("--out", default="preset_order_s10")
    a = ap.parse_args(argv)
    cmd = "benchmarks/preset_order.py " + " ".join(argv if argv is not None else sys.argv[1:])
    tags = a.tags.split(",")
    missing = [t for t in tags if not (OUT / f"marrow_indent_{t}.csv").exists()]
    if missing:
        ap.error(f"--tags: no table marrow_indent_TAG.csv for {', '.join(missing)}")
    rows = order_rows(tags)
    if not rows:
        ap.error(f"--tags: {a.tags!r} hold no all-bone runs (marrow fraction 0)")
    write_csv(OUT / f"{a.out}.csv", cmd, UNITS, rows)
    figure(rows, OUT / f"{a.out}.png")
    for tip in sorted({r["tip"] for r in rows}):
        for n in sorted({r["resolution"] for r in rows}):
            sel = [r for r in rows if r["tip"] == tip and r["resolution"] == n]
            by_peak = sorted(sel, key=lambda r: r["peak_force_n"])
            print(f"{tip} {n} per 10 mm, peak order: " + " < ".join(
                f"{r['material']} {r['peak_force_n']:.0f}" for r in by_peak), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
