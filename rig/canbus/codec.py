"""The rig's CAN frames, encoded and decoded with cantools against the shipped DBC.

`vivo_bench.dbc` (next to this module) is the one description of every frame: the
names, IDs, bit layouts, scales, ranges and units live there and nowhere else; this
module only maps the rig's SI values onto the DBC's edge units (mm, deg, N, N.m)
and back. Axis order and names come from rig/axes.py.

Multiplexed frames (`VB_AxisCommand`, `VB_Setpoint`) select an axis and a control
mode with `2 * axis + mode` (mode 0 displacement, 1 force); the value signal of that
selection is `Cmd_<AXIS>_<unit>` / `Sp_<AXIS>_<unit>`, unit mm|deg or N|Nm.

`decode()` turns a received frame into (message name, signals) or raises
`FrameError` whose `kind` says why it was ignored: `unknown` (an ID the DBC does
not name, an extended ID, or a frame only the bench sends), `malformed` (wrong
length, a multiplexer value the DBC has no signals for, a remote or error frame),
`range` (a value outside the signal's DBC range).
"""
from __future__ import annotations

import math
from functools import lru_cache
from importlib import resources

import can
import cantools
import numpy as np

from rig.axes import AXES, ROTATIONAL

DBC_NAME = "vivo_bench.dbc"

#: Frames the bench sends, in the order of one telemetry cycle (VB_Setpoint x 6).
TELEMETRY = ("VB_Force", "VB_Moment", "VB_PoseTranslation", "VB_PoseRotation",
             "VB_Setpoint", "VB_State")
#: Frames a client sends.
COMMANDS = ("VB_EStop", "VB_ClientHeartbeat", "VB_AxisCommand", "VB_GainSelect",
            "VB_PlanCommand", "VB_RigAction")
LOAD_SIGNALS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
POSE_SIGNALS = tuple(f"Pose{a}" for a in AXES)
#: RunState / BenchState values (the DBC's value table).
RUN_STATES = ("idle", "running", "paused", "done", "watchdog_hold", "estopped")
PLAN_ACTIONS = {1: "run", 2: "step", 3: "pause", 4: "stop"}
RIG_ACTIONS = {1: "auto_zero", 2: "set_reference", 3: "hold_all", 4: "clear_events"}
#: Bits of VB_State.Events.
EVENT_BITS = ("watchdog", "estop", "monitor_stop", "abort", "frames_ignored", "overrun",
              "bus_error", "command_refused")


class FrameError(Exception):
    """A received frame the node ignores; `kind` is unknown | malformed | range."""

    def __init__(self, kind: str, detail: str):
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


def dbc_text() -> str:
    """The shipped DBC file's text."""
    return resources.files("rig.canbus").joinpath(DBC_NAME).read_text(encoding="ascii")


@lru_cache(maxsize=1)
def database() -> cantools.database.can.Database:
    return cantools.database.load_string(dbc_text(), database_format="dbc")


def message(name: str):
    return database().get_message_by_name(name)


def _unit_suffix(axis: int, mode: int) -> str:
    if mode == 0:
        return "deg" if ROTATIONAL[axis] else "mm"
    return "Nm" if ROTATIONAL[axis] else "N"


def value_signal(prefix: str, axis: int, mode: int) -> str:
    """Name of the multiplexed value signal, e.g. ('Cmd', 2, 1) -> 'Cmd_SI_N'."""
    return f"{prefix}_{AXES[axis]}_{_unit_suffix(axis, mode)}"


def to_edge(axis: int, mode: int, value_si: float) -> float:
    """SI (m, rad, N, N.m) -> the DBC's unit for this axis and mode (mm, deg, N, N.m)."""
    if mode == 0:
        return math.degrees(value_si) if ROTATIONAL[axis] else value_si * 1e3
    return value_si


def from_edge(axis: int, mode: int, value: float) -> float:
    if mode == 0:
        return math.radians(value) if ROTATIONAL[axis] else value * 1e-3
    return value


def _clip(msg, values: dict) -> dict:
    """Telemetry values held inside their signals' DBC ranges (a reading past the
    range is sent as the range's end; the rig's guards abort before capacity)."""
    out = {}
    for k, v in values.items():
        s = msg.get_signal_by_name(k)
        if s.minimum is not None and s.maximum is not None and not s.is_multiplexer:
            v = min(max(float(v), s.minimum), s.maximum)
        out[k] = v
    return out


def encode(name: str, values: dict, clip: bool = False) -> can.Message:
    """One frame of message `name` from physical values (DBC units)."""
    msg = message(name)
    if clip:
        values = _clip(msg, values)
    data = msg.encode(values, scaling=True, strict=not clip)
    return can.Message(arbitration_id=msg.frame_id, data=data, is_extended_id=False)


def decode(frame: can.Message) -> tuple[str, dict]:
    """(message name, {signal: physical value}) of a received frame, or FrameError."""
    if frame.is_error_frame or frame.is_remote_frame:
        raise FrameError("malformed", f"{'error' if frame.is_error_frame else 'remote'} frame "
                                      f"id 0x{frame.arbitration_id:X}")
    if frame.is_extended_id:
        raise FrameError("unknown", f"extended id 0x{frame.arbitration_id:08X}")
    try:
        msg = database().get_message_by_frame_id(frame.arbitration_id)
    except KeyError:
        raise FrameError("unknown", f"id 0x{frame.arbitration_id:03X}") from None
    data = bytes(frame.data)
    if len(data) != msg.length:
        raise FrameError("malformed", f"{msg.name}: {len(data)} bytes, the DBC says {msg.length}")
    try:
        values = msg.decode(data, decode_choices=False, scaling=True)
    except Exception as exc:    # cantools raises DecodeError, KeyError... on bad muxes
        raise FrameError("malformed", f"{msg.name}: {exc}") from None
    for k, v in values.items():
        s = msg.get_signal_by_name(k)
        lo = s.minimum if s.minimum is not None else -math.inf
        hi = s.maximum if s.maximum is not None else math.inf
        # half a resolution step of slack: the end of a range may not be a raw step
        tol = 0.5 * abs(s.scale)
        if not (lo - tol <= float(v) <= hi + tol):
            raise FrameError("range", f"{msg.name}.{k} = {v:g} {s.unit or ''}, "
                                      f"allowed {lo:g} .. {hi:g}")
    return msg.name, values


# ---------------------------------------------------------------------- frames
def axis_command(axis: int, mode: int, value_si: float, ramp_s: float = 0.0) -> can.Message:
    """VB_AxisCommand: axis (index) to mode (0/1) at value_si (SI), ramped over ramp_s."""
    return encode("VB_AxisCommand", {"CmdSelect": 2 * axis + mode, "CmdRampTime": ramp_s,
                                     value_signal("Cmd", axis, mode): to_edge(axis, mode, value_si)})


def parse_axis_command(values: dict) -> tuple[int, int, float, float]:
    """(axis, mode, value SI, ramp s) of a decoded VB_AxisCommand."""
    sel = int(values["CmdSelect"])
    axis, mode = divmod(sel, 2)
    v = values[value_signal("Cmd", axis, mode)]
    return axis, mode, from_edge(axis, mode, v), float(values["CmdRampTime"])


def telemetry(load, pose, setpoint, modes, state: dict) -> list[can.Message]:
    """One telemetry cycle from SI arrays (rig axis order) and the VB_State signals."""
    frames = [encode("VB_Force", dict(zip(LOAD_SIGNALS[:3], load[:3])), clip=True),
              encode("VB_Moment", dict(zip(LOAD_SIGNALS[3:], load[3:])), clip=True)]
    edge = [to_edge(a, 0, pose[a]) for a in range(6)]
    frames.append(encode("VB_PoseTranslation", dict(zip(POSE_SIGNALS[:3], edge[:3])), clip=True))
    frames.append(encode("VB_PoseRotation", dict(zip(POSE_SIGNALS[3:], edge[3:])), clip=True))
    for a in range(6):
        m = int(modes[a])
        frames.append(encode("VB_Setpoint", {"SpSelect": 2 * a + m, value_signal("Sp", a, m):
                                             to_edge(a, m, setpoint[a])}, clip=True))
    frames.append(encode("VB_State", state, clip=True))
    return frames


def force_mode_bits(modes) -> int:
    return int(sum(1 << a for a in range(6) if int(modes[a]) == 1))


def event_bits(events) -> int:
    return int(sum(1 << EVENT_BITS.index(e) for e in set(events)))


def events_from_bits(bits: int) -> list[str]:
    return [e for i, e in enumerate(EVENT_BITS) if int(bits) >> i & 1]


class TelemetryView:
    """The latest decoded telemetry, in SI (what a client or `can watch` sees)."""

    def __init__(self):
        self.load = np.full(6, np.nan)
        self.pose = np.full(6, np.nan)
        self.setpoint = np.full(6, np.nan)
        self.modes = np.zeros(6, dtype=int)
        self.state: dict = {}
        self.diagnostics: dict = {}
        self.bench_heartbeat: dict = {}
        self.counts: dict[str, int] = {}

    def update(self, name: str, v: dict) -> None:
        self.counts[name] = self.counts.get(name, 0) + 1
        if name == "VB_Force" or name == "VB_Moment":
            off = 0 if name == "VB_Force" else 3
            for i, k in enumerate(LOAD_SIGNALS[off:off + 3]):
                self.load[off + i] = v[k]
        elif name in ("VB_PoseTranslation", "VB_PoseRotation"):
            off = 0 if name == "VB_PoseTranslation" else 3
            for i, k in enumerate(POSE_SIGNALS[off:off + 3]):
                self.pose[off + i] = from_edge(off + i, 0, v[k])
        elif name == "VB_Setpoint":
            a, m = divmod(int(v["SpSelect"]), 2)
            self.setpoint[a] = from_edge(a, m, v[value_signal("Sp", a, m)])
            self.modes[a] = m
        elif name == "VB_State":
            self.state = dict(v)
        elif name == "VB_Diagnostics":
            self.diagnostics = dict(v)
        elif name == "VB_BenchHeartbeat":
            self.bench_heartbeat = dict(v)

    @property
    def run_state(self) -> str:
        rs = self.state.get("RunState")
        return "" if rs is None else RUN_STATES[int(rs)]

    @property
    def events(self) -> list[str]:
        return events_from_bits(int(self.state.get("Events", 0)))
