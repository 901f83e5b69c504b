"""The one adapter between the CAN node and the plan runner (protocols/run_engine.py).

The node (rig/canbus/node.py) may not import protocols; it is handed a `SopSession`
and calls only `bind`, `step`, `run`, `pause`, `abort`, `state`, `exit_status` and
`sop_number`. Everything the node knows of the runner and the SOP plans is here,
so a reshaped runner is re-pointed in this file alone.

The runner's `start` and `stop` documents would open and close a recording a
second time inside the node's own record, so they are passed on as a `step`
("plan opened") and an `event` ("plan ended", with the exit status and reason).
"""
from __future__ import annotations

from protocols.plans import PLANS, check_parameters, sample_id
from protocols.run_engine import RunEngine
from rig.waveform import SOP_CYCLE_FREQUENCY_HZ


class SopSession:
    """The FC or BSJ SOP, opened on the first step/run and again after it ended."""

    def __init__(self, setup: str, peak_n: float = 4000.0, preload_n: float = 10.0,
                 cycle_hz: float = SOP_CYCLE_FREQUENCY_HZ, stop_mm: float = 9.0,
                 sample: str | None = None, gains=None):
        self.setup = setup
        self.sample = sample or sample_id()
        check_parameters(setup, peak_n, preload_n, cycle_hz, stop_mm, self.sample)
        self.kw = {"peak_n": peak_n, "preload_n": preload_n, "cycle_hz": cycle_hz,
                   "stop_mm": stop_mm, "sample": self.sample, "gains": gains}
        self.engine: RunEngine | None = None
        self.sop_number = 0
        self.step_name = ""
        self._emit = None
        self._rig = None

    def bind(self, rig, emit) -> None:
        """The rig the runner drives (the node's paced view) and the documents' sink."""
        self._rig, self._emit = rig, emit

    def _doc(self, name: str, doc: dict) -> None:
        if name == "step":
            self.step_name = str(doc.get("name", ""))
            try:
                self.sop_number = int(doc.get("sop", 0))
            except (TypeError, ValueError):
                pass
        if name == "start":
            name, doc = "step", {"name": "plan opened", "sop": "", "plan": doc.get("plan"),
                                 "uid": doc.get("uid"), "sample_id": doc.get("sample_id"),
                                 "description": f"{self.setup} SOP over CAN",
                                 "rig_time_s": self._rig.readback().rig_time_s}
        elif name == "stop":
            self.sop_number = 0
            name, doc = "event", {"name": "plan ended", "action": doc["exit_status"],
                                  "reason": doc["reason"], "step": self.step_name,
                                  "rig_time_s": doc["rig_time_s"]}
        self._emit(name, doc)

    def _open(self) -> None:
        self.engine = RunEngine(self._rig, [self._doc])
        self.engine.open(PLANS[self.setup](**self.kw),
                         {"plan": self.setup, "sample_id": self.sample, "specimen_name":
                          self._rig.specimen_name})

    @property
    def state(self) -> str:
        """none | paused (opened, between steps) | running | done."""
        return "none" if self.engine is None else {"idle": "none"}.get(self.engine.state,
                                                                        self.engine.state)

    @property
    def exit_status(self):
        return None if self.engine is None else self.engine.exit_status

    def step(self) -> None:
        if self.state in ("none", "done"):
            self._open()
        # a pause that has taken effect would stop the single step at once; the
        # runner clears it itself only in resume(), which runs on to the end
        self.engine.clear_pause()
        self.engine.step()

    def run(self) -> None:
        if self.state in ("none", "done"):
            self._open()
        self.engine.resume()

    def pause(self) -> None:
        if self.engine is not None:
            self.engine.pause()

    def abort(self, reason: str) -> None:
        if self.engine is not None:
            self.engine.abort(reason)
