"""The rig as a CAN node in another process, serving socketcand on 127.0.0.1.

One `vivo-bench can serve --interface socketcand --port 0` process serves the whole
module (its start-up dominates the time); the tests run in file order and each
leaves the rig holding. Clients: python-can's own logger (`python -m can.logger`),
our BenchClient (python-can's socketcand interface underneath), a raw TCP socket
for malformed text, and the `can send` / `can watch` commands. Loopback only.
"""
import json
import re
import signal
import socket
import subprocess
import sys
import time

import can
import cantools
import h5py
import numpy as np
import pytest

from protocols.cli import main
from protocols.recording import documents, run_status
from rig.canbus import codec
from rig.canbus.client import BenchClient

CLI = [sys.executable, "-m", "protocols.cli", "can"]
SOP_RAMP_N_PER_S = (4000.0 - 10.0) * 0.0065      # (peak - pre-load) x cycle frequency


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    out = tmp_path_factory.mktemp("can") / "served.h5"
    proc = subprocess.Popen(CLI + ["serve", "--interface", "socketcand", "--port", "0",
                                   "--setup", "fc", "--watchdog-s", "1.0", "--unload-s", "0.5",
                                   "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()
    m = re.search(r"socketcand on 127\.0\.0\.1:(\d+)", line)
    if m is None:
        proc.kill()
        pytest.fail(f"the node did not start: {line}{proc.stderr.read()}")
    info = {"proc": proc, "port": int(m.group(1)), "out": out}
    yield info
    if proc.poll() is None:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="module")
def bench(node):
    """One commanding client for the module: its heartbeat keeps the watchdog fed."""
    with BenchClient.connect("socketcand", port=node["port"]) as c:
        c.wait_for(lambda v: v.state and v.bench_heartbeat, timeout_s=10.0)
        yield c


def _free(view):
    return view.run_state in ("idle", "paused", "done")


def test_can_logger_records_telemetry_and_the_shipped_dbc_decodes_every_frame(node, tmp_path):
    dbc = tmp_path / "vivo_bench.dbc"
    assert main(["can", "dbc", "--out", str(dbc)]) == 0
    db = cantools.database.load_file(str(dbc))
    log = tmp_path / "bench.log"
    logger = subprocess.Popen(
        [sys.executable, "-m", "can.logger", "-i", "socketcand", "-c", "can0", "-f", str(log),
         "--bus-kwargs", "host=127.0.0.1", f"port={node['port']}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        # started from a script, can.logger would ignore SIGINT unless reset
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    end = time.monotonic() + 60.0                      # python-can's start-up, on a busy machine
    while time.monotonic() < end and logger.poll() is None and (
            not log.exists() or log.read_text().count("\n") < 11 * 100):
        time.sleep(0.1)
    logger.send_signal(signal.SIGINT)
    logger.wait(timeout=10)
    frames = list(can.LogReader(str(log)))
    assert len(frames) >= 11 * 100, logger.stderr.read()
    names, times, selects = [], [], set()
    for f in frames:
        msg = db.get_message_by_frame_id(f.arbitration_id)
        v = msg.decode(bytes(f.data), decode_choices=False)   # raises on any frame it cannot
        names.append(msg.name)
        if msg.name == "VB_State":
            times.append(v["RigTime"])
        elif msg.name == "VB_Setpoint":
            selects.add(int(v["SpSelect"]) // 2)
    for name in codec.TELEMETRY + ("VB_BenchHeartbeat",):
        assert name in names
    assert selects == set(range(6))                  # a setpoint frame for every axis
    # one telemetry cycle per 10 ms of rig time, none skipped or repeated
    steps = np.diff(times)
    assert np.allclose(steps, 0.010, atol=1.5e-3), steps[np.abs(steps - 0.01) > 1.5e-3]
    n_state = names.count("VB_State")
    assert names.count("VB_Force") in (n_state, n_state + 1, n_state - 1)


def test_client_sets_vl_to_force_control_and_the_telemetry_follows(bench):
    bench.action("auto_zero")
    bench.wait_for(lambda v: v.state["Zeroed"] == 1)
    bench.axis("VL", "force", 50.0, ramp_s=0.5)
    v = bench.wait_for(lambda v: v.modes[2] == 1 and abs(v.load[2] - 50.0) < 1.5
                       and v.setpoint[2] == pytest.approx(50.0, abs=1e-3), timeout_s=10.0)
    assert v.state["ForceModes"] == 0b000100           # VL alone in force control
    assert v.pose[2] < 0.0                             # the indenter went down into the foam
    bench.axis("VL", "force", 120.0)                   # a step
    v = bench.wait_for(lambda v: abs(v.load[2] - 120.0) < 1.5, timeout_s=10.0)
    assert v.pose[2] < 0.0 and abs(v.load[0]) < 5.0    # off-axis load stays small
    bench.action("hold_all")
    bench.wait_for(lambda v: v.state["ForceModes"] == 0)


def test_client_runs_the_fc_sop_pre_load_and_the_first_seconds_of_the_ramp(bench):
    for sop in (1, 2, 3, 4, 5):
        bench.plan("step")
        v = bench.wait_for(lambda v, s=sop: v.state["SopStep"] == s and v.run_state == "paused",
                           timeout_s=15.0)
    # after SOP 4 (auto-zero, 10 N pre-load, set reference) and 5 (all axes in force)
    assert v.state["Zeroed"] == 1 and v.state["ForceModes"] == 0b111111
    assert abs(v.load[2] - 10.0) < 1.5 and abs(v.setpoint[2] - 10.0) < 1e-3
    assert np.allclose(v.pose, 0.0, atol=2e-5)         # the reference was set at the pre-load
    bench.plan("step")                                 # SOP 6: the ramp to 4 kN
    a = bench.wait_for(lambda v: v.state["SopStep"] == 6 and v.setpoint[2] > 20.0, timeout_s=10.0)
    b = bench.wait_for(lambda v: v.state["RigTime"] > a.state["RigTime"] + 2.0, timeout_s=10.0)
    # the setpoint climbs at the SOP's rate in rig time (paced chunks cut the ramp exactly)
    slope = (b.setpoint[2] - a.setpoint[2]) / (b.state["RigTime"] - a.state["RigTime"])
    assert slope == pytest.approx(SOP_RAMP_N_PER_S, rel=0.02)
    assert abs(b.load[2] - b.setpoint[2]) < 5.0        # VL follows in force control
    assert b.run_state == "running" and b.state["ForceModes"] == 0b111111
    assert np.all(np.abs(b.load[[0, 1]]) < 5.0)        # FC: the off axes hold zero load
    bench.plan("stop")
    v = bench.wait_for(lambda v: v.run_state == "done" and v.state["ForceModes"] == 0)
    assert "abort" in v.events                          # a stopped plan is an aborted one
    bench.action("clear_events")


def test_watchdog_holds_and_unloads_vl_when_the_heartbeat_stops(bench):
    bench.action("auto_zero")
    bench.axis("VL", "force", 80.0, ramp_s=0.3)
    bench.wait_for(lambda v: abs(v.load[2] - 80.0) < 1.5, timeout_s=10.0)
    bench.heartbeat = False
    v = bench.wait_for(lambda v: v.run_state == "watchdog_hold", timeout_s=5.0)
    assert "watchdog" in v.events
    # VL unloads to the 10 N pre-load in force control; the other axes hold their pose
    v = bench.wait_for(lambda v: abs(v.load[2] - 10.0) < 1.0 and v.setpoint[2] == 10.0,
                       timeout_s=5.0)
    assert v.state["ForceModes"] == 0b000100
    refused = v.diagnostics.get("OutOfRange", 0)
    bench.axis("VL", "force", 200.0)                   # refused until acknowledged
    v = bench.wait_for(lambda v: v.diagnostics.get("OutOfRange", 0) > refused, timeout_s=5.0)
    assert v.setpoint[2] == 10.0
    bench.heartbeat = True
    bench.action("clear_events")
    v = bench.wait_for(lambda v: v.run_state in ("idle", "done") and "watchdog" not in v.events)
    bench.action("hold_all")


def _raw_client(port):
    s = socket.create_connection(("127.0.0.1", port), timeout=5.0)
    assert s.recv(64) == b"< hi >"
    s.sendall(b"< open can0 >")
    assert s.recv(64) == b"< ok >"
    return s


def test_a_burst_of_malformed_frames_leaves_the_node_running_and_counting(node, bench):
    # a client that asks for the wrong bus is refused and disconnected
    s = socket.create_connection(("127.0.0.1", node["port"]), timeout=5.0)
    s.recv(64)
    s.sendall(b"< open vcan9 >")
    assert s.recv(128).startswith(b"< error")
    s.close()
    v0 = bench.wait_for(lambda v: "BadFrames" in v.diagnostics, timeout_s=5.0)
    d0 = dict(v0.diagnostics)
    over = int(5000 / 0.001).to_bytes(4, "little", signed=True)       # 5000 N > 4500 N
    range_frame = " ".join(f"{b:X}" for b in bytes([5, 0, 0]) + over + b"\x00")
    burst = {"bad": ["< send 110 2 5 0 >",                        # wrong length
                     "< send 110 8 C 0 0 0 0 0 0 0 >",            # no signals for mux 12
                     "< send 123456 1 0 >",                       # ID neither 3 nor 8 digits
                     "< send 120 1 GG >",                         # not hex
                     "noise without brackets <",                  # text, then a bracket
                     "< frobnicate >"],                           # not a command
             "unknown": ["< send 555 1 0 >", "< send 00000110 8 5 0 0 0 0 0 0 0 >",
                         "< send 200 8 0 0 0 0 0 0 0 0 >"],       # a frame only the bench sends
             "range": [f"< send 110 8 {range_frame} >", "< send 130 1 9 >"]}
    n = 40
    s = _raw_client(node["port"])
    s.sendall("".join(line for lines in burst.values() for line in lines * n).encode())
    time.sleep(0.2)
    s.close()
    want = {"BadFrames": d0["BadFrames"] + n * len(burst["bad"]),
            "UnknownIds": d0["UnknownIds"] + n * len(burst["unknown"]),
            "OutOfRange": d0["OutOfRange"] + n * len(burst["range"])}
    v = bench.wait_for(lambda v: all(v.diagnostics[k] >= w for k, w in want.items()),
                       timeout_s=10.0)
    assert {k: v.diagnostics[k] for k in want} == want
    assert "frames_ignored" in v.events
    t = v.state["RigTime"]
    bench.wait_for(lambda v: v.state["RigTime"] > t + 0.5)     # still running and paced
    bench.action("clear_events")


def test_can_send_and_can_watch_commands(node, capsys):
    port = ["--port", str(node["port"])]
    assert main(["can", "send", *port, "action", "hold_all"]) == 0
    assert main(["can", "send", *port, "axis", "VL", "force", "9000"]) == 2
    assert "VALUE" in capsys.readouterr().err
    assert main(["can", "watch", *port, "--duration-s", "1.0", "--every-s", "0.5"]) == 0
    block = capsys.readouterr().out.strip().split("\n\n")[-1]
    assert "VL (SI)" in block and "displacement" in block and "rig time" in block
    assert float(re.search(r"rig time\s+([\d.]+) s", block).group(1)) > 1.0


def test_sigterm_during_a_plan_step_exits_5_and_the_file_records_the_session(node, bench):
    bench.plan("run")
    bench.wait_for(lambda v: v.run_state == "running" and v.state["SopStep"] == 4,
                   timeout_s=10.0)
    proc = node["proc"]
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 5                  # a plan step was interrupted
    err = proc.stderr.read()
    assert "Traceback" not in err and "stopped by SIGTERM" in err
    with h5py.File(node["out"], "r") as f:
        status = run_status(f)
        events = [e["name"] for e in documents(f, "events")]
        raw_t = f["raw"][:, 0]
        t = f["recorded"][:, 0]
        assert f["raw"].attrs["columns"][0] == "time_s"
    assert status["exit_status"] == "interrupted" and status["reason"] == "stopped by SIGTERM"
    assert "watchdog" in events and "plan ended" in events
    # every tick of the session once: 1 kHz raw rows, 100 Hz recorded rows
    assert np.allclose(np.diff(t), 0.01, atol=1e-9)
    assert len(raw_t) == round((raw_t[-1] - raw_t[0]) / 1e-3) + 1
    fig = status["figures"]
    assert fig["malformed"] >= 40 and fig["telemetry_cycles"] > 100


def test_serve_at_duration_exits_0_and_bad_options_exit_2(tmp_path, capsys):
    out = tmp_path / "short.h5"
    assert main(["can", "serve", "--duration-s", "0.3", "--out", str(out), "--json"]) == 0
    fig = json.loads(capsys.readouterr().out)
    assert fig["telemetry_cycles"] == 30 and fig["reason"] == "served 0.3 s"
    with h5py.File(out, "r") as f:
        assert run_status(f)["exit_status"] == "completed"
        assert len(f["raw"]) == 300                    # 0.3 s of 1 kHz ticks
    for bad, flag in ((["--telemetry-hz", "700"], "--telemetry-hz"),
                      (["--interface", "virtual", "--port", "5"], "--host/--port"),
                      (["--out", str(out)], "--out"), (["--watchdog-s", "0"], "--watchdog-s")):
        assert main(["can", "serve", *bad]) == 2
        assert flag in capsys.readouterr().err, bad
