"""Data acquisition: raw samples at the control tick, recorded after the 50 Hz low-pass.

The SOP records "all post-trigger data by elapsed time, 50 Hz data filter, load
cell data only". Raw rows come from the tick loop (rig/tick_loop.py, NREC columns:
time, loads, pose, setpoints, cage pose); every channel but time goes through a
Butterworth low-pass (scipy.signal, second-order sections, state carried across
segments so the filter is continuous over the whole run) and is then sampled at the
record rate.

The filter flushes values below the smallest normal double to zero (as DSP hardware
does): an IIR output decaying towards a channel that returned to exactly zero would
otherwise pass through subnormal numbers (down to 4.94e-324), which are meaningless
in a record and slow every later operation on them.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from rig.errors import RigError


class Acquisition:
    def __init__(self, tick_s: float, filter_hz: float = 50.0, order: int = 2,
                 record_rate_hz: float = 100.0, channels: int = 25):
        fs = 1.0 / tick_s
        if not 0.0 < filter_hz < fs / 2:
            raise RigError("filter_hz", filter_hz, f"0 < f < {fs / 2:g} Hz (Nyquist)")
        if not 0.0 < record_rate_hz <= fs:
            raise RigError("record_rate_hz", record_rate_hz, f"0 < rate <= {fs:g} Hz (tick)")
        self.sos = signal.butter(order, filter_hz, fs=fs, output="sos")
        self.every = max(1, int(round(fs / record_rate_hz)))
        self.channels = channels
        self.zi = None
        self.phase = 0

    def reset(self, first_row: np.ndarray | None = None) -> None:
        """Start the filter at rest on `first_row` (no start-up transient)."""
        self.phase = 0
        zi0 = signal.sosfilt_zi(self.sos)
        level = np.zeros(self.channels - 1) if first_row is None else first_row[1:]
        self.zi = zi0[:, :, None] * level[None, None, :]

    def process(self, raw: np.ndarray) -> np.ndarray:
        """Filter a block of raw rows (n, channels) and return the rows at the record rate."""
        if self.zi is None:
            self.reset(raw[0] if len(raw) else None)
        if len(raw) == 0:
            return raw[:0].copy()
        filt, self.zi = signal.sosfilt(self.sos, raw[:, 1:], axis=0, zi=self.zi)
        _flush_subnormals(filt)
        _flush_subnormals(self.zi)
        out = np.column_stack([raw[:, 0], filt])
        idx = np.arange((self.every - self.phase) % self.every, len(raw), self.every)
        self.phase = (self.phase + len(raw)) % self.every
        return out[idx]


_TINY = np.finfo(np.float64).tiny


def _flush_subnormals(a: np.ndarray) -> None:
    """Set the subnormal entries of `a` to zero, in place."""
    a[np.abs(a) < _TINY] = 0.0
