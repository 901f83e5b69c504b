"""`vivo-bench bench sph` and `vivo-bench indent flat|sharp`: the SPH solver at the CLI.

Parses, calls solver.sph and prints; lengths in mm and forces in N at this edge.
"""
from __future__ import annotations

import argparse
import json

from protocols.outcomes import EXIT_CODES_HELP


def register(sub) -> None:
    bench = sub.choices.get("bench") if hasattr(sub, "choices") else None
    if bench is None:
        bench = sub.add_parser("bench", help="throughput benchmarks")
        bench.add_subparsers(dest="bench_command", required=True)
    bsub = next(a for a in bench._actions if a.dest == "bench_command")
    q = bsub.add_parser("sph", help="full SPH steps: foam block under a flat indenter")
    q.add_argument("--resolution", type=int, default=32, help="particles per edge")
    q.add_argument("--steps", type=int, default=100)
    q.add_argument("--repeats", type=int, default=3)
    q.add_argument("--threads", type=int, default=None)
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_bench)

    p = sub.add_parser("indent", help="chapter-3 indentation protocol on the SPH prism",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog=INDENT_EPILOG + "\n" + EXIT_CODES_HELP)
    p.add_argument("tip", type=str.lower, choices=["flat", "sharp"], help="indenter (flat | sharp)")
    p.add_argument("--material", default="SB-CF-187",
                   help="bone material: preset or FILE.toml[:NAME] (default: SB-CF-187)")
    p.add_argument("--marrow-fraction", type=float, default=0.0,
                   help="share of the particles that are marrow, in [0, 1) (default: 0; the study's "
                        "bone shares 18 %% and 28 %% are 0.82 and 0.72)")
    p.add_argument("--seed", type=int, default=0, help="seed of the marrow draw (default: 0)")
    p.add_argument("--resolution", type=int, default=8,
                   help="particles per 10 mm edge of the 10 x 10 x 20 mm prism (default: 8)")
    p.add_argument("--pacing", choices=["energy", "fixed"], default="energy",
                   help="indenter pace: 'energy' slows down whenever the kinetic / internal "
                        "energy ratio rises above --ke-target (never faster than 'fixed'); "
                        "'fixed' keeps 0.002 of the P-wave speed (default: energy)")
    p.add_argument("--ke-target", type=float, default=None, metavar="R",
                   help="kinetic / internal energy ratio the energy pacing keeps under, in "
                        "(0, 0.05] (default: 0.03)")
    p.add_argument("--out", default=None, metavar="FILE.h5",
                   help="HDF5 file for histories and snapshots (default: none)")
    p.add_argument("--vtk", default=None, metavar="DIR",
                   help="folder for .vtu snapshots: every tenth sample, the final state, and "
                        "the fields at 0, 6 and 10 mm (indent_depth_NNmm.vtu, indent_depths.pvd)")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="cross-section figure of density and plastic strain at 0, 6 and 10 mm "
                        "(default: none)")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.add_argument("--yes", action="store_true",
                   help=f"run even when the estimated wall time exceeds "
                        f"{COST_LIMIT_S / 3600:g} h on this machine")
    p.add_argument("--quiet", action="store_true",
                   help="no progress line on stderr (it is off anyway when stderr is not a "
                        "terminal)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_indent)


#: Wall-time estimate of `indent`: seconds per particle-step on the 2-core machine (the
#: README's benchmark: 1.07 M particle-steps/s on 2 threads) x particles (2 r^3 for the
#: 10 x 10 x 20 mm prism) x steps. The staircase takes 2564 r steps at its initial time
#: step (total time / dt at r = 4 and 8; dt follows the particle spacing), more when
#: the smoothing length shrinks, and up to 1 / Pacing.min_factor (8x) more where the
#: energy pacing slows a ramp, so the estimate is a lower bound.
SECONDS_PER_PARTICLE_STEP = 1.0e-6
STEPS_PER_RESOLUTION = 2564.0
#: Beyond this estimated wall time `indent` asks for --yes before it starts.
COST_LIMIT_S = 3600.0

INDENT_EPILOG = f"""Progress (depth, force, percent, time left) is drawn on stderr when it is a
terminal (--quiet turns it off). A run estimated to take more than
{COST_LIMIT_S / 3600:g} h says so and needs --yes. A run is quasi-static when in every
increment the largest kinetic energy is at most 5 % of the indenter's work (force over
depth) at the increment's end (solver/sph/quasi_static.py says why: at first contact the
internal energy is ~0 and the sample ratio KE/IE means nothing); otherwise a warning
names the increment and the JSON has "quasi_static": false. The JSON keeps the largest
sample KE/IE as well ("max_ke_ratio", per increment too). The default --pacing energy
slows the indenter (never speeds it past the fixed pace) whenever KE/IE stays above
--ke-target for two samples; it acts after a burst, not on it.
--out, --vtk and --plot include the fields at 0, 6 and 10 mm.

examples:
  vivo-bench indent flat --resolution 8 --plot flat.png
  vivo-bench indent sharp --marrow-fraction 0.72 --seed 1 --out sharp.h5 --json
"""


def estimated_indent_wall_s(resolution: int) -> float:
    """Rough wall time (s) of an indent run on this machine (see the constants): 21 s at
    resolution 8, 5.6 min at 16, 1.5 h at 32, 6 days at 100."""
    particles = 2.0 * resolution ** 3
    return SECONDS_PER_PARTICLE_STEP * particles * STEPS_PER_RESOLUTION * resolution


def _bench(args) -> int:
    from solver.sph.benchmark import measure
    r = measure(args.resolution, args.steps, args.threads, args.repeats)
    keys = ("particles", "steps", "threads", "particle_steps_per_s", "wall_s")
    if args.json:
        print(json.dumps({k: r[k] for k in keys}))
    else:
        print(f"{r['particles']} particles x {r['steps']} steps on {r['threads']} threads: "
              f"{r['particle_steps_per_s'] / 1e6:.3f} M particle-steps/s "
              f"(median of {r['repeats']}, {r['wall_s']:.3f} s)")
    return 0


def _indent(args) -> int:
    import sys
    from pathlib import Path

    from protocols.outputs import check_file, check_folder, prepare, prepare_folder
    from protocols.progress import Progress, format_duration
    from solver.sph import SimulationError, drivers, output
    from solver.sph.errors import SPHInputError
    from solver.materials import resolve
    from solver.materials.errors import MaterialError
    # every input is checked here, under its flag's name, before anything is allocated
    if args.resolution < 1:
        raise SPHInputError("--resolution", args.resolution, "an integer >= 1")
    if not (0.0 <= args.marrow_fraction < 1.0):     # also refuses NaN
        raise SPHInputError("--marrow-fraction", args.marrow_fraction,
                            "[0, 1) (the share of marrow particles; 1 would leave no bone)")
    if args.seed < 0:
        raise SPHInputError("--seed", args.seed, "an integer >= 0")
    from solver.sph.pacing import FIXED, KE_TARGET, KE_TARGET_RANGE, Pacing
    from solver.sph.quasi_static import verdict
    if args.ke_target is not None and args.pacing != "energy":
        raise SPHInputError("--ke-target", args.ke_target,
                            "only with --pacing energy (the fixed pace has no target)")
    target = KE_TARGET if args.ke_target is None else args.ke_target
    if not (KE_TARGET_RANGE[0] < target <= KE_TARGET_RANGE[1]):     # also refuses NaN
        raise SPHInputError("--ke-target", args.ke_target,
                            f"({KE_TARGET_RANGE[0]:g}, {KE_TARGET_RANGE[1]:g}] (a kinetic / "
                            f"internal energy ratio under the quasi-static bound)")
    pacing = Pacing(ke_target=target) if args.pacing == "energy" else FIXED
    try:
        resolve(args.material)
    except MaterialError as exc:
        raise MaterialError(exc.field, exc.value, exc.allowed, context="--material") from None
    out = check_file("--out", args.out, args.overwrite, suffixes=(".h5", ".hdf5")) if args.out else None
    plot = check_file("--plot", args.plot, args.overwrite, suffixes=(".png", ".pdf", ".svg")) \
        if args.plot else None
    vtk = check_folder("--vtk", args.vtk, ["indent_final.vtu", output.DEPTH_PVD], args.overwrite) \
        if args.vtk else None
    est = estimated_indent_wall_s(args.resolution)
    if est > COST_LIMIT_S and not args.yes:
        print(f"vivo-bench: indent at --resolution {args.resolution} "
              f"({2 * args.resolution ** 3} particles) is estimated at {format_duration(est)} "
              f"of wall time on this machine; add --yes to run it", file=sys.stderr)
        return 2
    writer = None
    snap_every = 10
    state = {"k": 0}
    bar = Progress(total=10.0, unit="mm", label=f"{args.tip} indent", quiet=args.quiet)

    def on_sample(sim, hist):
        state["k"] += 1
        bar.update(max(hist.depth_m) * 1e3 if hist.depth_m else 0.0,
                   note=f"force {hist.force_n[-1]:.1f} N" if hist.force_n else "")
        if state["k"] % snap_every:
            return
        if writer is not None:
            writer.snapshot(sim)
        if vtk is not None:
            output.write_vtu(vtk / f"indent_{state['k']:05d}.vtu", sim)

    if vtk is not None:
        prepare_folder(vtk)
    if out is not None:
        writer = output.H5Writer(prepare(out), {"protocol": "indent", "tip": args.tip,
                                                "material": args.material,
                                                "marrow_fraction": args.marrow_fraction,
                                                "seed": args.seed, "resolution": args.resolution,
                                                "pacing": pacing.mode,
                                                "ke_target": pacing.ke_target
                                                if pacing.mode == "energy" else float("nan")})
    try:
        r = drivers.indent(args.tip, args.material, args.marrow_fraction, args.seed,
                           args.resolution, on_sample=on_sample, pacing=pacing)
        bar.close()
        if writer is not None:
            writer.history(r.history.arrays())
            writer.history({"pace_factor": r.pacing["factor"],
                            "pace_factor_time_s": r.pacing["factor_time_s"]})
            writer.f.attrs["pace_min_factor_used"] = r.pacing["min_factor_used"]
            writer.snapshot(r.sim)
            writer.depth_snapshots(r.snapshots)
    except SimulationError as err:
        bar.close("failed")
        if writer is not None:
            writer.history(err.history.arrays())
        print(f"vivo-bench: simulation failed: {err}", file=sys.stderr)
        return 4
    finally:
        if writer is not None:
            writer.close()
    if vtk is not None:
        output.write_vtu(vtk / "indent_final.vtu", r.sim)
        output.write_depth_vtus(vtk, r.snapshots)
    if plot is not None:
        output.plot_depth_sections(r.snapshots, prepare(plot),
                                   title=f"{args.tip} tip, {args.material}, marrow "
                                         f"{args.marrow_fraction:g}, {args.resolution} per 10 mm")
    h = r.history
    qs = verdict(r.increments)
    quasi = qs["quasi_static"]
    res = {"depth_mm": [d * 1e3 for d in h.depth_m], "force_n": list(h.force_n),
           "peak_force_n": r.peak_force_n, "particles": r.sim.p.n, "wall_s": r.wall_s,
           "max_ke_ratio": r.max_ke_ratio, "quasi_static": quasi,
           "quasi_static_test": qs["test"], "ke_work_ratio_max": qs["ke_work_ratio_max"],
           "worst_increment_depth_mm": qs["worst_increment_depth_mm"],
           "momentum_form": r.sim.num.momentum_form,
           "ke_ratio_limit": qs["limit"], "increments": r.increments,
           "pacing": {k: v for k, v in r.pacing.items() if k not in ("factor", "factor_time_s")},
           "snapshot_depths_mm": [sn.depth_m * 1e3 for sn in r.snapshots]}
    if not quasi:
        print(f"vivo-bench: warning: not quasi-static: in the increment to "
              f"{qs['worst_increment_depth_mm']:g} mm the kinetic energy reached "
              f"{qs['ke_work_ratio_max']:.3g} of the indenter's work (> {qs['limit']:g}); "
              f"inertia may carry part of the force", file=sys.stderr)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"{args.tip} indent, {res['particles']} particles: peak {res['peak_force_n']:.1f} N, "
              f"max KE/W {res['ke_work_ratio_max']:.3g} (sample KE/IE "
              f"{res['max_ke_ratio']:.3g}), {pacing.mode} pacing (slowest "
              f"{r.pacing['min_factor_used']:.3g} x the fixed pace), {res['wall_s']:.1f} s")
        for inc in r.increments:
            print(f"  {inc['depth_mm']:5.1f} mm: loading {inc['ramp_force_n']:8.1f} N, "
                  f"end of hold {inc['hold_force_n']:8.1f} N, max KE/W "
                  f"{inc.get('ke_work_ratio', float('nan')):.3g} (sample KE/IE <= "
                  f"{inc.get('max_ke_ratio', float('nan')):.3g}), ramp {inc['ramp_s'] * 1e3:.2f} ms")
    return 0
