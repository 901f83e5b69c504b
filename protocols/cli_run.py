"""`vivo-bench run fc|bsj ...` and `vivo-bench compare ...`: run the SOP and print its summary.

The CLI only parses, calls protocols.sop (which drives the rig command API) and
prints. Exit status: 0 when the plan completed or an event monitor stopped it (the
event is in the summary), 3 when the run aborted (e.g. unstable gains).
"""
from __future__ import annotations

import json
import math

from solver.factory import DEFAULT as DEFAULT_SPECIMEN, SPECIMENS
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
    p.add_argument("--specimen", default=DEFAULT_SPECIMEN, choices=SPECIMENS,
                   help=f"specimen model (default {DEFAULT_SPECIMEN}; macro: the macro-element calibrated to SPH)")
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
    q.add_argument("--out", default=None, metavar="PREFIX",
                   help="record both runs to PREFIX-fc.h5 and PREFIX-bsj.h5")
    q.set_defaults(func=_compare)


def _kwargs(args) -> dict:
    return {"specimen": args.specimen, "material": args.material, "gains": args.gains,
            "speedup": args.speedup, "overwrite": args.overwrite,
            "tick_s": None if args.tick_ms is None else args.tick_ms * 1e-3,
            "preload_n": args.preload_n, "peak_n": args.peak_n, "sample": args.sample_id,
            "rig_options": {"astm_pushrod": args.astm_pushrod}, "coordinates": args.coordinates}


def _status(summaries) -> int:
    return 3 if any(s["exit_status"] == "aborted" for s in summaries) else 0


def _run(args) -> int:
    from protocols.sop import run_sop
    s = run_sop(args.setup, out=args.out, **_kwargs(args))
    print(json.dumps(s) if args.json else table({args.setup: s}))
    return _status([s])


def _compare(args) -> int:
    from protocols.sop import compare
    res = compare(out=args.out, **_kwargs(args))
    print(json.dumps(res) if args.json else table(res))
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
