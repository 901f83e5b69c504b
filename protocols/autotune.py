"""Automatic tuning of one force-controlled axis: relay experiment, design, verification.

1. Relay feedback with an integrator (controllers/relay_tuning.py) on the bench:
   the SOP to the operating force, then the relay as plan steps
   (protocols/tuning_runs.py). The relay amplitude is adapted over at most
   RELAY_TRIES runs so the load oscillates by about RELAY_TARGET of the rig's
   oscillation-detector threshold: well above the load-cell noise, well below an
   abort.
2. Identification of the stiffness the loop sees, and a phase-margin design: one
   factor on the axis's starting controller (its kp : ki : kd structure kept).
3. Verification: the margins of the true loop (the specimen's tangent at the
   operating point, through the Specimen interface) for the starting and the tuned
   gains, and a full SOP run with each (tracking error, largest off-axis loads).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from controllers import gains as gainsets
from controllers.analysis import LoopMargins, analyse_loop
from controllers.gains import G_KD, G_KI, G_KP, MODE_ORDER, GainSet
from controllers.loop_model import AxisLoop, AxisPID
from controllers.relay_tuning import RelayIdentification, identify, phase_margin_design
from protocols.tuning_runs import (RunScore, TuneError, axis_mode, operating_point, relay_run,
                                   scored_run)
from rig.axes import AXES, CAPACITY, ROTATIONAL, axis_index
from rig.config import load_config

#: Target first-harmonic load amplitude of the relay, as a fraction of the rig's
#: oscillation-detector threshold (rig.toml [guards]).
RELAY_TARGET = 0.15
RELAY_TRIES = 3
#: First relay amplitude: 1 um (translations), 0.1 mrad (rotations).
RELAY_START = (1e-6, 1e-4)
RELAY_DURATION_S = 1.0


@dataclass
class AutoTuneResult:
    setup: str
    axis: str
    specimen: str
    force_n: float
    pm_target_deg: float
    relay_amplitude: float           # m or rad
    identification: RelayIdentification
    factor: float                    # tuned = factor x starting controller
    start: GainSet
    tuned: GainSet
    start_margins: LoopMargins       # true loop (specimen tangent) at the operating point
    tuned_margins: LoopMargins
    identified_margins: LoopMargins  # tuned gains on the identified loop (the design)
    tangent_stiffness: float         # the specimen's tangent on the axis there
    start_run: RunScore | None = None
    tuned_run: RunScore | None = None

    def to_dict(self) -> dict:
        idn = self.identification
        ax = self.axis
        pick = lambda gs: {k: float(gs.table[1, axis_index(ax), i])  # noqa: E731
                           for k, i in (("kp", G_KP), ("ki", G_KI), ("kd", G_KD))}
        return {"setup": self.setup, "axis": ax, "specimen": self.specimen,
                "at_force_n": self.force_n, "pm_target_deg": self.pm_target_deg,
                "relay": {"amplitude": self.relay_amplitude, "wu_hz": idn.wu_hz,
                          "periods": idn.periods, "load_amplitude": idn.load_amplitude,
                          "identified_stiffness": idn.stiffness,
                          "model_phase_error_deg": idn.model_phase_error_deg},
                "tangent_stiffness": self.tangent_stiffness, "factor": self.factor,
                "start_gains": pick(self.start), "tuned_gains": pick(self.tuned),
                "start": {"margins": self.start_margins.to_dict(),
                          "run": None if self.start_run is None else self.start_run.to_dict()},
                "identified_margins": self.identified_margins.to_dict(),
                "tuned": {"margins": self.tuned_margins.to_dict(),
                          "run": None if self.tuned_run is None else self.tuned_run.to_dict()}}


def auto_tune(setup: str, axis: str, pm_deg: float = 60.0, specimen: str = "winkler",
              material: str = "CF-Issa", gains: GainSet | None = None, force_n: float = 1000.0,
              verify: bool = True, speedup: float = 10.0) -> AutoTuneResult:
    """Tune the force controller of `axis` to the phase margin `pm_deg` (deg)."""
    a = axis_index(axis)
    ax = AXES[a]
    if axis_mode(setup, ax) != "force":
        raise TuneError("--axis", axis, f"a force-controlled axis of {setup} (SI only in bsj: "
                        "the other axes are in displacement control)")
    if not (isinstance(pm_deg, (int, float)) and math.isfinite(pm_deg) and 5 <= pm_deg <= 85):
        raise TuneError("--pm-deg", pm_deg, "5 to 85 deg")
    start = gains if gains is not None else gainsets.load()
    cfg = load_config()
    target = RELAY_TARGET * cfg.osc_threshold * CAPACITY[a]
    d = RELAY_START[int(ROTATIONAL[a])]
    idn = None
    for _ in range(RELAY_TRIES):
        rec = relay_run(setup, specimen, material, start, ax, force_n, d, target / 20.0,
                        RELAY_DURATION_S, speedup)
        if rec.exit_status != "success":
            raise TuneError("relay", rec.exit_status, f"a completed relay run (events: "
                            f"{', '.join(rec.events) or 'none'})")
        idn = identify(rec.time_s, rec.output(), rec.feedback, rec.servo)
        ratio = target / idn.load_amplitude
        if 0.7 < ratio < 1.4:
            break
        d *= min(max(ratio, 0.05), 20.0)
    pid0 = AxisPID.from_gains(start, "force", ax)
    pid, lam = phase_margin_design(pid0, rec.servo, idn.stiffness, float(pm_deg))
    tuned = start
    for key, val in (("kp", pid.kp), ("ki", pid.ki), ("kd", pid.kd)):
        tuned = tuned.with_gain("force", ax, key, val)
    tuned = GainSet(f"auto-tuned {ax} (pm {pm_deg:g} deg) on {specimen}", tuned.table,
                    "vivo-bench tune auto")
    op = operating_point(setup, specimen, material, start, force_n, speedup)
    k = op.axis_stiffness(ax)
    res = AutoTuneResult(setup, ax, specimen, force_n, float(pm_deg), d, idn, lam, start, tuned,
                         analyse_loop(AxisLoop(pid0, op.servo, k, True)),
                         analyse_loop(AxisLoop(pid, op.servo, k, True)),
                         analyse_loop(AxisLoop(pid, rec.servo, idn.stiffness, True)), k)
    if verify:
        res.start_run = scored_run(setup, specimen, material, start)
        res.tuned_run = scored_run(setup, specimen, material, tuned)
    return res


def tuned_toml(res: AutoTuneResult) -> str:
    """A partial gains file with the tuned axis (run and the console load it; the other
    axes come from the shipped set)."""
    m = res.tuned_margins
    note = (f"vivo-bench tune auto --setup {res.setup} --axis {res.axis} --pm-deg "
            f"{res.pm_target_deg:g} --specimen {res.specimen} --at-force-n {res.force_n:g}\n"
            f"relay: {res.identification.wu_hz:.2f} Hz, identified stiffness "
            f"{res.identification.stiffness:.4g}; factor {res.factor:.4g} on the start gains\n"
            f"true loop at the operating point: pm {m.pm_deg:.1f} deg, gm {m.gm_db:.1f} dB")
    return gainsets.to_toml(res.tuned, [(MODE_ORDER[1], res.axis)], note)
