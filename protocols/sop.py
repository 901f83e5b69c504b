"""Run a standard operating procedure end to end: the one call the CLI makes.

`run_sop("fc" | "bsj", ...)` builds the rig through the command API, runs the plan
with a Collector (and an HDF5Recorder when `out` is given) subscribed, and returns
the summary of the CLI contract (edge units labelled), plus the cage's angles at the
peak in the rig's coordinate setting (`coordinates`: cartesian or grood_suntay; the
BSJ plan switches to Cartesian as the SOP says). `compare()` runs both setups
on the same specimen and material.
"""
from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np

from protocols.analysis import Collector, summarize
from protocols.plans import PLANS, check_parameters, sample_id
from protocols.errors import PlanError
from protocols.recording import HDF5Recorder
from rig.commands import RigCommands
from solver.factory import DEFAULT as DEFAULT_SPECIMEN
from rig.coordinates import to_setting
from rig.waveform import SOP_CYCLE_FREQUENCY_HZ


def run_sop(setup: str = "fc", specimen: str = DEFAULT_SPECIMEN, material: str = "CF-Issa",
            gains=None, speedup: float = 1.0, out=None, overwrite: bool = False,
            tick_s: float | None = None, peak_n: float = 4000.0, preload_n: float = 10.0,
            cycle_hz: float = SOP_CYCLE_FREQUENCY_HZ, stop_mm: float = 9.0,
            sample: str | None = None, subscribers=(), rig_options: dict | None = None,
            engine_hook=None, coordinates: str | None = None, extra_monitors=(),
            handle_signals: bool = False, trackers: bool = True) -> dict:
    """Run the FC or BSJ plan; returns the summary dict (see protocols/analysis.py).

    `trackers` False leaves the optical trackers (rig/tracker.py) off: a run scored
    from its load record (a sweep point) has no use for their frames, which cost
    about a fifth of an FC run on the fast specimens.

    `handle_signals` (front-ends in the main thread): SIGINT / SIGTERM during the run
    interrupt it (the rig holds, the file records "interrupted"), no traceback."""
    from protocols.run_engine import RunEngine, interrupt_on_signals
    if setup not in PLANS:
        raise PlanError("setup", setup, " | ".join(PLANS))
    sid = sample or sample_id()
    check_parameters(setup, peak_n, preload_n, cycle_hz, stop_mm, sid)
    recorder = HDF5Recorder(out, overwrite) if out is not None else None
    rig = RigCommands.create(setup=setup, specimen=specimen, material=material, gains=gains,
                             speedup=speedup, tick_s=tick_s, **(rig_options or {}))
    if coordinates is not None:
        rig.set_switch("coordinates", coordinates)
    col = Collector()
    subs = [col] + ([recorder] if recorder else []) + list(subscribers)
    engine = RunEngine(rig, subs)
    if trackers:
        from rig.tracker import Tracker    # scipy.spatial: only for runs that track
        engine.subscribe(Tracker(engine.emit))      # SOP 11-12: the optical trackers
    if engine_hook is not None:
        engine_hook(engine)
    plan = PLANS[setup](peak_n=peak_n, preload_n=preload_n, cycle_hz=cycle_hz, stop_mm=stop_mm,
                        sample=sid, extra_monitors=extra_monitors)
    t0 = time.perf_counter()
    guard = interrupt_on_signals(engine) if handle_signals else contextlib.nullcontext()
    try:
        with guard:
            engine.run(plan, {"plan": setup, "sample_id": sid, "specimen_name": specimen,
                              "peak_n": peak_n, "preload_n": preload_n, "cycle_hz": cycle_hz,
                              "stop_mm": stop_mm})
    finally:
        if recorder is not None:
            recorder.close()
    wall = time.perf_counter() - t0
    ref = col.snapshots.get("reference", {}).get("cage_pose")
    weak_side = rig.weak_side
    summary = {"setup": setup, "specimen": specimen, "material": material}
    summary.update(summarize(col, weak_side, None if ref is None else np.asarray(ref)))
    peak = col.snapshots.get("peak", {}).get("cage_pose")
    if peak is not None:
        rel = np.asarray(peak) - (np.zeros(6) if ref is None else np.asarray(ref))
        summary["coordinates"] = rig.coordinates
        summary["cage_angles_deg"] = dict(zip(("AA", "FE", "IE"), np.degrees(
            to_setting(rel, rig.coordinates)[3:]).tolist()))
    sim = rig.rig_time_s
    summary.update(exit_status=engine.exit_status, reason=engine.reason, sim_s=sim, wall_s=wall,
                   realtime_factor=sim / wall if wall > 0 else float("inf"),
                   out=None if out is None else str(out), sample_id=sid,
                   speedup=rig.speedup, tick_s=rig.tick_s)
    summary.update(rig.specimen_run_info())   # SPH: particles, sph_steps, resolves, max_ke_ratio
    return summary


def compare(**kw) -> dict[str, dict]:
    """FC and BSJ on the same specimen and material: {"fc": summary, "bsj": summary}.

    `out`: a folder; the runs are recorded to out/fc.h5 and out/bsj.h5 (the report,
    protocols/report.py, goes beside them). An interrupted run ends the comparison."""
    out = kw.pop("out", None)
    res = {}
    for setup in ("fc", "bsj"):
        path = None if out is None else Path(out) / f"{setup}.h5"
        res[setup] = run_sop(setup, out=path, **kw)
        if res[setup]["exit_status"] == "interrupted":
            break
    return res
