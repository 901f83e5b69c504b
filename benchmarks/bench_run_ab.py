"""A/B of the plan CPU (benchmarks/bench_run.py --plan-only) of two source trees on one host.

Rounds of fresh processes, alternating the trees (A, B, A, B, ...), each process a
warm-up then `--repeats` timed runs per setup; the medians pool every timed run of a
tree. On a shared machine the alternation spreads the others' load over both trees.
Run `python benchmarks/bench_run_ab.py TREE_A TREE_B [--rounds 4] [--repeats 3]
[--json FILE] [--kernel] [--paired N [--cpu K]]` (each tree a checkout, e.g. `git worktree add` or `git archive | tar x`);
`--kernel` times the specimen kernel alone on one set of recorded SOP poses
(bench_run.py --replay), the same inputs for both trees.

`--paired N` instead keeps one warm worker process per tree (bench_run.py --serve) and
runs N pairs of plans per setup, the trees' plans back to back (A B, then B A, and
so on), optionally both workers on one CPU (`--cpu K`): each pair sees the same host
state, so the median of the pairs' ratios B / A resolves a few percent where the
pooled medians of fresh processes swing by a third (on this shared host one
process can run 1.7x slower than the next for its whole life).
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


def _tree_stats(xs: list[float], sim_s: float) -> dict:
    med = statistics.median(xs)
    return {"all_s": xs, "median_s": round(med, 4), "min_s": min(xs), "max_s": max(xs),
            "sim_s": sim_s, "realtime_factor": round(sim_s / med, 1)}


def _worker(tree: str, cpu: int | None) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=tree)
    cmd = [sys.executable, str(BENCH), "--serve"]
    if cpu is not None:
        cmd = ["taskset", "-c", str(cpu)] + cmd
    p = subprocess.Popen(cmd, cwd=tree, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         text=True)
    if p.stdout.readline().strip() != "ready":
        raise SystemExit(f"the worker of {tree} did not start")
    return p


def _plan(p: subprocess.Popen, setup: str) -> dict:
    p.stdin.write(setup + "\n")
    p.stdin.flush()
    return json.loads(p.stdout.readline())


def paired(trees: list[str], pairs: int, cpu: int | None) -> dict:
    """`pairs` back-to-back plan pairs per setup from one warm worker per tree."""
    workers = [_worker(t, cpu) for t in trees]
    runs = {t: {"fc": [], "bsj": []} for t in trees}
    sim = {}
    try:
        for k in range(pairs):
            for s in ("fc", "bsj"):
                order = (0, 1) if k % 2 == 0 else (1, 0)
                for i in order:
                    r = _plan(workers[i], s)
                    runs[trees[i]][s].append(r["cpu_s"])
                    sim[s] = r["sim_s"]
    finally:
        for p in workers:
            p.stdin.close()
            p.wait()
    out = {"trees": {}, "ratio_b_over_a": {}}
    for t in trees:
        out["trees"][t] = {}
        for s in ("fc", "bsj"):
            out["trees"][t][s] = _tree_stats(runs[t][s], sim[s])
    for s in ("fc", "bsj"):
        q = sorted(b / a for a, b in zip(runs[trees[0]][s], runs[trees[1]][s]))
        out["ratio_b_over_a"][s] = {"median": round(statistics.median(q), 4),
                                    "quartiles": [round(q[len(q) // 4], 4),
                                                  round(q[(3 * len(q)) // 4], 4)],
                                    "pairs": len(q)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs=2, metavar="TREE")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None, metavar="FILE")
    ap.add_argument("--kernel", action="store_true",
                    help="the specimen kernel alone on the first tree's recorded SOP poses")
    ap.add_argument("--paired", type=int, default=0, metavar="N",
                    help="N back-to-back plan pairs per setup from one warm worker per tree")
    ap.add_argument("--cpu", type=int, default=None, metavar="K",
                    help="with --paired: run both workers on CPU K (taskset)")
    args = ap.parse_args(argv)
    if args.paired:
        res = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               "cpus": os.cpu_count(), "pairs": args.paired, "cpu": args.cpu,
               "measure": "plan CPU, paired warm workers",
               "load_before": [round(x, 2) for x in os.getloadavg()]}
        res.update(paired(args.trees, args.paired, args.cpu))
        res["load_after"] = [round(x, 2) for x in os.getloadavg()]
        for t, v in res["trees"].items():
            for s in ("fc", "bsj"):
                print(f"{t} {s.upper()}: plan CPU median {v[s]['median_s']:.4f} s "
                      f"({v[s]['min_s']:.4f}-{v[s]['max_s']:.4f}, {len(v[s]['all_s'])} runs) -> "
                      f"{v[s]['realtime_factor']:.0f}x", flush=True)
        for s, r in res["ratio_b_over_a"].items():
            print(f"{s.upper()}: B / A per pair median {r['median']:.4f} (quartiles "
                  f"{r['quartiles'][0]:.4f}-{r['quartiles'][1]:.4f}, {r['pairs']} pairs)")
        print(f"load average before {res['load_before']}, after {res['load_after']}")
        if args.json:
            Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
        return 0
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
            res["trees"][t][s] = _tree_stats(xs, sim[s])
            print(f"{t} {s.upper()}: {res['measure']} median {med:.4f} s ({min(xs):.4f}-{max(xs):.4f}, "
                  f"{len(xs)} runs) -> {sim[s] / med:.0f}x", flush=True)
    print(f"load average before {res['load_before']}, after {res['load_after']}")
    tmp.cleanup()
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
