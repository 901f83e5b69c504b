"""The velocity-gradient pass of an older revision against this tree's, in one process.

    .venv/bin/python benchmarks/bench_sph_gradient_ab.py [--rev 7078f4c] [--threads 1]
        [--calls 15]

Loads `git show REV:solver/sph/forces.py` as a module of its own, builds the 32^3
benchmark case, runs 20 steps, and then calls both passes alternately on that same
state. It checks that the two give identical sums and prints the median wall and CPU
time of each. Both passes run in the same process under the same load, so on a shared
host this ratio is steadier than one between processes. 7078f4c is the last revision
before the one-buffer, split-loop pass.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
import types
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.sph import forces  # noqa: E402
from solver.sph.benchmark import indenter_case  # noqa: E402


def old_forces(rev: str) -> types.ModuleType:
    """forces.py at `rev`, compiled afresh (not cached) as module `forces_<rev>`."""
    src = subprocess.run(["git", "show", f"{rev}:solver/sph/forces.py"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    src = src.replace("from .kernel import", "from solver.sph.kernel import")
    src = src.replace("cache=True", "cache=False")
    mod = types.ModuleType(f"forces_{rev}")
    exec(compile(src, f"forces_{rev}.py", "exec"), mod.__dict__)
    return mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", default="7078f4c")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--calls", type=int, default=15)
    args = ap.parse_args(argv)
    if not 1 <= args.threads <= numba.config.NUMBA_NUM_THREADS:
        ap.error(f"--threads {args.threads}: must be in [1, {numba.config.NUMBA_NUM_THREADS}]")
    if args.calls < 1:
        ap.error(f"--calls {args.calls}: must be >= 1")
    old = old_forces(args.rev)
    numba.set_num_threads(args.threads)
    sim = indenter_case(32)
    sim.run(20)
    p, nl = sim.p, sim.nl
    vols = p.mass / p.rho
    outs = {args.rev: np.zeros((p.n, forces.NVG)), "this tree": np.zeros((p.n, forces.NVG))}
    passes = {args.rev: old.gradient_pairs, "this tree": forces.gradient_pairs}
    for name, f in passes.items():
        f(p.x, p.v, p.h, vols, nl, outs[name])
    same = np.array_equal(*outs.values())
    walls = {name: [] for name in passes}
    cpus = {name: [] for name in passes}
    for _ in range(args.calls):
        for name, f in passes.items():
            c0, t0 = time.process_time(), time.perf_counter()
            f(p.x, p.v, p.h, vols, nl, outs[name])
            walls[name].append(time.perf_counter() - t0)
            cpus[name].append(time.process_time() - c0)
    print(f"{p.n} particles, {nl.index.size} pairs, {args.threads} thread(s); "
          f"sums identical: {same}")
    for name in passes:
        print(f"{name}: wall {1e3 * statistics.median(walls[name]):.1f} ms, "
              f"CPU {1e3 * statistics.median(cpus[name]):.1f} ms (medians of {args.calls})")
    print("load average", open("/proc/loadavg").read().split()[:3])
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
