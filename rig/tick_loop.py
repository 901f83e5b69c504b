"""The compiled tick loop: one plan segment at the control tick, in numba.

Numba's on-disk cache (cache=True) invalidates a function only when its own source
file changes; this loop inlines the specimen dispatch (solver/dispatch.py and the
kernels it calls: solver/foams.py, ball_joint.py, winkler.py, linear.py, proxy.py),
the PID and the servo. After editing any of those, delete the __pycache__ folders
(CI starts without a cache).

Each tick (DESIGN.md, "Time model"): read the load cell and encoders, run each
axis's controller for its mode, advance the servos, ask the specimen for its
reaction at the new pose (`solver.dispatch.respond` over the specimen's kernel
handle, solver/specimen.py), check the event monitors and the built-in guards, and
sample the raw DAQ channels. The loop returns to Python only at the segment's end,
on an event, or when the specimen asks for a re-solve (STATUS_RESOLVE).

Every packed index (segment array SEG_*, record columns REC_*, feedback FB_*, axis
array AX_*, monitor rows MON_*, scratch rows WK_*) is named in rig/layout.py.

The loop is compiled without numba's runtime (`_nrt=False`, and so is every kernel it
calls, specimen kernels included): no reference counts, which were a third of an FC
tick (every array variable an inlined helper binds and every view took two atomic
operations), and no allocation, so the host passes the scratch (`wi`, `work`) and a
specimen kernel called from here must allocate nothing (it fails to compile if it
does: the BSJ joint solve keeps its trials in its state's scratch, solver/codes.py
P_SCRATCH). It, the macro-element and the BSJ joint solve use numba's
error_model="numpy" (no zero-divisor checks): the loop's own divisors are positive by
validation (the tick, the encoder resolution, a PID's filter time plus the tick, the
gap between the waveform knots the tick falls between), and a zero divisor in those
kernels gives inf or NaN, which their guards report (STATUS_FAILED: the element's
non-finite check, the joint's residual limit) instead of raising.
"""
from __future__ import annotations

from numba import njit

from controllers.pid import pid_step
from rig.event_monitor import (EXIT_CAPACITY, EXIT_DONE, EXIT_MONITOR, EXIT_RESOLVE,
                               EXIT_SPECIMEN, EXIT_TIMEOUT, EXIT_TRAVEL, EXIT_UNSTABLE)
from rig.layout import (AX_CAP, AX_CROSS, AX_EPEAK, AX_EPREV, AX_ESIGN, AX_GROW, AX_MODE,
                        AX_ENC, AX_OSC, AX_REF, AX_SUST, AX_TRAVEL, AX_U, AX_UREF, AX_VLIG, AX_X,
                        FB_ERROR, FB_LOAD, FB_POSE, MON_CH, MON_HI, MON_LO, REC_CAGE,
                        REC_LOAD, REC_POSE, REC_SETPOINT, REC_TIME, SEG_DT, SEG_MAXTICKS,
                        SEG_OSC_COUNT, SEG_OSC_RATIO, SEG_OSC_SUST, SEG_OSC_WIN,
                        SEG_SETTLE_AXIS, SEG_SETTLE_TICKS, SEG_SETTLE_TOL,
                        SEG_SPEEDUP, SEG_T0, SEG_TAU0, SEG_WFEND, SETTLE_ALL, WK_ERROR,
                        WK_FB, WK_GRAVITY, WK_LOAD, WK_POSE, WK_REL, WK_SETPOINT)
from rig.loadcell import read_sample
from rig.servo import encoder, servo_step
from solver.codes import S_CAGE, STATUS_FAILED, STATUS_RESOLVE
from solver.dispatch import respond


@njit(cache=True, inline="always")
def _waveform(wt, wv, wn, wi, a, tau):
    """Value of axis a's table at waveform time tau; wi[a] caches the segment index."""
    n = wn[a]
    if n == 1 or tau <= wt[a, 0]:
        return wv[a, 0]
    if tau >= wt[a, n - 1]:
        return wv[a, n - 1]
    j = wi[a]
    while j < n - 2 and wt[a, j + 1] <= tau:
        j += 1
    wi[a] = j
    f = (tau - wt[a, j]) / (wt[a, j + 1] - wt[a, j])
    return wv[a, j] + f * (wv[a, j + 1] - wv[a, j])


@njit(cache=True, inline="always")
def _oscillating(ax, a, e, win_end, ratio, count, sustained):
    """Oscillation detector of a force-controlled axis. A window oscillates when the
    error crosses zero (with a band of a quarter of the threshold AX_OSC) and its peak
    passes AX_OSC; unstable when the peak grows by `ratio` for `count` windows in a
    row (growing oscillation), or does not decay (>= 0.7 of the last) for `sustained`
    windows (a limit cycle, e.g. bouncing off the specimen)."""
    ae = abs(e)
    if ae > ax[a, AX_EPEAK]:
        ax[a, AX_EPEAK] = ae
    s = 1.0 if e > 0.25 * ax[a, AX_OSC] else (-1.0 if e < -0.25 * ax[a, AX_OSC] else 0.0)
    if s != 0.0:
        if ax[a, AX_ESIGN] != 0.0 and s != ax[a, AX_ESIGN]:
            ax[a, AX_CROSS] += 1.0
        ax[a, AX_ESIGN] = s
    if not win_end:
        return False
    peak = ax[a, AX_EPEAK]
    osc = ax[a, AX_CROSS] >= 2.0 and peak > ax[a, AX_OSC]
    growing = osc and peak > ratio * ax[a, AX_EPREV]
    ax[a, AX_GROW] = ax[a, AX_GROW] + 1.0 if growing else 0.0
    ax[a, AX_SUST] = ax[a, AX_SUST] + 1.0 if osc and peak >= 0.7 * ax[a, AX_EPREV] else 0.0
    ax[a, AX_EPREV] = peak
    ax[a, AX_EPEAK] = 0.0
    ax[a, AX_CROSS] = 0.0
    return ax[a, AX_GROW] >= count or ax[a, AX_SUST] >= sustained


@njit(cache=True, _nrt=False, error_model="numpy")
def run_segment(seg, ax, gains, pst, wt, wv, wn, lcp, lcx, lcg, mon,
                kind, spar, sstate, wspec, rec, noise, wi, work):
    """Run ticks until the segment ends or an event; returns (ticks, exit code, detail).

    (kind, spar, sstate) is the specimen's kernel handle; wspec (6) its last wrench;
    `noise` the load cell's noise generator state (rig/noise.py, advanced: six normals
    a tick; empty when the cell is noise-free);
    `wi` (6, int64) and `work` (NWORK, NFB) the loop's scratch (overwritten)."""
    dt = seg[SEG_DT]
    speed = seg[SEG_SPEEDUP]
    nmax = int(seg[SEG_MAXTICKS])
    settle_axis = int(seg[SEG_SETTLE_AXIS])
    settle_need = int(seg[SEG_SETTLE_TICKS])
    win = int(seg[SEG_OSC_WIN])
    # the segment's constants in locals: the loop's stores may alias any array, so a
    # value read from `seg` inside it would be read again every tick
    tau0 = seg[SEG_TAU0]
    t0 = seg[SEG_T0]
    wf_end = seg[SEG_WFEND]
    osc_ratio = seg[SEG_OSC_RATIO]
    osc_count = seg[SEG_OSC_COUNT]
    osc_sust = seg[SEG_OSC_SUST]
    settle_tol = seg[SEG_SETTLE_TOL]
    wi[:] = 0
    load = work[WK_LOAD]
    gw = work[WK_GRAVITY]
    pose = work[WK_POSE]
    rel = work[WK_REL]
    r = work[WK_SETPOINT]
    err = work[WK_ERROR]
    fb = work[WK_FB]
    settled = 0
    unstable = -1
    for a in range(6):
        pose[a] = ax[a, AX_X]       # then kept by each tick's servo step (respond reads it)
    for i in range(nmax):
        tau = tau0 + speed * (i * dt)
        read_sample(lcp, lcx, lcg, wspec, pose, noise, gw, load)
        win_end = win > 0 and (i + 1) % win == 0
        for a in range(6):
            rel[a] = encoder(ax, a) - ax[a, AX_REF]
            r[a] = _waveform(wt, wv, wn, wi, a, tau)
            if ax[a, AX_MODE] == 1.0:      # force control
                # virtual ligament: a spring on the axis seen by the force loop
                y = load[a] - ax[a, AX_VLIG] * rel[a]
                err[a] = r[a] - y
                v = pid_step(gains[1, a], pst[a], r[a], y, dt)
                ax[a, AX_U] = ax[a, AX_UREF] - v
                if _oscillating(ax, a, err[a], win_end, osc_ratio, osc_count, osc_sust):
                    unstable = a
            else:
                err[a] = r[a] - rel[a]
                v = pid_step(gains[0, a], pst[a], r[a], rel[a], dt)
                ax[a, AX_U] = ax[a, AX_REF] + v
            servo_step(ax, a, dt)
            pose[a] = ax[a, AX_X]
        status = respond(kind, spar, sstate, pose, wspec)
        # rec[i, col], not a row view: a view costs two atomic reference counts a tick
        rec[i, REC_TIME] = t0 + (i + 1) * dt
        for a in range(6):
            rec[i, REC_LOAD + a] = load[a]
            rec[i, REC_POSE + a] = rel[a]
            rec[i, REC_SETPOINT + a] = r[a]
            rec[i, REC_CAGE + a] = sstate[S_CAGE + a]
            fb[FB_LOAD + a] = load[a]
            fb[FB_POSE + a] = rel[a]
            fb[FB_ERROR + a] = err[a]
        if unstable >= 0:
            return i + 1, EXIT_UNSTABLE, unstable
        if status == STATUS_FAILED:
            return i + 1, EXIT_SPECIMEN, -1
        for a in range(6):
            if abs(load[a]) > ax[a, AX_CAP]:
                return i + 1, EXIT_CAPACITY, a
            if abs(ax[a, AX_X]) > ax[a, AX_TRAVEL]:
                return i + 1, EXIT_TRAVEL, a
        for k in range(mon.shape[0]):
            val = fb[int(mon[k, MON_CH])]
            if val < mon[k, MON_LO] or val > mon[k, MON_HI]:
                return i + 1, EXIT_MONITOR, k
        if status == STATUS_RESOLVE:
            return i + 1, EXIT_RESOLVE, -1
        if tau >= wf_end:
            if settle_axis < 0:
                return i + 1, EXIT_DONE, -1
            if settle_axis == SETTLE_ALL:
                ok = True
                for a in range(6):
                    ok = ok and abs(err[a]) <= settle_tol * ax[a, AX_ENC]
            else:
                ok = abs(err[settle_axis]) <= settle_tol
            settled = settled + 1 if ok else 0
            if settled >= settle_need:
                return i + 1, EXIT_DONE, -1
    return nmax, EXIT_TIMEOUT, -1
