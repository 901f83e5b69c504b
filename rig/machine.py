"""The emulated rig's state and its segment runner (the host side of the tick loop).

A `Machine` owns the axis arrays, controller states, load cell, gains, event
monitors and the specimen's kernel arrays, and runs one plan segment at a time
through the compiled tick loop (rig/tick_loop.py). Mode switches and gain changes
are bumpless: the controller state is preset so the servo command does not jump.
Everything a person or program does goes through rig/commands.py, which validates
and then calls this class.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

from controllers.gains import GainSet
from controllers.pid import NPID, PID_V, bumpless
from rig.acquisition import Acquisition
from rig.axes import CAPACITY, DISPLACEMENT, FORCE
from rig.clock import Clock
from rig.config import RigConfig
from rig.errors import RigError
from rig.event_monitor import (EXIT_RESOLVE, EXIT_SPECIMEN, EXIT_STOP_REQUEST, EXIT_TIMEOUT,
                               monitor_array)
from rig.loadcell import arrays as loadcell_arrays
from rig.loadcell import auto_zero
from rig.noise import stream as noise_stream
from rig.layout import (AX_AMAX, AX_CAP, AX_ENC, AX_MODE, AX_OSC, AX_REF, AX_TRAVEL, AX_U,
                        AX_UREF, AX_VLIG, AX_VMAX, AX_WN, AX_X, AX_ZETA, NAX, NFB, NREC, NSEG,
                        NWORK,
                        REC_LOAD, SEG_DT, SEG_MAXTICKS, SEG_NOISE, SEG_OSC_COUNT, SEG_OSC_RATIO,
                        SEG_OSC_SUST, SEG_OSC_WIN, SEG_SEED, SEG_SETTLE_AXIS, SEG_SETTLE_TICKS,
                        SEG_SETTLE_TOL, SEG_SPEEDUP, SEG_T0, SEG_TAU0, SEG_WFEND)
from rig.servo import encoder
from rig.tick_loop import run_segment
from solver.errors import SpecimenError
from rig.waveform import Waveform, hold, pack

#: The tick loop returns to Python at least this often (rig s) to stream data.
CHUNK_RIG_S = 5.0


@dataclass
class SegmentResult:
    label: str
    raw: np.ndarray            # (n, NREC) at the tick (the last row only: keep_raw=False)
    recorded: np.ndarray       # (m, NREC) filtered, at the record rate
    exit_code: int
    detail: int
    ticks: int
    wall_s: float
    note: str = ""             # the specimen's diagnosis when it failed


class Machine:
    def __init__(self, config: RigConfig, specimen, gains: GainSet, fixture: str,
                 clock: Clock | None = None):
        self.config = config
        self.specimen = specimen
        self.fixture = fixture
        self.clock = clock or Clock(config.tick_s)
        self.gains = gains
        self.ax = np.zeros((6, NAX))
        self.ax[:, AX_WN] = config.wn_rad_s
        self.ax[:, AX_ZETA] = config.damping
        self.ax[:, AX_VMAX] = config.vmax
        self.ax[:, AX_AMAX] = config.amax
        self.ax[:, AX_ENC] = config.encoder
        self.ax[:, AX_TRAVEL] = config.travel
        self.ax[:, AX_CAP] = CAPACITY
        self.ax[:, AX_OSC] = config.osc_threshold * CAPACITY
        self.ax[:, AX_VLIG] = config.virtual_ligament_stiffness if config.virtual_ligaments else 0.0
        self.pst = np.zeros((6, NPID))
        # the tick loop's scratch (rig/layout.py WK_*): it allocates nothing itself
        self._wi = np.zeros(6, dtype=np.int64)
        self._work = np.zeros((NWORK, NFB))
        self._rng = np.zeros(1, dtype=np.uint64)   # the noise state, re-seeded per chunk
        # the raw record's buffers (`_rows`): a segment's, and a chunk's (keep_raw=False)
        self._rec = np.empty((0, NREC))
        self._chunk_rec = np.empty((0, NREC))
        fx = config.fixtures[fixture]
        self.lcp, self.lcx, self.lcg = loadcell_arrays(config.lc_offset, config.lc_noise,
                                                       config.crosstalk, fx.mass_kg, fx.com_m,
                                                       config.gravity_compensation)
        self.acq = Acquisition(self.clock.tick_s, config.filter_hz, config.filter_order,
                               config.record_rate_hz, NREC)
        self.monitors: list = []
        self.setpoint = np.zeros(6)
        self.wspec = np.zeros(6)
        self.load = np.zeros(6)
        self.rig_time_s = 0.0
        self.segments = 0
        self.resolves = 0          # specimen re-solves asked for by its kernel
        self.zeroed = False
        self.estopped = False
        self.stop_requested = False
        self.specimen.reset()
        self.wspec[:] = self.specimen.respond(np.zeros(6))

    # -------------------------------------------------------------- state
    def modes(self) -> np.ndarray:
        return self.ax[:, AX_MODE].astype(int)

    def pose_rel(self) -> np.ndarray:
        """Encoder pose relative to the reference (m, rad)."""
        return np.array([encoder(self.ax, a) for a in range(6)]) - self.ax[:, AX_REF]

    def cage_pose(self) -> np.ndarray:
        return self.specimen.state().cage_pose

    # -------------------------------------------------------------- switching
    def set_mode(self, a: int, mode: int, setpoint: float | None = None) -> None:
        """Switch axis a bumplessly; the new setpoint defaults to the current feedback."""
        rel = self.pose_rel()[a]
        y = self.load[a] if mode == FORCE else rel
        r = y if setpoint is None else float(setpoint)
        g = self.gains.table[mode, a]
        if mode == FORCE:
            self.ax[a, AX_UREF] = self.ax[a, AX_U]
            bumpless(g, self.pst[a], r, y, 0.0)
        else:
            bumpless(g, self.pst[a], r, y, self.ax[a, AX_U] - self.ax[a, AX_REF])
        self.ax[a, AX_MODE] = float(mode)
        self.setpoint[a] = r

    def set_gains(self, gains: GainSet) -> None:
        """New gains without a bump: keep each axis's present output."""
        self.gains = gains
        for a in range(6):
            m = int(self.ax[a, AX_MODE])
            y = self.load[a] if m == FORCE else self.pose_rel()[a]
            bumpless(gains.table[m, a], self.pst[a], self.setpoint[a], y, self.pst[a, PID_V])

    def set_reference(self) -> None:
        """The current encoder pose becomes the reference (displacement setpoints kept)."""
        old = self.pose_rel()
        self.ax[:, AX_REF] = [encoder(self.ax, a) for a in range(6)]
        for a in range(6):
            if int(self.ax[a, AX_MODE]) == DISPLACEMENT:
                self.setpoint[a] = self.setpoint[a] - old[a]
                bumpless(self.gains.table[0, a], self.pst[a], self.setpoint[a], 0.0,
                         self.ax[a, AX_U] - self.ax[a, AX_REF])

    def auto_zero(self) -> None:
        auto_zero(self.lcp, self.lcx, self.lcg, self.wspec, self.ax[:, AX_X].copy())
        self.load[:] = 0.0
        self.zeroed = True

    def hold_all(self) -> None:
        """Stop and hold: every axis in displacement control at its present pose."""
        for a in range(6):
            self.set_mode(a, DISPLACEMENT)

    def set_monitors(self, monitors) -> None:
        self.monitors = list(monitors)

    # -------------------------------------------------------------- running
    def _rows(self, name: str, n: int) -> np.ndarray:
        """(n, NREC) rows for the raw record from the machine's buffer attribute `name`
        (`_rec`: a segment's; `_chunk_rec`: a chunk's), reused when no view of it is
        alive any more (the last result dropped, no subscriber keeping a block), else
        a new one. A new array's pages come fresh from the kernel, which zeroes each
        on first touch: 35 MB of rows and a few percent of an FC plan. The loop writes
        every row it runs in full; rows past the ones it ran are never read."""
        buf = getattr(self, name)
        # references: the attribute, `buf` and getrefcount's argument; a view adds one
        if buf.shape[0] < n or sys.getrefcount(buf) > 3:
            buf = np.empty((n, NREC))
            setattr(self, name, buf)
        return buf[:n]

    def _seg_array(self, wf_end: float, max_rig_s: float, settle) -> np.ndarray:
        c = self.config
        seg = np.zeros(NSEG)
        seg[SEG_DT] = self.clock.tick_s
        seg[SEG_SPEEDUP] = self.clock.speedup
        seg[SEG_T0] = self.rig_time_s
        seg[SEG_MAXTICKS] = self.clock.ticks(max_rig_s)
        seg[SEG_WFEND] = wf_end
        seg[SEG_SETTLE_AXIS] = -1 if settle is None else settle[0]
        seg[SEG_SETTLE_TOL] = 0.0 if settle is None else settle[1]
        seg[SEG_SETTLE_TICKS] = 0 if settle is None else self.clock.ticks(settle[2])
        seg[SEG_SEED] = (c.noise_seed + 7919 * self.segments) % (2 ** 31)
        seg[SEG_NOISE] = 1.0 if np.any(c.lc_noise > 0) else 0.0
        seg[SEG_OSC_WIN] = self.clock.ticks(c.osc_window_s)
        seg[SEG_OSC_RATIO] = c.osc_growth
        seg[SEG_OSC_COUNT] = c.osc_windows
        seg[SEG_OSC_SUST] = c.osc_sustained_windows
        return seg

    def run(self, label: str, waveforms: dict[int, Waveform], settle=None,
            settle_max_rig_s: float = 0.0, on_chunk=None, keep_raw: bool = True) -> SegmentResult:
        """Run one segment: axis -> waveform (others hold their setpoint).

        The segment lasts the longest waveform (waveform time) plus, with
        `settle = (axis, tolerance, hold_rig_s)`, until that axis's error stays
        within tolerance for hold_rig_s (at most `settle_max_rig_s` more). The
        compiled loop comes back every CHUNK_RIG_S of rig time so `on_chunk(raw,
        recorded)` can stream the data (the recorder flushes it). With `keep_raw`
        False the result's `raw` is the last row only: a caller that takes the rows
        from on_chunk (the plan runner) then leaves the loop one chunk's buffer to
        write (1 MB, reused while no block of it is kept) instead of the segment's
        (30 MB for the SOP's ramp, fresh pages)."""
        if self.estopped:
            raise RigError("rig", "emergency-stopped", "reset the emergency stop first")
        self.stop_requested = False
        wfs = [waveforms.get(a, hold(self.setpoint[a])) for a in range(6)]
        wf_end = max(w.duration_s for w in wfs)
        max_rig = wf_end / self.clock.speedup + self.clock.tick_s + settle_max_rig_s
        seg = self._seg_array(wf_end, max_rig, settle)
        wt, wv, wn = pack(wfs)
        n = int(seg[SEG_MAXTICKS])
        chunk = self.clock.ticks(CHUNK_RIG_S)
        rec = self._rows("_rec", n) if keep_raw else None
        last = np.zeros((0, NREC))
        mon = monitor_array(self.monitors)
        kernel = self.specimen.kernel()
        t0 = time.perf_counter()
        done, code, detail, blocks = 0, EXIT_TIMEOUT, -1, []
        while done < n:
            seg[SEG_T0] = self.rig_time_s + done * self.clock.tick_s
            seg[SEG_TAU0] = done * self.clock.tick_s * self.clock.speedup
            seg[SEG_MAXTICKS] = min(chunk, n - done)
            seg[SEG_SEED] = (self.config.noise_seed + 7919 * self.segments + done) % (2 ** 31)
            noise = noise_stream(int(seg[SEG_SEED]), seg[SEG_NOISE] != 0.0, self._rng)
            if keep_raw:
                out = rec[done:]
            else:
                out = block = None      # the last chunk's views gone: its buffer is free
                out = self._rows("_chunk_rec", int(seg[SEG_MAXTICKS]))
            ticks, code, detail = run_segment(seg, self.ax, self.gains.table, self.pst, wt, wv,
                                              wn, self.lcp, self.lcx, self.lcg, mon, kernel.kind,
                                              kernel.par, kernel.state, self.wspec, out,
                                              noise, self._wi, self._work)
            block = out[:ticks]
            done += ticks
            if not keep_raw and ticks:
                last = block[-1:].copy()
            blocks.append(self.acq.process(block))
            if on_chunk is not None:
                on_chunk(block, blocks[-1])
            if self.stop_requested and code in (EXIT_TIMEOUT, EXIT_RESOLVE):
                code, detail = EXIT_STOP_REQUEST, -1
                break
            if code == EXIT_RESOLVE:
                # the specimen asked to re-solve (e.g. SPH leaving its tangent's region):
                # it re-equilibrates at the committed pose, the loop goes on from there
                self.resolves += 1
                self.specimen.resolve()
                # the load cell's next reading is the re-solved wrench at this pose, not
                # the proxy's extrapolation that left the region (commits the same pose)
                try:
                    self.wspec[:] = self.specimen.respond(self.ax[:, AX_X].copy())
                except SpecimenError:
                    pass        # a failed re-solve: the next tick reports it, the rig aborts
            elif code != EXIT_TIMEOUT:
                break
        wall = time.perf_counter() - t0
        raw = rec[:done] if keep_raw else last
        self.segments += 1
        self.rig_time_s += done * self.clock.tick_s
        if done:
            self.load[:] = raw[-1, REC_LOAD:REC_LOAD + 6]
        # the setpoints where the waveforms stopped (their end, or earlier on an event)
        tau_end = min(wf_end, done * self.clock.tick_s * self.clock.speedup)
        for a in range(6):
            self.setpoint[a] = wfs[a].value_at(tau_end)
        recorded = np.vstack(blocks) if blocks else np.zeros((0, NREC))
        note = self.specimen.diagnosis if code == EXIT_SPECIMEN else ""
        return SegmentResult(label, raw, recorded, int(code), int(detail), done, wall, note)
