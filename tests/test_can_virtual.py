"""The node and a client on python-can's in-process `virtual` bus (threads of one
process): emergency stop, gain-set selection, refusals, and exact paced windows."""
import threading

import numpy as np
import pytest

from controllers import gains as gainsets
from protocols.can_plan import SopSession
from rig.canbus.bus import BusOptions, open_bus
from rig.canbus.client import BenchClient
from rig.canbus.node import CanNode, NodeOptions
from rig.canbus.pacing import chunk_window, window
from rig.commands import RigCommands
from rig.waveform import ramp, table


@pytest.fixture
def served():
    g0 = gainsets.load(None)
    g1 = g0.with_gain("force", "SI", "kp", 0.5 * g0.table[1, 2, 0])
    rig = RigCommands.create(setup="fc", gains=g0)
    node = CanNode(rig, open_bus(BusOptions("virtual", channel="vivo-bench-test")),
                   NodeOptions(), plan=SopSession("fc"), gain_sets=[g0, g1])
    node.start()
    th = threading.Thread(target=node.serve, daemon=True)
    th.start()
    client = BenchClient(open_bus(BusOptions("virtual", channel="vivo-bench-test")))
    client.wait_for(lambda v: v.state, timeout_s=10.0)
    yield node, client, rig
    node.request_stop("test over")
    th.join(timeout=10.0)
    node.close()
    client.close()


def test_emergency_stop_holds_refuses_motion_and_resets(served):
    node, bench, rig = served
    bench.action("auto_zero")
    bench.axis("SI", "force", 40.0)
    bench.wait_for(lambda v: v.load[2] > 35.0, timeout_s=10.0)
    bench.estop()
    v = bench.wait_for(lambda v: v.run_state == "estopped")
    assert v.state["EStopped"] == 1 and v.state["ForceModes"] == 0 and "estop" in v.events
    t = v.state["RigTime"]
    bench.axis("SI", "force", 100.0)                    # refused while stopped
    bench.wait_for(lambda v: node.c.refused >= 1)
    n = bench.snapshot().counts["VB_State"]
    v = bench.wait_for(lambda v: v.counts["VB_State"] > n + 20)   # telemetry goes on...
    assert v.state["RigTime"] == t                      # ...but no rig time runs while stopped
    assert rig.readback().setpoint[2] != 100.0
    bench.estop(reset=True)
    bench.wait_for(lambda v: v.state["EStopped"] == 0 and v.state["RigTime"] > t + 0.1)


def test_gain_set_selection_and_an_unknown_set(served):
    node, bench, rig = served
    bench.gains(1)
    bench.wait_for(lambda v: v.state["GainSetActive"] == 1)
    assert rig.describe()["gains"]["force"]["SI"]["kp"] == pytest.approx(
        0.5 * gainsets.load(None).table[1, 2, 0])
    bench.gains(7)                                      # the node has sets 0 and 1
    bench.wait_for(lambda v: node.c.refused >= 1)
    assert "GainSet" in node.c.last_refusal and bench.snapshot().state["GainSetActive"] == 1


def test_plan_pause_stops_at_the_next_sop_step_and_step_goes_on(served):
    node, bench, rig = served
    bench.plan("run")
    bench.wait_for(lambda v: v.run_state == "running" and v.state["SopStep"] == 4,
                   timeout_s=10.0)                      # the pre-load segment is running
    bench.plan("step")                                  # refused: a plan step is running
    bench.plan("pause")
    v = bench.wait_for(lambda v: v.run_state == "paused", timeout_s=10.0)
    assert v.state["SopStep"] == 4 and abs(v.load[2] - 10.0) < 1.5   # pre-load done
    assert node.c.refused == 1 and "plan step" in node.c.last_refusal
    bench.plan("step")
    v = bench.wait_for(lambda v: v.state["SopStep"] == 5 and v.run_state == "paused")
    assert v.state["ForceModes"] == 0b111111            # FC: every axis in force control
    bench.plan("stop")
    bench.wait_for(lambda v: v.run_state == "done" and v.state["ForceModes"] == 0)


def test_chunk_windows_cut_a_waveform_exactly():
    """Consecutive chunk windows tick through the waveform's own values, breakpoints
    included, with no tick repeated."""
    wf = table([0.0, 0.013, 0.02, 0.05], [0.0, 13.0, 6.0, 6.0])
    dt, n, tau, got = 1e-3, 10, 0.0, []
    while tau < wf.duration_s - 1e-12:
        k = min(n, int(np.ceil((wf.duration_s - tau) / dt - 1e-9)))
        w = chunk_window(wf, tau, k, dt)
        got += [w.value_at(i * dt) for i in range(k)]
        tau += k * dt
    want = [wf.value_at((i + 1) * dt) for i in range(50)]
    assert np.allclose(got, want, atol=1e-12) and len(got) == 50
    assert window(ramp(10.0, 4000.0), 1.0, 1.0).values == (pytest.approx(10.0 + 3990 * 0.0065),)
