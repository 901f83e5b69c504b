"""A/B of the plan CPU (benchmarks/bench_run.py --plan-only) of two source trees on one host.

Rounds of fresh processes, alternating the trees (A, B, A, B, ...), each process a
warm-up then `--repeats` timed runs per setup; the medians pool every timed run of a
tree. On a shared machine the alternation spreads the others' load over both trees.
Run `python benchmarks/bench_run_ab.py TREE_A TREE_B [--rounds 4] [--repeats 3]
[--json FILE] [--kernel]` (each tree a checkout, e.g. `git worktree add` or `git archive | tar x`);
`--kernel` times the specimen kernel alone on one set of recorded SOP poses
(bench_run.py --replay), the same inputs for both trees.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH = Path(__file__).with_name("bench_run.py")


def one(tree: str, repeats: int, poses: str | None = None) -> dict:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "r.json"
        env = dict(os.environ, PYTHONPATH=tree)
        mode = ["--replay", poses] if poses else ["--plan-only"]
        subprocess.run([sys.executable, str(BENCH), *mode, "--repeats", str(repeats),
                        "--json", str(out)], cwd=tree, env=env, check=True,
                       capture_output=True, text=True)
        r = json.loads(out.read_text())
        return r["kernel"] if poses else r["plan"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs=2, metavar="TREE")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None, metavar="FILE")
    ap.add_argument("--kernel", action="store_true",
                    help="the specimen kernel alone on the first tree's recorded SOP poses")
    args = ap.parse_args(argv)
    tmp = tempfile.TemporaryDirectory()
    poses = None
    if args.kernel:
        poses = str(Path(tmp.name) / "poses.npz")
        subprocess.run([sys.executable, str(BENCH), "--save-poses", poses], cwd=args.trees[0],
                       env=dict(os.environ, PYTHONPATH=args.trees[0]), check=True,
                       capture_output=True, text=True)
    runs = {t: {"fc": [], "bsj": []} for t in args.trees}
    sim = {}
    res = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "cpus": os.cpu_count(), "rounds": args.rounds, "repeats": args.repeats,
           "measure": "specimen kernel, replayed poses" if args.kernel else "plan CPU",
           "load_before": [round(x, 2) for x in os.getloadavg()]}
    for _ in range(args.rounds):
        for t in args.trees:
            r = one(t, args.repeats, poses)
            for s in ("fc", "bsj"):
                runs[t][s] += r[s]["cpu"]["all_s"]
                sim[s] = r[s]["sim_s"] if "sim_s" in r[s] else r[s]["ticks"] / 1000.0
    res["load_after"] = [round(x, 2) for x in os.getloadavg()]
    res["trees"] = {}
    for t in args.trees:
        res["trees"][t] = {}
        for s in ("fc", "bsj"):
            xs = runs[t][s]
            med = statistics.median(xs)
            res["trees"][t][s] = {"all_s": xs, "median_s": round(med, 4), "min_s": min(xs),
                                  "max_s": max(xs), "sim_s": sim[s],
                                  "realtime_factor": round(sim[s] / med, 1)}
            print(f"{t} {s.upper()}: {res['measure']} median {med:.4f} s ({min(xs):.4f}-{max(xs):.4f}, "
                  f"{len(xs)} runs) -> {sim[s] / med:.0f}x", flush=True)
    print(f"load average before {res['load_before']}, after {res['load_after']}")
    tmp.cleanup()
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
