"""The rig as a CAN node: commands in, telemetry out, paced to the wall clock.

The node owns one rig (rig/commands.py, the only API it touches) and one bus
(rig/canbus/bus.py). Its loop computes rig time in chunks of control ticks
through `RigCommands.start_step` (10 ticks = 10 ms at 1 kHz by default), waits for
the wall clock to reach each chunk's end while it reads the bus, then sends one
telemetry cycle (VB_Force, VB_Moment, VB_PoseTranslation, VB_PoseRotation, six
VB_Setpoint, VB_State: 11 frames, 100 Hz by default), the bench heartbeat every
100 ms and VB_Diagnostics every second. A chunk computed after its deadline is an
overrun (counted, latched in VB_State.Events); the bus is read while waiting and
`send` never blocks.

Plan steps (VB_PlanCommand) run through a plan adapter given by the caller (the
front-end owns the runner; see protocols/can_plan.py): it sees a rig whose
`start_step` is this node's paced version, so a plan segment is cut into the same
chunks, its waveforms into exact windows (rig/canbus/pacing.py), and settle
conditions are checked per chunk by the tick loop (a chunk settles when all its
ticks are within tolerance; hold times are met in whole chunks, at most one chunk
later than an unpaced run).

Safety:
- watchdog: armed by the first client heartbeat (VB_ClientHeartbeat); when none
  arrives for `watchdog_s` (counted while the node listens, so a stall of the
  node's own process is not taken for a silent client), a running plan is aborted, every axis holds its pose in
  displacement control and, on a zeroed rig carrying more than the pre-load, VL
  goes to force control and ramps down to the pre-load over `unload_s`. The event
  is latched (state watchdog_hold, Events bit watchdog) and recorded; motion
  commands are refused until a client sends RigAction clear_events, which also
  disarms the watchdog until the next heartbeat.
- frames that do not decode (malformed), IDs the DBC does not name (or that only
  the bench sends) and out-of-range values are counted, latched and ignored;
  commands the rig refuses (capacity, travel, mode, force control before an
  auto-zero, a plan running) are counted with the out-of-range ones.
- bus errors (send or receive raising, error frames) are counted, latched and
  reported on stderr (at most once a second), never swallowed silently.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass, field

import can
import numpy as np

from rig.axes import AXES, DISPLACEMENT, FORCE, MODES
from rig.canbus import codec
from rig.canbus.pacing import Pacer, chunk_window
from rig.commands import RigCommands
from rig.errors import RigError
from rig.event_monitor import (EXIT_DONE, EXIT_MONITOR, EXIT_NAMES, EXIT_STOP_REQUEST,
                               EXIT_TIMEOUT)
from rig.layout import NREC, REC_LOAD, REC_POSE
from rig.machine import SegmentResult
from rig.waveform import Waveform, move

SOP_NUMBERS = (0, 1, 2, 3, 4, 5, 6, 13)


@dataclass(frozen=True)
class NodeOptions:
    """Timing and safety settings of the node (rig seconds = wall seconds)."""
    telemetry_hz: float = 100.0      # one chunk of rig time per telemetry cycle
    watchdog_s: float = 0.5          # client heartbeat timeout
    unload_s: float = 1.0            # VL ramp to the pre-load after a watchdog trip
    preload_n: float = 10.0          # the SOP's pre-load
    heartbeat_s: float = 0.1         # bench heartbeat period
    diagnostics_s: float = 1.0
    bitrate: int = 1_000_000         # for the bus-load check

    def validated(self, tick_s: float) -> "NodeOptions":
        from rig.canbus.bus import bus_load
        ticks = 1.0 / (self.telemetry_hz * tick_s) if self.telemetry_hz > 0 else 0
        if not math.isfinite(self.telemetry_hz) or not 1.0 <= self.telemetry_hz or ticks < 2:
            raise RigError("--telemetry-hz", self.telemetry_hz,
                           f"1 .. {0.5 / tick_s:g} Hz (at least 2 control ticks per cycle)")
        if abs(ticks - round(ticks)) > 1e-9:
            raise RigError("--telemetry-hz", self.telemetry_hz,
                           f"a rate whose period is a whole number of {tick_s * 1e3:g} ms ticks")
        if not math.isfinite(self.watchdog_s) or not 0.05 <= self.watchdog_s <= 60.0:
            raise RigError("--watchdog-s", self.watchdog_s, "0.05 .. 60 s")
        if not math.isfinite(self.unload_s) or not 0.01 <= self.unload_s <= 60.0:
            raise RigError("--unload-s", self.unload_s, "0.01 .. 60 s")
        if not math.isfinite(self.preload_n) or not 0.0 <= self.preload_n <= 4500.0:
            raise RigError("--preload-n", self.preload_n, "0 .. 4500 N")
        load = bus_load(self.telemetry_hz * 11 + 1 / self.heartbeat_s + 1 / self.diagnostics_s,
                        self.bitrate)
        if load > 0.8:
            raise RigError("--bitrate", self.bitrate, f"a bit rate at which the telemetry at "
                           f"{self.telemetry_hz:g} Hz takes <= 80 % of the bus "
                           f"(now {100 * load:.0f} %); or lower --telemetry-hz")
        return self


@dataclass
class Counters:
    malformed: int = 0
    unknown: int = 0
    out_of_range: int = 0
    refused: int = 0
    bus_errors: int = 0
    frames_in: int = 0
    frames_out: int = 0
    telemetry_cycles: int = 0
    last_refusal: str = ""
    last_ignored: str = ""


@dataclass
class _Ramp:
    start_rig_s: float
    wf: Waveform


@dataclass
class _Samples:
    """Idle-chunk samples gathered before they go to the subscribers (one document
    per ~0.5 s, so a recorder is not flushed a hundred times a second)."""
    key: tuple = ("", "")
    raw: list = field(default_factory=list)
    recorded: list = field(default_factory=list)
    modes: np.ndarray | None = None
    rows: int = 0


class CanNode:
    def __init__(self, rig: RigCommands, bus, options: NodeOptions = NodeOptions(),
                 plan=None, gain_sets=(), subscribers=(), log=sys.stderr):
        self.rig = rig
        self.bus = bus
        tick = rig.describe()["tick_s"]
        self.opts = options.validated(tick)
        self.tick_s = tick
        self.speedup = rig.describe()["speedup"]
        self.ticks = int(round(1.0 / (self.opts.telemetry_hz * tick)))
        self.chunk_s = self.ticks * tick
        self.plan = plan
        if plan is not None:
            plan.bind(PacedRig(rig, self), self._plan_doc)
        self.gain_sets = list(gain_sets)
        self.gain_index = 0
        self.subscribers = list(subscribers)
        self.log = log
        self.c = Counters()
        self.events: set[str] = set()
        self.event_log: list[dict] = []
        self.ramps: dict[int, _Ramp] = {}
        self.watchdog_armed = False
        self.watchdog_hold = False
        self.last_heartbeat = 0.0
        self._hb_age = 0.0               # listening time since the last client heartbeat
        self._last_periodic: float | None = None
        self.running_plan = False
        self._plan_go: str | None = None
        self._step_stop = False
        self._stop = threading.Event()
        self.stop_reason = ""
        self._samples = _Samples()
        self._hb_counter = 0
        self._next_hb = 0.0
        self._next_diag = 0.0
        self._last_error_note = 0.0
        self.pacer: Pacer | None = None
        self.rig_t0 = 0.0
        self.interrupted_plan = False
        self.closed = False

    # ------------------------------------------------------------------ documents
    def emit(self, name: str, doc: dict) -> None:
        """A document to the subscribers; samples are gathered first (see _Samples)."""
        if name == "samples":
            self._gather(doc)
            return
        self._flush_samples()
        for fn in self.subscribers:
            fn(name, doc)

    def _gather(self, doc: dict) -> None:
        if not self.subscribers:
            return
        s = self._samples
        key = (doc["step"], doc["role"])
        if s.raw and (s.key != key or not np.array_equal(s.modes, doc["modes"])):
            self._flush_samples()
            s = self._samples
        s.key = key
        s.raw.append(doc["raw"])
        s.recorded.append(doc["recorded"])
        s.modes = np.array(doc["modes"], copy=True)
        s.rows += len(doc["raw"])
        if s.rows * self.tick_s >= 0.5:
            self._flush_samples()

    def _flush_samples(self) -> None:
        s = self._samples
        if not s.raw:
            return
        doc = {"step": s.key[0], "role": s.key[1], "raw": np.vstack(s.raw),
               "recorded": np.vstack(s.recorded), "modes": s.modes}
        self._samples = _Samples()
        for fn in self.subscribers:
            fn("samples", doc)

    def _plan_doc(self, name: str, doc: dict) -> None:
        """Documents of the plan runner, passed on to the subscribers."""
        self.emit(name, doc)

    def _event(self, name: str, **detail) -> None:
        self.events.add(name)
        doc = {"name": name, "action": detail.pop("action", "note"), "step": "can node",
               "rig_time_s": self.rig.readback().rig_time_s, **detail}
        self.event_log.append(doc)
        self.emit("event", doc)

    # ------------------------------------------------------------------ running
    def start(self, metadata: dict | None = None) -> None:
        """Emit the record's start document and start the wall clock. A two-tick hold
        runs first: it loads (or compiles) the tick loop before the schedule starts,
        and the DBC is parsed."""
        codec.database()
        sp = self.rig.readback().setpoint[0]
        self.rig.start_step("can node warm-up", {AXES[0]: move(sp, sp, self.tick_s)})
        doc = {"uid": f"can-{time.time():.0f}", "time": time.time(), "plan": "can node"}
        doc.update(metadata or {})
        doc.update(self.rig.describe())
        doc["material"] = self.rig.material
        self.emit("start", doc)
        self.pacer = Pacer(period_s=self.chunk_s)
        self.rig_t0 = self.rig.readback().rig_time_s
        now = time.perf_counter()
        self._next_hb = now
        self._next_diag = now + self.opts.diagnostics_s

    def request_stop(self, reason: str) -> None:
        """Stop serving (from a signal handler or another thread)."""
        self.stop_reason = reason
        if self.running_plan:
            self.interrupted_plan = True
            self._step_stop = True
        self._stop.set()

    def serve(self, duration_s: float | None = None) -> None:
        """Run until request_stop() (or `duration_s` of rig time)."""
        if self.pacer is None:
            self.start()
        while not self._stop.is_set():
            if duration_s is not None and self._rig_elapsed() >= duration_s - 0.5 * self.tick_s:
                self.stop_reason = self.stop_reason or f"served {duration_s:g} s"
                break
            go, self._plan_go = self._plan_go, None
            if go is not None and self.plan is not None:
                self._run_plan(go)
            else:
                self._idle_chunk()

    def close(self, status: str = "completed") -> None:
        """Hold the rig, end the record (stop document) and close the bus."""
        if self.closed:
            return
        self.closed = True
        if self.plan is not None and self.plan.state in ("running", "paused"):
            self.plan.abort(self.stop_reason or "node closed")
        try:
            self.rig.hold_all()
        except RigError:
            pass
        self.emit("stop", {"uid": "", "exit_status": status,
                           "reason": self.stop_reason or "node closed",
                           "rig_time_s": self.rig.readback().rig_time_s,
                           "figures": self.figures()})
        self.bus.shutdown()

    def _rig_elapsed(self) -> float:
        return self.rig.readback().rig_time_s - self.rig_t0

    def _run_plan(self, go: str) -> None:
        self.running_plan = True
        self._step_stop = False
        try:
            if go == "step":
                self.plan.step()
            else:
                self.plan.run()
        except RigError as exc:
            self._refuse(f"plan: {exc}")
            self.plan.abort(str(exc))
        finally:
            self.running_plan = False
        if self.plan.exit_status in ("stopped", "aborted") and self.plan.state == "done":
            if self.plan.exit_status == "stopped":
                self.events.add("monitor_stop")
            elif not self.watchdog_hold and "estop" not in self.events:
                self.events.add("abort")

    def _estopped_chunk(self) -> None:
        """Emergency-stopped: the command API runs no rig time (the axes hold where
        they stopped), so the schedule moves on with the wall clock while the node
        reads the bus and repeats the held state's telemetry."""
        self.pacer.t0 += self.chunk_s
        deadline = self.pacer.due(self._rig_elapsed())
        self._service_until(deadline)
        empty = np.zeros((0, NREC))
        self._telemetry(SegmentResult("estopped", empty, empty, EXIT_DONE, -1, 0, 0.0),
                        self.rig.readback())

    def _idle_chunk(self) -> None:
        rb = self.rig.readback()
        if rb.estopped:
            self._estopped_chunk()
            return
        step = self.speedup * self.tick_s
        wfs = {}
        for a in range(6):
            r = self.ramps.get(a)
            if r is not None:
                tau = (rb.rig_time_s - r.start_rig_s) * self.speedup
                if tau >= r.wf.duration_s:
                    del self.ramps[a]
                else:
                    wfs[AXES[a]] = chunk_window(r.wf, tau, self.ticks, step)
        if not wfs:
            sp = rb.setpoint[0]
            wfs[AXES[0]] = move(sp, sp, (self.ticks - 1) * step)
        t = time.perf_counter()
        try:
            res = self.rig.start_step("can node", wfs)
        except RigError as exc:
            # e.g. a ramp that leaves the travel: drop the ramps, hold
            self.ramps.clear()
            self._refuse(f"ramp: {exc}")
            sp = rb.setpoint[0]
            res = self.rig.start_step("can node", {AXES[0]: move(sp, sp, (self.ticks - 1) * step)})
        self.emit("samples", {"step": "can node", "role": "other", "raw": res.raw,
                              "recorded": res.recorded, "modes": rb.modes})
        if res.exit_code not in (EXIT_DONE, EXIT_TIMEOUT):
            self._guard_exit(res)
        self._after_chunk(res, time.perf_counter() - t)

    def _guard_exit(self, res: SegmentResult) -> None:
        """A rig guard or monitor fired outside a plan: hold and latch it."""
        self.ramps.clear()
        self.rig.hold_all()
        if res.exit_code == EXIT_MONITOR:
            self._event("monitor_stop", action="stop_hold", detail=EXIT_NAMES[res.exit_code])
        else:
            self._event("abort", action="abort", detail=EXIT_NAMES[res.exit_code],
                        axis=AXES[res.detail] if 0 <= res.detail < 6 else None)

    def paced_step(self, name, waveforms, settle=None, settle_max_s=0.0, on_chunk=None,
                   keep_raw=True):
        """RigCommands.start_step for the plan runner, run in paced chunks. Each chunk's
        rows go to `on_chunk` whole; with `keep_raw` False the result's raw is the last
        row only, as RigCommands.start_step's."""
        step = self.speedup * self.tick_s
        wf_end = max([w.duration_s for w in waveforms.values()] + [0.0])
        raws, recs = [], []
        code, detail, ticks, tau = EXIT_DONE, -1, 0, 0.0
        t_start = time.perf_counter()

        def one(res, t):
            nonlocal code, detail, ticks
            raws.append(res.raw)
            recs.append(res.recorded)
            ticks += res.ticks
            if on_chunk is not None:
                on_chunk(res.raw, res.recorded)
            code, detail = res.exit_code, res.detail
            self._after_chunk(res, time.perf_counter() - t)

        while tau < wf_end - 1e-12 and not self._step_stop:
            n = min(self.ticks, max(1, int(math.ceil((wf_end - tau) / step - 1e-9))))
            wins = {ax: chunk_window(w, tau, n, step) for ax, w in waveforms.items()}
            t = time.perf_counter()
            res = self.rig.start_step(name, wins)
            tau += n * step
            one(res, t)
            if code not in (EXIT_DONE, EXIT_TIMEOUT):
                return self._result(name, raws, recs, code, detail, ticks, t_start, keep_raw)
        code = EXIT_DONE
        if settle is not None and not self._step_stop:
            need = max(1, int(math.ceil(float(settle[2]) / self.chunk_s - 1e-9)))
            limit = int(math.ceil(float(settle_max_s) / self.chunk_s - 1e-9))
            ok_run, k = 0, 0
            hold_set = (settle[0], settle[1], self.chunk_s)
            code = EXIT_TIMEOUT
            while k < limit and not self._step_stop:
                t = time.perf_counter()
                res = self.rig.start_step(name, {}, hold_set, (self.ticks - 1) * self.tick_s)
                k += 1
                one(res, t)
                if code == EXIT_DONE:
                    ok_run += 1
                    if ok_run >= need:
                        break
                    code = EXIT_TIMEOUT
                elif code == EXIT_TIMEOUT:
                    ok_run = 0
                else:
                    return self._result(name, raws, recs, code, detail, ticks, t_start, keep_raw)
        if self._step_stop:
            code, detail = EXIT_STOP_REQUEST, -1
        return self._result(name, raws, recs, code, detail, ticks, t_start, keep_raw)

    @staticmethod
    def _result(name, raws, recs, code, detail, ticks, t_start, keep_raw=True) -> SegmentResult:
        if not keep_raw:
            rows = [r for r in raws if len(r)]
            raws = [rows[-1][-1:]] if rows else []
        raw = np.vstack(raws) if raws else np.zeros((0, NREC))
        rec = np.vstack(recs) if recs else np.zeros((0, NREC))
        return SegmentResult(name, raw, rec, int(code), int(detail), ticks,
                             time.perf_counter() - t_start)

    # ------------------------------------------------------------------ pacing
    def _after_chunk(self, res: SegmentResult, compute_s: float) -> None:
        rb = self.rig.readback()
        before, resyncs = self.pacer.overruns, self.pacer.resyncs
        deadline = self.pacer.finished(rb.rig_time_s - self.rig_t0, compute_s)
        if self.pacer.overruns > before:
            self.events.add("overrun")
        if self.pacer.resyncs > resyncs:
            self._note(f"fell {1e3 * self.pacer.last_late_s:.0f} ms behind the wall clock; "
                       f"the schedule moved on ({self.pacer.resyncs} times, "
                       f"{self.pacer.overruns} overruns so far)")
        self._service_until(deadline)
        self._telemetry(res, self.rig.readback())

    def _service_until(self, deadline: float) -> None:
        while True:
            now = time.perf_counter()
            self._periodic(now)
            left = deadline - now
            try:
                msg = self.bus.recv(timeout=max(0.0, left))
            except (can.CanError, OSError) as exc:
                self._bus_error(f"receive: {exc}")
                msg = None
                time.sleep(max(0.0, min(left, 0.01)))
            if msg is not None:
                self._handle(msg)
            elif time.perf_counter() >= deadline:
                return
            if self._stop.is_set() and not self.running_plan:
                return

    def _periodic(self, now: float) -> None:
        # the heartbeat's age grows only while the node listens: a stall of this
        # process (a loaded machine) is not taken for a silent client; its frames
        # are still waiting to be read
        if self._last_periodic is not None:
            self._hb_age += min(now - self._last_periodic, 2.0 * self.chunk_s)
        self._last_periodic = now
        if self.watchdog_armed and not self.watchdog_hold and self._hb_age > self.opts.watchdog_s:
            self._watchdog()
        if now >= self._next_hb:
            self._next_hb = now + self.opts.heartbeat_s
            self._hb_counter = (self._hb_counter + 1) % 256
            self._send(codec.encode("VB_BenchHeartbeat", {"BenchCounter": self._hb_counter,
                                                          "BenchState": self._run_state()}))
        if now >= self._next_diag:
            self._next_diag = now + self.opts.diagnostics_s
            ov = self.pacer.overruns if self.pacer else 0
            # the socketcand server's unparsable text counts with the malformed frames
            text = getattr(self.bus, "counters", {}).get("malformed", 0)
            self._send(codec.encode("VB_Diagnostics", {
                "BadFrames": (self.c.malformed + text) % 65536, "UnknownIds": self.c.unknown % 65536,
                "OutOfRange": (self.c.out_of_range + self.c.refused) % 65536,
                "Overruns": ov % 65536}))

    def _send(self, msg: can.Message) -> None:
        msg.timestamp = time.time()
        try:
            self.bus.send(msg)
            self.c.frames_out += 1
        except (can.CanError, OSError) as exc:
            self._bus_error(f"send 0x{msg.arbitration_id:03X}: {exc}")

    def _bus_error(self, what: str) -> None:
        self.c.bus_errors += 1
        self.events.add("bus_error")
        self._note(f"bus error ({self.c.bus_errors} so far): {what}")

    def _note(self, text: str) -> None:
        """A line on stderr, at most one a second (the counters keep the rest)."""
        now = time.monotonic()
        if now - self._last_error_note >= 1.0:
            self._last_error_note = now
            print(f"vivo-bench can: {text}", file=self.log, flush=True)

    def _run_state(self) -> int:
        if self.rig.readback().estopped:
            return codec.RUN_STATES.index("estopped")
        if self.watchdog_hold:
            return codec.RUN_STATES.index("watchdog_hold")
        if self.running_plan:
            return codec.RUN_STATES.index("running")
        if self.plan is not None and self.plan.state in ("paused", "done"):
            return codec.RUN_STATES.index(self.plan.state)
        return codec.RUN_STATES.index("idle")

    def _telemetry(self, res: SegmentResult, rb) -> None:
        row = res.recorded[-1] if len(res.recorded) else (res.raw[-1] if len(res.raw) else None)
        load = rb.load if row is None else row[REC_LOAD:REC_LOAD + 6]
        pose = rb.pose if row is None else row[REC_POSE:REC_POSE + 6]
        sop = self.plan.sop_number if self.plan is not None else 0
        state = {"RigTime": min(rb.rig_time_s, 4294967.0), "ForceModes": codec.force_mode_bits(rb.modes),
                 "Zeroed": int(rb.zeroed), "EStopped": int(rb.estopped),
                 "RunState": self._run_state(), "GainSetActive": self.gain_index,
                 "SopStep": sop if sop in SOP_NUMBERS else 0,
                 "Events": codec.event_bits(self.events)}
        for m in codec.telemetry(load, pose, rb.setpoint, rb.modes, state):
            self._send(m)
        self.c.telemetry_cycles += 1

    # ------------------------------------------------------------------ commands
    def _ignore(self, kind: str, detail: str) -> None:
        if kind == "unknown":
            self.c.unknown += 1
        elif kind == "range":
            self.c.out_of_range += 1
        else:
            self.c.malformed += 1
        self.c.last_ignored = detail
        self.events.add("frames_ignored")

    def _refuse(self, why: str) -> None:
        self.c.refused += 1
        self.c.last_refusal = why
        self.events.add("command_refused")

    def _handle(self, msg: can.Message) -> None:
        self.c.frames_in += 1
        if msg.is_error_frame:
            self._bus_error(f"error frame 0x{msg.arbitration_id:X}")
            return
        try:
            name, v = codec.decode(msg)
        except codec.FrameError as exc:
            self._ignore(exc.kind, exc.detail)
            return
        if name not in codec.COMMANDS:
            self._ignore("unknown", f"{name} is sent by the bench, not to it")
            return
        try:
            getattr(self, "_on_" + name[3:])(v)
        except RigError as exc:
            self._refuse(f"{name}: {exc}")

    def _on_ClientHeartbeat(self, v: dict) -> None:
        self.last_heartbeat = time.perf_counter()
        self._hb_age = 0.0
        self.watchdog_armed = True

    def _on_EStop(self, v: dict) -> None:
        if v["EStop"]:
            if self.plan is not None and self.plan.state in ("running", "paused"):
                self.plan.abort("emergency stop over CAN")
            self._step_stop = True
            self.ramps.clear()
            self.rig.emergency_stop()
            self._event("estop", action="stop_hold")
        elif v["EStopReset"]:
            self.rig.reset_emergency_stop()

    def _motion_allowed(self, what: str) -> None:
        if self.running_plan:
            raise RigError(what, "during a plan step", "pause or stop the plan first")
        if self.watchdog_hold:
            raise RigError(what, "after a watchdog trip", "RigAction clear_events first")
        if self.rig.readback().estopped:
            raise RigError(what, "emergency-stopped", "EStopReset first")

    def _on_AxisCommand(self, v: dict) -> None:
        axis, mode, value, ramp_s = codec.parse_axis_command(v)
        name = AXES[axis]
        self._motion_allowed(f"axis command {name}")
        rb = self.rig.readback()
        if mode == FORCE and not rb.zeroed:
            raise RigError(f"axis command {name}", "force", "an auto-zero first (RigAction auto_zero)")
        self.ramps.pop(axis, None)
        if int(rb.modes[axis]) != mode:
            self.rig.set_mode(name, MODES[mode], None if ramp_s > 0 else value)
        if ramp_s > 0:
            start = self.rig.readback().setpoint[axis]
            self.rig.set_setpoint(name, value)       # validates the target...
            self.rig.set_setpoint(name, start)       # ...the ramp starts where the axis is
            self.ramps[axis] = _Ramp(self.rig.readback().rig_time_s,
                                     move(start, value, ramp_s * self.speedup))
        elif int(rb.modes[axis]) == mode:
            self.rig.set_setpoint(name, value)

    def _on_GainSelect(self, v: dict) -> None:
        i = int(v["GainSet"])
        self._motion_allowed("GainSet")
        if i >= len(self.gain_sets):
            raise RigError("GainSet", i, f"0 .. {len(self.gain_sets) - 1} (the node's gain sets)")
        self.rig.set_gains(self.gain_sets[i])
        self.gain_index = i

    def _on_PlanCommand(self, v: dict) -> None:
        action = codec.PLAN_ACTIONS[int(v["PlanAction"])]
        if self.plan is None:
            raise RigError("PlanAction", action, "a node served with a plan (--setup)")
        if action in ("run", "step"):
            self._motion_allowed(f"plan {action}")
            self._plan_go = action
            self.ramps.clear()
        elif action == "pause":
            self.plan.pause()
        elif action == "stop":
            if self.plan.state in ("running", "paused") or self.running_plan:
                self.plan.abort("stopped over CAN")
                self._step_stop = True

    def _on_RigAction(self, v: dict) -> None:
        action = codec.RIG_ACTIONS[int(v["RigAction"])]
        if action == "clear_events":
            # acknowledges a watchdog trip; the watchdog re-arms with the next heartbeat
            self.events.clear()
            self.watchdog_hold = False
            self.watchdog_armed = self._heartbeat_alive()
            return
        self._motion_allowed(action)
        if action == "auto_zero":
            self.rig.auto_zero()
        elif action == "set_reference":
            self.ramps.clear()
            self.rig.set_reference()
        elif action == "hold_all":
            self.ramps.clear()
            self.rig.hold_all()

    def _heartbeat_alive(self) -> bool:
        return self.watchdog_armed and self._hb_age <= self.opts.watchdog_s

    # ------------------------------------------------------------------ watchdog
    def _watchdog(self) -> None:
        """No client heartbeat: hold the pose and unload VL to the pre-load."""
        self.watchdog_hold = True
        silent = self._hb_age
        if self.plan is not None and self.plan.state in ("running", "paused"):
            self.plan.abort("client heartbeat lost")
        self._step_stop = True
        self.ramps.clear()
        rb = self.rig.readback()
        if rb.estopped:
            action = "none (emergency-stopped)"
        else:
            self.rig.hold_all()
            vl = float(rb.load[2])
            if rb.zeroed and vl > self.opts.preload_n:
                self.rig.set_mode("SI", "force", vl)
                self.ramps[2] = _Ramp(rb.rig_time_s, move(vl, self.opts.preload_n,
                                                          self.opts.unload_s * self.speedup))
                action = f"hold pose, unload VL {vl:.1f} N -> {self.opts.preload_n:g} N"
            else:
                action = "hold pose (VL at or below the pre-load)"
        self._event("watchdog", action=action, silent_s=silent, limit_s=self.opts.watchdog_s)

    # ------------------------------------------------------------------ figures
    def figures(self) -> dict:
        f = self.pacer.figures(self._rig_elapsed()) if self.pacer else {}
        f.update({"telemetry_cycles": self.c.telemetry_cycles,
                  "telemetry_hz_target": self.opts.telemetry_hz,
                  "telemetry_hz": self.c.telemetry_cycles / f["wall_s"] if f.get("wall_s") else 0.0,
                  "frames_out": self.c.frames_out, "frames_in": self.c.frames_in,
                  "malformed": self.c.malformed, "unknown_ids": self.c.unknown,
                  "out_of_range": self.c.out_of_range, "refused": self.c.refused,
                  "bus_errors": self.c.bus_errors,
                  "events": [e["name"] for e in self.event_log]})
        counters = getattr(self.bus, "counters", None)
        if counters:
            f["socketcand"] = dict(counters)
        return f


class PacedRig:
    """The rig as the plan runner sees it inside the node: RigCommands, except that
    `start_step` runs in the node's paced chunks."""

    def __init__(self, rig: RigCommands, node: CanNode):
        self._rig = rig
        self._node = node

    def __getattr__(self, name):
        return getattr(self._rig, name)

    def start_step(self, name, waveforms, settle=None, settle_max_s=0.0, on_chunk=None,
                   keep_raw=True):
        return self._node.paced_step(name, waveforms, settle, settle_max_s, on_chunk, keep_raw)
