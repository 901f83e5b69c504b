"""Loop analysis of one axis with python-control: margins, bandwidth and the step.

On the discrete loop of controllers/loop_model.py (sampling and the one-tick delay
included, no Pade approximation):

- gain margin `gm_db` (dB; the factor on the whole controller, kp ki kd together, at
  which the loop reaches -180 deg) at the phase-crossover frequency `wpc_hz`;
- phase margin `pm_deg` at the gain-crossover frequency `wgc_hz`;
- closed-loop bandwidth `bandwidth_hz`: where |y/r| first falls 3 dB below its value
  at zero frequency;
- the setpoint step: overshoot `overshoot_pct` (% of the final value) and the 2 %
  settling time `settling_s`.

Frequencies are reported in Hz (w / 2 pi), the Nyquist limit is 1 / (2 dt). An
unstable closed loop has no step figures (NaN) and `stable` False.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import control
import numpy as np
from scipy.optimize import brentq

from controllers.gains import AXIS_ORDER, MODE_ORDER, GainSet
from controllers.loop_model import AxisLoop, AxisPID, ServoModel

#: Settling band of the step (fraction of the final value).
SETTLING_BAND = 0.02
#: Log-spaced frequencies of the margin search (1e-3 rad/s to Nyquist).
GRID_POINTS = 3000
#: Longest setpoint-step simulation (s).
STEP_MAX_S = 20.0


@dataclass(frozen=True)
class LoopMargins:
    gm_db: float             # gain margin (dB); inf when the phase never reaches -180 deg
    pm_deg: float            # phase margin (deg); inf when |L| never crosses 1
    wgc_hz: float            # gain-crossover frequency (Hz)
    wpc_hz: float            # phase-crossover frequency (Hz)
    bandwidth_hz: float      # closed-loop -3 dB bandwidth of y/r (Hz)
    overshoot_pct: float     # setpoint-step overshoot (% of the final value)
    settling_s: float        # setpoint-step settling time into +/-2 % (s)
    stable: bool             # every closed-loop pole inside the unit circle

    @property
    def gain_margin(self) -> float:
        """The gain margin as a factor on the controller."""
        return 10.0 ** (self.gm_db / 20.0)

    def to_dict(self) -> dict:
        return asdict(self)


def _crossings(f, w: np.ndarray) -> list[float]:
    """Frequencies where f (vectorised) changes sign on the grid w, refined by brentq."""
    v = f(w)
    idx = np.nonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]
    return [brentq(lambda x: float(f(np.array([x]))[0]), w[k], w[k + 1]) for k in idx]


def loop_margins(loop: AxisLoop) -> tuple[float, float, float, float]:
    """(gm_db, pm_deg, wgc_rad_s, wpc_rad_s) from L(e^{jw dt}) on a dense log grid up to
    Nyquist (the smallest margins when a curve crosses several times)."""
    dt = loop.dt
    L = loop.open_loop()
    num, den = (np.atleast_1d(np.squeeze(a)) for a in (L.num[0][0], L.den[0][0]))
    resp = lambda w: np.polyval(num, np.exp(1j * w * dt)) / np.polyval(den, np.exp(1j * w * dt))  # noqa: E731
    w = np.geomspace(1e-3, math.pi / dt * (1 - 1e-9), GRID_POINTS)
    gm, pm, wgc, wpc = math.inf, math.inf, math.nan, math.nan
    for x in _crossings(lambda w: np.abs(resp(w)) - 1.0, w):
        m = 180.0 + math.degrees(np.angle(resp(np.array([x]))[0]))
        m = (m + 180.0) % 360.0 - 180.0
        if m < pm:
            pm, wgc = m, x
    # the phase passes -180 deg where Im L changes sign with Re L < 0
    for x in _crossings(lambda w: np.imag(resp(w)), w):
        r = resp(np.array([x]))[0]
        if r.real < 0.0 and 1.0 / abs(r) < gm:
            gm, wpc = 1.0 / abs(r), x
    return 20.0 * math.log10(gm) if math.isfinite(gm) else math.inf, pm, wgc, wpc


def _bandwidth_hz(T: control.TransferFunction, dt: float) -> float:
    """First frequency where |T| drops 3 dB below |T(1)| (z = 1, zero frequency)."""
    num, den = (np.atleast_1d(np.squeeze(a)) for a in (T.num[0][0], T.den[0][0]))
    target = abs(np.polyval(num, 1.0) / np.polyval(den, 1.0)) / math.sqrt(2.0)
    w = np.geomspace(1e-3, math.pi / dt * (1 - 1e-9), GRID_POINTS)
    f = lambda w: np.abs(np.polyval(num, np.exp(1j * w * dt)) / np.polyval(  # noqa: E731
        den, np.exp(1j * w * dt))) - target
    xs = _crossings(f, w)
    return xs[0] / (2 * math.pi) if xs else math.inf


def _step(loop: AxisLoop, T: control.TransferFunction, poles: np.ndarray) -> tuple[float, float]:
    """(overshoot %, 2 % settling s) of the setpoint step, simulated long enough for the
    slowest closed-loop pole to decay 1000-fold (at most STEP_MAX_S)."""
    dt = loop.dt
    r = float(np.max(np.abs(poles))) if len(poles) else 0.0
    tau = -dt / math.log(r) if 0.0 < r < 1.0 else dt
    n = int(min(STEP_MAX_S, max(0.05, 7.0 * tau)) / dt) + 1
    info = control.step_info(T, T=np.arange(n) * dt, SettlingTimeThreshold=SETTLING_BAND)
    return float(info["Overshoot"]), float(info["SettlingTime"])


def analyse_loop(loop: AxisLoop) -> LoopMargins:
    """Margins, bandwidth and step figures of one axis loop."""
    gm_db, pm, wgc, wpc = loop_margins(loop)
    poles = loop.closed_loop_poles()
    stable = bool(np.all(np.abs(poles) < 1.0))
    over, settle, bw = math.nan, math.nan, math.nan
    if stable:
        T = loop.setpoint_response()
        bw = _bandwidth_hz(T, loop.dt)
        over, settle = _step(loop, T, poles)
    return LoopMargins(gm_db=gm_db, pm_deg=pm, wgc_hz=wgc / (2 * math.pi),
                       wpc_hz=wpc / (2 * math.pi), bandwidth_hz=bw, overshoot_pct=over,
                       settling_s=settle, stable=stable)


def axis_loop(gs: GainSet, mode: str, axis: str, stiffness: float,
              servo: ServoModel) -> AxisLoop:
    """The loop of `axis` in `mode` with the gain set's controller."""
    return AxisLoop(AxisPID.from_gains(gs, mode, axis), servo, float(stiffness),
                    mode == "force")


def analyse(gs: GainSet, stiffness: np.ndarray, servo: ServoModel) -> dict[str, LoopMargins]:
    """Every axis in both modes against the diagonal stiffness (6,): {"mode.AXIS": ...}."""
    return {f"{mode}.{ax}": analyse_loop(axis_loop(gs, mode, ax, stiffness[a], servo))
            for mode in MODE_ORDER for a, ax in enumerate(AXIS_ORDER)}
