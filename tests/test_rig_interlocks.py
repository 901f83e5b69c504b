"""Event monitors, guards, servo limits and the configured acquisition filter, through
the rig command API, with numbers the rig's own definitions fix."""
import math

import numpy as np
import pytest

from protocols.run_engine import COLUMNS
from rig.commands import RigCommands
from rig.config import load_config
from rig.event_monitor import EXIT_DONE, EXIT_MONITOR, EXIT_TRAVEL, Monitor
from rig.waveform import table

TICK = 1e-3
ENCODER = 1e-7                            # rig.toml: 0.1 um


def test_pose_monitor_fires_on_the_reference_relative_pose_after_a_re_referenced_jog():
    """Lift SI 1 mm, make that the reference, arm SI within +/-0.5 mm, lift 1 mm more
    at 1 mm/s: the monitor watches the pose relative to the new reference, so the
    step stops on the first tick past +0.5 mm. The axis then stands at most two ticks
    of travel (2 x 1 um, the tick it fired on and the one it was read after) past the
    threshold, plus an encoder count; on the absolute encoder it would fire at once."""
    rig = RigCommands.create("fc")
    rig.jog("SI", 1e-3, 0.5)
    rig.set_reference()
    assert rig.status()["pose_rel"]["SI"] == pytest.approx(0.0, abs=ENCODER)
    rig.set_monitors([Monitor("pose", "SI", -0.5e-3, 0.5e-3, "stop_hold", "lift")])
    res = rig.jog("SI", 1e-3, 1.0)
    assert res.exit_code == EXIT_MONITOR
    z = rig.status()["pose_rel"]["SI"]
    assert 0.5e-3 < z <= 0.5e-3 + 2 * 1e-3 * TICK + ENCODER


@pytest.mark.parametrize("force_n, side", [(200.0, -1.0), (-200.0, 1.0)])
def test_travel_guard_aborts_on_either_side(force_n, side):
    """AP in force control against nothing (the unloaded cage slides freely): the
    integral term drives the command at ki F = 6e-6 m/(N s) x 200 N = 1.2 mm/s. With
    AP travel set to 5 mm the guard must stop it on the first tick past 5 mm,
    whichever way it runs: at most one tick of motion (1.2 um) plus an encoder count
    beyond."""
    cfg = load_config(overrides={"travel": {"AP_mm": 5.0}})
    rig = RigCommands.create("fc", config=cfg)
    rig.auto_zero()
    rig.set_mode("AP", "force", force_n)
    res = rig.start_step("run away", {"AP": table([0.0, 10.0], [force_n, force_n])})
    assert res.exit_code == EXIT_TRAVEL and res.detail == 0          # axis 0 = AP
    assert 5e-3 - ENCODER < side * rig.status()["pose_rel"]["AP"] <= 5e-3 + 1.2e-6 + ENCODER


def test_force_mode_brings_vl_to_its_setpoint():
    """VL in force control with the shipped gains, setpoint ramped 0 -> 50 N over 1 s
    and held until VL stays within 1 N for 0.2 s: the step settles (no guard fires)
    and the load cell reads 50 N within that band plus 3 sigma of its 0.3 N noise."""
    rig = RigCommands.create("fc")
    rig.auto_zero()
    rig.set_mode("SI", "force", 0.0)
    res = rig.start_step("pre-load", {"SI": table([0.0, 1.0], [0.0, 50.0])}, ("SI", 1.0, 0.2), 5.0)
    assert res.exit_code == EXIT_DONE
    assert rig.status()["load"]["SI"] == pytest.approx(50.0, abs=1.0 + 3 * 0.3)
    assert rig.status()["pose_rel"]["SI"] < 0.0            # the indenter went down into the foam


def fitted_amplitudes(t, x, freqs):
    """Amplitude of each frequency component of x(t), least squares (constant + sin +
    cos of every frequency, fitted together)."""
    cols = [np.ones_like(t)]
    for f in freqs:
        cols += [np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)]
    c = np.linalg.lstsq(np.column_stack(cols), x, rcond=None)[0]
    return np.hypot(c[1::2], c[2::2])


def test_recorded_channels_pass_the_sops_50_hz_second_order_filter():
    """The SOP records after a 50 Hz filter; rig.toml's [acquisition] configures it.
    A 50 Hz + 200 Hz setpoint (0.1 mm each, 1 mm above the foam so nothing touches)
    is recorded at every tick; after the start-up transient the recorded amplitudes
    are those of a digital 2nd-order Butterworth with its corner at 50 Hz (bilinear,
    prewarped: |H| = 1 / sqrt(1 + w^4), w = tan(pi f / fs) / tan(pi 50 / fs)):
    1 / sqrt(2) at 50 Hz (the -3 dB point) and 0.0475 at 200 Hz."""
    cfg = load_config(overrides={"acquisition": {"record_rate_hz": 1000.0}})
    rig = RigCommands.create("fc", config=cfg)
    t = np.arange(0.0, 0.6 + TICK / 2, TICK)
    amp = 1e-4
    r = 1e-3 + amp * (np.sin(2 * np.pi * 50 * t) + np.sin(2 * np.pi * 200 * t))
    res = rig.start_step("sine", {"SI": table(t, r)})
    col = COLUMNS.index("setpoint_SI")
    tr, raw = res.raw[:, 0], res.raw[:, col]
    tq, rec = res.recorded[:, 0], res.recorded[:, col]
    assert np.array_equal(tq, tr)                 # every tick recorded
    keep = tq > 0.2                               # the filter's transient is long gone (~3 ms)
    freqs = np.array([50.0, 200.0])
    gain = (fitted_amplitudes(tq[keep], rec[keep], freqs)
            / fitted_amplitudes(tr[keep], raw[keep], freqs))
    w = np.tan(np.pi * freqs * TICK) / math.tan(math.pi * 50.0 * TICK)
    np.testing.assert_allclose(gain, 1.0 / np.sqrt(1.0 + w ** 4), atol=1e-6)
    assert gain[0] == pytest.approx(1.0 / math.sqrt(2.0), abs=1e-6)
