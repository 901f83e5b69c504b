"""Benchmark: single full FC SOP runs and 100-point sweeps of them (speed-up 1, 1 kHz
tick), the figures of issue 12's speed target.

1. Single runs (`scored_run`, what one sweep point runs): median wall and CPU time of
   `--repeats` runs, and where the CPU time goes (the compiled tick loop with the
   load-cell noise it draws, the 50 Hz record filter, the rest: plan, runner, scoring).
2. Sweeps of `--points` points (ki from 0.5x to 2x the shipped gain) with local
   worker processes (each of `--workers`) and on a dask LocalCluster with the same
   numbers of worker processes (started, and warmed by a 2-point sweep, before the
   clock runs; its start-up is reported). Median of `--sweep-repeats`.

Prints the figures and `uptime`'s load before and after (the machine may be shared:
quote the load with the figures), and writes them as JSON to `--json FILE`.
Never asserted in tests.

    python benchmarks/bench_sweep.py [--specimen winkler|macro|linear] [--points 100]
        [--repeats 5] [--sweep-repeats 1] [--workers 2,1] [--no-dask] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import time


def load_average() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def single_runs(specimen: str, repeats: int) -> dict:
    """Median wall and CPU of full FC runs, with the CPU split by part."""
    import rig.acquisition as acq_mod
    import rig.machine as machine_mod
    from controllers import gains as gainsets
    from protocols.tuning_runs import scored_run

    # the load-cell noise is drawn inside the tick loop (rig/noise.py): counted there
    spent = {"tick_loop": 0.0, "record_filter": 0.0}

    def timed(key, fn):
        def wrapper(*a, **k):
            t = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                spent[key] += time.process_time() - t
        return wrapper

    originals = (machine_mod.run_segment, acq_mod.Acquisition.process)
    machine_mod.run_segment = timed("tick_loop", originals[0])
    acq_mod.Acquisition.process = timed("record_filter", originals[1])
    gs = gainsets.load()
    try:
        scored_run("fc", specimen, "CF-Issa", gs)          # numba cache load, envelopes
        walls, cpus, parts = [], [], []
        for _ in range(repeats):
            for k in spent:
                spent[k] = 0.0
            t, c = time.perf_counter(), time.process_time()
            score = scored_run("fc", specimen, "CF-Issa", gs)
            walls.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
            parts.append(dict(spent))
    finally:
        machine_mod.run_segment, acq_mod.Acquisition.process = originals
    med = {k: statistics.median(p[k] for p in parts) for k in spent}
    med["rest"] = statistics.median(cpus) - sum(med.values())
    return {"specimen": specimen, "repeats": repeats, "exit_status": score.exit_status,
            "wall_s": walls, "cpu_s": cpus, "wall_median_s": statistics.median(walls),
            "cpu_median_s": statistics.median(cpus),
            "cpu_parts_median_s": {k: round(v, 4) for k, v in med.items()}}


def sweeps(specimen: str, points: int, repeats: int, workers: list[int], dask: bool) -> dict:
    from protocols.sweep import make_spec, run_sweep
    spec = make_spec("fc", "SI", {"ki": f"0.5x:2x:{points}"}, specimen=specimen)
    warm = make_spec("fc", "SI", {"ki": "1x:2x:2"}, specimen=specimen)
    out = {}
    for w in workers:
        walls = [run_sweep(spec, workers=w).wall_s for _ in range(repeats)]
        out[f"local_{w}"] = {"wall_s": walls, "median_s": statistics.median(walls),
                             "load_after": load_average()}
        print(f"  {points} points, local {w} workers: median {statistics.median(walls):.1f} s "
              f"{[round(x, 1) for x in walls]}  load {load_average()}", flush=True)
    if dask:
        from distributed import LocalCluster
        for w in workers:
            t0 = time.perf_counter()
            with LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                              dashboard_address=None) as c:
                up = time.perf_counter() - t0
                # the workers import the bench and load the compiled kernels once
                first = run_sweep(warm, scheduler=c.scheduler_address).wall_s
                walls = [run_sweep(spec, scheduler=c.scheduler_address).wall_s
                         for _ in range(repeats)]
            out[f"dask_{w}"] = {"wall_s": walls, "median_s": statistics.median(walls),
                                "cluster_start_s": up, "warm_sweep_2_points_s": first,
                                "load_after": load_average()}
            print(f"  {points} points, dask LocalCluster {w} workers: median "
                  f"{statistics.median(walls):.1f} s {[round(x, 1) for x in walls]} (cluster "
                  f"start {up:.1f} s, warm-up 2 points {first:.1f} s)  load {load_average()}",
                  flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--specimen", default="winkler")
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=5, help="single runs")
    ap.add_argument("--sweep-repeats", type=int, default=1)
    ap.add_argument("--workers", default="2,1", help="comma list of worker counts")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--no-sweep", action="store_true", help="single runs only")
    ap.add_argument("--json", default=None, metavar="FILE")
    a = ap.parse_args()
    t0 = time.perf_counter()
    res = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "cpus": os.cpu_count(), "load_before": load_average()}
    single = single_runs(a.specimen, a.repeats)
    res["single_run"] = single
    print(f"{a.specimen}: full FC run (scored, no trackers) median wall "
          f"{single['wall_median_s']:.2f} s, CPU {single['cpu_median_s']:.2f} s over "
          f"{a.repeats} runs (wall {min(single['wall_s']):.2f}-{max(single['wall_s']):.2f} s); "
          f"CPU parts {single['cpu_parts_median_s']}  load {load_average()}", flush=True)
    if not a.no_sweep:
        res["sweeps"] = sweeps(a.specimen, a.points, a.sweep_repeats,
                               [int(w) for w in a.workers.split(",")], not a.no_dask)
    res["load_after"] = load_average()
    res["total_s"] = time.perf_counter() - t0
    print(f"total {res['total_s']:.0f} s, load before {res['load_before']} after "
          f"{res['load_after']}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
