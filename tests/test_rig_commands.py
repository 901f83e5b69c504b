"""The one rig command API: validation before anything moves, bumpless switching,
emergency stop, waveforms and acquisition."""
import math

import numpy as np
import pytest

from controllers.gains import GainError
from rig.acquisition import Acquisition
from rig.commands import RigCommands
from rig.config import load_config
from rig.errors import RigError
from rig.servo import AX_U
from rig.waveform import SOP_CYCLE_FREQUENCY_HZ, move, ramp, table


@pytest.fixture
def rig():
    return RigCommands.create("fc", speedup=10.0)


def unmoved(rig):
    return np.array_equal(rig.m.ax[:, 0], np.zeros(6)) and rig.m.rig_time_s == 0.0


@pytest.mark.parametrize("call, field", [
    (lambda r: r.set_mode("XX", "force"), "axis"),
    (lambda r: r.set_mode("SI", "torque"), "mode"),
    (lambda r: r.set_mode("SI", "force", 5000.0), "setpoint.SI"),
    (lambda r: r.set_mode("FE", "force", 90.0), "setpoint.FE"),
    (lambda r: r.jog("AP", 0.1), "setpoint.AP"),
    (lambda r: r.start_step("s", {"SI": move(0.0, 0.2, 1.0)}), "setpoint.SI"),
    (lambda r: r.set_gain("force", "SI", "ki", float("nan")), "force.SI.ki"),
    (lambda r: r.set_gain("force", "SI", "kp", -1.0), "force.SI.kp"),
    (lambda r: r.set_switch("ilc", True), "switch.ilc"),
    (lambda r: r.set_switch("coordinates", "polar"), "switch.coordinates"),
])
def test_bad_commands_raise_named_errors_before_anything_moves(rig, call, field):
    with pytest.raises((RigError, GainError)) as exc:
        call(rig)
    assert exc.value.field == field
    assert unmoved(rig)


def test_unknown_setup_and_ilc_on_are_refused():
    with pytest.raises(RigError, match="setup"):
        RigCommands.create("press")
    cfg = load_config(overrides={"switches": {"ilc": True}})
    with pytest.raises(RigError, match="ilc"):
        RigCommands.create("fc", config=cfg)
    with pytest.raises(RigError, match="servo.damping"):
        load_config(overrides={"servo": {"damping": float("nan")}})


def test_emergency_stop_holds_and_refuses_motion(rig):
    rig.set_mode("SI", "force", 0.0)
    rig.emergency_stop()
    st = rig.status()
    assert st["estopped"] and set(st["modes"].values()) == {"displacement"}
    with pytest.raises(RigError, match="emergency"):
        rig.jog("SI", -1e-4)
    rig.reset_emergency_stop()
    rig.jog("SI", -1e-5, 0.5)
    assert rig.m.pose_rel()[2] == pytest.approx(-1e-5, abs=1e-6)   # the jog settle band


def test_mode_switch_is_bumpless(rig):
    rig.auto_zero()
    rig.set_mode("SI", "force", 0.0)
    rig.start_step("pre", {"SI": move(0.0, 50.0, 1.0)})
    u0 = rig.m.ax[:, AX_U].copy()
    rig.set_mode("SI", "displacement")
    res = rig.start_step("hold", {}, None)
    # the first command after the switch continues from the last one (< 0.1 um jump)
    assert np.abs(rig.m.ax[2, AX_U] - u0[2]) < 1e-7
    assert abs(res.raw[0, 3] - res.raw[-1, 3]) < 2.0     # VL load stays put within noise


def test_sop_ramp_lasts_one_cycle():
    w = ramp(10.0, 4000.0, SOP_CYCLE_FREQUENCY_HZ)
    assert w.duration_s == pytest.approx(1 / 0.0065) and w.value_at(w.duration_s / 2) == 2005.0
    with pytest.raises(RigError, match="waveform.times_s"):
        table([0.0, 2.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(RigError, match="cycle_frequency_hz"):
        ramp(0.0, 1.0, 0.0)


def test_acquisition_50hz_lowpass_and_record_rate():
    t = np.arange(4000) * 1e-3
    raw = np.column_stack([t, np.sin(2 * np.pi * 10 * t), np.sin(2 * np.pi * 200 * t)])
    every_tick = Acquisition(1e-3, 50.0, 2, 1000.0, channels=3).process(raw)[1000:]
    # digital 2nd-order Butterworth (bilinear): |H| = 1 / sqrt(1 + w^4) with the warped
    # ratio w = tan(pi f / fs) / tan(pi fc / fs): 0.9992 at 10 Hz, 0.0475 at 200 Hz
    for col, f in ((1, 10.0), (2, 200.0)):
        w = math.tan(math.pi * f / 1000) / math.tan(math.pi * 50 / 1000)
        assert np.abs(every_tick[:, col]).max() == pytest.approx(1 / math.sqrt(1 + w ** 4), abs=0.003)
    acq = Acquisition(1e-3, 50.0, 2, 100.0, channels=3)
    out = np.vstack([acq.process(raw[:1234]), acq.process(raw[1234:])])
    # 100 Hz record rate across blocks: every 10th tick, continuous
    assert len(out) == 400 and np.allclose(np.diff(out[:, 0]), 0.01)


def test_virtual_ligaments_are_off_by_default_and_act_as_a_spring_when_on():
    """Unloaded cage, AP in force control at 5 N: a virtual ligament of k = 2e5 N/m is
    what the force loop balances (time constant 1 / (ki k) = 0.8 s), so AP settles
    at -F / k = -25 um."""
    cfg = load_config(overrides={"switches": {
        "virtual_ligament_stiffness": [2e5, 0.0, 0.0, 0.0, 0.0, 0.0]}})
    rig = RigCommands.create("fc", speedup=1.0, config=cfg)
    assert rig.describe()["virtual_ligaments"] is False
    rig.auto_zero()
    rig.set_switch("virtual_ligaments", True)
    rig.set_mode("AP", "force", 5.0)
    rig.start_step("ligament", {}, ("AP", 0.01, 0.2), 20.0)
    assert rig.m.pose_rel()[0] == pytest.approx(-2.5e-5, rel=0.01)
