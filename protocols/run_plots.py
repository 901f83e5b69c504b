"""Subsidence curves of recorded runs and their figures (matplotlib, Agg).

A run's curves are read from its HDF5 file: the filtered record from the start of
the `ramp` step to the start of the `return` step (ramp and peak hold), force =
filtered VL (N, compression positive). Axial subsidence (mm, positive = the cage
sinks into the foam) and rotational subsidence (deg, positive = towards the weaker
foam) come, as in the laboratory, from the optical-tracker path when the file has
tracker frames (protocols/pose_analysis.py, Appendix C), otherwise from the
specimen's own cage pose; both relative to the reference (after the pre-load).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from protocols.analysis import weak_side_of  # noqa: E402
from protocols.recording import documents, metadata, open_run  # noqa: E402
from protocols.run_engine import COLUMNS  # noqa: E402

_I = {name: i for i, name in enumerate(COLUMNS)}
SETUP_STYLE = {"fc": dict(color="tab:blue", label="FC (force control)"),
               "bsj": dict(color="tab:red", label="BSJ (ball-and-socket joint)")}


@dataclass
class RunCurves:
    """One run's loaded-phase curves (edge units in the names)."""
    label: str
    setup: str
    time_s: np.ndarray
    force_n: np.ndarray
    axial_mm: np.ndarray
    rotation_deg: np.ndarray
    source: str              # "tracker" | "cage pose"


def loaded_window(steps: list[dict]) -> tuple[float, float]:
    """Rig-time window (s) of the ramp and peak hold from a run's step documents."""
    t = {d["name"]: d["rig_time_s"] for d in steps}
    return t.get("ramp", np.inf), t.get("return", np.inf)


def curves_from_rows(rows: np.ndarray, reference_cage, weak_side: int, label: str = "",
                     setup: str = "") -> RunCurves:
    """Curves from filtered rows (COLUMNS) and the reference cage pose (m, rad)."""
    ref = np.zeros(6) if reference_cage is None else np.asarray(reference_cage, float)
    return RunCurves(label, setup, rows[:, _I["time_s"]], rows[:, _I["load_Fz_n"]],
                     -(rows[:, _I["cage_SI"]] - ref[2]) * 1e3,
                     np.degrees((rows[:, _I["cage_FE"]] - ref[4]) * weak_side), "cage pose")


def curves_from_file(path, source: str = "auto") -> RunCurves:
    """A run file's curves; source auto (tracker if recorded) | tracker | cage."""
    from protocols.pose_analysis import tracker_subsidence
    with open_run(path) as f:
        meta = metadata(f)
        rec = f["recorded"][:]
        t0, t1 = loaded_window(documents(f, "steps"))
        snaps = {d["label"]: d for d in documents(f, "snapshots")}
        tracker = tracker_subsidence(f) if source != "cage" and "tracker" in f else None
    if source == "tracker" and tracker is None:
        raise ValueError(f"{path}: no tracker frames recorded (use the cage pose)")
    setup = meta.get("setup", "")
    label = f"{setup.upper()} {meta.get('sample_id', '')}".strip()
    weak = weak_side_of(meta)
    keep = (rec[:, 0] >= t0) & (rec[:, 0] < t1)
    rows = rec[keep]
    c = curves_from_rows(rows, snaps.get("reference", {}).get("cage_pose"), weak, label, setup)
    if tracker is not None:
        # tracker frames (60 fps) onto the record's times; dropped frames are gaps
        c.axial_mm = np.interp(c.time_s, tracker.time_s, tracker.axial_mm)
        c.rotation_deg = np.interp(c.time_s, tracker.time_s, tracker.rotation_deg * weak)
        c.source = "tracker"
    return c


def on_force_grid(c: RunCurves, force_grid_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(axial_mm, rotation_deg) of a run's loading branch (up to its peak force)
    interpolated onto a force grid (N): the abscissa two runs are compared on."""
    k = int(np.argmax(c.force_n)) + 1
    f = np.maximum.accumulate(c.force_n[:k])
    rising = np.concatenate([[True], np.diff(f) > 0])
    f = f[rising]
    return (np.interp(force_grid_n, f, c.axial_mm[:k][rising]),
            np.interp(force_grid_n, f, c.rotation_deg[:k][rising]))


@dataclass
class Figure:
    """What a figure shows: its file and, per panel, the axis labels and the lines
    {legend label: (x, y)} as plotted."""
    path: Path
    panels: dict


def plot_subsidence(curves: list[RunCurves], path, which: str = "both",
                    title: str = "") -> Figure:
    """Axial and/or rotational subsidence vs axial force, one line per run, to a PNG.

    which: axial | rotation | both (two panels side by side)."""
    panels = {"axial": ("axial_mm", "Axial subsidence (mm)"),
              "rotation": ("rotation_deg", "Rotational subsidence (deg)")}
    keys = list(panels) if which == "both" else [which]
    path = Path(path)
    fig, axes = plt.subplots(1, len(keys), figsize=(4.6 * len(keys), 3.6), constrained_layout=True,
                             squeeze=False)
    shown = {}
    for ax, key in zip(axes[0], keys):
        field, ylabel = panels[key]
        for c in curves:
            style = dict(SETUP_STYLE.get(c.setup, {}))
            style["label"] = c.label or style.get("label", c.setup)
            if sum(x.setup == c.setup for x in curves) == 1 and c.setup in SETUP_STYLE:
                style["label"] = SETUP_STYLE[c.setup]["label"]
            ax.plot(c.force_n, getattr(c, field), lw=1.4, **style)
        ax.set_xlabel("Axial force (N)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0.0)
        ax.legend(fontsize=8, frameon=False)
        shown[key] = {"xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
                      "lines": {ln.get_label(): ln.get_xydata() for ln in ax.get_lines()}}
    src = sorted({c.source for c in curves})
    fig.suptitle(title or f"Subsidence vs axial force (from the {' / '.join(src)}; rotation "
                          "positive towards the weaker foam)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Figure(path, shown)
