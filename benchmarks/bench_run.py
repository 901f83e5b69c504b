"""Benchmark: wall time of a full FC run on the reduced (Winkler) specimen at a 1 kHz tick.

Reports medians over repeats (after one warm-up run that compiles or loads the numba
cache): (a) pre-load + whole ramp + peak hold, stepping the run engine through the
SOP steps up to the ramp; (b) the whole plan including the return to start. Never
asserted in tests; run `python benchmarks/bench_run.py [repeats]`.
"""
from __future__ import annotations

import statistics
import sys
import time

from protocols.plans import fc
from protocols.run_engine import RunEngine
from protocols.sop import run_sop
from rig.commands import RigCommands


def preload_and_ramp() -> tuple[float, float]:
    rig = RigCommands.create("fc")
    eng = RunEngine(rig)
    eng.open(fc(), {"plan": "fc"})
    t0 = time.perf_counter()
    while eng.state != "done" and eng.next_step != "return":
        eng.step()
    wall = time.perf_counter() - t0
    return wall, rig.rig_time_s


def main(repeats: int = 5) -> None:
    run_sop("fc")                                     # warm-up: compile / load cache
    walls, sims = zip(*(preload_and_ramp() for _ in range(repeats)))
    full = [run_sop("fc") for _ in range(repeats)]
    w = statistics.median(walls)
    print(f"FC pre-load + ramp + peak hold at 1 kHz: median wall {w:.3f} s for "
          f"{statistics.median(sims):.1f} s rig time -> {statistics.median(sims) / w:.0f}x real time "
          f"(repeats {repeats}, all {', '.join(f'{x:.3f}' for x in walls)})")
    fw = statistics.median(s["wall_s"] for s in full)
    fs = statistics.median(s["sim_s"] for s in full)
    print(f"FC whole plan (incl. return to start): median wall {fw:.3f} s for {fs:.1f} s "
          f"-> {fs / fw:.0f}x real time")
    bsj = [run_sop("bsj")["wall_s"] for _ in range(repeats)]
    print(f"BSJ whole plan: median wall {statistics.median(bsj):.3f} s")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
