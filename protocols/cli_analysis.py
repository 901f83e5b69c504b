"""`vivo-bench plot FILE.h5 [...] --out FIG.png` and `vivo-bench score A.h5 B.h5`.

plot: the axial and rotational subsidence vs axial force of one or several recorded
runs on one figure (the tracker path when the file has one, as the report does).
score: rates run B against run A (the reference) on their common force range, for
both curves: R^2, RMSE and the CORA-style ratings (protocols/curve_metrics.py).
Exit status: 0, or 2 for a bad input (a missing file, no loaded data).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

SOURCES = ("auto", "tracker", "cage")
#: Points of the common force grid the curves are compared on.
GRID_POINTS = 500


def register(sub) -> None:
    p = sub.add_parser("plot", help="re-plot one or several recorded runs on one figure")
    p.add_argument("files", nargs="+", metavar="FILE.h5")
    p.add_argument("--out", required=True, metavar="FIG.png", help="the figure to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--source", default="auto", choices=SOURCES,
                   help="subsidence from the tracker path (auto: when recorded) or the cage pose")
    p.set_defaults(func=_plot)
    q = sub.add_parser("score", help="rate run B against run A (R^2, RMSE, CORA-style)")
    q.add_argument("reference", metavar="A.h5")
    q.add_argument("candidate", metavar="B.h5")
    q.add_argument("--source", default="auto", choices=SOURCES)
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=_score)


def _curves(paths, source):
    from protocols.errors import RecordingError
    from protocols.run_plots import curves_from_file
    out = []
    for path in paths:
        if not Path(path).is_file():
            raise RecordingError("FILE.h5", str(path), "an existing run file")
        c = curves_from_file(path, source)
        if len(c.force_n) < 10:
            raise RecordingError("FILE.h5", str(path), "a run that reached its ramp")
        c.label = f"{c.label} ({Path(path).name})"
        out.append(c)
    return out


def _plot(args) -> int:
    from protocols.outputs import check_file, prepare
    from protocols.run_plots import plot_subsidence
    path = prepare(check_file("--out", args.out, args.overwrite, suffixes=(".png",)))
    curves = _curves(args.files, args.source)
    plot_subsidence(curves, path)
    print(f"wrote {path} ({len(curves)} run{'s' if len(curves) > 1 else ''})")
    return 0


def score_runs(a, b) -> dict:
    """Scores of run curves b against a on their common force range."""
    from protocols.curve_metrics import score
    from protocols.run_plots import on_force_grid
    lo = max(a.force_n.min(), b.force_n.min(), 0.0)
    hi = min(a.force_n.max(), b.force_n.max())
    grid = np.linspace(lo, hi, GRID_POINTS)
    (ax_a, rot_a), (ax_b, rot_b) = on_force_grid(a, grid), on_force_grid(b, grid)
    return {"force_range_n": [float(lo), float(hi)],
            "axial_subsidence_mm": score(ax_b, ax_a).to_dict(),
            "rotational_subsidence_deg": score(rot_b, rot_a).to_dict()}


def _score(args) -> int:
    a, b = _curves([args.reference, args.candidate], args.source)
    res = {"reference": args.reference, "candidate": args.candidate, **score_runs(a, b)}
    if args.json:
        print(json.dumps(res))
        return 0
    lo, hi = res["force_range_n"]
    print(f"{b.label} against {a.label}, force {lo:.0f}-{hi:.0f} N ({GRID_POINTS} points)")
    keys = ("r2", "rmse", "corridor", "phase", "size", "shape", "cora")
    print(f"{'curve':34s}" + "".join(f"{k:>10s}" for k in keys))
    for name, unit in (("axial_subsidence_mm", "mm"), ("rotational_subsidence_deg", "deg")):
        s = res[name]
        print(f"{name + ' (RMSE ' + unit + ')':34s}" + "".join(f"{s[k]:10.4f}" for k in keys))
    return 0
