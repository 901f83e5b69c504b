"""Benchmark: wall time of a 100-point sweep of full FC SOP runs (speed-up 1, 1 kHz
tick) on the linear (fast) specimen: local worker processes (1 and 2) and a dask
LocalCluster (1 and 2 worker processes, started before the clock runs). Medians over
`repeats` (default 3) for each; never asserted in tests.

    python benchmarks/bench_sweep.py [repeats] [points] [specimen]
"""
from __future__ import annotations

import statistics
import sys
import time


def main() -> None:
    from distributed import LocalCluster

    from protocols.sweep import make_spec, run_sweep
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    points = int(sys.argv[2]) if len(sys.argv) > 2 else 100
    specimen = sys.argv[3] if len(sys.argv) > 3 else "linear"
    spec = make_spec("fc", "SI", {"ki": f"0.5x:2x:{points}"}, specimen=specimen)
    run_sweep(make_spec("fc", "SI", {"ki": "1x:1x:1"}, specimen=specimen), workers=1)  # warm
    res = {}
    for w in (2, 1):
        res[f"local {w}"] = [run_sweep(spec, workers=w).wall_s for _ in range(repeats)]
        print(f"local {w} workers: {res[f'local {w}']}", flush=True)
    for w in (2, 1):
        with LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                          dashboard_address=None) as c:
            run_sweep(make_spec("fc", "SI", {"ki": "1x:2x:2"}, specimen=specimen),
                      scheduler=c.scheduler_address)   # workers import and load the kernels
            res[f"dask {w}"] = [run_sweep(spec, scheduler=c.scheduler_address).wall_s
                                for _ in range(repeats)]
        print(f"dask {w} workers: {res[f'dask {w}']}", flush=True)
    for k, v in res.items():
        print(f"{points} points, {specimen}, {k}: median {statistics.median(v):.1f} s "
              f"(min {min(v):.1f}, max {max(v):.1f})")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - t0:.0f} s")
