"""The figure of one SOP run (`vivo-bench run ... --plot FILE.png`), matplotlib Agg.

Three panels from the filtered record, as a paper would show them:
- axial subsidence (mm, cage bottom-face descent from the reference after the
  pre-load) against the vertical load VL (N), loading (ramp and peak hold) solid,
  return dashed;
- rotation of the cage about the FE axis (deg, positive towards the weaker foam,
  the summary's sign) against VL;
- the off-axis loads against rig time: Fx, Fy (N, left axis) and Mx, My, Mz (N.m,
  right axis). In FC those axes hold zero load, so the traces show the control error.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from protocols.analysis import weak_side_of
from protocols.run_engine import COLUMNS
from protocols.run_plots import curves_from_rows

_I = {name: i for i, name in enumerate(COLUMNS)}


def _rows(col, roles) -> np.ndarray:
    parts = [b for r in roles for b in col.blocks.get(r, [])]
    return np.vstack(parts) if parts else np.zeros((0, len(COLUMNS)))


def plot_run(col, summary: dict, path) -> Path:
    """Write the run figure of a Collector (protocols.analysis) to `path`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ref = np.asarray(col.snapshots.get("reference", {}).get("cage_pose", np.zeros(6)), float)
    weak_side = weak_side_of(col.start)
    title = (f"{summary['setup'].upper()} - {summary['specimen']} specimen, "
             f"{summary['material']}, sample {summary.get('sample_id', '')}: "
             f"{summary['exit_status']}")
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    for roles, style, label in ((("preload", "ramp", "peak"), "-", "loading"),
                                (("return",), "--", "return to start")):
        rec = _rows(col, roles)
        if not len(rec):
            continue
        c = curves_from_rows(rec, ref, weak_side)     # the report's curves, cage pose
        axes[0].plot(c.force_n, c.axial_mm, style, color="C0", label=label)
        axes[1].plot(c.force_n, c.rotation_deg, style, color="C1", label=label)
    axes[0].set(xlabel="vertical load VL (N)", ylabel="axial subsidence (mm)",
                title="axial subsidence vs load")
    axes[1].set(xlabel="vertical load VL (N)",
                ylabel="rotation about FE (deg, + towards the weaker foam)",
                title="rotational subsidence vs load")
    rec = _rows(col, ("preload", "ramp", "peak", "return"))
    ax, ax2 = axes[2], axes[2].twinx()
    if len(rec):
        t = rec[:, 0]
        for k, (c, lab) in enumerate((("load_Fx_n", "Fx (N)"), ("load_Fy_n", "Fy (N)"))):
            ax.plot(t, rec[:, _I[c]], "-", color=f"C{k}", label=lab)
        for k, (c, lab) in enumerate((("load_Mx_nm", "Mx (N.m)"), ("load_My_nm", "My (N.m)"),
                                      ("load_Mz_nm", "Mz (N.m)"))):
            ax2.plot(t, rec[:, _I[c]], ":", color=f"C{k + 2}", label=lab)
    ax.set(xlabel="rig time (s)", ylabel="off-axis force (N)", title="off-axis loads vs time")
    ax2.set_ylabel("off-axis moment (N.m)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="best", fontsize="small")
    for a in axes[:2]:
        a.grid(True, alpha=0.3)
        a.legend(loc="best")
    ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    p = Path(path)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
