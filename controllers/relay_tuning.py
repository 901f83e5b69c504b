"""Relay-feedback identification of a force loop and a phase-margin design on it.

Identification (Astrom & Hagglund's relay experiment, the variant with an integrator
before the relay): with an integrating relay in place of the controller, the loop
settles into a limit cycle at the frequency wu where the plant P = y/v (controller
output to measured load) lags 90 deg, near the band a force loop crosses over in (a
plain relay would oscillate near 180 deg, a few ticks per period at 1 kHz). From the tick samples of
the relay output v and the load y over whole periods, the first Fourier harmonics
give P(e^{j wu dt}) = Y1 / V1 (magnitude and phase, no describing-function
approximation needed). The plant of a force loop is P = k G(z) (controllers/
loop_model.py): the rig's drive G is known from its configuration, the specimen is
not, so the experiment identifies the stiffness the loop sees, k = |P| / |G|, and
the phase of P against that of G checks the model (`model_phase_error_deg`).

Design: the axis keeps its controller's structure (the ratios kp : ki : kd and the
derivative filter of the starting gains) and one factor on it is solved (brentq) so
the identified loop has the requested phase margin.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from controllers.errors import ConfigError
from controllers.loop_model import AxisLoop, AxisPID, ServoModel

#: Part of the relay record discarded as the start-up transient.
TRANSIENT_FRACTION = 0.3
#: Fewest whole limit-cycle periods an identification accepts.
MIN_PERIODS = 4


class TuningError(ConfigError):
    """An experiment or design that cannot give an answer (names what and why)."""


@dataclass(frozen=True)
class RelayIdentification:
    wu_hz: float                   # limit-cycle frequency (Hz)
    periods: int                   # whole periods analysed
    load_amplitude: float          # first-harmonic amplitude of the load (N or N.m)
    plant_gain: float              # |P(e^{j wu dt})| (N/m or N.m/rad)
    plant_phase_deg: float         # angle of P there (deg)
    stiffness: float               # identified k = |P| / |G| (N/m or N.m/rad)
    model_phase_error_deg: float   # angle(P) - angle(G) (0 when the model fits)


def identify(time_s: np.ndarray, output: np.ndarray, load: np.ndarray,
             servo: ServoModel) -> RelayIdentification:
    """Identify the plant point from a relay record (relay output v, load y per tick)."""
    t, v, y = (np.asarray(a, dtype=float) for a in (time_s, output, load))
    start = int(len(t) * TRANSIENT_FRACTION)
    t, v, y = t[start:], v[start:], y[start:]
    up = np.nonzero((v[:-1] <= 0.0) & (v[1:] > 0.0))[0] + 1   # rising edges of the relay
    if len(up) < MIN_PERIODS + 1:
        raise TuningError("relay", f"{max(len(up) - 1, 0)} periods",
                          f">= {MIN_PERIODS} limit-cycle periods (the loop did not oscillate: "
                          "a larger relay amplitude or a longer experiment)")
    i0, i1 = up[0], up[-1]
    n_per = len(up) - 1
    period = (t[i1] - t[i0]) / n_per
    w = 2.0 * math.pi / period
    tt, vv, yy = t[i0:i1], v[i0:i1], y[i0:i1]
    basis = np.exp(-1j * w * tt)
    V1 = np.sum((vv - vv.mean()) * basis)
    Y1 = np.sum((yy - yy.mean()) * basis)
    P = Y1 / V1
    loop = AxisLoop(AxisPID(0.0, 0.0, 0.0, 1.0), servo, 1.0, True)
    G = complex(loop.servo_tf()(np.exp(1j * w * servo.tick_s)))
    err = math.degrees(np.angle(P / G))
    return RelayIdentification(wu_hz=w / (2 * math.pi), periods=n_per,
                               load_amplitude=float(2.0 * abs(Y1) / len(tt)),
                               plant_gain=float(abs(P)), plant_phase_deg=math.degrees(np.angle(P)),
                               stiffness=float(abs(P) / abs(G)), model_phase_error_deg=err)


def phase_margin_design(pid: AxisPID, servo: ServoModel, stiffness: float,
                        pm_deg: float) -> tuple[AxisPID, float]:
    """The factor lambda on `pid` (kp, ki, kd together) giving the loop with the
    identified `stiffness` the phase margin `pm_deg`; returns (scaled pid, lambda)."""
    from controllers.analysis import loop_margins
    if not (math.isfinite(pm_deg) and 5.0 <= pm_deg <= 85.0):
        raise TuningError("--pm-deg", pm_deg, "5 to 85 deg")
    if pid.kp == pid.ki == pid.kd == 0.0:
        raise TuningError("gains", "kp = ki = kd = 0", "a controller with a gain to scale")

    def pm(log_lam: float) -> float:
        p = loop_margins(AxisLoop(pid.scaled(math.exp(log_lam)), servo, stiffness, True))[1]
        return (p if math.isfinite(p) else 180.0) - pm_deg

    grid = np.linspace(-12.0, 12.0, 49)
    vals = [pm(x) for x in grid]
    for k in range(len(grid) - 1):
        if vals[k] > 0.0 >= vals[k + 1]:
            lam = math.exp(brentq(pm, grid[k], grid[k + 1], xtol=1e-10))
            return pid.scaled(lam), lam
    raise TuningError("--pm-deg", pm_deg, "a phase margin this controller structure reaches "
                      f"on the identified loop (k = {stiffness:.4g})")
