"""Event monitors: thresholds on any feedback channel with an action.

A monitor watches one feedback channel and fires when it leaves [low, high]:
channels 0-5 are the load-cell loads (N, N.m), 6-11 the encoder pose relative to
the reference (m, rad), 12-17 the controller errors of the axes (setpoint minus
feedback, units of each axis's mode). Actions: `stop_hold` (end the step, hold the
pose in displacement control; the plan ends), `abort` (hold the pose, the plan
stops with an error status), `unload` (end the step and go to the plan's
return-to-start step). The SOP's VL hard stop is `Monitor("pose", "SI", -9 mm, 9 mm,
"stop_hold")`.

Built in, always armed: load capacity and travel of every axis (abort), an
oscillation detector on force-controlled axes (abort as `unstable`) and a failed
specimen solve (abort).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rig.axes import AXES, axis_index
from rig.errors import RigError

KINDS = ("load", "pose", "error")
ACTIONS = ("stop_hold", "abort", "unload")
ACT_STOP_HOLD, ACT_ABORT, ACT_UNLOAD = 0, 1, 2
from rig.layout import FB_ERROR, FB_LOAD, FB_POSE, MON_ACT, MON_CH, MON_HI, MON_LO  # noqa: F401

# tick-loop exit codes
EXIT_DONE, EXIT_MONITOR, EXIT_CAPACITY, EXIT_TRAVEL = 0, 1, 2, 3
EXIT_UNSTABLE, EXIT_SPECIMEN, EXIT_RESOLVE, EXIT_TIMEOUT = 4, 5, 6, 7
EXIT_STOP_REQUEST = 8      # host side: a stop was requested between chunks
EXIT_NAMES = ("done", "monitor", "capacity", "travel", "unstable", "specimen_failed",
              "specimen_resolve", "settle_timeout", "stop_request")
#: Action the runner takes for each exit of the tick loop.
EXIT_ACTION = {EXIT_CAPACITY: "abort", EXIT_TRAVEL: "abort", EXIT_UNSTABLE: "abort",
               EXIT_SPECIMEN: "abort", EXIT_STOP_REQUEST: "abort"}


@dataclass(frozen=True)
class Monitor:
    kind: str          # load | pose | error
    axis: str          # AP ML SI(VL) AA FE IE
    low: float         # SI units of the channel
    high: float
    action: str = "stop_hold"
    name: str = ""

    def validated(self) -> "Monitor":
        if self.kind not in KINDS:
            raise RigError("monitor.kind", self.kind, " | ".join(KINDS))
        if self.action not in ACTIONS:
            raise RigError("monitor.action", self.action, " | ".join(ACTIONS))
        axis_index(self.axis)
        lo, hi = float(self.low), float(self.high)
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
            raise RigError("monitor.low/high", (self.low, self.high), "finite low < high")
        return self

    @property
    def channel(self) -> int:
        return (FB_LOAD, FB_POSE, FB_ERROR)[KINDS.index(self.kind)] + axis_index(self.axis)

    @property
    def label(self) -> str:
        return self.name or f"{self.kind}.{AXES[axis_index(self.axis)]}"


def vl_hard_stop(travel_m: float = 0.009) -> Monitor:
    """The SOP's +/-9 mm VL (SI travel) hard stop."""
    return Monitor("pose", "SI", -travel_m, travel_m, "stop_hold", "VL hard stop +/-9 mm")


def monitor_array(monitors) -> np.ndarray:
    """Rows (channel, low, high, action) for the tick loop."""
    rows = [(m.channel, m.low, m.high, ACTIONS.index(m.action)) for m in monitors]
    return np.array(rows, dtype=float).reshape(len(rows), 4)
