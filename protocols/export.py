"""Run files to CSV: the filtered curves of each SOP step and one summary row per run.

`step_curves(f)` splits `/recorded` at the step documents' rig times; `summary_row(f)`
recomputes the run summary (protocols.analysis.summarize) from the file: the loaded
part is the record from the `ramp` step to the `return` step, the reference the
`reference` snapshot. CSV headers carry the unit in every name (`cage_SI_m`,
`load_Fz_n`), so a spreadsheet needs nothing else.
"""
from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np

from protocols.analysis import Collector, summarize, weak_side_of
from protocols.recording import column_info, documents, metadata, open_run, run_status

SUMMARY_FIELDS = ("file", "sample_id", "setup", "specimen", "material", "exit_status", "reason",
                  "peak_force_n", "axial_subsidence_mm", "rotation_deg", "max_rotation_deg",
                  "max_abs_fx_n", "max_abs_fy_n", "max_abs_mx_nm", "max_abs_my_nm",
                  "max_abs_mz_nm", "events", "rig_time_s")


def csv_header(columns) -> list[str]:
    """Column names with their unit as a suffix where the name lacks one."""
    out = []
    for c in columns:
        unit, _ = column_info(c)
        suffix = {"m": "_m", "rad": "_rad"}.get(unit, "")
        out.append(c + suffix if suffix and not c.endswith(suffix) else c)
    return out


def step_curves(f) -> list[tuple[str, np.ndarray]]:
    """(step name, recorded rows) per step that holds data, in run order."""
    rec = f["recorded"][:]
    steps = documents(f, "steps")
    t = rec[:, 0]
    out = []
    for i, s in enumerate(steps):
        t1 = steps[i + 1]["rig_time_s"] if i + 1 < len(steps) else math.inf
        sel = (t >= s["rig_time_s"]) & (t < t1)
        if sel.any():
            out.append((s["name"], rec[sel]))
    return out


def summary_row(path) -> dict:
    """One summary row (edge units in the names) of a run file."""
    with open_run(path) as f:
        meta = metadata(f)
        steps = documents(f, "steps")
        t_ramp = next((s["rig_time_s"] for s in steps if s["name"] == "ramp"), math.inf)
        t_ret = next((s["rig_time_s"] for s in steps if s["name"] == "return"), math.inf)
        rec = f["recorded"][:]
        col = Collector()
        col.blocks["ramp"] = [rec[(rec[:, 0] >= t_ramp) & (rec[:, 0] < t_ret)]]
        col.events = documents(f, "events")
        snaps = {d["label"]: d for d in documents(f, "snapshots")}
        status = run_status(f)
    ref = snaps.get("reference", {}).get("cage_pose")
    spec = meta.get("specimen", {})
    weak = weak_side_of(meta)
    s = summarize(col, weak, None if ref is None else np.asarray(ref))
    off = s["offaxis_max"]
    return {"file": str(path), "sample_id": meta.get("sample_id", ""),
            "setup": meta.get("setup", ""),
            "specimen": spec.get("name", "") if isinstance(spec, dict) else str(spec),
            "material": meta.get("material", ""),
            "exit_status": status.get("exit_status", "unfinished"),
            "reason": status.get("reason", "the file has no stop record"),
            "peak_force_n": s["peak_force_n"], "axial_subsidence_mm": s["axial_subsidence_mm"],
            "rotation_deg": s["rotation_deg"], "max_rotation_deg": s["max_rotation_deg"],
            "max_abs_fx_n": off["fx_n"], "max_abs_fy_n": off["fy_n"],
            "max_abs_mx_nm": off["mx_nm"], "max_abs_my_nm": off["my_nm"],
            "max_abs_mz_nm": off["mz_nm"],
            "events": "; ".join(e["name"] for e in s["events"]),
            "rig_time_s": status.get("rig_time_s", float(rec[-1, 0]) if len(rec) else math.nan)}


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-").lower() or "step"


def curve_names(path) -> list[str]:
    """The CSV file names `write_curves` will write for a run file."""
    stem = Path(path).stem
    with open_run(path) as f:
        return [f"{stem}_{i:02d}_{_slug(n)}.csv" for i, (n, _) in enumerate(step_curves(f))]


def write_curves(path, folder) -> list[Path]:
    """One CSV per step with data (`<stem>_<NN>_<step>.csv`) in `folder`."""
    folder = Path(folder)
    written = []
    with open_run(path) as f:
        header = csv_header(f["recorded"].attrs["columns"].astype(str))
        for name, (_, rows) in zip(curve_names(path), step_curves(f)):
            p = folder / name
            np.savetxt(p, rows, delimiter=",", header=",".join(header), comments="", fmt="%.9g")
            written.append(p)
    return written


def write_summary(rows: list[dict], path, append: bool = False) -> Path:
    """Summary rows to CSV; `append` adds to an existing table (header written once)."""
    p = Path(path)
    new = not (append and p.exists() and p.stat().st_size > 0)
    if not new:
        check_summary_table(p)
    with p.open("w" if new else "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY_FIELDS)
        if new:
            w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return p


def check_summary_table(path, flag: str = "--append") -> None:
    """Refuse to append to a CSV that is not a summary table of this layout."""
    from protocols.outputs import OutputError
    p = Path(path)
    if p.is_dir():
        raise OutputError(flag, str(p), "a CSV file (this is a folder)")
    if not p.exists() or p.stat().st_size == 0:
        return
    with p.open(newline="") as fh:
        header = next(csv.reader(fh), [])
    if header != list(SUMMARY_FIELDS):
        raise OutputError(flag, str(p), "a summary table with the columns "
                          + ",".join(SUMMARY_FIELDS))
