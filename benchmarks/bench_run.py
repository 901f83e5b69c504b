"""Benchmark: wall time of a full FC run on a reduced specimen at a 1 kHz tick.

Reports medians over repeats (after one warm-up run that compiles or loads the numba
cache): (a) pre-load + whole ramp + peak hold, stepping the run engine through the
SOP steps up to the ramp; (b) the whole plan including the return to start. Never
asserted in tests; run `python benchmarks/bench_run.py [repeats] [specimen]` (default
specimen: the factory's default).
"""
from __future__ import annotations

import statistics
import sys
import time

from protocols.plans import fc
from protocols.run_engine import RunEngine
from protocols.sop import run_sop
from rig.commands import RigCommands
from solver.factory import DEFAULT


def preload_and_ramp(specimen: str = DEFAULT) -> tuple[float, float]:
    rig = RigCommands.create("fc", specimen=specimen)
    eng = RunEngine(rig)
    eng.open(fc(), {"plan": "fc"})
    t0 = time.perf_counter()
    while eng.state != "done" and eng.next_step != "return":
        eng.step()
    wall = time.perf_counter() - t0
    return wall, rig.rig_time_s


def main(repeats: int = 5, specimen: str = DEFAULT) -> None:
    run_sop("fc", specimen=specimen)                  # warm-up: compile / load cache
    run_sop("bsj", specimen=specimen)
    walls, sims = zip(*(preload_and_ramp(specimen) for _ in range(repeats)))
    full = [run_sop("fc", specimen=specimen) for _ in range(repeats)]
    print(f"specimen {specimen}")
    w = statistics.median(walls)
    print(f"FC pre-load + ramp + peak hold at 1 kHz: median wall {w:.3f} s for "
          f"{statistics.median(sims):.1f} s rig time -> {statistics.median(sims) / w:.0f}x real time "
          f"(repeats {repeats}, all {', '.join(f'{x:.3f}' for x in walls)})")
    fw = statistics.median(s["wall_s"] for s in full)
    fs = statistics.median(s["sim_s"] for s in full)
    print(f"FC whole plan (incl. return to start): median wall {fw:.3f} s for {fs:.1f} s "
          f"-> {fs / fw:.0f}x real time")
    bsj = [run_sop("bsj", specimen=specimen) for _ in range(repeats)]
    bw = statistics.median(s["wall_s"] for s in bsj)
    bs = statistics.median(s["sim_s"] for s in bsj)
    print(f"BSJ whole plan: median wall {bw:.3f} s for {bs:.1f} s -> {bs / bw:.0f}x real time "
          f"(all {', '.join(f'{w:.3f}' for w in (s['wall_s'] for s in bsj))})")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5, sys.argv[2] if len(sys.argv) > 2 else DEFAULT)
