"""The SOP as plans: `fc` and `bsj` (source study section 5), composed from shared
sub-plans (warm-up, fixture set-up, pre-load, control parameters, ramp, peak hold,
return to start) that receive the runner's answers; the set-up enters only as data
(SETUP_SPECS).

Both run: warm-up/neutral (SOP 1), fixture set-up (2), specimen (3), rig settings:
auto-zero, pre-load on VL in force control, set reference (4), gains (10) and
control parameters per setup (5), event monitor +/-9 mm on VL (9), the linear ramp at
0.0065 Hz to 4 kN (6; one cycle = the ramp, 153.8 s), a hold at the peak until VL
settles (ours: it makes the peak independent of the waveform speed-up; the
laboratory's rig holds the stop pose, SOP 8), and the return of all axes to their
start positions (13; VL first, see `return_to_start`).

FC: every axis in force control, VL follows the ramp and the other five hold zero
load. BSJ: VL in force control, every other axis in displacement control holding
its position; pre-load 10 N (the chapter text's 20 N is `preload_n=20`).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import date

from protocols import plan_stubs as ps
from protocols.errors import PlanError
from rig.axes import AXES, CAPACITY
from rig.event_monitor import vl_hard_stop
from rig.waveform import SOP_CYCLE_FREQUENCY_HZ, hold, move
from rig.waveform import ramp as ramp_waveform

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
#: SOP 13's first move: VL alone back to its start height over this waveform time
#: (the other axes keep the test's control), then within 1 um (10 counts) for 0.05 s.
LIFT_S = 10.0
LIFT_SETTLE = ("SI", 1e-6, 0.05)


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


@dataclass(frozen=True)
class SetupSpec:
    """What differs between the set-ups, as data (the SOP's steps 2 and 5)."""
    name: str
    mount: dict                  # fixture details of the mount message
    coordinates: str | None      # coordinate switch set after mounting (None: keep)
    off_axis_mode: str           # mode of AP, ML, AA, FE, IE during the ramp
    off_axis_setpoint: float | None   # their setpoint (None: hold the present value)
    fixture_text: str
    control_text: str


SETUP_SPECS = {
    "fc": SetupSpec("fc", {"indenter_arm": "abduction"}, None, "force", 0.0,
                    "FC indenter on the abduction arm (welded to the cage top); base plate up 20 mm",
                    "all axes in force control (VL ramp, others zero load); ILC off, VL disabled"),
    # the arm is jogged before the indenter goes on; the pose datum is set after it
    "bsj": SetupSpec("bsj", {"flexion_arm_deg": BSJ_FLEXION_ARM_DEG}, "cartesian", "displacement",
                     None, "Cartesian setting, flexion arm jogged to 110 deg, BSJ indenter on the "
                     "flexion arm; base plate up 20 mm",
                     "VL in force control, others in displacement control; ILC off, VL disabled"),
}


@dataclass(frozen=True)
class SopParameters:
    """The SOP's numbers (SI except where the name says): see `sop`."""
    setup: str
    peak_n: float = 4000.0
    preload_n: float = 10.0
    cycle_hz: float = SOP_CYCLE_FREQUENCY_HZ
    stop_mm: float = 9.0
    gains: object = None
    sample: str = ""
    extra_monitors: tuple = ()


class Plan:
    """A re-iterable plan: each `iter()` starts a fresh generator, so the runner can
    dry-run it whole against its checks before anything moves, then run it."""

    def __init__(self, name: str, factory, *args, **kwargs):
        self.name = name
        self._factory, self._args, self._kwargs = factory, args, kwargs
        #: the parameter object of a plan built from one (SopParameters, StepRampParameters)
        self.parameters = args[0] if len(args) == 1 and not kwargs else None

    def __iter__(self):
        return self._factory(*self._args, **self._kwargs)


# ------------------------------------------------------------------ shared sub-plans
def warm_up():
    """SOP 1: every axis to neutral, i.e. holding its pose in displacement control."""
    yield from ps.step("warm-up", "1", "rig on, all controls to neutral (displacement hold)")
    for ax in AXES:
        yield from ps.set_mode(ax, "displacement")


def fixture_setup(spec: SetupSpec, sid: str):
    """SOP 2 and 3: mount the set-up's fixture, insert the specimen."""
    yield from ps.step("fixture set-up", "2", spec.fixture_text)
    yield from ps.mount(spec.name, sample_id=sid, **spec.mount)
    if spec.coordinates is not None:
        yield from ps.switch("coordinates", spec.coordinates)
    yield from ps.step("specimen", "3", "foam/tube specimen inserted, implant centred with the jig")


def pre_load(preload_n: float, gains=None):
    """SOP 4 (and 10, the gains): auto-zero, VL pre-load in force control, reference."""
    yield from ps.step("rig settings", "4", f"auto-zero, {preload_n:g} N pre-load on VL, "
                                            "set reference")
    yield from ps.gains(gains)
    yield from ps.auto_zero()
    yield from ps.set_mode("SI", "force", 0.0)
    res = yield from ps.segment("pre-load", "preload", {"SI": move(0.0, preload_n, PRELOAD_RAMP_S)},
                                PRELOAD_SETTLE, SETTLE_MAX_S)
    yield from ps.set_reference()
    yield from ps.snapshot("reference")
    return res


def control_parameters(spec: SetupSpec, monitors):
    """SOP 5 and 9: the set-up's control modes, ILC and virtual ligaments off, monitors."""
    yield from ps.step("control parameters", "5", spec.control_text)
    yield from ps.switch("ilc", False)
    yield from ps.switch("virtual_ligaments", False)
    for ax in OFF_AXES:
        yield from ps.set_mode(ax, spec.off_axis_mode, spec.off_axis_setpoint)
    yield from ps.monitors(monitors)


def ramp(preload_n: float, peak_n: float, cycle_hz: float):
    """SOP 6: the linear VL ramp (one cycle); answers its SegmentOutcome."""
    yield from ps.step("ramp", "6", f"linear ramp at {cycle_hz:g} Hz to {peak_n:g} N (one cycle, "
                                    f"{1.0 / cycle_hz:.1f} s)")
    return (yield from ps.segment("ramp", "ramp", {"SI": ramp_waveform(preload_n, peak_n,
                                                                      cycle_hz)}))


def vl_held(name: str, role: str, level_n: float, settle, settle_max_s: float, label: str):
    """VL's setpoint at `level_n` until VL settles, then snapshot `label`; answers the
    segment's outcome."""
    res = yield from ps.segment(name, role, {"SI": hold(level_n)}, settle, settle_max_s)
    yield from ps.snapshot(label)
    return res


def peak_hold(peak_n: float):
    """Hold the peak until VL settles (ours, see the module docstring), then snapshot."""
    return (yield from vl_held("peak hold", "peak", peak_n, PEAK_SETTLE, SETTLE_MAX_S, "peak"))


def return_to_start():
    """SOP 13: every axis back to its start position, VL first.

    VL goes back to its start height in displacement control while the other axes
    keep the test's control (FC: zero load, BSJ: held), so the cage leaves the foam
    before anything else moves; then every axis in displacement control goes to its
    start. Why not all at once (the SOP's text gives no order): a cage embedded in
    crushed foam and turned back while still loaded is pulled sideways through it;
    on the SPH sandwich (FC, 6 per edge, 4 kN, 12.8 deg) the load cell read 1 kN of
    Fx (its capacity) with 0.6 kN of Fz still on, and the run aborted (the SPH's own
    answer at each re-solve, not the proxy's extrapolation). A laboratory unloads
    and lifts the indenter first, then returns the rotations (SOP 13: "the test ends
    and all axes return to their start positions ... jog the base plate to separate
    specimen and indenter")."""
    yield from ps.step("return", "13", "VL back to its start height, then all axes return to "
                                       "their start positions")
    yield from ps.set_mode("SI", "displacement")
    yield from ps.segment("return VL", "return", {}, LIFT_SETTLE, SETTLE_MAX_S,
                          to_start_s=LIFT_S, to_start_axes=("SI",))
    for ax in AXES:
        yield from ps.set_mode(ax, "displacement")
    res = yield from ps.segment("return", "return", {}, RETURN_SETTLE, SETTLE_MAX_S,
                                to_start_s=RETURN_S)
    yield from ps.snapshot("end")
    return res


def set_up(spec: SetupSpec, sid: str, preload_n: float, gains, monitors):
    """SOP 1-5 and 9-10: warm-up, fixture and specimen, pre-load and reference, the
    set-up's control parameters and `monitors`; what every loading plan starts with."""
    yield from warm_up()
    yield from fixture_setup(spec, sid)
    yield from pre_load(preload_n, gains)
    yield from control_parameters(spec, monitors)


def sop_plan(p: SopParameters):
    """The SOP composed from the shared sub-plans; the set-up enters only as data.

    When an `unload` monitor ends the ramp (the plan receives that outcome) the peak
    hold is skipped and the rig returns to start."""
    yield from set_up(SETUP_SPECS[p.setup], p.sample, p.preload_n, p.gains,
                      [vl_hard_stop(p.stop_mm * 1e-3), *p.extra_monitors])
    res = yield from ramp(p.preload_n, p.peak_n, p.cycle_hz)
    if res.completed:
        yield from peak_hold(p.peak_n)
    yield from return_to_start()


def sop(setup: str, peak_n: float = 4000.0, preload_n: float = 10.0,
        cycle_hz: float = SOP_CYCLE_FREQUENCY_HZ, stop_mm: float = 9.0, gains=None,
        sample: str | None = None, extra_monitors=()) -> Plan:
    """The FC or BSJ standard operating procedure as a re-iterable Plan; the
    parameters are checked here (PlanError), `extra_monitors` are armed with the
    SOP's VL hard stop."""
    sid = sample or sample_id()
    check_parameters(setup, peak_n, preload_n, cycle_hz, stop_mm, sid)
    p = SopParameters(setup, peak_n, preload_n, cycle_hz, stop_mm, gains, sid,
                      tuple(extra_monitors))
    return Plan(setup, sop_plan, p)


def fc(**kw) -> Plan:
    return sop("fc", **kw)


def bsj(**kw) -> Plan:
    return sop("bsj", **kw)


PLANS = {"fc": fc, "bsj": bsj}


# ------------------------------------------------------- short standard excitation
#: The short standard excitation for gain tuning (a sweep point's alternative to the
#: full SOP): VL steps from the pre-load to STEP_N, is held until it settles (VL
#: within 2 N for 0.5 s, at most STEP_SETTLE_MAX_S rig s), then ramps on at the SOP's
#: loading rate ((4 kN - pre-load) x 0.0065 Hz = 25.9 N/s) for RAMP_S waveform s.
STEP_N = 1000.0
STEP_SETTLE = PEAK_SETTLE
STEP_SETTLE_MAX_S = 10.0
RAMP_S = 20.0


@dataclass(frozen=True)
class StepRampParameters:
    """The short excitation's numbers (SI except where the name says): see `step_ramp`."""
    setup: str
    step_n: float = STEP_N
    ramp_s: float = RAMP_S
    peak_n: float = 4000.0           # with cycle_hz, sets the SOP's ramp rate
    preload_n: float = 10.0
    cycle_hz: float = SOP_CYCLE_FREQUENCY_HZ
    stop_mm: float = 9.0
    gains: object = None
    sample: str = ""

    @property
    def rate_n_s(self) -> float:
        """The SOP's VL loading rate (N/s of waveform time)."""
        return (self.peak_n - self.preload_n) * self.cycle_hz

    @property
    def end_n(self) -> float:
        return self.step_n + self.rate_n_s * self.ramp_s


def force_step(step_n: float):
    """VL's setpoint jumps to `step_n` and is held until VL settles; snapshot "step".
    Answers the segment's outcome."""
    yield from ps.step("force step", "tune", f"VL force step to {step_n:g} N, held until it "
                                             "settles")
    return (yield from vl_held("force step", "step", step_n, STEP_SETTLE, STEP_SETTLE_MAX_S,
                               "step"))


def hold_pose():
    """Stop and hold: every axis in displacement control at its present pose."""
    yield from ps.step("hold", "tune", "all axes hold their pose (displacement control)")
    for ax in AXES:
        yield from ps.set_mode(ax, "displacement")
    yield from ps.snapshot("end")


def step_ramp_plan(p: StepRampParameters):
    """The SOP's set-up (warm-up, fixture, pre-load, control parameters and the VL hard
    stop), then a force step and a ramp at the SOP's rate, composed from the same
    sub-plans; ends holding the pose (no return: the excitation is a tuning probe).
    The ramp runs only when the step completed (the plan receives its outcome)."""
    yield from set_up(SETUP_SPECS[p.setup], p.sample, p.preload_n, p.gains,
                      [vl_hard_stop(p.stop_mm * 1e-3)])
    res = yield from force_step(p.step_n)
    if res.completed:
        res = yield from ramp(p.step_n, p.end_n, 1.0 / p.ramp_s)
    if res.status != "unload":
        yield from hold_pose()
    else:
        yield from return_to_start()


def step_ramp(setup: str, step_n: float = STEP_N, ramp_s: float = RAMP_S, preload_n: float = 10.0,
              stop_mm: float = 9.0, gains=None, sample: str | None = None) -> Plan:
    """The short standard excitation as a re-iterable Plan (parameters checked here)."""
    sid = sample or sample_id()
    p = StepRampParameters(setup, step_n, ramp_s, preload_n=preload_n, stop_mm=stop_mm,
                           gains=gains, sample=sid)
    check_parameters(setup, p.peak_n, preload_n, p.cycle_hz, stop_mm, sid)
    for name, v, lo, hi in (("step_n", step_n, preload_n, CAPACITY[2]),
                            ("ramp_s", ramp_s, 0.0, 1.0 / p.cycle_hz)):
        if not isinstance(v, (int, float)) or not math.isfinite(v) or not lo < v <= hi:
            raise PlanError(name, v, f"a number in ({lo:g}, {hi:g}]")
    if p.end_n > CAPACITY[2]:
        raise PlanError("ramp_s", ramp_s, f"a ramp ending within capacity ({CAPACITY[2]:g} N; "
                        f"{p.end_n:g} N)")
    return Plan(f"{setup}-step-ramp", step_ramp_plan, p)
