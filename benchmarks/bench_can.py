"""Benchmark: the CAN node's pacing on this machine (never asserted in tests).

Serves the FC rig for `seconds` of rig time on python-can's virtual bus (no client,
or with `--socketcand`, our socketcand server with one python-can client reading
every frame in this process) and reports, per repeat, the telemetry rate achieved
(cycles per wall second; target 100 Hz), the chunks computed after their deadline
(late), the overruns (more than one 10 ms period late), the resyncs (more than
0.25 s behind) and the median chunk compute time; then the medians over repeats.
Run `python benchmarks/bench_can.py [seconds] [repeats] [--socketcand]`; say what
else ran on the machine.
"""
from __future__ import annotations

import statistics
import sys
import threading
import time

from rig.canbus.bus import BusOptions, open_bus
from rig.canbus.client import BenchClient
from rig.canbus.node import CanNode
from rig.commands import RigCommands


def once(seconds: float, socketcand: bool) -> dict:
    rig = RigCommands.create("fc")
    opts = BusOptions("socketcand", port=0) if socketcand else BusOptions("virtual",
                                                                         channel="bench-can")
    bus = open_bus(opts)
    node = CanNode(rig, bus)
    node.start()
    client = BenchClient.connect("socketcand", port=bus.port, heartbeat=False) if socketcand \
        else None
    th = threading.Thread(target=node.serve, args=(seconds,))
    th.start()
    th.join()
    node.close()
    if client is not None:
        client.close()
    return node.figures()


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    seconds = float(args[0]) if args else 10.0
    repeats = int(args[1]) if len(args) > 1 else 3
    sockets = "--socketcand" in sys.argv
    keys = ("telemetry_hz", "late_chunks", "overruns", "resyncs", "max_late_ms",
            "mean_compute_ms")
    rows = []
    for r in range(repeats):
        f = once(seconds, sockets)
        rows.append(f)
        print(f"repeat {r + 1}: " + ", ".join(f"{k} {f[k]:.3g}" for k in keys), flush=True)
    print(f"median of {repeats} x {seconds:g} s ({'socketcand + 1 client' if sockets else 'virtual'}"
          f", {rows[0]['chunks']} chunks each): "
          + ", ".join(f"{k} {statistics.median(x[k] for x in rows):.3g}" for k in keys))


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"({time.perf_counter() - t0:.0f} s wall)")
