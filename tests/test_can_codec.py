"""The shipped DBC and its cantools codec, and the socketcand text protocol (in process)."""
import math

import can
import numpy as np
import pytest

from rig.axes import AXES, CAPACITY, TRAVEL, ROTATIONAL
from rig.canbus import codec
from rig.canbus.socketcand import format_frame, parse_send


def test_dbc_ranges_hold_the_rig_capacity_and_travel():
    """Every command and setpoint signal spans exactly the published capacity and the
    default travel; the telemetry covers them; the resolution is in each comment."""
    cmd = codec.message("VB_AxisCommand")
    for a, name in enumerate(AXES):
        f = cmd.get_signal_by_name(codec.value_signal("Cmd", a, 1))
        p = cmd.get_signal_by_name(codec.value_signal("Cmd", a, 0))
        assert (f.minimum, f.maximum) == (-CAPACITY[a], CAPACITY[a])
        travel = math.degrees(TRAVEL[a]) if ROTATIONAL[a] else TRAVEL[a] * 1e3
        assert p.maximum == pytest.approx(travel) and p.minimum == pytest.approx(-travel)
        assert "resolution" in f.comment and "resolution" in p.comment
    tlm = {s.name: s for m in ("VB_Force", "VB_Moment") for s in codec.message(m).signals}
    for a, sig in enumerate(codec.LOAD_SIGNALS):
        assert tlm[sig].maximum >= CAPACITY[a] and tlm[sig].minimum <= -CAPACITY[a]
    vl_pose = codec.message("VB_PoseTranslation").get_signal_by_name("PoseSI")
    assert vl_pose.maximum > 9.0 and vl_pose.scale <= 1e-3    # +/-9 mm at better than 1 um
    assert codec.message("VB_State").cycle_time == 10


@pytest.mark.parametrize("axis", range(6))
@pytest.mark.parametrize("mode", (0, 1))
def test_axis_command_round_trip_in_si(axis, mode):
    """SI in, SI out, within half a resolution step of the signal."""
    lim = CAPACITY[axis] if mode else TRAVEL[axis]
    v = 0.37 * lim
    name, values = codec.decode(codec.axis_command(axis, mode, v, 1.25))
    assert name == "VB_AxisCommand"
    a, m, back, ramp = codec.parse_axis_command(values)
    step = codec.message("VB_AxisCommand").get_signal_by_name(codec.value_signal("Cmd", axis, mode)).scale
    step_si = codec.from_edge(axis, mode, step)
    assert (a, m) == (axis, mode) and ramp == pytest.approx(1.25)
    assert abs(back - v) <= 0.5 * step_si + 1e-15


def test_telemetry_round_trip_and_clipping():
    load = np.array([12.5, -3.25, 4123.4, 1.5, -79.0, 0.25])
    pose = np.array([1e-4, -2e-4, -8.9e-3, 0.01, -0.2, 0.03])
    sp = np.array([0.0, 0.0, 4000.0, 0.0, 0.0, 0.0])
    modes = np.array([1, 1, 1, 1, 1, 1])
    state = {"RigTime": 12.345, "ForceModes": 63, "Zeroed": 1, "EStopped": 0, "RunState": 1,
             "GainSetActive": 0, "SopStep": 6, "Events": 0}
    view = codec.TelemetryView()
    frames = codec.telemetry(load, pose, sp, modes, state)
    assert len(frames) == 11 and all(len(f.data) <= 8 for f in frames)
    for f in frames:
        view.update(*codec.decode(f))
    assert np.allclose(view.load, load, atol=2e-3)
    assert np.allclose(view.pose[:3], pose[:3], atol=1e-7)
    assert np.allclose(view.pose[3:], pose[3:], atol=math.radians(2e-4))
    assert np.allclose(view.setpoint, sp, atol=1e-3) and view.run_state == "running"
    # a reading past the DBC range goes out as the range's end, not as an error
    over = codec.telemetry(load * [1, 1, 3, 1, 1, 1], pose, sp, modes, state)
    assert codec.decode(over[0])[1]["Fz"] == pytest.approx(8388.0)


def test_decode_classifies_what_it_ignores():
    with pytest.raises(codec.FrameError) as e:
        codec.decode(can.Message(arbitration_id=0x555, data=b"\x00", is_extended_id=False))
    assert e.value.kind == "unknown"
    with pytest.raises(codec.FrameError) as e:
        codec.decode(can.Message(arbitration_id=0x110, data=b"\x05\x00", is_extended_id=False))
    assert e.value.kind == "malformed"
    bad_mux = bytes([12, 0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(codec.FrameError) as e:
        codec.decode(can.Message(arbitration_id=0x110, data=bad_mux, is_extended_id=False))
    assert e.value.kind == "malformed"
    # raw 5000.000 N on Cmd_SI_N (the DBC allows 4500)
    raw = int(5000 / 0.001).to_bytes(4, "little", signed=True)
    with pytest.raises(codec.FrameError) as e:
        codec.decode(can.Message(arbitration_id=0x110, data=bytes([5, 0, 0]) + raw + b"\x00",
                                 is_extended_id=False))
    assert e.value.kind == "range"
    with pytest.raises(codec.FrameError) as e:
        codec.decode(can.Message(arbitration_id=0x110, data=bytes(8), is_extended_id=True))
    assert e.value.kind == "unknown"


def test_socketcand_lines_match_python_cans_client():
    """Our frame lines parse with python-can's socketcand parser, and its send lines
    parse with ours (both directions of the text protocol)."""
    from can.interfaces.socketcand.socketcand import (convert_ascii_message_to_can_message,
                                                      convert_can_message_to_ascii_message)
    msg = codec.axis_command(2, 1, 123.4)
    back = convert_ascii_message_to_can_message(format_frame(msg, 12.5))
    assert back.arbitration_id == 0x110 and bytes(back.data) == bytes(msg.data)
    assert not back.is_extended_id and back.timestamp == 12.5
    line = convert_can_message_to_ascii_message(msg)
    ours = parse_send(line.strip("<> ").split())
    assert ours.arbitration_id == 0x110 and bytes(ours.data) == bytes(msg.data)
    ext = can.Message(arbitration_id=0x1ABCDE, data=b"\x01\xf1", is_extended_id=True)
    assert parse_send(convert_can_message_to_ascii_message(ext).strip("<> ").split()).is_extended_id
    for bad in ("send 1234 1 00", "send 110 2 00", "send 110 9 " + "00 " * 9, "send 110 1 zz",
                "send 800 0", "send 110 1 123"):
        with pytest.raises(ValueError):
            parse_send(bad.split())
