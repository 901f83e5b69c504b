"""The FC vs BSJ report: figures, the summary table (CSV) and a one-page HTML report.

`write_report(folder, summaries)` reads the two runs' HDF5 files (fc.h5, bsj.h5 in
the folder) and writes, beside them:

- `axial_subsidence_vs_force.png`, `rotational_subsidence_vs_force.png`: both
  set-ups on one figure each, from the optical-tracker path (Appendix C) as in the
  laboratory; `subsidence_vs_force.png` both panels side by side (the README's);
- `summary.csv`: one row per quantity (unit in its own column), one column per set-up;
  the subsidence at the peak both from the tracker and from the specimen's own cage
  pose, so the two can be compared;
- `report.html`: one page with the run metadata, the figures, the table and links.

REPORT_FILES lists every name, so the CLI can check them all before any work.
"""
from __future__ import annotations

import csv
import html
import json
import math
from pathlib import Path

import numpy as np

from protocols.recording import documents, metadata, open_run, run_status
from protocols.run_plots import curves_from_file, plot_subsidence

SETUPS = ("fc", "bsj")
FIGURES = {"axial": "axial_subsidence_vs_force.png",
           "rotation": "rotational_subsidence_vs_force.png",
           "both": "subsidence_vs_force.png"}
REPORT_FILES = tuple(f"{s}.h5" for s in SETUPS) + tuple(FIGURES.values()) + (
    "summary.csv", "report.html")

#: (key in the summary, label, unit, format); dotted keys reach into nested dicts.
TABLE = (("peak_force_n", "peak force", "N", "{:.1f}"),
         ("tracker_axial_subsidence_mm", "axial subsidence at peak (tracker)", "mm", "{:.3f}"),
         ("axial_subsidence_mm", "axial subsidence at peak (cage pose)", "mm", "{:.3f}"),
         ("tracker_rotation_deg", "rotational subsidence at peak (tracker)", "deg", "{:.3f}"),
         ("rotation_deg", "rotational subsidence at peak (cage pose)", "deg", "{:.3f}"),
         ("max_rotation_deg", "max |rotation| (cage pose)", "deg", "{:.3f}"),
         ("offaxis_max.fx_n", "max |Fx|", "N", "{:.3f}"),
         ("offaxis_max.fy_n", "max |Fy|", "N", "{:.3f}"),
         ("offaxis_max.mx_nm", "max |Mx|", "N.m", "{:.4f}"),
         ("offaxis_max.my_nm", "max |My|", "N.m", "{:.4f}"),
         ("offaxis_max.mz_nm", "max |Mz|", "N.m", "{:.4f}"),
         ("tracker_dropped_frames", "tracker frames dropped", "-", "{}"),
         ("exit_status", "exit status", "-", "{}"),
         ("sim_s", "rig time", "s", "{:.1f}"),
         ("wall_s", "wall time", "s", "{:.2f}"))


def _get(d: dict, dotted: str):
    for k in dotted.split("."):
        d = d.get(k, math.nan) if isinstance(d, dict) else math.nan
    return d


def _cell(fmt: str, v) -> str:
    return "-" if isinstance(v, float) and math.isnan(v) else fmt.format(v)


def tracker_at_peak(curves) -> dict:
    """Tracker-path subsidence at the peak force of a run's curves."""
    if not len(curves.force_n):
        return {}
    k = int(np.argmax(curves.force_n))
    return {"tracker_axial_subsidence_mm": float(curves.axial_mm[k]),
            "tracker_rotation_deg": float(curves.rotation_deg[k])}


def write_report(folder, summaries: dict[str, dict]) -> dict[str, Path]:
    """Write the figures, summary.csv and report.html into `folder` (fc.h5, bsj.h5 are
    there already); returns {name: path}. Adds the tracker values to `summaries`."""
    d = Path(folder)
    written = {}
    curves, meta = [], {}
    for s in SETUPS:
        if s not in summaries:
            continue
        c = curves_from_file(d / f"{s}.h5")
        curves.append(c)
        summaries[s].update(tracker_at_peak(c))
        with open_run(d / f"{s}.h5") as f:
            meta[s] = metadata(f)
            meta[s]["stop"] = run_status(f)
            meta[s]["events"] = documents(f, "events")
            summaries[s]["tracker_dropped_frames"] = int(np.sum(f["tracker/frames"][:, 1] == 0))
    for which, name in FIGURES.items():
        written[name] = plot_subsidence(curves, d / name, which).path
    written["summary.csv"] = _write_csv(d / "summary.csv", summaries)
    written["report.html"] = _write_html(d / "report.html", summaries, meta, curves)
    return written


def _write_csv(path: Path, summaries: dict) -> Path:
    names = [s for s in SETUPS if s in summaries]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["quantity", "unit"] + [n.upper() for n in names])
        for key, label, unit, fmt in TABLE:
            w.writerow([label, unit] + [_cell(fmt, _get(summaries[n], key)) for n in names])
    return path


def _write_html(path: Path, summaries: dict, meta: dict, curves) -> Path:
    e = html.escape
    names = [s for s in SETUPS if s in summaries]
    first = meta[names[0]]
    rows = "".join(
        f"<tr><td>{e(label)}</td><td>{e(unit)}</td>"
        + "".join(f"<td>{e(_cell(fmt, _get(summaries[n], key)))}</td>" for n in names) + "</tr>"
        for key, label, unit, fmt in TABLE)
    runs = "".join(
        f"<tr><td>{n.upper()}</td><td>{e(str(meta[n].get('sample_id', '')))}</td>"
        f"<td><a href='{n}.h5'>{n}.h5</a></td><td>{e(str(meta[n].get('uid', '')))}</td>"
        f"<td>{e(meta[n]['stop'].get('exit_status', ''))}: {e(meta[n]['stop'].get('reason', ''))}"
        f"</td><td>{e('; '.join(ev['name'] + ' (' + ev['action'] + ')' for ev in meta[n]['events']) or 'none')}"
        f"</td></tr>" for n in names)
    versions = ", ".join(f"{k} {v}" for k, v in first.get("versions", {}).items())
    spec = first.get("specimen", {})
    src = ", ".join(sorted({c.source for c in curves}))
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>vivo-bench: FC vs BSJ</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:1em auto}}
table{{border-collapse:collapse}}td,th{{border:1px solid #bbb;padding:2px 8px;text-align:right}}
td:first-child{{text-align:left}}img{{max-width:49%}}</style></head><body>
<h1>Interbody-cage subsidence: force control (FC) vs ball-and-socket joint (BSJ)</h1>
<p>Specimen {e(str(spec.get('name', '')))}, material {e(str(first.get('material', '')))};
gains {e(str(first.get('gains', {}).get('name', '')))}; control tick
{1e3 * float(first.get('tick_s', 0.0)):g} ms, waveform speed-up {float(first.get('speedup', 1.0)):g};
SOP: {e(str(first.get('preload_n', '')))} N pre-load, linear ramp to {e(str(first.get('peak_n', '')))} N
at {e(str(first.get('cycle_hz', '')))} Hz, +/-9 mm VL hard stop, return to start. Subsidence from the {e(src)}
(Appendix C), relative to the reference after the pre-load; rotation positive towards the
weaker (20 PCF) foam.</p>
<h2>Runs</h2>
<table><tr><th>set-up</th><th>sample ID</th><th>file</th><th>uid</th><th>stop</th><th>events</th></tr>
{runs}</table>
<h2>Subsidence vs axial force</h2>
<img src="{FIGURES['axial']}" alt="axial subsidence vs force">
<img src="{FIGURES['rotation']}" alt="rotational subsidence vs force">
<h2>Summary</h2>
<table><tr><th>quantity</th><th>unit</th>{''.join(f'<th>{n.upper()}</th>' for n in names)}</tr>
{rows}</table>
<p><a href="summary.csv">summary.csv</a>. Software: {e(versions)}.</p>
</body></html>
"""
    path.write_text(page)
    return path
