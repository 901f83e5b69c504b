"""`vivo-bench bench sph` and `vivo-bench indent flat|sharp`: the SPH solver at the CLI.

Parses, calls solver.sph and prints; lengths in mm and forces in N at this edge.
"""
from __future__ import annotations

import json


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

    p = sub.add_parser("indent", help="chapter-3 indentation protocol on the SPH prism")
    p.add_argument("tip", choices=["flat", "sharp"])
    p.add_argument("--material", default="SB-CF-187")
    p.add_argument("--marrow-fraction", type=float, default=0.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resolution", type=int, default=8, help="particles per 10 mm edge")
    p.add_argument("--out", default=None, help="HDF5 file for histories and snapshots")
    p.add_argument("--vtk", default=None, help="directory for .vtu snapshots")
    p.add_argument("--plot", default=None, help="PNG of the final von Mises cross-section")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_indent)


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
    from pathlib import Path

    import sys

    from solver.sph import SimulationError, drivers, output
    writer = None
    snap_every = 10
    state = {"k": 0}

    def on_sample(sim, hist):
        state["k"] += 1
        if state["k"] % snap_every:
            return
        if writer is not None:
            writer.snapshot(sim)
        if args.vtk:
            output.write_vtu(Path(args.vtk) / f"indent_{state['k']:05d}.vtu", sim)

    if args.out:
        writer = output.H5Writer(args.out, {"protocol": "indent", "tip": args.tip,
                                            "material": args.material,
                                            "marrow_fraction": args.marrow_fraction,
                                            "seed": args.seed, "resolution": args.resolution})
    try:
        r = drivers.indent(args.tip, args.material, args.marrow_fraction, args.seed,
                           args.resolution, on_sample=on_sample)
        if writer is not None:
            writer.history(r.history.arrays())
            writer.snapshot(r.sim)
    except SimulationError as err:
        if writer is not None:
            writer.history(err.history.arrays())
        print(f"vivo-bench: simulation failed: {err}", file=sys.stderr)
        return 3
    finally:
        if writer is not None:
            writer.close()
    if args.vtk:
        output.write_vtu(Path(args.vtk) / "indent_final.vtu", r.sim)
    if args.plot:
        output.plot_section(r.sim, "von_mises", args.plot, bodies=r.sim.bodies)
    h = r.history
    res = {"depth_mm": [d * 1e3 for d in h.depth_m], "force_n": list(h.force_n),
           "peak_force_n": r.peak_force_n, "particles": r.sim.p.n, "wall_s": r.wall_s,
           "max_ke_ratio": r.max_ke_ratio, "increments": r.increments}
    if args.json:
        print(json.dumps(res))
    else:
        print(f"{args.tip} indent, {res['particles']} particles: peak {res['peak_force_n']:.1f} N, "
              f"max KE/IE {res['max_ke_ratio']:.3g}, {res['wall_s']:.1f} s")
        for inc in r.increments:
            print(f"  {inc['depth_mm']:5.1f} mm: loading {inc['ramp_force_n']:8.1f} N, "
                  f"end of hold {inc['hold_force_n']:8.1f} N")
    return 0
