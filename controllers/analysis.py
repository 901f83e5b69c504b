"""Linear analysis of each axis loop with python-control.

Force mode (admittance through the position servo): the loop is

    L(s) = C(s) * G(s) * k * D(s)

with C = kp + ki/s + kd s / (tf s + 1) (m per N), the servo G = wn^2 / (s^2 + 2 zeta
wn s + wn^2), the specimen's tangent stiffness k on that axis (N/m or N.m/rad) and
the one-tick delay D (first-order Pade of the tick). Displacement mode: L = C G D
(the feedback part; the feed-forward is outside the loop). Reported: gain margin
(factor), phase margin (deg), gain-crossover frequency (rad/s) and whether the
closed loop is stable.
"""
from __future__ import annotations

import math

import control
import numpy as np

from controllers.gains import AXIS_ORDER, G_KD, G_KI, G_KP, G_TF, MODE_ORDER, GainSet


def pid_tf(kp: float, ki: float, kd: float, tf: float) -> control.TransferFunction:
    s = control.tf("s")
    c = kp + kd * s / (tf * s + 1.0)
    if ki > 0.0:
        c = c + ki / s
    return c


def loop(gains: np.ndarray, stiffness: float, wn_rad_s: float, damping: float,
         tick_s: float, force_mode: bool = True) -> control.TransferFunction:
    """Open loop L(s) of one axis (`gains` = one row table[mode, axis])."""
    c = pid_tf(gains[G_KP], gains[G_KI], gains[G_KD], gains[G_TF])
    servo = control.tf([wn_rad_s ** 2], [1.0, 2.0 * damping * wn_rad_s, wn_rad_s ** 2])
    num, den = control.pade(tick_s, 1)
    delay = control.tf(num, den)
    return c * servo * delay * (stiffness if force_mode else 1.0)


def margins(L: control.TransferFunction) -> dict:
    gm, pm, _, _, wgc, _ = control.stability_margins(L)
    cl = control.feedback(L, 1)
    stable = bool(np.all(np.real(control.poles(cl)) < 0.0))
    return {"gain_margin": float(gm) if math.isfinite(gm) else math.inf,
            "phase_margin_deg": float(pm), "crossover_rad_s": float(wgc), "stable": stable}


def analyse(gs: GainSet, stiffness: np.ndarray, wn_rad_s: float, damping: float,
            tick_s: float) -> dict:
    """Margins of every axis in both modes against the diagonal stiffness (6,)."""
    out = {}
    for m, mode in enumerate(MODE_ORDER):
        for a, ax in enumerate(AXIS_ORDER):
            L = loop(gs.table[m, a], float(stiffness[a]), wn_rad_s, damping, tick_s, m == 1)
            out[f"{mode}.{ax}"] = margins(L)
    return out
