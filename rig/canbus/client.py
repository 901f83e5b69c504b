"""A small client of the rig's CAN node, for scripts and tests.

    with BenchClient.connect("socketcand", port=29536) as bench:
        bench.action("auto_zero")
        bench.axis("SI", "force", 100.0, ramp_s=1.0)       # N (SI units in, SI out)
        bench.wait_for(lambda t: t.load[2] > 95.0, timeout_s=5.0)

Values are SI (m, rad, N, N.m) on both sides; the codec converts to the DBC's mm
and deg. A background thread reads and decodes every frame (`view`, a
codec.TelemetryView, guarded by `lock`) and another sends the client heartbeat
every 100 ms while `heartbeat` is true (set it false to let the node's watchdog fire).
"""
from __future__ import annotations

import logging
import threading
import time

import can

from rig.axes import axis_index, mode_index
from rig.canbus import codec

HEARTBEAT_S = 0.1
# python-can's socketcand client warns whenever one TCP read ends inside a frame
# (it then waits for the rest, as it should): routine on a busy bus, not a fault.
logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.ERROR)


class BenchClient:
    def __init__(self, bus, client_id: int = 1, heartbeat: bool = True):
        self.bus = bus
        self.client_id = client_id
        self.heartbeat = heartbeat
        self.view = codec.TelemetryView()
        self.lock = threading.Lock()
        self.ignored = 0
        self.lost = False
        self._open = True
        self._counter = 0
        self._rx = threading.Thread(target=self._read, daemon=True, name="bench-client-rx")
        self._hb = threading.Thread(target=self._beat, daemon=True, name="bench-client-hb")
        self._rx.start()
        self._hb.start()

    @classmethod
    def connect(cls, interface: str = "socketcand", channel: str = "can0",
                host: str = "127.0.0.1", port: int = 29536, **kw) -> "BenchClient":
        if interface == "socketcand":
            bus = can.Bus(interface="socketcand", channel=channel, host=host, port=port)
        elif interface in ("virtual", "socketcan"):
            bus = can.Bus(interface=interface, channel=channel)
        else:
            raise ValueError(f"interface = {interface!r} is invalid; allowed: virtual | "
                             "socketcand | socketcan")
        return cls(bus, **kw)

    # ------------------------------------------------------------------ threads
    def _read(self) -> None:
        while self._open:
            try:
                msg = self.bus.recv(timeout=0.05)
            except (can.CanError, OSError, ValueError):
                if not self._open:
                    return
                time.sleep(0.01)
                continue
            if msg is None:
                continue
            try:
                name, v = codec.decode(msg)
            except codec.FrameError:
                with self.lock:
                    self.ignored += 1
                continue
            with self.lock:
                self.view.update(name, v)

    def _beat(self) -> None:
        while self._open:
            if self.heartbeat:
                self._counter = (self._counter + 1) % 256
                try:
                    self.send(codec.encode("VB_ClientHeartbeat", {
                        "ClientCounter": self._counter, "ClientId": self.client_id}))
                except (can.CanError, OSError):
                    self.lost = True         # the node went away: no more heartbeats
                    return
            time.sleep(HEARTBEAT_S)

    # ------------------------------------------------------------------ commands
    def send(self, msg: can.Message) -> None:
        if self._open:
            self.bus.send(msg)

    def axis(self, axis: str, mode: str, value_si: float, ramp_s: float = 0.0) -> None:
        """Axis to mode (displacement | force) at value_si (m, rad, N, N.m)."""
        self.send(codec.axis_command(axis_index(axis), mode_index(mode), value_si, ramp_s))

    def plan(self, action: str) -> None:
        """run | step | pause | stop the node's SOP plan."""
        codes = {v: k for k, v in codec.PLAN_ACTIONS.items()}
        self.send(codec.encode("VB_PlanCommand", {"PlanAction": codes[action]}))

    def action(self, action: str) -> None:
        """auto_zero | set_reference | hold_all | clear_events."""
        codes = {v: k for k, v in codec.RIG_ACTIONS.items()}
        self.send(codec.encode("VB_RigAction", {"RigAction": codes[action]}))

    def gains(self, index: int) -> None:
        self.send(codec.encode("VB_GainSelect", {"GainSet": index}))

    def estop(self, reset: bool = False) -> None:
        self.send(codec.encode("VB_EStop", {"EStop": 0 if reset else 1,
                                            "EStopReset": 1 if reset else 0}))

    # ------------------------------------------------------------------ reading
    def snapshot(self) -> codec.TelemetryView:
        """A copy of the latest telemetry."""
        with self.lock:
            v = codec.TelemetryView()
            v.load, v.pose = self.view.load.copy(), self.view.pose.copy()
            v.setpoint, v.modes = self.view.setpoint.copy(), self.view.modes.copy()
            v.state, v.diagnostics = dict(self.view.state), dict(self.view.diagnostics)
            v.bench_heartbeat, v.counts = dict(self.view.bench_heartbeat), dict(self.view.counts)
            return v

    def wait_for(self, predicate, timeout_s: float = 5.0, poll_s: float = 0.01):
        """Poll the telemetry until predicate(view) is true; the view, or TimeoutError."""
        end = time.monotonic() + timeout_s
        while True:
            v = self.snapshot()
            try:
                if predicate(v):
                    return v
            except (KeyError, IndexError):
                pass
            if time.monotonic() > end:
                raise TimeoutError(f"telemetry did not meet the condition in {timeout_s:g} s; "
                                   f"last state {v.state}")
            time.sleep(poll_s)

    def close(self) -> None:
        self._open = False
        self._hb.join(timeout=1.0)
        self._rx.join(timeout=1.0)
        self.bus.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
