"""The BSJ band over joint friction on a reduced specimen, against FC (CF-Issa).

Full FC SOP and BSJ SOP (joint at the implant) at mu_j = 0.05, 0.08, 0.10, 0.15 on the
factory's default specimen (the macro-element) unless named; subsidence and rotation
(cage pose, rotation positive into the 20 PCF foam) on the loading branch at 0.5-4 kN.
Writes benchmarks/results/bsj_friction_band_<specimen>.csv (units in the column
names) and docs/bsj_friction_band_<specimen>.png.

    .venv/bin/python benchmarks/bsj_friction_band.py [specimen]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from protocols.analysis import Collector
from protocols.run_plots import curves_from_rows, on_force_grid, plt
from protocols.sop import run_sop
from solver.factory import DEFAULT

from results_csv import write_rows

FRICTIONS = (0.05, 0.08, 0.10, 0.15)
GRID_N = np.arange(500.0, 4000.0 + 1.0, 500.0)
ROOT = Path(__file__).resolve().parents[1]


def curves(setup: str, specimen: str, mu: float | None):
    col = Collector()
    opts = {} if mu is None else {"joint_friction": mu, "joint_position": "implant"}
    s = run_sop(setup, specimen=specimen, rig_options=opts, subscribers=(col,))
    rows = np.vstack(col.blocks["ramp"] + col.blocks.get("peak", []))
    c = curves_from_rows(rows, col.snapshots["reference"]["cage_pose"], -1, setup=setup)
    return s, c


def main(specimen: str = DEFAULT) -> int:
    runs = [("fc", None)] + [("bsj", mu) for mu in FRICTIONS]
    table, lines = [], []
    for setup, mu in runs:
        s, c = curves(setup, specimen, mu)
        if s["exit_status"] != "success":
            print(f"{setup} mu={mu}: {s['exit_status']} ({s.get('reason')})", file=sys.stderr)
            return 1
        ax, rot = on_force_grid(c, GRID_N)
        label = "FC" if mu is None else f"BSJ mu_j {mu:.2f}"
        lines.append((label, c))
        for f, a, r in zip(GRID_N, ax, rot):
            table.append({"setup": setup, "joint_friction": "" if mu is None else mu,
                          "force_kn": f / 1e3, "axial_subsidence_mm": round(float(a), 5),
                          "rotation_deg": round(float(r), 5)})
        print(f"{label}: 4 kN {ax[-1]:.3f} mm, {rot[-1]:.3f} deg", flush=True)
    out = ROOT / "benchmarks" / "results" / f"bsj_friction_band_{specimen}.csv"
    write_rows(out, f".venv/bin/python benchmarks/bsj_friction_band.py {specimen} "
               "(CF-Issa, SOP at speed-up 1, BSJ joint at the implant; cage pose, rotation "
               "positive into the 20 PCF foam)", table)
    fig, axes = plt.subplots(1, 2, figsize=(9.2, 3.6), constrained_layout=True)
    colours = ["tab:blue"] + [plt.cm.Reds(x) for x in np.linspace(0.45, 0.95, len(FRICTIONS))]
    for (label, c), col in zip(lines, colours):
        axes[0].plot(c.force_n / 1e3, c.axial_mm, color=col, lw=1.4, label=label)
        axes[1].plot(c.force_n / 1e3, c.rotation_deg, color=col, lw=1.4, label=label)
    for a, yl in zip(axes, ("Axial subsidence (mm)", "Rotation into the 20 PCF foam (deg)")):
        a.set_xlabel("Axial force (kN)")
        a.set_ylabel(yl)
        a.grid(alpha=0.3)
        a.set_xlim(left=0.0)
        a.legend(fontsize=8, frameon=False)
    fig.suptitle(f"FC vs the BSJ band over joint friction ({specimen} specimen, CF-Issa, "
                 "joint at the implant)", fontsize=10)
    png = ROOT / "docs" / f"bsj_friction_band_{specimen}.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    print(out, png)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:2]))
