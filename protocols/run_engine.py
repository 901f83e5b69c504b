"""The plan runner: executes a plan's messages against the rig commands and emits
documents to subscribers (Bluesky-like).

Documents, each `subscriber(name, doc)`:
- `start`: uid, plan, setup, specimen, material, sample ID, gains, versions, config;
- `step`: a named SOP step begins (name, sop, description, rig time);
- `samples`: a block of the raw tick rows and the filtered rows at the record rate
  (streamed every few seconds of rig time while a segment runs) with the control
  mode of each axis (0 displacement, 1 force; constant within a step);
- `event`: an event monitor or guard fired (name, action, step, rig time, values);
- `snapshot`: the specimen's state (cage pose, column fields);
- `stop`: exit status (success | stopped | aborted) and reason.

Control: `run()` to the end; `step()` one SOP step at a time; `pause()` (from a
subscriber or another thread) stops at the next step boundary, `resume()` goes on;
`abort(reason)` holds the rig and stops. Before anything moves the whole plan is
checked (PlanError): e.g. a force-controlled segment before an auto-zero.
"""
from __future__ import annotations

import platform
import time
import uuid

import numpy as np

from protocols.errors import PlanError
from protocols.plan_stubs import Msg
from rig.axes import AXES, axis_index, mode_index
from rig.commands import RigCommands
from rig.event_monitor import (ACTIONS, EXIT_ACTION, EXIT_DONE, EXIT_MONITOR, EXIT_NAMES,
                               EXIT_TIMEOUT)
from rig.layout import COLUMNS, NREC, REC_LOAD, REC_POSE, REC_TIME
from rig.waveform import move

#: Column names of the raw and recorded rows: rig/layout.py (with their UNITS).
COLUMNS = list(COLUMNS)


def check_plan(msgs: list[Msg]) -> None:
    """Refuse a plan before anything moves: unknown commands, axes or modes, and force
    control before the load cell was auto-zeroed."""
    known = {"step", "mount", "set_mode", "auto_zero", "set_reference", "set_monitors",
             "set_gains", "set_switch", "segment", "snapshot"}
    modes = ["displacement"] * 6
    zeroed = False
    for i, m in enumerate(msgs):
        if m.command not in known:
            raise PlanError(f"msg[{i}].command", m.command, " | ".join(sorted(known)))
        if m.command == "set_mode":
            modes[axis_index(m.kwargs["axis"])] = m.kwargs["mode"]
            mode_index(m.kwargs["mode"])
        elif m.command == "auto_zero":
            zeroed = True
        elif m.command == "segment" and "force" in modes and not zeroed:
            raise PlanError("auto_zero", "missing", f"an auto-zero before the force-controlled "
                            f"step {m.kwargs['name']!r}")


class RunEngine:
    def __init__(self, rig: RigCommands, subscribers=()):
        self.rig = rig
        self.subscribers = list(subscribers)
        self.msgs: list[Msg] = []
        self.cursor = 0
        self.state = "idle"
        self._pause = False
        self.exit_status = None
        self.reason = ""
        self.current_step = ""
        self.unloaded = ""
        self.wall_s = 0.0

    def subscribe(self, fn) -> None:
        self.subscribers.append(fn)

    def emit(self, name: str, doc: dict) -> None:
        for fn in self.subscribers:
            fn(name, doc)

    # ------------------------------------------------------------------ control
    def open(self, plan, metadata: dict | None = None) -> None:
        """Take a plan (generator), check it whole, emit `start`."""
        if self.state not in ("idle", "done"):
            raise PlanError("run engine", self.state, "idle (a run is in progress)")
        msgs = list(plan)
        check_plan(msgs)
        self.msgs, self.cursor, self.exit_status, self.reason = msgs, 0, None, ""
        self.unloaded = ""
        self.uid = uuid.uuid4().hex
        start = {"uid": self.uid, "time": time.time(), "versions": _versions()}
        start.update(metadata or {})
        start.update(self.rig.describe())
        start["material"] = self.rig.material
        self.emit("start", start)
        self.state = "paused"

    def pause(self) -> None:
        self._pause = True

    def resume(self) -> str:
        """Run until the end, a pause request or a stop; returns the state."""
        self._pause = False
        return self._advance(single_step=False)

    def step(self) -> str:
        """Run exactly one SOP step (up to the next step marker)."""
        return self._advance(single_step=True)

    def run(self, plan, metadata: dict | None = None) -> str:
        self.open(plan, metadata)
        return self.resume()

    def abort(self, reason: str = "aborted by request") -> None:
        """Stop now: a running step ends at its next data chunk, the rig holds its pose."""
        if self.state in ("done", "idle"):
            return
        self.rig.request_stop()
        self.rig.hold_all()
        self._finish("aborted", reason)

    # ------------------------------------------------------------------ execution
    def _advance(self, single_step: bool) -> str:
        if self.state == "done":
            return self.state
        self.state = "running"
        seen_step = False
        t0 = time.perf_counter()
        try:
            while self.cursor < len(self.msgs) and self.state == "running":
                msg = self.msgs[self.cursor]
                if msg.command == "step":
                    if (single_step and seen_step) or (self._pause and self.cursor > 0):
                        self.state = "paused"
                        break
                    seen_step = True
                self.cursor += 1
                self._execute(msg)
        finally:
            self.wall_s += time.perf_counter() - t0
        if self.state == "running" and self.cursor >= len(self.msgs):
            if self.unloaded:
                self._finish("stopped", self.unloaded)
            else:
                self._finish("success", "plan complete")
        return self.state

    def _finish(self, status: str, reason: str) -> None:
        self.exit_status, self.reason, self.state = status, reason, "done"
        self.emit("stop", {"uid": self.uid, "exit_status": status, "reason": reason,
                           "rig_time_s": self.rig.m.rig_time_s, "wall_s": self.wall_s})

    def _execute(self, msg: Msg) -> None:
        k = msg.kwargs
        c = msg.command
        if c == "step":
            self.current_step = k["name"]
            self.emit("step", dict(k, rig_time_s=self.rig.m.rig_time_s))
        elif c == "mount":
            self.emit("step", {"name": "mount", "sop": "2", "description": f"mounted {k['setup']}",
                               "rig_time_s": self.rig.m.rig_time_s, **k})
        elif c == "set_mode":
            self.rig.set_mode(k["axis"], k["mode"], k["setpoint"])
        elif c == "auto_zero":
            self.rig.auto_zero()
        elif c == "set_reference":
            self.rig.set_reference()
        elif c == "set_monitors":
            self.rig.set_monitors(k["monitors"])
        elif c == "set_gains":
            if k["gains"] is not None:
                self.rig.set_gains(k["gains"])
        elif c == "set_switch":
            self.rig.set_switch(k["name"], k["value"])
        elif c == "snapshot":
            self.emit("snapshot", dict(self.rig.specimen_snapshot(), label=k["label"],
                                       rig_time_s=self.rig.m.rig_time_s))
        elif c == "segment":
            self._segment(k)

    def _segment(self, k: dict) -> None:
        waveforms = dict(k["waveforms"])
        if k.get("to_start_s"):
            for a, ax in enumerate(AXES):
                waveforms[ax] = move(self.rig.m.setpoint[a], 0.0, k["to_start_s"])
        name, role = k["name"], k["role"]

        modes = self.rig.m.modes().copy()

        def chunk(raw, recorded):
            self.emit("samples", {"step": name, "role": role, "raw": raw, "recorded": recorded,
                                  "columns": COLUMNS, "modes": modes})

        res = self.rig.start_step(name, waveforms, k["settle"], k["settle_max_s"], chunk)
        if res.exit_code == EXIT_DONE or self.state == "done":
            return
        self._event(res, name)

    def _event(self, res, step_name: str) -> None:
        last = res.raw[-1] if len(res.raw) else np.zeros(NREC)
        doc = {"name": EXIT_NAMES[res.exit_code], "step": step_name,
               "rig_time_s": float(last[REC_TIME]), "loads": last[REC_LOAD:REC_LOAD + 6].tolist(),
               "pose": last[REC_POSE:REC_POSE + 6].tolist()}
        if res.exit_code == EXIT_TIMEOUT:
            doc.update(action="continue", detail="the settle condition was not met in time")
            self.emit("event", doc)
            return
        if res.exit_code == EXIT_MONITOR:
            mon = self.rig.m.monitors[res.detail]
            doc.update(name=mon.label, action=mon.action, channel=mon.channel)
        else:
            doc.update(action=EXIT_ACTION.get(res.exit_code, "abort"),
                       axis=AXES[res.detail] if 0 <= res.detail < 6 else None)
        self.emit("event", doc)
        self.rig.hold_all()
        if doc["action"] == "unload" and not self.unloaded:
            # return to start without the monitors (one that fired would fire again)
            self.unloaded = f"{doc['name']} in step {step_name!r}: unloaded, returned to start"
            self.rig.set_monitors([])
            self.cursor = self._index_of_step("return")
        elif doc["action"] == ACTIONS[0]:
            self._finish("stopped", f"{doc['name']} in step {step_name!r}: stop and hold")
        else:
            self._finish("aborted", f"{doc['name']} in step {step_name!r}")

    def _index_of_step(self, name: str) -> int:
        for i, m in enumerate(self.msgs):
            if m.command == "step" and m.kwargs["name"] == name:
                return i
        return len(self.msgs)


def _versions() -> dict:
    import h5py
    import numba
    import scipy

    from importlib.metadata import PackageNotFoundError, version
    try:
        bench = version("vivo-bench")
    except PackageNotFoundError:
        bench = "source tree"
    return {"vivo_bench": bench, "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "scipy": scipy.__version__, "h5py": h5py.__version__}
