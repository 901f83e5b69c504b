"""Benchmark: crushable-foam stress updates (material-point updates per second).

Runs MaterialTable.update on N points of CF-Issa-20 under a compressive plus
random shear strain increment that yields every point (the return map's Newton
path), and under a small elastic increment, on 1 and 2 threads. Prints medians
of repeated runs; `--json` prints them as one object.

    python benchmarks/bench_materials.py [--points 400000] [--repeats 7] [--json]
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import numba
import numpy as np

from solver.materials import MaterialTable, preset


def _case(table, n, deps_scale, rng):
    deps = rng.normal(0.0, deps_scale, (n, 6))
    deps[:, :3] -= 3 * deps_scale
    sig = np.zeros((n, 6))
    return sig, deps


def measure(points: int, repeats: int, threads: int, plastic: bool) -> float:
    numba.set_num_threads(threads)
    table = MaterialTable.of(preset("CF-Issa-20"))
    rng = np.random.default_rng(0)
    sig, deps = _case(table, points, 0.02 if plastic else 1e-5, rng)
    ids = np.zeros(points, dtype=np.int64)
    table.update(ids[:10], sig[:10], deps[:10], table.new_state(10))  # compile
    rates = []
    for _ in range(repeats):
        state = table.new_state(points)
        t0 = time.perf_counter()
        _, status = table.update(ids, sig, deps, state)
        rates.append(points / (time.perf_counter() - t0))
        if plastic:
            assert (status == 1).all()
    return statistics.median(rates)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=400_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = {"points": a.points, "repeats": a.repeats}
    for threads in (1, 2):
        for plastic in (True, False):
            key = f"{'plastic' if plastic else 'elastic'}_{threads}t_updates_per_s"
            out[key] = measure(a.points, a.repeats, threads, plastic)
    if a.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:32s} {v:,.0f}")


if __name__ == "__main__":
    main()
