"""Plan messages and stubs: what a plan yields, and the answers it receives.

A plan is a generator of `Msg`s, like a Bluesky plan: it yields a message, the
runner executes it through its command registry (protocols/run_engine.py) and sends
the answer back, so `ret = yield msg` sees the result. Each stub here is itself a
tiny plan (`ret = yield from ps.segment(...)`), which is how plans compose.

Answers: `segment` and `jog` answer a `SegmentOutcome`; `snapshot` the snapshot
document; `read` the rig's status (RigCommands.status); `set_mode` the setpoint the
axis now holds (its mode's SI unit); the others None. `step(...)` opens a named SOP
step (the runner emits a `step` document and can pause or single-step there).
Segment roles let the analysis find the pre-load, the ramp, the peak hold and the
return.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Msg:
    command: str
    kwargs: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SegmentOutcome:
    """How a segment ended, as the plan sees it.

    status: done | settle_timeout (the settle condition was not met in time; the plan
    goes on) | unload (an unload monitor fired: the plan should return to start) |
    stopped | aborted (the runner then ends the plan: it never sees these).
    `event` is the event document (None when done); `rig_time_s` the rig time at
    the end; `load` (N, N.m) and `pose` (m, rad) the last raw row's six values."""
    step: str
    status: str
    rig_time_s: float
    load: tuple = ()
    pose: tuple = ()
    event: dict | None = None

    @property
    def completed(self) -> bool:
        return self.status in ("done", "settle_timeout")


def msg(command: str, **kwargs):
    """One message as a plan: `ret = yield from msg("read")`."""
    return (yield Msg(command, kwargs))


def step(name: str, sop: str, description: str):
    return (yield Msg("step", {"name": name, "sop": sop, "description": description}))


def mount(setup: str, **details):
    return (yield Msg("mount", {"setup": setup, **details}))


def set_mode(axis: str, mode: str, setpoint: float | None = None):
    return (yield Msg("set_mode", {"axis": axis, "mode": mode, "setpoint": setpoint}))


def auto_zero():
    return (yield Msg("auto_zero"))


def set_reference():
    return (yield Msg("set_reference"))


def monitors(monitor_list):
    return (yield Msg("set_monitors", {"monitors": list(monitor_list)}))


def gains(source):
    """Load a gain set (a GainSet, a TOML path, or None: keep the rig's)."""
    return (yield Msg("set_gains", {"gains": source}))


def gain(mode: str, axis: str, **values):
    """Change single gains of one axis in one mode: gain("force", "SI", kp=1e-5)."""
    return (yield Msg("set_gain", {"mode": mode, "axis": axis, "values": dict(values)}))


def switch(name: str, value):
    return (yield Msg("set_switch", {"name": name, "value": value}))


def segment(name: str, role: str, waveforms: dict, settle=None, settle_max_s: float = 0.0,
            to_start_s: float | None = None, to_start_axes=None):
    """Run rig time: {axis: waveform}; role is preload | ramp | peak | return | jog.

    `to_start_s`: every axis (or those in `to_start_axes`) moves from its present
    setpoint to the reference (0) over that waveform time (the SOP's return to the
    start positions). Answer: a SegmentOutcome."""
    return (yield Msg("segment", {"name": name, "role": role, "waveforms": waveforms,
                                  "settle": settle, "settle_max_s": settle_max_s,
                                  "to_start_s": to_start_s, "to_start_axes": to_start_axes}))


def jog(axis: str, delta: float, duration_s: float = 1.0):
    """Move one displacement-controlled axis by `delta` (m or rad); answer a SegmentOutcome."""
    return (yield Msg("jog", {"axis": axis, "delta": float(delta), "duration_s": duration_s}))


def snapshot(label: str):
    """Record the specimen's state (cage pose, column fields); answer the document."""
    return (yield Msg("snapshot", {"label": label}))


def read():
    """The rig's status (RigCommands.status)."""
    return (yield Msg("read"))
