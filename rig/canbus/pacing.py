"""Pacing pieces: waveform windows, the wall-clock pacer and its overrun figures.

The node computes rig time in chunks of `n` control ticks (10 ms at 1 kHz by
default) through RigCommands.start_step, then waits for the wall clock to reach
the chunk's end before it sends the chunk's telemetry. A plan segment's waveforms
are cut into windows, one per chunk: piecewise-linear waveforms cut at their
breakpoints are exact, so a paced segment follows the same setpoints as an unpaced
one.

A window for a chunk of n ticks starting at waveform time tau covers
(tau + s*dt .. tau + n*s*dt]: the tick loop evaluates a segment at its own start
time too, so a window that began at tau would repeat the previous chunk's last
value and stretch the waveform by one tick per chunk.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from rig.waveform import Waveform, hold, table


def window(wf: Waveform, t0: float, t1: float) -> Waveform:
    """The part of `wf` between waveform times t0 and t1 (t0 <= t1), shifted to start
    at 0, with its breakpoints inside; a single point (a hold) when t1 == t0."""
    if t1 <= t0:
        return hold(wf.value_at(t0))
    ts = [t0] + [t for t in wf.times_s if t0 < t < t1] + [t1]
    return table([t - t0 for t in ts], [wf.value_at(t) for t in ts], kind=wf.kind)


def chunk_window(wf: Waveform, tau: float, ticks: int, step: float) -> Waveform:
    """The window a chunk of `ticks` ticks starting at waveform time `tau` runs
    (`step` = waveform seconds per tick = speedup * tick_s)."""
    return window(wf, tau + step, tau + ticks * step)


@dataclass
class Pacer:
    """Rig time against the wall clock. `due(rig_elapsed_s)` is the wall time
    (perf_counter) when that much rig time has passed; `finished(...)` notes a chunk
    computed after its deadline (`late_chunks`), an overrun when more than `period_s`
    (one telemetry period) late; falling more than `resync_s` behind moves the
    schedule (counted in `resyncs`) instead of racing to catch up."""
    period_s: float = 0.01
    resync_s: float = 0.25
    t0: float = field(default_factory=time.perf_counter)
    overruns: int = 0
    late_chunks: int = 0
    resyncs: int = 0
    chunks: int = 0
    max_late_s: float = 0.0
    last_late_s: float = 0.0
    compute_s: float = 0.0

    def __post_init__(self):
        self.start = self.t0

    def due(self, rig_elapsed_s: float) -> float:
        return self.t0 + rig_elapsed_s

    def finished(self, rig_elapsed_s: float, compute_s: float) -> float:
        """Record one computed chunk; returns its deadline (perf_counter s)."""
        self.chunks += 1
        self.compute_s += compute_s
        deadline = self.due(rig_elapsed_s)
        late = time.perf_counter() - deadline
        self.last_late_s = late
        if late > 0.0:
            self.late_chunks += 1
            self.max_late_s = max(self.max_late_s, late)
            if late > self.period_s:
                self.overruns += 1
            if late > self.resync_s:
                self.t0 += late
                self.resyncs += 1
                deadline += late
        return deadline

    def figures(self, rig_elapsed_s: float) -> dict:
        wall = time.perf_counter() - self.start
        return {"chunks": self.chunks, "overruns": self.overruns,
                "late_chunks": self.late_chunks, "resyncs": self.resyncs,
                "max_late_ms": 1e3 * self.max_late_s,
                "mean_compute_ms": 1e3 * self.compute_s / self.chunks if self.chunks else 0.0,
                "chunk_ms": 1e3 * self.period_s,
                "rig_s": rig_elapsed_s, "wall_s": wall}
