"""The tuning tools' runs on the bench: the one module where loop analysis, the
auto-tuner and sweeps use the runner (protocols/sop.py, protocols/run_engine.py).

- `operating_point`: run the SOP to a VL force (its ramp and peak hold, `peak_n` =
  that force) or only through the pre-load, and take the specimen's tangent there
  through the rig command API (`RigCommands.specimen_tangent`, the Specimen
  interface).
- `scored_run`: one full SOP run with a gain set, scored (`RunScore`).
- `relay_run`: the SOP to a force, then a relay experiment on one force-controlled
  axis as extra plan steps (`relay_plan`), returning the tick samples.

Off-axis bounds are the maintainer's error bounds of source-study section 1.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from controllers.errors import ConfigError
from controllers.gains import G_B, G_FF, G_KAW, G_KD, G_KI, G_KP, G_OUT, G_RATE, GainSet
from protocols import plan_stubs as ps
from protocols.analysis import LOADED_ROLES, Collector, offaxis_max
from protocols.run_engine import COLUMNS
from protocols.sop import run_sop
from rig.axes import AXES, CAPACITY, axis_index
from rig.waveform import move

if TYPE_CHECKING:     # python-control (and with it matplotlib) only where a model is built
    from controllers.loop_model import ServoModel

#: Largest |off-axis load| a good FC run keeps (source study section 1): N, N.m.
OFFAXIS_BOUNDS = {"fx_n": 1.4, "fy_n": 1.4, "mx_nm": 0.2, "my_nm": 0.2, "mz_nm": 0.05}
#: VL within this band (N) of the peak counts as settled (the SOP's peak-hold band).
SETTLE_BAND_N = 2.0
#: The pose direction of the SOP's loading path (signs, rig axis order): VL
#: compression moves the SI axis down (negative); the others hold zero load.
VL_LOADING = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
SETUPS = ("fc", "bsj")
#: What a scored run runs: the full SOP or the short standard excitation.
EXCITATIONS = ("sop", "step-ramp")
_I = {name: i for i, name in enumerate(COLUMNS)}


class TuneError(ConfigError):
    """Bad input to a tuning command (names the CLI flag, the value and what is allowed)."""


def axis_mode(setup: str, axis: str) -> str:
    """The SOP's control mode of `axis` in `setup` (FC: all force; BSJ: only VL)."""
    if setup not in SETUPS:
        raise TuneError("--setup", setup, " | ".join(SETUPS))
    return "force" if setup == "fc" or AXES[axis_index(axis)] == "SI" else "displacement"


def check_force(force_n, preload_n: float = 10.0, flag: str = "--at-force-n") -> float:
    f = float(force_n) if isinstance(force_n, (int, float)) else math.nan
    if not math.isfinite(f) or f <= preload_n or f > CAPACITY[2]:
        raise TuneError(flag, force_n, f"a VL force in ({preload_n:g}, {CAPACITY[2]:g}] N "
                        f"(above the {preload_n:g} N pre-load, within capacity)")
    return f


@dataclass(frozen=True)
class OperatingPoint:
    setup: str
    specimen: str
    material: str
    label: str                 # "pre-load" or "peak" (the SOP snapshot it was taken at)
    force_n: float             # VL load of the specimen there (N)
    stiffness: np.ndarray      # 6x6 tangent (N/m, N/rad, N.m/m, N.m/rad)
    servo: ServoModel

    def axis_stiffness(self, axis: str) -> float:
        a = axis_index(axis)
        return float(self.stiffness[a, a])


def operating_point(setup: str = "fc", specimen: str = "winkler", material: str = "CF-Issa",
                    gains=None, force_n: float | None = None, speedup: float = 10.0
                    ) -> OperatingPoint:
    """The specimen's tangent after the SOP's pre-load (force_n None) or at the end of
    the SOP's ramp and peak hold to `force_n` (N). The specimen models are
    rate-independent, so a waveform speed-up (default 10) gives the same state."""
    label = "reference" if force_n is None else "peak"
    peak = 4000.0 if force_n is None else check_force(force_n)
    got: dict = {}
    holder: dict = {}

    def take(name, doc):
        if name == "snapshot" and doc["label"] == label and "K" not in got:
            rig = holder["engine"].rig
            # on the SOP's loading path (VL compressing: the SI pose moving down), the
            # loading branch of the tangent is the one the loop sees
            got["K"] = rig.specimen_tangent(loading=VL_LOADING)
            got["force"] = float(rig.status()["load"]["SI"])
            got["servo"] = rig.servo_model()

    run_sop(setup, specimen=specimen, material=material, gains=gains, speedup=speedup,
            peak_n=peak, subscribers=(take,), engine_hook=lambda e: holder.update(engine=e),
            trackers=False)
    if "K" not in got:
        raise TuneError("--at-force-n", force_n, "a force the SOP reaches with these gains "
                        "(the run stopped before it)")
    return OperatingPoint(setup, specimen, material, "pre-load" if force_n is None else "peak",
                          got["force"], got["K"], got["servo"])


@dataclass(frozen=True)
class RunScore:
    """Scores of one SOP run (edge units in the names)."""

    exit_status: str           # success | stopped | aborted
    events: str                # event names, ';'-joined ("" when none)
    stable: bool               # no oscillation-detector abort
    vl_rms_error_n: float      # RMS of VL setpoint - load over the ramp (filtered)
    vl_max_error_n: float      # largest |VL setpoint - load| over the ramp
    overshoot_pct: float       # VL above the peak setpoint during ramp and hold (% of peak)
    settling_s: float          # from the end of the ramp until VL stays within 2 N of the peak
    fx_n: float
    fy_n: float
    mx_nm: float
    my_nm: float
    mz_nm: float
    offaxis_ok: bool           # every off-axis maximum within OFFAXIS_BOUNDS
    wall_s: float

    def to_dict(self) -> dict:
        return asdict(self)


def scored_run(setup: str, specimen: str, material: str, gains: GainSet, speedup: float = 1.0,
               peak_n: float = 4000.0, excitation: str = "sop") -> RunScore:
    """One run with `gains`, scored on tracking, step, off-axis loads, stability.

    `excitation` "sop": the full SOP; tracking over its ramp, overshoot (% of the
    peak) over ramp and peak hold, settling from the end of the ramp. "step-ramp":
    the short standard excitation (protocols/plans.py `step_ramp`, `peak_n` unused);
    tracking over its ramp, overshoot (% of the step) and settling from the step's
    start over the step hold. Off-axis loads over the SOP's ramp and peak hold, or
    over the excitation's ramp (the bounds are the quasi-static loading's)."""
    if excitation not in EXCITATIONS:
        raise TuneError("--excitation", excitation, " | ".join(EXCITATIONS))
    col = Collector()
    if excitation == "sop":
        s = run_sop(setup, specimen=specimen, material=material, gains=gains, speedup=speedup,
                    peak_n=peak_n, subscribers=(col,), trackers=False)
        ramp, hold = col.recorded(("ramp",)), col.recorded(("peak",))
        t0 = ramp[-1, _I["time_s"]] if len(ramp) else (hold[0, _I["time_s"]] if len(hold) else 0.0)
        step = _StepResponse(np.vstack([ramp, hold]), hold, peak_n, peak_n, t0)
        return _score(col, ramp, step, s["exit_status"], float(s["wall_s"]), LOADED_ROLES)
    from protocols.plans import step_ramp
    from protocols.run_engine import RunEngine
    from rig.commands import RigCommands
    starts: dict = {}

    def mark(name, doc):
        if name == "step":
            starts.setdefault(doc["name"], doc["rig_time_s"])

    rig = RigCommands.create(setup=setup, specimen=specimen, material=material, gains=gains,
                             speedup=speedup)
    engine = RunEngine(rig, [col, mark])
    plan = step_ramp(setup)
    p = plan.parameters
    engine.run(plan, {"plan": plan.name, "sample_id": p.sample, "specimen_name": specimen})
    held = col.recorded(("step",))
    step = _StepResponse(held, held, p.step_n, p.step_n - p.preload_n,
                         starts.get("force step", 0.0))
    # the off-axis bounds are the quasi-static loading's (the SOP's ramp): the step is a
    # probe of the VL loop, so off-axis loads count over the ramp only
    return _score(col, col.recorded(("ramp",)), step, str(engine.exit_status), engine.wall_s,
                  ("ramp",))


@dataclass(frozen=True)
class _StepResponse:
    """What overshoot and settling are read from: `over` rows (the peak within), `hold`
    rows (settled when VL stays within SETTLE_BAND_N of `target_n` to their end),
    overshoot in % of `scale_n`, settling counted from rig time `t0_s`."""
    over: np.ndarray
    hold: np.ndarray
    target_n: float
    scale_n: float
    t0_s: float


def _score(col: Collector, ramp: np.ndarray, step: _StepResponse, exit_status: str,
           wall_s: float, loaded_roles) -> RunScore:
    rms = mx = over = settle = math.nan
    vl, t_col = _I["load_Fz_n"], _I["time_s"]
    if len(ramp):
        err = ramp[:, _I["setpoint_SI"]] - ramp[:, vl]
        rms, mx = float(np.sqrt(np.mean(err ** 2))), float(np.max(np.abs(err)))
    if len(step.over):
        over = max(0.0, 100.0 * (float(step.over[:, vl].max()) - step.target_n) / step.scale_n)
    if len(step.hold):
        out = np.nonzero(np.abs(step.hold[:, vl] - step.target_n) > SETTLE_BAND_N)[0]
        t = step.hold[:, t_col]
        settle = 0.0 if len(out) == 0 else (math.inf if out[-1] == len(t) - 1
                                             else float(t[out[-1] + 1] - step.t0_s))
    names = [e["name"] for e in col.events]
    off = offaxis_max(col.recorded(loaded_roles))
    ok = all(math.isfinite(off[k]) and off[k] <= OFFAXIS_BOUNDS[k] for k in OFFAXIS_BOUNDS)
    return RunScore(exit_status=exit_status, events=";".join(names),
                    stable="unstable" not in names, vl_rms_error_n=rms, vl_max_error_n=mx,
                    overshoot_pct=over, settling_s=settle, offaxis_ok=bool(ok),
                    wall_s=float(wall_s), **{k: float(off[k]) for k in OFFAXIS_BOUNDS})


# --------------------------------------------------------------------------- relay
def relay_gains(gs: GainSet, axis: str, amplitude: float, linear_band: float,
                tick_s: float) -> GainSet:
    """The force-mode controller of `axis` turned into a relay behind an integrator:
    v = clip(ki * integral of e, +/-d), d = `amplitude` (m or rad), ki such that an
    error of `linear_band` (N or N.m) swings the output fully in one tick; no
    proportional, derivative, feed-forward or anti-windup term, no rate limit in
    practice. The loop then oscillates where the plant lags 90 deg."""
    t = gs.table.copy()
    a = axis_index(axis)
    row = t[1, a]
    row[[G_KP, G_KD, G_FF, G_KAW]] = 0.0
    row[G_B] = 1.0
    row[G_KI] = 2.0 * amplitude / (linear_band * tick_s)
    row[G_OUT] = amplitude
    row[G_RATE] = 1.0e3 * amplitude / tick_s    # far beyond one tick's full swing
    return GainSet(f"{gs.name} + integral relay on {AXES[a]}", t, gs.source)


def relay_plan(setup: str, axis: str, force_n: float, relay: GainSet, gains: GainSet,
               duration_s: float, setpoint: float, **sop_kw):
    """The SOP to `force_n` (pre-load, ramp, peak hold), then the relay experiment as
    plan steps: relay gains on, the axis re-based in force control at `setpoint`, a
    segment of `duration_s` (waveform s, i.e. rig s times the speed-up), the original gains back; then the SOP's
    return. Composed from the SOP plan (protocols/plans.py)."""
    from protocols.plans import PLANS
    sop_gen = iter(PLANS[setup](peak_n=force_n, **sop_kw))
    answer = None
    while True:
        try:
            msg = sop_gen.send(answer)         # the SOP plan receives its answers
        except StopIteration:
            return
        answer = yield msg
        if msg.command == "snapshot" and msg.kwargs["label"] == "peak":
            yield from ps.step("relay", "tune", f"relay feedback on {axis} for {duration_s:g} s")
            yield from ps.gains(relay)
            yield from ps.set_mode(axis, "force", setpoint)
            yield from ps.segment("relay", "relay", {axis: move(setpoint, setpoint, duration_s)})
            yield from ps.gains(gains)
            yield from ps.set_mode(axis, "force", setpoint)


@dataclass(frozen=True)
class RelayRecord:
    """Tick samples of a relay experiment on one axis."""

    time_s: np.ndarray         # rig time (s)
    feedback: np.ndarray       # the axis load (N or N.m) read each tick
    setpoint: float            # its setpoint (N or N.m)
    ki: float                  # relay integrator gain (m/(N.s) or rad/(N.m.s))
    amplitude: float           # relay output limit (m or rad)
    exit_status: str
    events: tuple
    servo: ServoModel

    def output(self) -> np.ndarray:
        """The relay's output v each tick, as the PID computed it: the integral state
        starts at 0 at the switch (bumpless, v = 0) and is updated after the output."""
        dt = self.servo.tick_s
        integral = np.concatenate([[0.0], np.cumsum(self.setpoint - self.feedback)[:-1]])
        return np.clip(self.ki * dt * integral, -self.amplitude, self.amplitude)


def relay_run(setup: str, specimen: str, material: str, gains: GainSet, axis: str,
              force_n: float, amplitude: float, linear_band: float, duration_s: float = 1.0,
              speedup: float = 10.0) -> RelayRecord:
    """Run `relay_plan` on a fresh rig and return the relay segment's tick samples."""
    from protocols.run_engine import RunEngine
    from rig.commands import RigCommands
    a = axis_index(axis)
    setpoint = force_n if AXES[a] == "SI" else 0.0
    rig = RigCommands.create(setup=setup, specimen=specimen, material=material, gains=gains,
                             speedup=speedup)
    servo = rig.servo_model()
    relay = relay_gains(gains, axis, amplitude, linear_band, servo.tick_s)
    rows = []
    col = Collector()

    def keep(name, doc):
        if name == "samples" and doc["step"] == "relay" and len(doc["raw"]):
            rows.append(doc["raw"].copy())

    engine = RunEngine(rig, [col, keep])
    # waveform time runs `speedup` times faster than rig time
    engine.run(relay_plan(setup, AXES[a], force_n, relay, gains, duration_s * speedup, setpoint),
               {"plan": f"{setup}+relay", "sample_id": "SB-0101-01-A", "specimen_name": specimen})
    raw = np.vstack(rows) if rows else np.zeros((0, len(COLUMNS)))
    return RelayRecord(time_s=raw[:, 0], feedback=raw[:, 1 + a], setpoint=setpoint,
                       ki=float(relay.table[1, a, G_KI]), amplitude=amplitude,
                       exit_status=str(engine.exit_status),
                       events=tuple(e["name"] for e in col.events), servo=servo)
