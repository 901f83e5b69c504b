"""Waveforms: hold, linear ramp at a cycle frequency, and user tables.

A waveform is a table of (waveform time s, value) points, linear in between and held
after the last point. Waveform time runs `speedup` times faster than rig time; the
servo dynamics stay in rig time.

The SOP's waveform is "linear, cycle frequency 0.0065 Hz, to 4 kN": we read one
cycle as the whole ramp from the start value to the peak, so the ramp lasts
1 / 0.0065 Hz = 153.8 s (about 2.6 min, ~26 N/s), as the study's test durations
suggest. `ramp(...)` takes the cycle frequency and builds that table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rig.errors import RigError

SOP_CYCLE_FREQUENCY_HZ = 0.0065


@dataclass(frozen=True)
class Waveform:
    times_s: tuple[float, ...]
    values: tuple[float, ...]
    kind: str = "table"

    @property
    def duration_s(self) -> float:
        return self.times_s[-1]

    def value_at(self, t: float) -> float:
        return float(np.interp(t, self.times_s, self.values))


def hold(value: float) -> Waveform:
    return table([0.0], [value], kind="hold")


def ramp(start: float, end: float, cycle_frequency_hz: float = SOP_CYCLE_FREQUENCY_HZ) -> Waveform:
    """Linear ramp from start to end lasting one cycle (1 / cycle_frequency_hz s)."""
    f = float(cycle_frequency_hz)
    if not math.isfinite(f) or f <= 0.0 or f > 100.0:
        raise RigError("cycle_frequency_hz", cycle_frequency_hz, "0 < f <= 100 Hz")
    return table([0.0, 1.0 / f], [start, end], kind="ramp")


def move(start: float, end: float, duration_s: float) -> Waveform:
    """Linear move over a given waveform duration (s)."""
    if not math.isfinite(duration_s) or duration_s <= 0.0:
        raise RigError("duration_s", duration_s, "> 0 s")
    return table([0.0, duration_s], [start, end], kind="ramp")


def table(times_s, values, kind: str = "table") -> Waveform:
    """A user table: strictly increasing times from 0 s, finite values."""
    t = np.asarray(times_s, dtype=float)
    v = np.asarray(values, dtype=float)
    if t.ndim != 1 or t.shape != v.shape or t.size < 1:
        raise RigError("waveform", (t.shape, v.shape), "equal-length 1-D times and values")
    if not (np.isfinite(t).all() and np.isfinite(v).all()):
        raise RigError("waveform", "NaN/inf", "finite times and values")
    if t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
        raise RigError("waveform.times_s", t[:4].tolist(), "strictly increasing from 0 s")
    return Waveform(tuple(t.tolist()), tuple(v.tolist()), kind)


def pack(waveforms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times[6, K], values[6, K], counts[6]) for the tick loop."""
    k = max(len(w.times_s) for w in waveforms)
    tt = np.zeros((6, k))
    vv = np.zeros((6, k))
    n = np.zeros(6, dtype=np.int64)
    for a, w in enumerate(waveforms):
        m = len(w.times_s)
        tt[a, :m] = w.times_s
        vv[a, :m] = w.values
        n[a] = m
    return tt, vv, n
