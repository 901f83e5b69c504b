"""`vivo-bench run fc|bsj ...` and `vivo-bench compare ...`: run the SOP and print its summary.

The CLI only parses, calls protocols.sop (which drives the rig command API) and
prints. Exit status: protocols/outcomes.py (0 completed, 3 event stop, 4 aborted, 5
interrupted by SIGINT / SIGTERM: one line on stderr, the file records it).
"""
from __future__ import annotations

import json
import math
import sys

from solver.factory import SPECIMENS
from solver.materials import FOAM_FAMILIES

ROWS = (("peak_force_n", "peak force (N)", "{:.1f}"),
        ("axial_subsidence_mm", "axial subsidence (mm)", "{:.3f}"),
        ("rotation_deg", "rotation at peak (deg, + = weaker foam)", "{:.3f}"),
        ("max_rotation_deg", "max |rotation| (deg)", "{:.3f}"),
        ("offaxis_max.fx_n", "max |Fx| (N)", "{:.3f}"),
        ("offaxis_max.fy_n", "max |Fy| (N)", "{:.3f}"),
        ("offaxis_max.mx_nm", "max |Mx| (N.m)", "{:.4f}"),
        ("offaxis_max.my_nm", "max |My| (N.m)", "{:.4f}"),
        ("offaxis_max.mz_nm", "max |Mz| (N.m)", "{:.4f}"),
        ("exit_status", "exit status", "{}"),
        ("sim_s", "rig time (s)", "{:.1f}"),
        ("wall_s", "wall time (s)", "{:.3f}"),
        ("realtime_factor", "real-time factor (x)", "{:.0f}"))


def _common(p) -> None:
    p.add_argument("--specimen", default="winkler", choices=SPECIMENS)
    p.add_argument("--material", default="CF-Issa", choices=sorted(FOAM_FAMILIES))
    p.add_argument("--gains", default=None, metavar="FILE.toml",
                   help="gain set (default: the shipped pre-calibrated servo response)")
    p.add_argument("--speedup", type=float, default=1.0, help="waveform speed-up (default 1)")
    p.add_argument("--tick-ms", type=float, default=None, help="control tick in ms (default 1)")
    p.add_argument("--preload-n", type=float, default=10.0, help="VL pre-load in N (SOP: 10)")
    p.add_argument("--peak-n", type=float, default=4000.0, help="ramp peak in N (SOP: 4000)")
    p.add_argument("--astm-pushrod", action="store_true",
                   help="BSJ pushrod 38 cm (ASTM F2267) instead of the study's 12.7 cm")
    p.add_argument("--sample-id", default=None, help="SB-<MMDD>-<NN>-<A|B> (default: today, 01, A)")
    p.add_argument("--coordinates", default=None, choices=("cartesian", "grood_suntay"),
                   help="coordinate setting for reporting the cage angles (BSJ: Cartesian)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def register(sub) -> None:
    p = sub.add_parser("run", help="run the FC or BSJ standard operating procedure")
    p.add_argument("setup", choices=("fc", "bsj"))
    _common(p)
    p.add_argument("--out", default=None, metavar="FILE.h5", help="record the run to HDF5")
    p.set_defaults(func=_run)
    q = sub.add_parser("compare", help="run FC and BSJ on the same specimen, side by side")
    _common(q)
    q.add_argument("--out", default=None, metavar="DIR",
                   help="write both runs (fc.h5, bsj.h5), the figures, summary.csv and "
                        "report.html into this folder")
    q.set_defaults(func=_compare)


def _kwargs(args) -> dict:
    return {"specimen": args.specimen, "material": args.material, "gains": args.gains,
            "speedup": args.speedup, "overwrite": args.overwrite,
            "tick_s": None if args.tick_ms is None else args.tick_ms * 1e-3,
            "preload_n": args.preload_n, "peak_n": args.peak_n, "sample": args.sample_id,
            "rig_options": {"astm_pushrod": args.astm_pushrod}, "coordinates": args.coordinates}


def _status(summaries) -> int:
    from protocols.outcomes import exit_code
    summaries = list(summaries)
    for s in summaries:
        if s["exit_status"] == "interrupted":
            print(f"vivo-bench: {s['setup']} run interrupted ({s['reason']}) at rig time "
                  f"{s['sim_s']:.2f} s; the rig holds"
                  + (f"; {s['out']} records it" if s.get("out") else ""), file=sys.stderr)
    return exit_code([s["exit_status"] for s in summaries])


def _run(args) -> int:
    from protocols.sop import run_sop
    s = run_sop(args.setup, out=args.out, handle_signals=True, **_kwargs(args))
    print(json.dumps(s) if args.json else table({args.setup: s}))
    return _status([s])


def _compare(args) -> int:
    from protocols import report
    from protocols.outputs import check_folder, prepare_folder
    from protocols.sop import compare
    if args.out is not None:
        check_folder("--out", args.out, report.REPORT_FILES, args.overwrite)
        prepare_folder(args.out)
    res = compare(out=args.out, handle_signals=True, **_kwargs(args))
    written = {}
    if args.out is not None and set(res) == {"fc", "bsj"} and all(
            s["exit_status"] != "interrupted" for s in res.values()):
        written = report.write_report(args.out, res)
    print(json.dumps(res) if args.json else table(res))
    if written and not args.json:
        print(f"wrote {args.out}: " + ", ".join(p.name for p in written.values()))
    return _status(res.values())


def _get(d: dict, dotted: str):
    for k in dotted.split("."):
        d = d.get(k, math.nan) if isinstance(d, dict) else math.nan
    return d


def table(summaries: dict[str, dict]) -> str:
    """Summaries side by side, one column per setup."""
    names = list(summaries)
    first = next(iter(summaries.values()))
    lines = [f"specimen {first['specimen']}, material {first['material']}, "
             f"speedup {first['speedup']:g}, tick {first['tick_s'] * 1e3:g} ms",
             f"{'':42s}" + "".join(f"{n.upper():>14s}" for n in names)]
    for key, label, fmt in ROWS:
        cells = []
        for n in names:
            v = _get(summaries[n], key)
            cells.append(fmt.format(v) if not (isinstance(v, float) and math.isnan(v)) else "-")
        lines.append(f"{label:42s}" + "".join(f"{c:>14s}" for c in cells))
    for n in names:
        for e in summaries[n]["events"]:
            lines.append(f"{n.upper()} event: {e['name']} ({e['action']}) in {e['step']} "
                         f"at {e['rig_time_s']:.2f} s")
    return "\n".join(lines)
