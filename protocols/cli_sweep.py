"""`vivo-bench sweep ...`: run a grid of gain sets for one axis as full SOP runs.

    vivo-bench sweep --setup fc --axis SI --kp 0.5x:2x:10 [--ki A:B:N] [--kd A:B:N]
        [--specimen ...] [--excitation sop|step-ramp] [--workers N | --scheduler ADDR]
        [--out FILE.h5]
        [--plot FILE.png] [--best-gains FILE.toml] [--json] [--resume] [--quiet]

JSON keys: points, best (gains and scores, or null when no point is feasible),
wall_s, table (the HDF5 path or null), plus csv, plot, failed, resumed, objective.
Exit status: 0 every point ran, 4 some points failed (kept as failed rows), 5
interrupted (the finished points are in the table; --resume continues), 2 bad input.
"""
from __future__ import annotations

import json
import math
import signal
import sys
from pathlib import Path

from protocols.progress import Progress
from protocols.tuning_runs import EXCITATIONS
from solver.factory import SPECIMENS
from solver.materials import FOAM_FAMILIES


def register(sub) -> None:
    p = sub.add_parser("sweep", help="gain sweep over full SOP runs, scored; local or on dask")
    p.add_argument("--setup", required=True, choices=("fc", "bsj"))
    p.add_argument("--axis", required=True, help="AP | ML | SI (VL) | AA | FE | IE")
    for k in ("kp", "ki", "kd"):
        p.add_argument(f"--{k}", default=None, metavar="A:B:N",
                       help=f"{k} from A to B in N points (a bound may be '0.5x': times the start gain)")
    p.add_argument("--specimen", default="winkler", choices=SPECIMENS)
    p.add_argument("--material", default="CF-Issa", choices=sorted(FOAM_FAMILIES))
    p.add_argument("--gains", default=None, metavar="FILE.toml",
                   help="start gain set: the other gains and the 'x' multiples (default shipped)")
    p.add_argument("--excitation", default="sop", choices=EXCITATIONS,
                   help="each point runs the full SOP (default) or the short standard "
                        "excitation: a 1 kN VL force step, then 20 s of the SOP's ramp")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="SOP waveform speed-up of every run (default 1: the SOP's rate)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default 2; not with --scheduler)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run the points on this dask.distributed cluster")
    p.add_argument("--out", default=None, metavar="FILE.h5",
                   help="result table (HDF5, written as points finish; CSV beside it)")
    p.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    p.add_argument("--overwrite", action="store_true",
                   help="replace existing --out (a new sweep), --plot and --best-gains files")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="heat map of the objective")
    p.add_argument("--best-gains", default=None, metavar="FILE.toml",
                   help="write the best point's gains (the swept axis) as a gains file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=_sweep)


def _sweep(args) -> int:
    from controllers import gains as gainsets
    from protocols.executor import check_placement
    from protocols.outputs import check_file, prepare
    from protocols.sweep import SweepError, make_spec, run_sweep
    from protocols.sweep_table import write_csv

    ranges = {k: getattr(args, k) for k in ("kp", "ki", "kd") if getattr(args, k) is not None}
    workers = check_placement(args.scheduler, args.workers, 2)
    if not (math.isfinite(args.speedup) and 0.1 <= args.speedup <= 1000):
        raise SweepError("--speedup", args.speedup, "0.1 to 1000")
    if args.resume and args.out is None:
        raise SweepError("--resume", True, "with --out FILE.h5 (the sweep to continue)")
    outs = [(flag, path, suffixes, resume) for flag, path, suffixes, resume in (
        ("--out", args.out, (".h5", ".hdf5"), args.resume), ("--plot", args.plot, (".png",), None),
        ("--best-gains", args.best_gains, (".toml",), None)) if path is not None]
    for flag, path, suffixes, resume in outs:
        check_file(flag, path, args.overwrite, suffixes=suffixes, resume=resume)
    start = gainsets.load(args.gains)
    spec = make_spec(args.setup, args.axis, ranges, args.specimen, args.material, start,
                     args.speedup, args.excitation)
    for _, path, _, _ in outs:
        prepare(path)
    old = signal.signal(signal.SIGTERM, _raise_interrupt)
    bar = Progress(total=len(spec.points()), unit="points", label="sweep", quiet=args.quiet)
    try:
        with bar:
            res = run_sweep(spec, workers, args.scheduler, args.out, args.resume,
                            lambda done, total, elapsed: bar.update(done), args.overwrite)
    except KeyboardInterrupt:
        where = f"kept in {args.out}; --resume continues" if args.out else "not kept (no --out)"
        print(f"vivo-bench sweep: interrupted; the finished points are {where}", file=sys.stderr)
        return 5
    finally:
        signal.signal(signal.SIGTERM, old)
    csv_path = None
    if args.out:
        csv_path = str(Path(args.out).with_suffix(".csv"))
        write_csv(csv_path, spec, res.rows)
    best = res.best()
    if args.plot:
        _plot(res, best, args.plot)
    if args.best_gains and best is not None:
        Path(args.best_gains).write_text(gainsets.to_toml(
            res.best_gains(), [("force", spec.axis)],
            f"best point of a vivo-bench sweep ({spec.setup}, {spec.axis}, {spec.specimen}); "
            f"objective {res.objective} = {best[res.objective]:.6g}"))
    out = {"points": len(res.rows), "best": None if best is None else {
               "gains": {k: best[k] for k in spec.grids},
               "scores": {k: v for k, v in best.items() if k not in spec.grids}},
           "wall_s": res.wall_s, "table": args.out, "csv": csv_path, "plot": args.plot,
           "best_gains": args.best_gains if best is not None else None,
           "failed": res.failed, "resumed": res.resumed, "objective": res.objective,
           "excitation": spec.excitation,
           "workers": None if args.scheduler else workers, "scheduler": args.scheduler}
    print(json.dumps(out) if args.json else _text(res, best))
    return 4 if res.failed else 0


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _text(res, best) -> str:
    spec = res.spec
    keys = list(spec.grids)
    lines = [f"sweep {spec.setup.upper()} {spec.axis} on {spec.specimen} ({spec.excitation}): "
             f"{len(res.rows)} points "
             f"in {res.wall_s:.1f} s ({res.resumed} from the file, {res.failed} failed); "
             f"objective {res.objective}"]
    head = "".join(f"{k:>12s}" for k in keys) + f"{res.objective:>16s}{'pm_deg':>9s}{'ok':>5s}  events"
    lines.append(head)
    from protocols.sweep import feasible
    for r in sorted(res.rows, key=lambda r: (not feasible(r), r[res.objective]))[:10]:
        lines.append("".join(f"{r[k]:12.4g}" for k in keys) + f"{r[res.objective]:16.5g}"
                     f"{r['pm_deg']:9.1f}{'yes' if feasible(r) else 'no':>5s}  {r['events']}")
    lines.append("best: " + ("none feasible" if best is None else
                             ", ".join(f"{k} = {best[k]:.5g}" for k in keys)))
    return "\n".join(lines)


def _plot(res, best, path: str) -> None:
    from protocols.sweep import feasible
    from protocols.sweep import gain_units
    from protocols.tune_plots import heatmap
    spec = res.spec
    keys = list(spec.grids)
    xk = keys[0]
    yk = keys[1] if len(keys) > 1 else None
    rows = res.rows
    x = [r[xk] for r in rows]
    y = [r[yk] for r in rows] if yk else None
    z = [r[res.objective] for r in rows]
    b = None if best is None else (best[xk], best[yk] if yk else None, best[res.objective])
    unit = "N" if res.objective.endswith("_n") else "N.m"
    heatmap(x, y, z, [feasible(r) for r in rows], b, f"{xk} ({gain_units(spec.axis, xk)})",
            f"{yk} ({gain_units(spec.axis, yk)})" if yk else "", f"{res.objective} ({unit})",
            path, f"sweep {spec.setup.upper()} {spec.axis} on {spec.specimen} "
            f"({len(rows)} {'full SOP runs' if spec.excitation == 'sop' else 'step-ramp runs'})")
