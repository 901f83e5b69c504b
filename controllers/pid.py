"""PID per axis (numba): setpoint weighting, filtered derivative, output and rate limits,
back-calculation anti-windup and feed-forward.

    e  = r - y
    P  = kp (b r - y)                         (setpoint weight b)
    D  = filtered kd d(-y)/dt, time constant tf (derivative on measurement)
    v* = ff r + P + I + D ;  v = v* limited to |v| <= output_limit and
         |v - v_prev| <= rate_limit dt
    I += (ki e + kaw (v - v*)) dt             (back-calculation)

The output v is a position offset (m or rad). Units follow the mode: in force mode
r, y are loads (N, N.m) and the rig commands u = u_ref - v (more compression needs
the actuator to move into the specimen); in displacement mode r, y are positions and
u = reference + v. State per axis: `st[PID_I, PID_D, PID_Y, PID_V]`.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from controllers.gains import G_B, G_FF, G_KAW, G_KD, G_KI, G_KP, G_OUT, G_RATE, G_TF

PID_I, PID_D, PID_Y, PID_V = 0, 1, 2, 3
NPID = 4


@njit(cache=True, inline="always")
def pid_step(g, st, r, y, dt):
    """One controller update; returns the limited output v and updates `st`."""
    e = r - y
    p = g[G_KP] * (g[G_B] * r - y)
    tf = g[G_TF]
    d = (tf * st[PID_D] - g[G_KD] * (y - st[PID_Y])) / (tf + dt)
    v_un = g[G_FF] * r + p + st[PID_I] + d
    lim = g[G_OUT]
    v = min(max(v_un, -lim), lim)
    dv = g[G_RATE] * dt
    v = min(max(v, st[PID_V] - dv), st[PID_V] + dv)
    st[PID_I] += (g[G_KI] * e + g[G_KAW] * (v - v_un)) * dt
    st[PID_D] = d
    st[PID_Y] = y
    st[PID_V] = v
    return v


def bumpless(g: np.ndarray, st: np.ndarray, r: float, y: float, v_target: float) -> None:
    """Preset the state so the next output equals `v_target` at setpoint r, measurement y
    (bumpless transfer on a mode or gain switch)."""
    st[PID_D] = 0.0
    st[PID_Y] = y
    st[PID_V] = v_target
    st[PID_I] = v_target - g[G_FF] * r - g[G_KP] * (g[G_B] * r - y)
