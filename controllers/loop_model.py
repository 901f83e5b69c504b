"""The linear model of one axis loop, exactly as the rig's tick loop computes it.

The model is discrete-time at the control tick dt (rig/tick_loop.py order): at tick i
the controller reads the feedback y_i, computes its output v_i (controllers/pid.py),
the servo command u_i = u_ref -/+ v_i advances the second-order drive by one
semi-implicit Euler step (rig/servo.py)

    w_{i+1} = w_i + dt (wn^2 (u_i - x_i) - 2 zeta wn w_i),   x_{i+1} = x_i + dt w_{i+1}

and the specimen answers at x_{i+1}, read as y_{i+1}. So the servo's discrete transfer
G(z) = x/u carries the sampling and the one tick of delay between a controller output
and the load it causes; no Pade or half-tick approximation is needed. The PID in the
feedback path, as the tick loop runs it (proportional and filtered derivative on the
measurement, integral of the error, updated after the output):

    C(z) = kp + ki dt / (z - 1) + kd (z - 1) / ((tf + dt) z - tf)

Force mode (admittance through the servo; kp in m/N or rad/(N.m)): more compression
asks for motion into the specimen, so the loop is L = C G k with k the specimen's
tangent stiffness on the axis (N/m, N.m/rad, the diagonal term; a SISO model: the
other axes' loops are taken as holding their loads). Displacement mode: L = C G.
Linear means: the output, rate, velocity and acceleration limits and the encoder
quantisation are left out (they only matter once the loop is far from linear).
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from controllers.gains import AXIS_ORDER, G_B, G_FF, G_KD, G_KI, G_KP, G_TF, MODE_ORDER, GainSet


@dataclass(frozen=True)
class ServoModel:
    """The rig's position drive per axis (rig.toml [servo], [clock])."""

    wn_rad_s: float       # natural frequency (rad/s)
    damping: float        # damping ratio (-)
    tick_s: float         # control tick (s)


@dataclass(frozen=True)
class AxisPID:
    """One axis's PID gains in one mode (units of controllers/pre_calibrated_gains.toml)."""

    kp: float
    ki: float
    kd: float
    tf_s: float
    b: float = 1.0        # setpoint weight of the proportional term
    ff: float = 0.0       # feed-forward gain on the setpoint

    @classmethod
    def from_gains(cls, gs: GainSet, mode: str, axis: str) -> "AxisPID":
        g = gs.table[MODE_ORDER.index(mode), AXIS_ORDER.index(axis)]
        return cls(float(g[G_KP]), float(g[G_KI]), float(g[G_KD]), float(g[G_TF]),
                   float(g[G_B]), float(g[G_FF]))

    def scaled(self, factor: float) -> "AxisPID":
        """The same controller with kp, ki and kd multiplied by `factor` (loop gain)."""
        return AxisPID(self.kp * factor, self.ki * factor, self.kd * factor, self.tf_s,
                       self.b, self.ff)


@dataclass(frozen=True)
class AxisLoop:
    """One axis loop: controller, servo and (force mode) the specimen's tangent."""

    pid: AxisPID
    servo: ServoModel
    stiffness: float = 1.0    # N/m or N.m/rad on the axis (force mode)
    force_mode: bool = True

    @property
    def dt(self) -> float:
        return self.servo.tick_s

    def servo_tf(self) -> control.TransferFunction:
        """G(z) = x/u of the semi-implicit Euler drive (one tick of delay inside)."""
        dt, wn, z = self.dt, self.servo.wn_rad_s, self.servo.damping
        c = 2.0 * z * wn * dt
        A = np.array([[1.0 - (wn * dt) ** 2, dt * (1.0 - c)], [-dt * wn * wn, 1.0 - c]])
        B = np.array([[(wn * dt) ** 2], [dt * wn * wn]])
        return control.ss2tf(control.ss(A, B, [[1.0, 0.0]], [[0.0]], dt))

    def _parts(self):
        dt, p = self.dt, self.pid
        z = control.tf([1.0, 0.0], [1.0], dt)
        prop = control.tf([p.kp], [1.0], dt)
        integ = control.tf([p.ki * dt], [1.0, -1.0], dt)
        deriv = p.kd * (z - 1) / ((p.tf_s + dt) * z - p.tf_s) if p.kd > 0 else control.tf(
            [0.0], [1.0], dt)
        plant = self.servo_tf() * (self.stiffness if self.force_mode else 1.0)
        return prop, integ, deriv, plant

    def open_loop(self) -> control.TransferFunction:
        """L(z): the loop broken at the controller output."""
        prop, integ, deriv, plant = self._parts()
        return control.minreal((prop + integ + deriv) * plant, verbose=False)

    def setpoint_response(self) -> control.TransferFunction:
        """y/r: the closed loop's answer to the setpoint, with the setpoint weight b and
        the feed-forward, as the PID applies them (P and D act on the measurement)."""
        prop, integ, deriv, plant = self._parts()
        forward = (control.tf([self.pid.ff + self.pid.b * self.pid.kp], [1.0], self.dt)
                   + integ) * plant
        return control.minreal(forward / (1 + (prop + integ + deriv) * plant), verbose=False)

    def closed_loop_poles(self) -> np.ndarray:
        """Poles of 1/(1 + L) (z-plane); stable when all lie inside the unit circle."""
        L = self.open_loop()
        num, den = (np.atleast_1d(np.squeeze(a)) for a in (L.num[0][0], L.den[0][0]))
        n = max(len(num), len(den))
        char = np.pad(den, (n - len(den), 0)) + np.pad(num, (n - len(num), 0))
        return np.roots(char)

    def frequency_response(self, w_rad_s: np.ndarray) -> np.ndarray:
        """L(e^{j w dt}) (complex) at the frequencies w (rad/s, below Nyquist)."""
        return np.asarray(self.open_loop()(np.exp(1j * np.asarray(w_rad_s) * self.dt)))
