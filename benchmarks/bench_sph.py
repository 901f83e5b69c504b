"""Throughput of a full SPH step at 32^3 on 1 and 2 threads (medians of repeats).

    PYTHONPATH=. python benchmarks/bench_sph.py [--resolution 32] [--steps 100] [--repeats 5]
"""
import argparse
import json

import numba

from solver.sph.benchmark import measure


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", type=int, default=32)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
        r = measure(args.resolution, args.steps, threads, args.repeats)
        print(json.dumps(r))


if __name__ == "__main__":
    main()
