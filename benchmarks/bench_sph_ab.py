"""A/B of the SPH step's throughput (solver.sph.benchmark.measure) of two source trees on one host.

Rounds of fresh processes alternating the trees (A, B, A, B, ...), on 1 and on 2
threads; each process builds the 32^3 benchmark case, warms up (compiling the kernels
is not timed) and times `--repeats` runs of `--steps` steps. The medians pool every
timed run of a tree and thread count. On a shared host whose speed drifts, only the
ratio of the two trees measured this way means something.
Run `python benchmarks/bench_sph_ab.py TREE_A TREE_B [--rounds 3] [--steps 20]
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

PROBE = ("import json, sys; from solver.sph.benchmark import measure; "
         "print(json.dumps(measure(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), "
         "int(sys.argv[4]), int(sys.argv[5]))))")


def one(tree: str, resolution: int, steps: int, threads: int, repeats: int, warmup: int) -> dict:
    env = dict(os.environ, PYTHONPATH=tree, NUMBA_NUM_THREADS="2")
    out = subprocess.run([sys.executable, "-c", PROBE, str(resolution), str(steps), str(threads),
                          str(repeats), str(warmup)], cwd=tree, env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs=2, metavar="TREE")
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
    threads = [int(t) for t in args.threads.split(",")]
    if any(t not in (1, 2) for t in threads):
        ap.error(f"--threads {args.threads}: each must be 1 or 2 (this is a 2-core benchmark)")
    res = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "cpus": os.cpu_count(), "rounds": args.rounds, "steps": args.steps,
           "repeats": args.repeats, "resolution": args.resolution,
           "measure": "solver.sph.benchmark.measure: full production step, particle-steps/s",
           "load_before": [round(x, 2) for x in os.getloadavg()], "processes": []}
    walls = {(t, n): [] for t in args.trees for n in threads}
    parts = 0
    for _ in range(args.rounds):
        for n in threads:
            for t in args.trees:
                r = one(t, args.resolution, args.steps, n, args.repeats, args.warmup)
                parts = r["particles"]
                walls[(t, n)] += r["wall_s_all"]
                res["processes"].append({"tree": t, "threads": n, "wall_s_all": r["wall_s_all"],
                                         "load_1min": round(os.getloadavg()[0], 2)})
                print(f"{t} {n} thr: {[round(w, 3) for w in r['wall_s_all']]}", flush=True)
    res["load_after"] = [round(x, 2) for x in os.getloadavg()]
    res["particles"] = parts
    res["result"] = {}
    for n in threads:
        meds = {}
        for t in args.trees:
            xs = walls[(t, n)]
            med = statistics.median(xs)
            meds[t] = med
            res["result"][f"{t} {n} threads"] = {
                "median_wall_s": round(med, 4), "min_s": round(min(xs), 4),
                "max_s": round(max(xs), 4), "runs": len(xs),
                "particle_steps_per_s": round(parts * args.steps / med)}
        a, b = args.trees
        res["result"][f"ratio B/A {n} threads"] = round(meds[a] / meds[b], 3)
        print(f"{n} thread(s): A {parts * args.steps / meds[a] / 1e6:.3f} M, "
              f"B {parts * args.steps / meds[b] / 1e6:.3f} M particle-steps/s; B/A {meds[a] / meds[b]:.3f}")
    print(f"load average before {res['load_before']}, after {res['load_after']}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
