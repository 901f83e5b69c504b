"""The SOP as plans: `fc` and `bsj` (source study section 5), generators of named steps.

Both run: warm-up/neutral (SOP 1), fixture set-up (2), specimen (3), rig settings:
auto-zero, pre-load on VL in force control, set reference (4), gains (10) and
control parameters per setup (5), event monitor +/-9 mm on VL (9), the linear ramp at
0.0065 Hz to 4 kN (6; one cycle = the ramp, 153.8 s), a hold at the peak until VL
settles (ours: it makes the peak independent of the waveform speed-up; the
laboratory's rig holds the stop pose, SOP 8), and the return of all axes to their
start positions (13).

FC: every axis in force control, VL follows the ramp and the other five hold zero
load. BSJ: VL in force control, every other axis in displacement control holding
its position; pre-load 10 N (the chapter text's 20 N is `preload_n=20`).
"""
from __future__ import annotations

import math
import re
from datetime import date

from protocols import plan_stubs as ps
from protocols.errors import PlanError
from rig.axes import AXES, CAPACITY
from rig.event_monitor import vl_hard_stop
from rig.waveform import SOP_CYCLE_FREQUENCY_HZ, hold, move, ramp

SETUPS = ("fc", "bsj")
OFF_AXES = ("AP", "ML", "AA", "FE", "IE")
SAMPLE_ID = re.compile(r"^SB-(0[1-9]|1[0-2])(0[1-9]|[12]\d|3[01])-\d{2}-[AB]$")
#: Pre-load ramp (waveform s) and its settling (VL within 1 N for 0.2 s, rig s).
PRELOAD_RAMP_S = 1.0
PRELOAD_SETTLE = ("SI", 1.0, 0.2)
#: Peak hold: VL within 2 N for 0.5 s; at most 60 s rig time.
PEAK_SETTLE = ("SI", 2.0, 0.5)
SETTLE_MAX_S = 60.0
#: SOP 2 (BSJ): the flexion arm is jogged to 110 deg (vertical) to take the BSJ indenter.
BSJ_FLEXION_ARM_DEG = 110.0
#: Return to the start pose over this waveform time, then every axis within 10
#: encoder counts of it for 0.05 s.
RETURN_S = 10.0
RETURN_SETTLE = ("all", 10.0, 0.05)


def sample_id(day: date | None = None, number: int = 1, face: str = "A") -> str:
    """The SOP's sample ID, SB-<MMDD>-<NN>-<A|B>."""
    d = day or date.today()
    return f"SB-{d.month:02d}{d.day:02d}-{int(number):02d}-{face}"


def check_parameters(setup: str, peak_n: float, preload_n: float, cycle_hz: float,
                     stop_mm: float, sid: str) -> None:
    """Named errors for a plan the rig must refuse before anything moves."""
    if setup not in SETUPS:
        raise PlanError("setup", setup, " | ".join(SETUPS))
    for name, v in (("peak_n", peak_n), ("preload_n", preload_n), ("cycle_hz", cycle_hz),
                    ("stop_mm", stop_mm)):
        if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise PlanError(name, v, "a finite number > 0")
    if peak_n > CAPACITY[2]:
        raise PlanError("peak_n", peak_n, f"<= {CAPACITY[2]:g} N (VL capacity)")
    if preload_n >= peak_n:
        raise PlanError("preload_n", preload_n, f"< peak_n = {peak_n:g} N")
    if not SAMPLE_ID.match(sid):
        raise PlanError("sample_id", sid, "SB-<MMDD>-<NN>-<A|B>, e.g. SB-1213-02-B")


def sop(setup: str, peak_n: float = 4000.0, preload_n: float = 10.0,
        cycle_hz: float = SOP_CYCLE_FREQUENCY_HZ, stop_mm: float = 9.0, gains=None,
        sample: str | None = None, extra_monitors=()):
    """The FC or BSJ standard operating procedure as a plan (generator of Msgs);
    `extra_monitors` are armed with the SOP's VL hard stop."""
    sid = sample or sample_id()
    check_parameters(setup, peak_n, preload_n, cycle_hz, stop_mm, sid)
    yield ps.step("warm-up", "1", "rig on, all controls to neutral (displacement hold)")
    for ax in AXES:
        yield ps.set_mode(ax, "displacement")
    yield ps.step("fixture set-up", "2", _fixture_text(setup))
    if setup == "bsj":
        # the arm is jogged before the indenter goes on; the pose datum is set after it
        yield ps.mount(setup, sample_id=sid, flexion_arm_deg=BSJ_FLEXION_ARM_DEG)
    else:
        yield ps.mount(setup, sample_id=sid, indenter_arm="abduction")
    if setup == "bsj":
        yield ps.switch("coordinates", "cartesian")
    yield ps.step("specimen", "3", "foam/tube specimen inserted, implant centred with the jig")
    yield ps.step("rig settings", "4", f"auto-zero, {preload_n:g} N pre-load on VL, set reference")
    yield ps.gains(gains)
    yield ps.auto_zero()
    yield ps.set_mode("SI", "force", 0.0)
    yield ps.segment("pre-load", "preload", {"SI": move(0.0, preload_n, PRELOAD_RAMP_S)},
                     PRELOAD_SETTLE, SETTLE_MAX_S)
    yield ps.set_reference()
    yield ps.snapshot("reference")
    yield ps.step("control parameters", "5", _control_text(setup))
    yield ps.switch("ilc", False)
    yield ps.switch("virtual_ligaments", False)
    for ax in OFF_AXES:
        yield ps.set_mode(ax, "force" if setup == "fc" else "displacement",
                          0.0 if setup == "fc" else None)
    yield ps.monitors([vl_hard_stop(stop_mm * 1e-3), *extra_monitors])
    yield ps.step("ramp", "6", f"linear ramp at {cycle_hz:g} Hz to {peak_n:g} N (one cycle, "
                               f"{1.0 / cycle_hz:.1f} s)")
    yield ps.segment("ramp", "ramp", {"SI": ramp(preload_n, peak_n, cycle_hz)})
    yield ps.segment("peak hold", "peak", {"SI": hold(peak_n)}, PEAK_SETTLE, SETTLE_MAX_S)
    yield ps.snapshot("peak")
    yield ps.step("return", "13", "all axes return to their start positions")
    for ax in AXES:
        yield ps.set_mode(ax, "displacement")
    yield ps.segment("return", "return", {}, RETURN_SETTLE, SETTLE_MAX_S, to_start_s=RETURN_S)
    yield ps.snapshot("end")


def _fixture_text(setup: str) -> str:
    if setup == "fc":
        return "FC indenter on the abduction arm (welded to the cage top); base plate up 20 mm"
    return ("Cartesian setting, flexion arm jogged to 110 deg, BSJ indenter on the flexion arm; "
            "base plate up 20 mm")


def _control_text(setup: str) -> str:
    if setup == "fc":
        return "all axes in force control (VL ramp, others zero load); ILC off, VL disabled"
    return "VL in force control, others in displacement control; ILC off, VL disabled"


def fc(**kw):
    return sop("fc", **kw)


def bsj(**kw):
    return sop("bsj", **kw)


PLANS = {"fc": fc, "bsj": bsj}
