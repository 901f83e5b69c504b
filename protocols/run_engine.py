"""The plan runner: executes a plan's messages through a command registry against the
rig commands, sends each answer back into the plan (`ret = yield msg`, as Bluesky's
RunEngine does) and emits documents to subscribers.

Documents, each `subscriber(name, doc)`:
- `start`: uid, plan, setup, specimen, material, sample ID, gains, versions, config;
- `step`: a named SOP step begins (name, sop, description, rig time);
- `samples`: a block of the raw tick rows and the filtered rows at the record rate
  (streamed every few seconds of rig time while a segment runs) with the control
  mode of each axis (0 displacement, 1 force; constant within a step);
- `event`: an event monitor or guard fired (name, action, step, rig time, values);
- `snapshot`: the specimen's state (cage pose, column fields);
- `stop`: exit status (success | stopped | aborted | interrupted), reason, rig time.

Commands: `RunEngine.commands` is the one table of command names; each entry has the
function that executes it and the function that checks it (`Command`). A new
command is one `register_command` call.

Checks before anything moves: `open()` dry-runs a re-iterable plan (protocols.plans.
Plan) whole against the check functions, which follow the rig's modes and auto-zero
state and answer nominal outcomes (every segment completes): a force-controlled
segment before an auto-zero, an unknown command, axis or mode is a PlanError and
nothing has moved. The dry pass also gives the step names (`plan_steps`). A bare
generator cannot be replayed: it is checked message by message as it is dispatched,
each check before its message acts (so it is refused before the motion that would
be wrong, not before earlier ones).

Control: `run()` to the end; `step()` one SOP step at a time; `pause()` (from a
subscriber or another thread) stops at the next step boundary, `resume()` goes on;
`clear_pause()` withdraws a request; `abort(reason)` and `interrupt(reason)` (what the SIGINT / SIGTERM handlers of
`interrupt_on_signals` call) end the running segment at its next data chunk; the
thread running it then holds the rig (every axis in displacement control at its
present pose) and stops with status "aborted" or "interrupted" (at once when nothing
runs). `do(plan)` runs an interactive command (a jog, a mode change) between steps
through the same registry.
"""
from __future__ import annotations

import contextlib
import functools
import platform
import signal
import threading
import time
import uuid
from dataclasses import dataclass
from typing import Callable

import numpy as np

from protocols.errors import PlanError
from protocols.plan_stubs import Msg, SegmentOutcome
from rig.axes import AXES, axis_index, mode_index
from rig.commands import RigCommands
from rig.event_monitor import ACTIONS, EXIT_ACTION, EXIT_DONE, EXIT_MONITOR, EXIT_NAMES, EXIT_TIMEOUT
from rig.layout import COLUMNS, NREC, REC_LOAD, REC_POSE, REC_TIME
from rig.waveform import move

#: Column names of the raw and recorded rows: rig/layout.py (with their UNITS).
COLUMNS = list(COLUMNS)


@dataclass(frozen=True)
class Command:
    """One registry entry: `run(kwargs) -> answer` acts on the rig; `check(state,
    kwargs) -> nominal answer` only validates (PlanError) and follows the state."""
    run: Callable
    check: Callable


class PlanCheck:
    """What the checks follow: each axis's mode and whether the load cell is zeroed."""

    def __init__(self, modes=None, zeroed: bool = False):
        self.modes = list(modes) if modes is not None else ["displacement"] * 6
        self.zeroed = zeroed
        self.steps: list[str] = []


# ------------------------------------------------------------------ checks (dry answers)
def _check_nothing(state: PlanCheck, k: dict):
    return None


def _check_step(state: PlanCheck, k: dict):
    state.steps.append(k["name"])


def _check_set_mode(state: PlanCheck, k: dict):
    a, mode = axis_index(k["axis"]), k["mode"]
    mode_index(mode)
    if mode == "force" and not state.zeroed:
        raise PlanError("auto_zero", "missing", f"an auto-zero before force control of {AXES[a]}")
    state.modes[a] = mode
    return k.get("setpoint") or 0.0


def _check_auto_zero(state: PlanCheck, k: dict):
    if "force" in state.modes:
        raise PlanError("auto_zero", "an axis in force control",
                        "every axis in displacement control (zeroing would drop the load "
                        "the rig is holding)")
    state.zeroed = True


def _check_segment(state: PlanCheck, k: dict):
    for ax in k["waveforms"]:
        axis_index(ax)
    if "force" in state.modes and not state.zeroed:
        raise PlanError("auto_zero", "missing", f"an auto-zero before the force-controlled "
                        f"step {k['name']!r}")
    return SegmentOutcome(k["name"], "done", 0.0)


def _check_jog(state: PlanCheck, k: dict):
    a = axis_index(k["axis"])
    if state.modes[a] != "displacement":
        raise PlanError(f"mode.{AXES[a]}", state.modes[a], "displacement (to jog)")
    return SegmentOutcome("jog", "done", 0.0)


def _check_snapshot(state: PlanCheck, k: dict):
    return {"label": k["label"], "cage_pose": [0.0] * 6}


class RunEngine:
    def __init__(self, rig: RigCommands, subscribers=()):
        self.rig = rig
        self.subscribers = list(subscribers)
        self.commands: dict[str, Command] = {
            "step": Command(self._step, _check_step),
            "mount": Command(self._mount, _check_nothing),
            "set_mode": Command(self._set_mode, _check_set_mode),
            "auto_zero": Command(lambda k: rig.auto_zero(), _check_auto_zero),
            "set_reference": Command(lambda k: rig.set_reference(), _check_nothing),
            "set_monitors": Command(lambda k: rig.set_monitors(k["monitors"]), _check_nothing),
            "set_gains": Command(self._set_gains, _check_nothing),
            "set_gain": Command(self._set_gain, _check_nothing),
            "set_switch": Command(lambda k: rig.set_switch(k["name"], k["value"]), _check_nothing),
            "segment": Command(self._segment, _check_segment),
            "jog": Command(self._jog, _check_jog),
            "snapshot": Command(self._snapshot, _check_snapshot),
            # the dry pass answers the rig's present status (reading moves nothing)
            "read": Command(lambda k: rig.status(), lambda state, k: rig.status()),
        }
        self.state = "idle"
        self._pause = False
        self._stop: tuple[str, str] | None = None     # (status, reason) requested
        self._busy = False
        self._gen = None
        self._answer = None
        self._pending: Msg | None = None
        self._check = PlanCheck()
        self._lock = threading.Lock()
        self.exit_status = None
        self.reason = ""
        self.current_step = ""
        self.plan_steps: list[str] = []
        self.steps_done = 0
        self.unloaded = ""
        self.wall_s = 0.0
        self._advance_t0 = None          # perf_counter at the start of the running _advance
        self.uid = ""

    def register_command(self, name: str, run: Callable, check: Callable = _check_nothing) -> None:
        """Add (or replace) a command: `run(kwargs) -> answer`, `check(PlanCheck, kwargs)`."""
        self.commands[name] = Command(run, check)

    def subscribe(self, fn) -> None:
        self.subscribers.append(fn)

    def emit(self, name: str, doc: dict) -> None:
        for fn in self.subscribers:
            fn(name, doc)

    @property
    def next_step(self) -> str | None:
        """The step the runner is paused in front of (None when not at a step)."""
        p = self._pending
        return p.kwargs["name"] if p is not None and p.command == "step" else None

    def check(self, plan) -> PlanCheck:
        """Dry-run a re-iterable plan against the checks (PlanError); nothing moves."""
        state = PlanCheck()
        gen, answer = iter(plan), None
        while True:
            try:
                msg = _send(gen, answer)
            except StopIteration:
                return state
            answer = self._checked(state, msg)

    def _checked(self, state: PlanCheck, msg: Msg):
        cmd = self.commands.get(msg.command)
        if cmd is None:
            raise PlanError("msg.command", msg.command, " | ".join(sorted(self.commands)))
        return cmd.check(state, msg.kwargs)

    # ------------------------------------------------------------------ control
    def open(self, plan, metadata: dict | None = None) -> None:
        """Take a plan, check it (whole when re-iterable), emit `start`."""
        if self.state not in ("idle", "done"):
            raise PlanError("run engine", self.state, "idle (a run is in progress)")
        replayable = not hasattr(plan, "__next__")
        if replayable:
            self.plan_steps = self.check(plan).steps
        self._gen = iter(plan)
        self._check = PlanCheck(self._mode_names(), self.rig.zeroed)
        self._answer, self._pending = None, None
        self.exit_status, self.reason, self.unloaded, self._stop = None, "", "", None
        self.steps_done = 0
        self.uid = uuid.uuid4().hex
        start = {"uid": self.uid, "time": time.time(), "versions": _versions()}
        start.update(metadata or {})
        start.update(self.rig.describe())
        start["material"] = self.rig.material
        start["weak_side"] = self.rig.weak_side
        start["plan_steps"] = list(self.plan_steps)
        self.emit("start", start)
        self.state = "paused"

    def pause(self) -> None:
        self._pause = True

    def clear_pause(self) -> None:
        """Withdraw a pause request (one that has taken effect would also stop the next
        single `step()` at its first boundary; `resume()` clears it itself)."""
        self._pause = False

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
        """Stop: a running step ends at its next data chunk, then the rig holds its pose
        and the run stops as "aborted" (at once when nothing runs)."""
        self._request_stop("aborted", reason)

    def interrupt(self, reason: str = "interrupted") -> None:
        """As abort, with status "interrupted" (what the SIGINT / SIGTERM handlers call).
        Safe from a signal handler or another thread: it only flags and requests."""
        self._request_stop("interrupted", reason or "interrupted")

    def _request_stop(self, status: str, reason: str) -> None:
        if self.state in ("done", "idle"):
            return
        if self._stop is None:
            self._stop = (status, reason)
        if self.state == "running" or self._busy:
            self.rig.request_stop()      # the thread running the step holds and finishes
        else:
            self._stopped()

    def _stopped(self) -> None:
        self.rig.hold_all()
        self._finish(*self._stop)

    def do(self, plan):
        """Run a short interactive plan (or one Msg) between steps through the same
        registry and checks; returns the plan's return value. Emits documents."""
        if self.state == "running":
            raise PlanError("run engine", "running", "paused or idle (between steps)")
        gen = iter([plan]) if isinstance(plan, Msg) else iter(plan)
        state = PlanCheck(self._mode_names(), self.rig.zeroed)
        answer, ret = None, None
        self._busy = True
        try:
            while self._stop is None:
                try:
                    msg = _send(gen, answer)
                except StopIteration as stop:
                    ret = stop.value
                    break
                self._checked(state, msg)
                answer = self.commands[msg.command].run(msg.kwargs)
                ret = answer
        finally:
            self._busy = False
        if self._stop is not None and self.state == "paused":
            self._stopped()
        return ret

    # ------------------------------------------------------------------ execution
    def _mode_names(self) -> list[str]:
        return ["force" if m else "displacement" for m in self.rig.modes()]

    def _advance(self, single_step: bool) -> str:
        if self.state in ("done", "idle"):
            return self.state
        self.state = "running"
        seen_step = False
        t0 = self._advance_t0 = time.perf_counter()
        try:
            while self.state == "running":
                if self._stop is not None:
                    self._stopped()
                    break
                msg = self._pending
                if msg is None:
                    try:
                        msg = _send(self._gen, self._answer)
                    except StopIteration:
                        self._complete()
                        break
                    self._answer = None
                if msg.command == "step":
                    if (single_step and seen_step) or (self._pause and self.steps_done > 0):
                        self._pending = msg
                        self.state = "paused"
                        break
                    seen_step = True
                self._pending = None
                try:
                    self._checked(self._check, msg)
                    self._answer = self.commands[msg.command].run(msg.kwargs)
                except BaseException as exc:
                    if self.state != "done":
                        self.rig.hold_all()
                        self._finish("aborted", f"{msg.command}: {exc}")
                    raise
        finally:
            self.wall_s += time.perf_counter() - t0
            self._advance_t0 = None
        return self.state

    def _complete(self) -> None:
        if self.unloaded:
            self._finish("stopped", self.unloaded)
        else:
            self._finish("success", "plan complete")

    def _finish(self, status: str, reason: str) -> None:
        with self._lock:
            if self.state == "done" and self.exit_status is not None:
                return
            self.exit_status, self.reason, self.state = status, reason, "done"
        if self._gen is not None and hasattr(self._gen, "close"):
            self._gen.close()
        # the stop may come inside _advance, before its wall time is added
        t0 = self._advance_t0
        wall = self.wall_s + (time.perf_counter() - t0 if t0 is not None else 0.0)
        self.emit("stop", {"uid": self.uid, "exit_status": status, "reason": reason,
                           "rig_time_s": self.rig.rig_time_s, "wall_s": wall,
                           "step": self.current_step})

    # ------------------------------------------------------------------ commands
    def _step(self, k: dict) -> None:
        self.current_step = k["name"]
        self.steps_done += 1
        self.emit("step", dict(k, rig_time_s=self.rig.rig_time_s))

    def _mount(self, k: dict) -> None:
        self.emit("step", {"name": "mount", "sop": "2", "description": f"mounted {k['setup']}",
                           "rig_time_s": self.rig.rig_time_s, **k})

    def _set_mode(self, k: dict) -> float:
        self.rig.set_mode(k["axis"], k["mode"], k["setpoint"])
        return float(self.rig.setpoints()[axis_index(k["axis"])])

    def _set_gains(self, k: dict) -> None:
        if k["gains"] is not None:
            self.rig.set_gains(k["gains"])

    def _set_gain(self, k: dict) -> None:
        for key, v in k["values"].items():
            self.rig.set_gain(k["mode"], k["axis"], key, v)

    def _snapshot(self, k: dict) -> dict:
        doc = dict(self.rig.specimen_snapshot(), label=k["label"], rig_time_s=self.rig.rig_time_s)
        self.emit("snapshot", doc)
        return doc

    def _chunk_emitter(self, name: str, role: str):
        modes = self.rig.modes()

        def chunk(raw, recorded):
            if self._stop is not None:
                self.rig.request_stop()      # a stop requested between two segments
            self.emit("samples", {"step": name, "role": role, "raw": raw, "recorded": recorded,
                                  "columns": COLUMNS, "modes": modes})
        return chunk

    def _jog(self, k: dict) -> SegmentOutcome:
        name = f"jog {AXES[axis_index(k['axis'])]}"
        res = self.rig.jog(k["axis"], k["delta"], k["duration_s"], self._chunk_emitter(name, "jog"),
                           keep_raw=False)
        return self._outcome(res, name)

    def _segment(self, k: dict) -> SegmentOutcome:
        waveforms = dict(k["waveforms"])
        if k.get("to_start_s"):
            sp = self.rig.setpoints()
            for a, ax in enumerate(AXES):
                if k.get("to_start_axes") is None or ax in k["to_start_axes"]:
                    waveforms[ax] = move(sp[a], 0.0, k["to_start_s"])
        name, role = k["name"], k["role"]
        # the rows go to the subscribers chunk by chunk; the outcome needs the last
        res = self.rig.start_step(name, waveforms, k["settle"], k["settle_max_s"],
                                  self._chunk_emitter(name, role), keep_raw=False)
        return self._outcome(res, name)

    def _outcome(self, res, step_name: str) -> SegmentOutcome:
        last = res.raw[-1] if len(res.raw) else np.zeros(NREC)
        t = float(last[REC_TIME])
        load = tuple(last[REC_LOAD:REC_LOAD + 6].tolist())
        pose = tuple(last[REC_POSE:REC_POSE + 6].tolist())
        if res.exit_code == EXIT_DONE or self.state == "done":
            return SegmentOutcome(step_name, "done", t, load, pose)
        if self._stop is not None:
            return SegmentOutcome(step_name, self._stop[0], t, load, pose)
        doc = {"name": EXIT_NAMES[res.exit_code], "step": step_name, "rig_time_s": t,
               "loads": list(load), "pose": list(pose)}
        if res.exit_code == EXIT_TIMEOUT:
            doc.update(action="continue", detail="the settle condition was not met in time")
            self.emit("event", doc)
            return SegmentOutcome(step_name, "settle_timeout", t, load, pose, doc)
        if res.exit_code == EXIT_MONITOR:
            mon = self.rig.monitors()[res.detail]
            doc.update(name=mon.label, action=mon.action, channel=mon.channel)
        else:
            doc.update(action=EXIT_ACTION.get(res.exit_code, "abort"),
                       axis=AXES[res.detail] if 0 <= res.detail < 6 else None)
        if getattr(res, "note", ""):
            doc["diagnosis"] = res.note        # e.g. the SPH solver's own account
        self.emit("event", doc)
        self.rig.hold_all()
        if doc["action"] == "unload":
            # the plan returns to start; without the monitors (one that fired would fire again)
            if not self.unloaded:
                self.unloaded = f"{doc['name']} in step {step_name!r}: unloaded, returned to start"
            self.rig.set_monitors([])
            return SegmentOutcome(step_name, "unload", t, load, pose, doc)
        if doc["action"] == ACTIONS[0]:
            self._finish("stopped", f"{doc['name']} in step {step_name!r}: stop and hold")
            return SegmentOutcome(step_name, "stopped", t, load, pose, doc)
        why = f": {doc['diagnosis']}" if doc.get("diagnosis") else ""
        self._finish("aborted", f"{doc['name']} in step {step_name!r}{why}")
        return SegmentOutcome(step_name, "aborted", t, load, pose, doc)


def _send(gen, answer):
    """Next message of a plan: generators receive the answer, plain iterators do not."""
    if answer is not None and hasattr(gen, "send"):
        return gen.send(answer)
    return next(gen)


@contextlib.contextmanager
def interrupt_on_signals(engine: RunEngine, signals=(signal.SIGINT, signal.SIGTERM)):
    """For the duration of a run: SIGINT / SIGTERM interrupt the engine (no
    KeyboardInterrupt); the previous handlers come back afterwards. Main thread only."""
    previous = {}

    def handler(signum, frame):
        engine.interrupt(f"{signal.Signals(signum).name} received")

    for s in signals:
        previous[s] = signal.signal(s, handler)
    try:
        yield engine
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _versions() -> dict:
    """The software versions a run file records (a fresh dict; looked up once a process:
    reading the installed package's metadata took about 3 ms a run)."""
    return dict(_versions_once())


@functools.lru_cache(maxsize=1)
def _versions_once() -> dict:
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
