"""`vivo-bench calibrate --from-sph`: fit the macro-element to SPH probe runs.

Runs (or reads from the cache) the SPH probes of solver/calibration_probes.py for a
foam family at a resolution, fits the macro-element by least squares
(solver/calibration.py), writes the calibration TOML with its provenance and prints
the residual per probe and the element against the SPH at 1-4 kN (mm, deg).
A probe run that fails stops the calibration naming it; nothing is written.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from protocols.outcomes import EXIT_ABORTED, EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_CODES_HELP

RESOLUTION_RANGE = (4, 32)
REPORT_FORCES_N = (1000.0, 2000.0, 3000.0, 4000.0)


def register(sub) -> None:
    from solver.materials import FOAM_FAMILIES
    p = sub.add_parser("calibrate", help="fit the macro-element specimen to SPH probe runs",
                       epilog=EXIT_CODES_HELP)
    p.add_argument("--from-sph", action="store_true",
                   help="calibrate from SPH probe runs (the only source: required)")
    p.add_argument("--material", default="CF-Issa", choices=sorted(FOAM_FAMILIES),
                   help="foam family of the sandwich (default CF-Issa)")
    p.add_argument("--resolution", type=int, default=8,
                   help="SPH particles per cube edge (default 8, the shipped sets' resolution)")
    p.add_argument("--out", required=True, metavar="FILE.toml", help="calibration file to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--cache", default=None, metavar="DIR",
                   help="probe-result cache (default: the package's solver/calibration_data)")
    p.add_argument("--rerun", action="store_true", help="run every probe even if cached")
    p.add_argument("--cached-only", action="store_true",
                   help="run no SPH: fit the cached probes (the two sandwich pushes are required; "
                        "a missing uniform or held-out probe is left out and said so)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=_calibrate)


def _bad(flag: str, value, allowed: str) -> int:
    print(f"vivo-bench: error: {flag} = {value!r} is invalid; allowed: {allowed}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _calibrate(args) -> int:
    from protocols.progress import Progress
    from solver import calibration, calibration_probes as cp
    if not args.from_sph:
        return _bad("--from-sph", False, "given: the macro-element is calibrated to SPH probe "
                    "runs only")
    lo, hi = RESOLUTION_RANGE
    if not lo <= args.resolution <= hi:
        return _bad("--resolution", args.resolution, f"an integer in [{lo}, {hi}] particles per edge")
    from protocols.outputs import check_file, prepare
    out = check_file("--out", args.out, args.overwrite, suffixes=(".toml",))
    cache = Path(args.cache) if args.cache else cp.DATA_DIR
    if args.cache and not cache.is_dir():
        return _bad("--cache", args.cache, "an existing directory")
    if args.cached_only and args.rerun:
        return _bad("--cached-only", True, "not with --rerun")
    prepare(out)
    results = {}
    todo = []
    from solver.errors import SpecimenError
    for spec in cp.PROBES:
        try:
            hit = None if args.rerun else cp.load(args.material, args.resolution, spec.name, cache)
        except SpecimenError as err:
            return _bad("--cache", str(cache), f"a cache whose probe files are usable ({err}); "
                        "or --rerun")
        if hit is None and args.cached_only:
            if spec.name in calibration.REQUIRED:
                return _bad("--cached-only", True, f"a cache holding probe {spec.name} for "
                            f"{args.material} at {args.resolution} per edge ({cache})")
            print(f"vivo-bench: note: probe {spec.name} not cached: left out", file=sys.stderr)
        elif hit is None:
            todo.append(spec)
        else:
            results[spec.name] = hit
    try:
        with Progress(total=max(len(todo), 1), unit="probes", label="SPH probes",
                      quiet=args.quiet) as bar:
            for i, spec in enumerate(todo):
                def on_sample(sim, hist, i=i, name=spec.name):
                    bar.update(i + min(len(hist.time_s) / 160.0, 1.0), note=name)
                results[spec.name] = cp.run_probe(spec, args.material, args.resolution,
                                                  on_sample=on_sample)
                cp.save(results[spec.name], cache)
            bar.update(max(len(todo), 1), final=True)
    except cp.ProbeFailed as err:
        print(f"vivo-bench: calibration stopped: {err}; nothing written", file=sys.stderr)
        return EXIT_ABORTED
    except KeyboardInterrupt:
        print("vivo-bench: calibration interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    try:
        cal = calibration.calibrate(results)
    except calibration.FitFailed as err:
        print(f"vivo-bench: calibration stopped: {err}; nothing written", file=sys.stderr)
        return EXIT_ABORTED
    calibration.write(cal, out)
    report = calibration.report(cal, results)
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"{cal.material} at {cal.resolution} per edge -> {out}")
    print("residual per probe (RMS of errors over each quantity's range):")
    for name, r in report["residual"].items():
        print(f"  {name:18s} {r:.4f}")
    print("force_kN  probe               SPH_mm  macro_mm  SPH_deg  macro_deg")
    for row in report["table"]:
        print(f"  {row['force_kn']:4.1f}    {row['probe']:18s} {row['sph_subsidence_mm']:6.3f}  "
              f"{row['macro_subsidence_mm']:8.3f}  {row['sph_tilt_deg']:7.2f}  "
              f"{row['macro_tilt_deg']:9.2f}")
    return 0
