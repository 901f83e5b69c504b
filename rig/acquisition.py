"""Data acquisition: raw samples at the control tick, recorded after the 50 Hz low-pass.

The SOP records "all post-trigger data by elapsed time, 50 Hz data filter, load
cell data only". Raw rows come from the tick loop (rig/tick_loop.py, NREC columns:
time, loads, pose, setpoints, cage pose); every channel but time goes through a
Butterworth low-pass (second-order sections as scipy.signal.butter designs them, in
closed form: rig/butterworth.py, so a run never imports scipy.signal; state
carried across segments so the filter is continuous over the whole run) and is then
sampled at the record rate. The filter runs in numba (`_filter_block`): scipy's
`sosfilt` recursion (direct form II transposed) term for term, so the record is bit
for bit what `sosfilt` gives on the same sections, without its per-block copies and
without filtering rows that the record-rate sampling then throws away as a separate
pass (it was a seventh of a full FC run).

The filter flushes values below the smallest normal double to zero (as DSP hardware
does): an IIR output decaying towards a channel that returned to exactly zero would
otherwise pass through subnormal numbers (down to 4.94e-324), which are meaningless
in a record and slow every later operation on them.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from rig.butterworth import butter_lowpass_sos, sos_steady_state
from rig.errors import RigError


class Acquisition:
    def __init__(self, tick_s: float, filter_hz: float = 50.0, order: int = 2,
                 record_rate_hz: float = 100.0, channels: int = 25):
        fs = 1.0 / tick_s
        if not 0.0 < filter_hz < fs / 2:
            raise RigError("filter_hz", filter_hz, f"0 < f < {fs / 2:g} Hz (Nyquist)")
        if not 0.0 < record_rate_hz <= fs:
            raise RigError("record_rate_hz", record_rate_hz, f"0 < rate <= {fs:g} Hz (tick)")
        self.sos = butter_lowpass_sos(order, filter_hz, fs)    # scipy.signal's, closed form
        self.every = max(1, int(round(fs / record_rate_hz)))
        self.channels = channels
        self.zi = None
        self.phase = 0

    def reset(self, first_row: np.ndarray | None = None) -> None:
        """Start the filter at rest on `first_row` (no start-up transient)."""
        self.phase = 0
        zi0 = sos_steady_state(self.sos)
        level = np.zeros(self.channels - 1) if first_row is None else first_row[1:]
        self.zi = zi0[:, :, None] * level[None, None, :]

    def process(self, raw: np.ndarray) -> np.ndarray:
        """Filter a block of raw rows (n, channels) and return the rows at the record rate."""
        if self.zi is None:
            self.reset(raw[0] if len(raw) else None)
        if len(raw) == 0:
            return raw[:0].copy()
        first = (self.every - self.phase) % self.every
        out = np.empty((max(0, (len(raw) - first + self.every - 1) // self.every), raw.shape[1]))
        _filter_block(self.sos, self.zi, np.ascontiguousarray(raw, dtype=np.float64), first,
                      self.every, out)
        self.phase = (self.phase + len(raw)) % self.every
        return out


@njit(cache=True, error_model="numpy")
def _filter_block(sos, zi, raw, first, every, out):
    """Low-pass every channel but time (column 0) of `raw` (n, channels) through the
    sections `sos` (k, 6: b0 b1 b2 a0 a1 a2, a0 = 1) from the state `zi` (k, 2,
    channels - 1; updated in place), and write rows first, first + every, ... (time
    and the filtered channels) into `out`. The recursion and its operation order are
    scipy.signal.sosfilt's (_sosfilt.pyx), so the numbers are the same to the bit.
    Outputs and the carried state below the smallest normal double are flushed to 0
    (the filter decaying onto an exact zero would otherwise leave subnormals).

    Each row goes through one section at a time for all channels (the channels are
    independent, so per channel the operations and their order are unchanged): the
    inner loop then runs over contiguous channel arrays with the section's
    coefficients in registers, instead of re-reading them per channel."""
    tiny = np.finfo(np.float64).tiny
    n, nc = raw.shape
    ns = sos.shape[0]
    nch = nc - 1
    z0 = np.empty((ns, nch))
    z1 = np.empty((ns, nch))
    for s in range(ns):
        for c in range(nch):
            z0[s, c] = zi[s, 0, c]
            z1[s, c] = zi[s, 1, c]
    xb = np.empty(nch)
    m = 0
    for i in range(n):
        for c in range(nch):
            xb[c] = raw[i, c + 1]
        for s in range(ns):
            b0 = sos[s, 0]
            b1 = sos[s, 1]
            b2 = sos[s, 2]
            a1 = sos[s, 4]
            a2 = sos[s, 5]
            for c in range(nch):
                x = xb[c]
                y = b0 * x + z0[s, c]
                z0[s, c] = b1 * x - a1 * y + z1[s, c]
                z1[s, c] = b2 * x - a2 * y
                xb[c] = y
        if i >= first and (i - first) % every == 0:
            out[m, 0] = raw[i, 0]
            for c in range(nch):
                x = xb[c]
                out[m, c + 1] = 0.0 if abs(x) < tiny else x
            m += 1
    for s in range(ns):
        for c in range(nch):
            zi[s, 0, c] = 0.0 if abs(z0[s, c]) < tiny else z0[s, c]
            zi[s, 1, c] = 0.0 if abs(z1[s, c]) < tiny else z1[s, c]
