"""Plan messages: what a plan yields and the runner executes against the rig commands.

A plan is a generator of `Msg`s, like a Bluesky plan. `step(...)` opens a named SOP
step (the runner emits a `step` document and can pause or single-step there); the
other stubs map one-to-one onto rig/commands.py. Segment roles let the analysis find
the pre-load, the ramp, the peak hold and the return.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Msg:
    command: str
    kwargs: dict = field(default_factory=dict)


def step(name: str, sop: str, description: str) -> Msg:
    return Msg("step", {"name": name, "sop": sop, "description": description})


def mount(setup: str, **details) -> Msg:
    return Msg("mount", {"setup": setup, **details})


def set_mode(axis: str, mode: str, setpoint: float | None = None) -> Msg:
    return Msg("set_mode", {"axis": axis, "mode": mode, "setpoint": setpoint})


def auto_zero() -> Msg:
    return Msg("auto_zero")


def set_reference() -> Msg:
    return Msg("set_reference")


def monitors(monitor_list) -> Msg:
    return Msg("set_monitors", {"monitors": list(monitor_list)})


def gains(source) -> Msg:
    return Msg("set_gains", {"gains": source})


def switch(name: str, value) -> Msg:
    return Msg("set_switch", {"name": name, "value": value})


def segment(name: str, role: str, waveforms: dict, settle=None, settle_max_s: float = 0.0,
            to_start_s: float | None = None) -> Msg:
    """Run rig time: {axis: waveform}; role is preload | ramp | peak | return | other.

    `to_start_s`: every axis moves from its present setpoint to the reference (0)
    over that waveform time (the SOP's return to the start positions)."""
    return Msg("segment", {"name": name, "role": role, "waveforms": waveforms,
                           "settle": settle, "settle_max_s": settle_max_s,
                           "to_start_s": to_start_s})


def snapshot(label: str) -> Msg:
    """Record the specimen's state (cage pose, column fields)."""
    return Msg("snapshot", {"label": label})
