"""A/B of the SPH step's throughput (solver.sph.benchmark.measure) of source trees on one host.

Rounds of fresh processes alternating two (or more) trees (A, B, A, B, ...; A, B, C,
A, B, C, ... for three), on 1 and on 2 threads; each process builds the 32^3
benchmark case, warms up (compiling the kernels is not timed) and times `--repeats`
runs of `--steps` steps. The medians pool every timed run of a tree and thread
count. On a shared host whose speed drifts, only the ratio of trees measured this
way means something. Each run's process CPU
time is kept too: on one thread it is the run's work, whatever else held the core
(the wall time includes that), so on a loaded host its ratio is the steadier one; on
two threads it counts both threads' work, not how fast they finish together.
Every ratio is against the first tree (B/A, C/A).
Run `python benchmarks/bench_sph_ab.py TREE_A TREE_B [TREE_C ...] [--rounds 3] [--steps 20]
[--repeats 3] [--resolution 32] [--json FILE]` (each tree a checkout, e.g. `git worktree add`).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

#: One process: the tree's own `measure`, and the process CPU time of each timed run
#: (its `Simulation.run` calls after the warm-up's), which works on any tree.
PROBE = """
import json, sys, time
from solver.sph import integrator
from solver.sph.benchmark import measure
cpu = []
run = integrator.Simulation.run
def timed(self, *a, **k):
    c0 = time.process_time()
    out = run(self, *a, **k)
    cpu.append(time.process_time() - c0)
    return out
integrator.Simulation.run = timed
r = measure(*(int(a) for a in sys.argv[1:6]))
r["cpu_s_all"] = cpu[1:]
print(json.dumps(r))
"""


def one(tree: str, resolution: int, steps: int, threads: int, repeats: int, warmup: int) -> dict:
    env = dict(os.environ, PYTHONPATH=tree, NUMBA_NUM_THREADS="2")
    out = subprocess.run([sys.executable, "-c", PROBE, str(resolution), str(steps), str(threads),
                          str(repeats), str(warmup)], cwd=tree, env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", metavar="TREE")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=30)
    ap.add_argument("--resolution", type=int, default=32)
    ap.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    for name, v, lo in (("--rounds", args.rounds, 1), ("--steps", args.steps, 1),
                        ("--repeats", args.repeats, 1), ("--warmup", args.warmup, 0),
                        ("--resolution", args.resolution, 4)):
        if v < lo:
            ap.error(f"{name} {v}: must be >= {lo}")
    if len(args.trees) < 2:
        ap.error(f"TREE: {len(args.trees)} given, need at least 2 to compare")
    threads = [int(t) for t in args.threads.split(",")]
    if any(t not in (1, 2) for t in threads):
        ap.error(f"--threads {args.threads}: each must be 1 or 2 (this is a 2-core benchmark)")
    res = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "cpus": os.cpu_count(), "rounds": args.rounds, "steps": args.steps,
           "repeats": args.repeats, "resolution": args.resolution,
           "measure": "solver.sph.benchmark.measure: full production step, particle-steps/s",
           "load_before": [round(x, 2) for x in os.getloadavg()], "processes": []}
    walls = {(t, n): [] for t in args.trees for n in threads}
    cpus = {(t, n): [] for t in args.trees for n in threads}
    parts = 0
    for _ in range(args.rounds):
        for n in threads:
            for t in args.trees:
                r = one(t, args.resolution, args.steps, n, args.repeats, args.warmup)
                parts = r["particles"]
                walls[(t, n)] += r["wall_s_all"]
                cpus[(t, n)] += r["cpu_s_all"]
                res["processes"].append({"tree": t, "threads": n, "wall_s_all": r["wall_s_all"],
                                         "cpu_s_all": r["cpu_s_all"],
                                         "load_1min": round(os.getloadavg()[0], 2)})
                print(f"{t} {n} thr: wall {[round(w, 3) for w in r['wall_s_all']]}, "
                      f"cpu {[round(w, 3) for w in r['cpu_s_all']]}", flush=True)
    res["load_after"] = [round(x, 2) for x in os.getloadavg()]
    res["particles"] = parts
    res["result"] = {}
    for n in threads:
        meds = {}
        cmeds = {}
        for t in args.trees:
            xs = walls[(t, n)]
            cs = cpus[(t, n)]
            med = statistics.median(xs)
            meds[t] = med
            cmeds[t] = statistics.median(cs)
            res["result"][f"{t} {n} threads"] = {
                "median_wall_s": round(med, 4), "min_s": round(min(xs), 4),
                "max_s": round(max(xs), 4), "runs": len(xs),
                "particle_steps_per_s": round(parts * args.steps / med),
                "median_cpu_s": round(cmeds[t], 4), "cpu_min_s": round(min(cs), 4),
                "cpu_max_s": round(max(cs), 4)}
        a = args.trees[0]
        line = f"{n} thread(s): A {parts * args.steps / meds[a] / 1e6:.3f} M"
        for k, b in enumerate(args.trees[1:]):
            name = "BCDEFGH"[k] if k < 7 else f"T{k + 1}"
            res["result"][f"ratio {name}/A {n} threads"] = round(meds[a] / meds[b], 3)
            res["result"][f"cpu ratio {name}/A {n} threads"] = round(cmeds[a] / cmeds[b], 3)
            line += (f", {name} {parts * args.steps / meds[b] / 1e6:.3f} M ({name}/A "
                     f"{meds[a] / meds[b]:.3f}, CPU time {cmeds[a] / cmeds[b]:.3f})")
        print(line + " particle-steps/s")
    print(f"load average before {res['load_before']}, after {res['load_after']}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
