"""Where the time of a rig-driven SPH run goes, against the solver's own cage ramp.

    .venv/bin/python benchmarks/sph_profile.py [--resolution 8] [--peak-n 4000]
        [--setup fc] [--whole] [--tag NAME]
    .venv/bin/python benchmarks/sph_profile.py --resolve-profile 8,16 [--tag NAME]
    .venv/bin/python benchmarks/sph_profile.py --step-cost 8,16,32 [--tag NAME]

Runs (1) the FC (or BSJ) SOP on the SPH specimen to the peak hold (`--whole`: SOP
13's return too) and (2) `solver.sph.drivers.cage_force_ramp` over the same load
(0 to the peak, every cage DOF free as under the FC weld's zero-load axes), each
under cProfile, and writes benchmarks/results/sph_profile_<setup>_<N>[_<tag>].json:

- SPH steps, re-solves, steps per re-solve (moving and holding), re-solves per kN;
- the wall time per SPH step split into categories (`CATEGORIES`): the SPH pair
  passes, the wall ghosts, neighbour rebuilds, contact, integration and monitor,
  the step's Python glue, the proxy / re-solve Python, the rig's tick loop and
  acquisition, the rest. Self time of each function; numpy and other builtins are
  given to their callers' categories in proportion to the calls' time;
- the same two runs' wall times without the profiler, so its overhead shows.

`--resolve-profile`: only the rig specimen's re-solves (FC weld, the cage pressed to
30, 60, ... 180 um), one of them under cProfile split the same way, the later ones
timed plainly (wall and CPU ms per step): a re-solve's steps at the rig's counts.

SPH step and re-solve counts are deterministic; wall times are what this shared
machine gave (the load average is recorded before and after).
"""
from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
import time
from pathlib import Path

import numpy as np

from protocols.sop import run_sop
from solver.sph.specimen import SphOptions

OUT = Path(__file__).parent / "results"

#: Category of a function: the first (module path part, function name or None) that
#: matches its file and name; None matches any function of the file.
CATEGORIES = (
    ("SPH pair passes", (("sph/forces.py", "_gradient_half"), ("sph/forces.py", "_merge_overflow"),
                         ("sph/forces.py", "finish_gradient"),
                         ("sph/forces.py", "_accelerations_half"), ("sph/forces.py", "accelerations"),
                         ("sph/forces.py", "gradient_pairs"), ("sph/stress.py", None))),
    ("wall ghosts", (("sph/ghosts.py", None), ("sph/forces.py", "gradient_sums"),
                     ("sph/forces.py", "ghost_accelerations"),
                     ("sph/integrator.py", "_mirror_kinematics"))),
    ("neighbour rebuilds and checks", (("sph/neighbours.py", None),
                                       ("sph/integrator.py", "_rebuild"))),
    ("contact (walls, cage)", (("sph/walls.py", None), ("sph/contact.py", None),
                               ("sph/bodies.py", "body_contacts"), ("sph/bodies.py", "pack"))),
    ("integration, monitor, checkpoints", (("sph/integrator.py", "advance"),
                                          ("sph/integrator.py", "_checkpoint"),
                                          ("sph/particles.py", None), ("sph/monitor.py", None),
                                          ("sph/bodies.py", None))),
    ("SPH step Python glue", (("sph/integrator.py", None), ("numba/", None))),
    ("proxy / re-solve Python", (("solver/sph/specimen.py", None), ("solver/proxy.py", None),
                                 ("solver/specimen.py", None), ("solver/fixtures.py", None),
                                 ("solver/dispatch.py", None), ("sph/output.py", None))),
    ("cage force ramp driver", (("sph/drivers.py", None),)),
    ("rig tick loop", (("rig/tick_loop.py", None), ("rig/machine.py", None))),
    ("rig acquisition and recording", (("rig/", None), ("protocols/", None))),
)


def category(filename: str, func: str) -> str | None:
    f = filename.replace("\\", "/")
    for name, rules in CATEGORIES:
        for part, fn in rules:
            if part in f and (fn is None or fn == func):
                return name
    return None


def breakdown(prof: cProfile.Profile) -> dict:
    """Self time (s) per category; builtins ('~' files) go to their callers'."""
    st = pstats.Stats(prof).stats
    out: dict[str, float] = {}

    def add(cat, t):
        out[cat or "other"] = out.get(cat or "other", 0.0) + t

    for (fname, _, func), (_, _, tt, _, callers) in st.items():
        if fname != "~" and category(fname, func) is not None:
            add(category(fname, func), tt)
            continue
        # a builtin (or a file of no category): its callers' categories, by their share
        shares = [(category(cf, cfn), ctt) for (cf, _, cfn), (_, _, ctt, _) in callers.items()]
        tot = sum(s for _, s in shares)
        if tot <= 0.0 or fname != "~":
            add(category(fname, func), tt)
            continue
        for cat, s in shares:
            add(cat, tt * s / tot)
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def per_kn(forces: np.ndarray, peak: float) -> list[dict]:
    edges = np.arange(0.0, peak + 1000.0, 1000.0)
    return [{"from_kn": lo / 1e3, "to_kn": hi / 1e3,
             "resolves": int(np.sum((forces >= lo) & (forces < hi)))}
            for lo, hi in zip(edges[:-1], edges[1:])]


def rig_run(a, profile: bool) -> dict:
    seen = {}
    step_of = {"name": None}

    def hook(engine):
        seen["foam"] = engine.rig.watch_specimen_resolves(lambda foam, rec: seen.setdefault(
            "steps_of", []).append(step_of["name"]))

        def sub(name, doc):
            if name == "samples":
                step_of["name"] = doc.get("step")
                if not a.whole and str(doc.get("step", "")).startswith("return"):
                    engine.rig.request_stop()
        engine.subscribe(sub)

    prof = cProfile.Profile() if profile else None
    t = time.perf_counter()
    if prof:
        prof.enable()
    s = run_sop(a.setup, specimen="sph", speedup=10.0, peak_n=a.peak_n, engine_hook=hook,
                trackers=False, rig_options={"specimen_options": {"sph_options": SphOptions(
                    resolution=a.resolution)}})
    if prof:
        prof.disable()
    wall = time.perf_counter() - t
    foam = seen["foam"]
    recs = foam.records
    steps = np.array([r.steps for r in recs])
    settle = np.array([r.settle_steps for r in recs])
    fz = np.array([r.wrench[2] for r in recs])
    names = seen.get("steps_of", [None] * len(recs))
    per_step = {}
    for r, nm in zip(recs, names):
        p = per_step.setdefault(nm or "", {"resolves": 0, "sph_steps": 0, "settle_steps": 0})
        p["resolves"] += 1
        p["sph_steps"] += r.steps
        p["settle_steps"] += r.settle_steps
    ramp = np.array([n == "ramp" for n in names])
    res = {"exit_status": s.get("exit_status"), "reason": s.get("reason"),
           "particles": foam.particles, "sph_steps": foam.sph_steps, "resolves": len(recs),
           "rebuilds": int(foam.sim.rebuilds),
           "steps_per_resolve_mean": float(steps.mean()) if steps.size else 0.0,
           "steps_per_resolve_median": float(np.median(steps)) if steps.size else 0.0,
           "move_steps": int((steps - settle).sum()), "settle_steps": int(settle.sum()),
           "settle_windows_mean": float(np.mean([r.windows for r in recs])) if recs else 0.0,
           "free_flight_resolves": int(np.sum(steps == 0)),
           "ramp_resolves_per_kn": per_kn(fz[ramp], a.peak_n) if ramp.any() else [],
           "per_plan_step": per_step, "wall_s": wall, "sph_wall_s": foam.wall_s,
           "axial_subsidence_mm": s.get("axial_subsidence_mm"), "rotation_deg": s.get("rotation_deg")}
    if prof:
        res["profile_s"] = breakdown(prof)
        res["profile_ms_per_sph_step"] = {k: 1e3 * v / max(foam.sph_steps, 1)
                                          for k, v in res["profile_s"].items()}
    return res


def ramp_run(a, profile: bool) -> dict:
    from solver.sph.drivers import cage_force_ramp
    locked = (False,) * 6 if a.setup == "fc" else (True, True, False, True, True, True)
    prof = cProfile.Profile() if profile else None
    t = time.perf_counter()
    if prof:
        prof.enable()
    r = cage_force_ramp(max_force=a.peak_n, resolution=a.resolution, edge=22.4e-3,
                        locked=locked)
    if prof:
        prof.disable()
    wall = time.perf_counter() - t
    res = {"particles": int(r.sim.p.n), "sph_steps": int(r.sim.steps),
           "rebuilds": int(r.sim.rebuilds), "wall_s": wall, "max_ke_ratio": r.max_ke_ratio,
           "locked": list(locked), "axial_subsidence_mm": float(r.history.depth_m[-1] * 1e3)}
    if prof:
        res["profile_s"] = breakdown(prof)
        res["profile_ms_per_sph_step"] = {k: 1e3 * v / max(r.sim.steps, 1)
                                          for k, v in res["profile_s"].items()}
    return res


def step_cost(resolutions, steps: int, repeats: int = 3) -> list[dict]:
    """ms per SPH step of the rig's specimen (sandwich, cage pressed 50 um into it at
    the re-solve pace) at each resolution, on the threads numba has (medians of
    `repeats` runs of `steps` steps after a warm-up), for the estimates at 32 and 64.
    Also the CPU time per step (process_time: this process's own cores' time, which a
    loaded machine inflates less than the wall) and, beside each, the same figures of
    solver/sph/benchmark.py's punch case at that resolution, whose quiet throughput is
    on record: the ratio of the two carries the quiet figure over to the rig's specimen."""
    import numba
    from solver.sph.benchmark import indenter_case
    from solver.sph.specimen import SphFoam

    def timed(sim, foam=None):
        walls, cpus = [], []
        with sim.threads():
            sim.run(10)
            for _ in range(repeats):
                t, c = time.perf_counter(), time.process_time()
                sim.run(steps)
                walls.append(time.perf_counter() - t)
                cpus.append(time.process_time() - c)
        return walls, cpus
    out = []
    for r in resolutions:
        t_build = time.perf_counter()
        foam = SphFoam("CF-Issa", SphOptions(resolution=r))
        build_s = time.perf_counter() - t_build
        sim = foam.sim
        foam._from = np.zeros(6)
        foam._to = np.array([0.0, 0.0, -50e-6, 0.0, 0.0, 0.0])
        foam._t0, foam._t1 = 0.0, 50e-6 / (foam.options.speed_fraction * foam.wave_speed)
        walls, cpus = timed(sim)
        ms = 1e3 * float(np.median(walls)) / steps
        punch = indenter_case(r)
        p_walls, p_cpus = timed(punch)
        out.append({"per_edge": r, "particles": int(sim.p.n), "ms_per_step": ms,
                    "ms_per_step_all": [1e3 * w / steps for w in walls],
                    "cpu_ms_per_step": 1e3 * float(np.median(cpus)) / steps,
                    "particle_steps_per_s": sim.p.n / (ms * 1e-3), "build_s": build_s,
                    "threads": 1 if sim.p.n < 4096 else int(numba.get_num_threads()),
                    "transit_steps": foam.transit_s / sim.dt,
                    "benchmark_punch": {"particles": int(punch.p.n),
                                        "ms_per_step": 1e3 * float(np.median(p_walls)) / steps,
                                        "cpu_ms_per_step": 1e3 * float(np.median(p_cpus)) / steps}})
    return out


def resolve_profile(resolutions, depths_um=(30.0, 60.0, 90.0, 120.0, 150.0, 180.0),
                    profiled=2) -> list[dict]:
    """One re-solve's SPH steps at each resolution, split by `CATEGORIES`: the rig's
    specimen (FC weld: the cage pose is the target) pressed by re-solves to each of
    `depths_um` in turn, the first `profiled` (warm-up and compile) left out of the
    timing, the next one under cProfile, the rest timed plainly (ms per step, median)."""
    from solver.sph.specimen import SphFoam
    out = []
    for r in resolutions:
        foam = SphFoam("CF-Issa", SphOptions(resolution=r))
        block = foam.initial_state()
        plain, prof_res = [], None
        for k, d in enumerate(depths_um):
            pose = np.array([0.0, 0.0, -d * 1e-6, 0.0, 0.0, 0.0])
            s0 = foam.sph_steps
            prof = cProfile.Profile() if k == profiled else None
            t, c = time.perf_counter(), time.process_time()
            if prof:
                prof.enable()
            foam.resolve(block, pose)
            if prof:
                prof.disable()
            wall = time.perf_counter() - t
            cpu = time.process_time() - c
            steps = foam.sph_steps - s0
            if prof:
                b = breakdown(prof)
                prof_res = {"depth_um": d, "sph_steps": steps, "wall_s": wall, "cpu_s": cpu,
                            "profile_ms_per_sph_step": {c: 1e3 * v / max(steps, 1)
                                                        for c, v in b.items()}}
            elif k > profiled:
                plain.append({"depth_um": d, "sph_steps": steps,
                              "ms_per_step": 1e3 * wall / max(steps, 1),
                              "cpu_ms_per_step": 1e3 * cpu / max(steps, 1)})
        p = foam.sim
        out.append({"per_edge": r, "particles": int(p.p.n),
                    "ghosts": int(p.ghosts.n), "rows_next_to_a_wall": int(p.ghost_rows.size),
                    "profiled_resolve": prof_res, "plain_resolves": plain,
                    "ms_per_step_median": float(np.median([q["ms_per_step"] for q in plain])),
                    "cpu_ms_per_step_median": float(np.median([q["cpu_ms_per_step"]
                                                               for q in plain])),
                    "fz_n": float(block[__import__("solver.codes", fromlist=["X_W0"]).X_W0 + 2])})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", type=int, default=8)
    ap.add_argument("--peak-n", type=float, default=4000.0)
    ap.add_argument("--setup", choices=("fc", "bsj"), default="fc")
    ap.add_argument("--whole", action="store_true", help="SOP 13's return too")
    ap.add_argument("--no-ramp", action="store_true", help="skip the cage_force_ramp comparison")
    ap.add_argument("--no-plain", action="store_true", help="skip the runs without profiler")
    ap.add_argument("--tag", default="")
    ap.add_argument("--step-cost", default=None, metavar="N,N,..",
                    help="only the ms per SPH step at these resolutions (writes "
                         "sph_step_cost[_TAG].json)")
    ap.add_argument("--steps", type=int, default=20, help="steps per --step-cost repeat")
    ap.add_argument("--resolve-profile", default=None, metavar="N,N,..",
                    help="only one re-solve's steps, profiled, at these resolutions (writes "
                         "sph_resolve_profile[_TAG].json)")
    ap.add_argument("--depths-um", default=None, metavar="D,D,..",
                    help="--resolve-profile's cage depths (um; default 30,60,...,180: the "
                         "first two warm up, the third is profiled, the rest timed plainly)")
    a = ap.parse_args(argv)
    depths = resolve_profile.__defaults__[0]
    if a.depths_um is not None:
        if not a.resolve_profile:
            ap.error("--depths-um: only with --resolve-profile")
        try:
            depths = tuple(float(v) for v in a.depths_um.split(","))
        except ValueError:
            ap.error(f"--depths-um {a.depths_um}: comma-separated depths in um")
        if len(depths) < 3 or any(not 0.0 < d <= 2000.0 for d in depths):
            ap.error(f"--depths-um {a.depths_um}: at least 3 depths in (0, 2000] um "
                     "(two warm up, the third is profiled)")
    load0 = os.getloadavg()
    command = "benchmarks/sph_profile.py " + " ".join(sys.argv[1:] if argv is None else argv)
    for mode, run, stem in (("resolve_profile", lambda rs: resolve_profile(rs, depths), "sph_resolve_profile"),
                            ("step_cost", lambda rs: step_cost(rs, a.steps), "sph_step_cost")):
        if getattr(a, mode):
            res = {"command": command, "numba_threads": int(__import__("numba").get_num_threads()),
                   mode: run([int(v) for v in getattr(a, mode).split(",")]),
                   "machine": {"load_average_before": load0, "load_average_after": os.getloadavg(),
                               "note": "shared 2-core machine: as measured"}}
            name = stem + (f"_{a.tag}" if a.tag else "") + ".json"
            (OUT / name).write_text(json.dumps(res, indent=1, default=float))
            print(json.dumps(res, indent=1, default=float))
            return 0
    res = {"command": "benchmarks/sph_profile.py " + " ".join(sys.argv[1:] if argv is None else argv),
           "numba_threads": int(__import__("numba").get_num_threads()),
           "rig_profiled": rig_run(a, True)}
    if not a.no_plain:
        res["rig_plain"] = {k: v for k, v in rig_run(a, False).items()
                            if k in ("sph_steps", "resolves", "wall_s", "sph_wall_s")}
    if not a.no_ramp:
        res["ramp_profiled"] = ramp_run(a, True)
        if not a.no_plain:
            res["ramp_plain"] = {k: v for k, v in ramp_run(a, False).items()
                                 if k in ("sph_steps", "wall_s")}
    res["machine"] = {"load_average_before": load0, "load_average_after": os.getloadavg(),
                      "note": "shared 2-core machine (other engineers' and the lead's jobs): "
                              "wall times as measured; step and re-solve counts deterministic"}
    name = f"sph_profile_{a.setup}_{a.resolution}" + (f"_{a.tag}" if a.tag else "") + ".json"
    (OUT / name).write_text(json.dumps(res, indent=1, default=float))
    print(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
