"""`vivo-bench run fc|bsj ...` and `vivo-bench compare ...`: run the SOP and print its summary.

The CLI only parses, validates (every option and every output before any work),
calls protocols.sop (which drives the rig command API) and prints. `add_run_options`
builds the options, `check_run_args` validates them into a `RunRequest`; the exit
status is protocols.outcomes.exit_code of the runs' outcomes (0 completed, 3 stopped
by an event monitor such as the VL hard stop, 4 aborted, 5 interrupted by SIGINT /
SIGTERM: one line on stderr, the file records it). `compare --out DIR` also writes
the FC vs BSJ report (protocols/report.py) into DIR.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

from protocols.material_options import add_material_options, foam_choice_from_args
from protocols.outcomes import EXIT_CODES_HELP, exit_code
from protocols.outputs import OutputError, check_file, check_folder, prepare, prepare_folder
from rig.waveform import SOP_CYCLE_FREQUENCY_HZ
from protocols import sph_run
from solver.factory import DEFAULT as DEFAULT_SPECIMEN, SPECIMENS

SETUPS = ("fc", "bsj")

ROWS = (("peak_force_n", "peak force (N)", "{:.1f}"),
        ("axial_subsidence_mm", "axial subsidence (mm)", "{:.3f}"),
        ("rotation_deg", "rotation at peak (deg, + = weaker foam)", "{:.3f}"),
        ("max_rotation_deg", "max |rotation| (deg)", "{:.3f}"),
        ("offaxis_max.fx_n", "max |Fx| (N)", "{:.3f}"),
        ("offaxis_max.fy_n", "max |Fy| (N)", "{:.3f}"),
        ("offaxis_max.mx_nm", "max |Mx| (N.m)", "{:.4f}"),
        ("offaxis_max.my_nm", "max |My| (N.m)", "{:.4f}"),
        ("offaxis_max.mz_nm", "max |Mz| (N.m)", "{:.4f}"),
        ("exit_status", "exit status", "{}"),
        ("sim_s", "rig time (s)", "{:.1f}"),
        ("wall_s", "wall time (s)", "{:.3f}"),
        ("realtime_factor", "real-time factor (x)", "{:.0f}"),
        ("particles", "SPH particles", "{}"),
        ("sph_steps", "SPH steps", "{}"),
        ("resolves", "SPH re-solves", "{}"),
        ("max_ke_ratio", "SPH max kinetic/internal energy", "{:.2g}"))

#: Rows only an SPH specimen's summary has (solver/sph/specimen.py run_info).
SPH_KEYS = ("particles", "sph_steps", "resolves", "max_ke_ratio")

#: Python argument / plan field -> the CLI flag that sets it (error messages name the flag).
FLAGS = {"peak_n": "--peak-n", "preload_n": "--preload-n", "cycle_hz": "--cycle-hz",
         "stop_mm": "--stop-mm", "sample_id": "--sample-id", "tick_s": "--tick-ms",
         "speedup": "--speedup", "gains": "--gains", "out": "--out"}

RUN_EXAMPLES = """examples:
  vivo-bench run fc                                  # the FC SOP, default specimen
  vivo-bench run bsj --speedup 100 --out runs/bsj.h5 --plot runs/bsj.png
  vivo-bench run fc --weak-material my-foam.toml     # a fitted 20 PCF half
  vivo-bench run fc --stop-mm 5                      # hard stop at 5 mm (exit 3 if it fires)
"""
COMPARE_EXAMPLES = """examples:
  vivo-bench compare                                 # FC and BSJ side by side
  vivo-bench compare --speedup 100 --out runs/A      # runs/A/fc.h5 and runs/A/bsj.h5
"""


def _lower(s: str) -> str:
    return s.lower()


def add_run_options(p, *, compare: bool) -> None:
    """The options `run` and `compare` share (defaults and units in every help)."""
    p.add_argument("--specimen", default=DEFAULT_SPECIMEN, type=_lower, choices=SPECIMENS,
                   help=f"specimen model (default: {DEFAULT_SPECIMEN}); macro: the "
                        "macro-element calibrated to SPH; sph: the SPH foam sandwich")
    add_material_options(p)
    p.add_argument("--calibration", default=None, metavar="FILE.toml",
                   help="macro only: a calibration file made by `vivo-bench calibrate "
                        "--from-sph` (default: the shipped one of the --material family)")
    p.add_argument("--gains", default=None, metavar="FILE.toml",
                   help="gain set; axes it leaves out keep the shipped gains "
                        "(default: the shipped pre-calibrated servo response)")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="waveform time compression, 0.01-1000 (default: 1, real time)")
    p.add_argument("--tick-ms", type=float, default=None,
                   help="control tick in ms (default: 1 ms from rig/rig.toml)")
    p.add_argument("--preload-n", type=float, default=10.0, help="VL pre-load in N (default: 10)")
    p.add_argument("--peak-n", type=float, default=4000.0, help="ramp peak in N (default: 4000)")
    p.add_argument("--stop-mm", type=float, default=9.0,
                   help="VL hard-stop travel in mm: beyond it the rig stops and holds, exit "
                        "status 3 (default: 9)")
    p.add_argument("--cycle-hz", type=float, default=SOP_CYCLE_FREQUENCY_HZ,
                   help=f"ramp rate as one cycle's frequency in Hz: the ramp lasts 1/f s "
                        f"(default: {SOP_CYCLE_FREQUENCY_HZ:g})")
    p.add_argument("--astm-pushrod", action="store_true",
                   help="BSJ only: joint centre 38 cm above the cage (ASTM F2267), the same as "
                        "--joint-position astm" + ("; applies to the BSJ run" if compare else ""))
    p.add_argument("--joint-position", default=None, type=_lower,
                   choices=("implant", "pushrod", "astm"),
                   help="BSJ only: joint centre at the implant (a socket on the cage top, "
                        "10 mm above its bottom; default), pushrod (the study's 12.7 cm pivot) "
                        "or astm (38 cm)")
    p.add_argument("--joint-height-mm", type=float, default=None,
                   help="BSJ only: joint-centre height above the cage bottom in mm (overrides "
                        "--joint-position; default: from the position)")
    p.add_argument("--joint-friction", type=float, default=None,
                   help="BSJ only: joint Coulomb friction coefficient (default: 0.08, an "
                        "assumption: lubricated steel on steel)")
    sph_run.add_arguments(p)
    p.add_argument("--sample-id", default=None,
                   help="SB-<MMDD>-<NN>-<A|B> (default: today, 01, A)")
    p.add_argument("--coordinates", default=None, type=_lower, choices=("cartesian", "grood_suntay"),
                   help="setting in which the cage angles at the peak are reported "
                        "(cage_angles_deg; default: the rig's, cartesian). FC only: the BSJ "
                        "SOP reports in Cartesian. Control and record stay Cartesian.")
    p.add_argument("--overwrite", action="store_true",
                   help="replace existing output files (default: refuse)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def register(sub) -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("run", help="run the FC or BSJ standard operating procedure",
                       epilog=RUN_EXAMPLES + "\n" + EXIT_CODES_HELP, formatter_class=fmt)
    p.add_argument("setup", type=_lower, choices=SETUPS, help="fc | bsj (case-insensitive)")
    add_run_options(p, compare=False)
    p.add_argument("--out", default=None, metavar="FILE.h5",
                   help="record the run to HDF5 (default: no file)")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="figure: subsidence and rotation vs force, off-axis loads vs time "
                        "(default: none)")
    p.set_defaults(func=_run)
    q = sub.add_parser("compare", help="run FC and BSJ on the same specimen, side by side",
                       epilog=COMPARE_EXAMPLES + "\n" + EXIT_CODES_HELP, formatter_class=fmt)
    add_run_options(q, compare=True)
    q.add_argument("--out", default=None, metavar="DIR",
                   help="folder for both runs (fc.h5, bsj.h5), the figures, summary.csv and "
                        "report.html (created if missing; default: no files)")
    q.set_defaults(func=_compare)


@dataclass
class RunRequest:
    """Validated run options: run_sop keyword arguments per setup, output paths, notes."""
    kwargs: dict
    outs: dict = field(default_factory=dict)       # setup -> Path or None
    plot: object = None
    notes: list = field(default_factory=list)


def _flag_error(exc, args):
    """Re-raise a library input error under the CLI flag (and CLI value) that caused it."""
    from controllers.errors import ConfigError
    flag = FLAGS.get(getattr(exc, "field", None))
    if flag is None:
        return exc
    value = {"--tick-ms": args.tick_ms}.get(flag, exc.value)
    return ConfigError(flag, value, exc.allowed)


def check_run_args(args, setups) -> RunRequest:
    """Every option and output of `run` / `compare`, checked before any work."""
    from controllers import gains as gainsets
    from controllers.errors import ConfigError
    from protocols.plans import check_parameters, sample_id
    notes = []
    choice = foam_choice_from_args(args)
    rig_options = {}
    if choice.materials is not None:
        if args.specimen != "winkler":
            raise ConfigError("--weak-material/--strong-material/--material FILE", choice.label,
                              "--specimen winkler (the bed built from the materials' own "
                              "properties; the macro-element is calibrated to SPH per shipped "
                              "family, the linear stand-in has no foam halves)")
        rig_options["materials"] = choice.materials
    joint = [(f, v) for f, v in (("--astm-pushrod", args.astm_pushrod or None),
                                 ("--joint-position", args.joint_position),
                                 ("--joint-height-mm", args.joint_height_mm),
                                 ("--joint-friction", args.joint_friction)) if v is not None]
    if joint and "bsj" not in setups:
        raise ConfigError(joint[0][0], joint[0][1], "run bsj or compare (a BSJ joint option; "
                          "the FC set-up has no joint)")
    if joint and "fc" in setups:
        notes.append(", ".join(f for f, _ in joint) + ": applies to the BSJ run (the FC "
                     "set-up has no joint)")
    rig_options.update(
        astm_pushrod=args.astm_pushrod, joint_position=args.joint_position,
        joint_friction=args.joint_friction,
        joint_height_m=None if args.joint_height_mm is None else args.joint_height_mm * 1e-3,
        specimen_options=sph_run.specimen_options(args))
    if args.calibration is not None:
        if args.specimen != "macro":
            raise ConfigError("--calibration", args.calibration, "only with --specimen macro")
        from solver.errors import SpecimenError
        from solver.macro_element import load_params
        try:
            load_params(choice.family, args.calibration)
        except SpecimenError as exc:
            raise ConfigError("--calibration", args.calibration, str(exc)) from None
        rig_options["specimen_options"]["calibration"] = args.calibration
    if args.coordinates == "grood_suntay":
        if setups == ("bsj",):
            raise ConfigError("--coordinates", "grood_suntay", "cartesian for bsj (the BSJ SOP "
                              "reports the cage angles in Cartesian)")
        notes.append("--coordinates grood_suntay: the FC summary's cage_angles_deg are "
                     "Grood-Suntay" + ("; the BSJ SOP reports Cartesian" if "bsj" in setups
                                       else "") + "; control and the record stay Cartesian")
    sid = args.sample_id or sample_id()
    tick_s = None if args.tick_ms is None else args.tick_ms * 1e-3
    try:
        for setup in setups:
            check_parameters(setup, args.peak_n, args.preload_n, args.cycle_hz, args.stop_mm, sid)
        gains = gainsets.load(args.gains)
        from rig.clock import Clock
        from rig.config import load_config
        Clock(load_config().tick_s if tick_s is None else tick_s, args.speedup)
    except ConfigError as exc:
        raise _flag_error(exc, args) from None
    kwargs = {"specimen": args.specimen,
              "material": choice.label if choice.materials is not None else choice.family,
              "gains": gains, "speedup": args.speedup, "overwrite": args.overwrite,
              "tick_s": tick_s, "preload_n": args.preload_n, "peak_n": args.peak_n,
              "stop_mm": args.stop_mm, "cycle_hz": args.cycle_hz, "sample": sid,
              "rig_options": rig_options, "coordinates": args.coordinates}
    outs = dict.fromkeys(setups)
    if args.out is not None and len(setups) > 1:
        if Path(args.out).suffix.lower() in (".h5", ".hdf5"):
            raise OutputError("--out", args.out, "a folder (compare writes DIR/fc.h5 and "
                              "DIR/bsj.h5)")
        from protocols.report import REPORT_FILES
        d = check_folder("--out", args.out, REPORT_FILES, args.overwrite)
        outs = {s: d / f"{s}.h5" for s in setups}
    elif args.out is not None:
        outs = {setups[0]: check_file("--out", args.out, args.overwrite,
                                      suffixes=(".h5", ".hdf5"))}
    plot = getattr(args, "plot", None)
    if plot is not None:
        plot = check_file("--plot", plot, args.overwrite, suffixes=(".png", ".pdf", ".svg"))
    return RunRequest(kwargs, outs, plot, notes)


def _execute(args, setups) -> tuple[dict, int]:
    from controllers.errors import ConfigError
    from protocols.analysis import Collector
    from protocols.sop import run_sop
    req = check_run_args(args, setups)
    for note in req.notes:
        print(f"vivo-bench: note: {note}", file=sys.stderr)
    if len(setups) > 1 and args.out is not None:
        prepare_folder(args.out)
    for path in [*req.outs.values(), req.plot]:
        if path is not None:
            prepare(path)
    res, cols = {}, {}
    for setup in setups:
        cols[setup] = Collector()
        try:
            hooks = ({"engine_hook": sph_run.SphRunHooks(args.peak_n)}
                     if args.specimen == "sph" else {})
            # the optical trackers' frames are read only from the run file (report,
            # analysis): without --out nothing reads them, so they stay off
            res[setup] = run_sop(setup, out=req.outs[setup], subscribers=(cols[setup],),
                                 handle_signals=True, trackers=req.outs[setup] is not None,
                                 **hooks, **req.kwargs)
        except ConfigError as exc:
            raise _flag_error(exc, args) from None
        if res[setup]["exit_status"] == "interrupted":
            break                       # an interrupted comparison runs nothing more
    if req.plot is not None:
        from protocols.run_figure import plot_run
        plot_run(cols[setups[0]], res[setups[0]], req.plot)
        res[setups[0]]["plot"] = str(req.plot)
    return res, _status(res.values())


def _status(summaries) -> int:
    """The exit code of the runs; an interrupted run says so in one line on stderr."""
    summaries = list(summaries)
    for s in summaries:
        if s["exit_status"] == "interrupted":
            print(f"vivo-bench: {s['setup']} run interrupted ({s['reason']}) at rig time "
                  f"{s['sim_s']:.2f} s; the rig holds"
                  + (f"; {s['out']} records it" if s.get("out") else ""), file=sys.stderr)
    return exit_code([s["exit_status"] for s in summaries])


def _run(args) -> int:
    res, code = _execute(args, (args.setup,))
    s = res[args.setup]
    print(json.dumps(s) if args.json else table(res))
    return code


def _compare(args) -> int:
    from protocols import report
    res, code = _execute(args, SETUPS)
    written = {}
    if args.out is not None and set(res) == {"fc", "bsj"} and all(
            s["exit_status"] != "interrupted" for s in res.values()):
        written = report.write_report(args.out, res)
    print(json.dumps(res) if args.json else table(res))
    if written and not args.json:
        print(f"wrote {args.out}: " + ", ".join(p.name for p in written.values()))
    return code


def _get(d: dict, dotted: str):
    for k in dotted.split("."):
        d = d.get(k, math.nan) if isinstance(d, dict) else math.nan
    return d


def table(summaries: dict[str, dict]) -> str:
    """Summaries side by side, one column per setup."""
    names = list(summaries)
    first = next(iter(summaries.values()))
    lines = [f"specimen {first['specimen']}, material {first['material']}, "
             f"speedup {first['speedup']:g}, tick {first['tick_s'] * 1e3:g} ms",
             f"{'':42s}" + "".join(f"{n.upper():>14s}" for n in names)]
    for key, label, fmt in ROWS:
        if key in SPH_KEYS and not any(key in s for s in summaries.values()):
            continue                # the SPH rows only for SPH runs
        cells = []
        for n in names:
            v = _get(summaries[n], key)
            cells.append(fmt.format(v) if not (isinstance(v, float) and math.isnan(v)) else "-")
        lines.append(f"{label:42s}" + "".join(f"{c:>14s}" for c in cells))
    for n in names:
        ang = summaries[n].get("cage_angles_deg")
        if ang:
            lines.append(f"{n.upper()} cage angles at peak ({summaries[n]['coordinates']}, deg): "
                         + ", ".join(f"{k} {v:.3f}" for k, v in ang.items()))
    for n in names:
        for e in summaries[n]["events"]:
            lines.append(f"{n.upper()} event: {e['name']} ({e['action']}) in {e['step']} "
                         f"at {e['rig_time_s']:.2f} s")
    for n in names:
        if summaries[n].get("out"):
            lines.append(f"{n.upper()} record: {summaries[n]['out']}")
    return "\n".join(lines)
