"""`vivo-bench tune margins ...` and `vivo-bench tune auto ...`: loop analysis and
automatic tuning of one axis (controllers/analysis.py, protocols/autotune.py).

margins: the loop of AXIS in the set-up's control mode (FC: force on every axis;
BSJ: force on VL, displacement on the others) with the specimen's tangent after the
SOP's pre-load, or at `--at-force-n` (the SOP's ramp and peak hold to that force).
JSON keys: gm_db, pm_deg, wgc_hz, wpc_hz, bandwidth_hz, overshoot_pct, settling_s
(plus stable, axis, mode, stiffness, at_force_n). Exit 0; bad input 2.
"""
from __future__ import annotations

import json
from pathlib import Path

from solver.factory import SPECIMENS
from solver.materials import FOAM_FAMILIES

AXIS_CHOICES = ("AP", "ML", "SI", "VL", "AA", "FE", "IE")


def _common(p) -> None:
    p.add_argument("--setup", required=True, choices=("fc", "bsj"))
    p.add_argument("--axis", required=True, type=str.upper, choices=AXIS_CHOICES,
                   help="axis (VL = SI)")
    p.add_argument("--specimen", default="winkler", choices=SPECIMENS)
    p.add_argument("--material", default="CF-Issa", choices=sorted(FOAM_FAMILIES))
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")


def register(sub) -> None:
    p = sub.add_parser("tune", help="servo-gain tuning: loop margins, automatic tuning")
    tsub = p.add_subparsers(dest="tune_command", required=True)
    m = tsub.add_parser("margins", help="gain and phase margins, bandwidth and step of one loop")
    _common(m)
    m.add_argument("--gains", default=None, metavar="FILE.toml",
                   help="gain set (default: the shipped pre-calibrated servo response)")
    m.add_argument("--at-force-n", type=float, default=None, metavar="F",
                   help="operating point: the SOP's ramp to F N (default: after the pre-load)")
    m.add_argument("--bode", default=None, metavar="FILE.png", help="write the loop's Bode plot")
    m.set_defaults(func=_margins)
    a = tsub.add_parser("auto", help="relay-feedback identification and phase-margin tuning")
    _common(a)
    a.add_argument("--pm-deg", type=float, default=60.0, help="phase margin to reach (deg)")
    a.add_argument("--gains", default=None, metavar="FILE.toml",
                   help="starting gain set, whose controller structure is kept (default shipped)")
    a.add_argument("--at-force-n", type=float, default=1000.0, metavar="F",
                   help="VL force of the relay experiment (N, default 1000)")
    a.add_argument("--out", default=None, metavar="FILE.toml",
                   help="write the tuned axis as a gains file (`run --gains` loads it)")
    a.add_argument("--no-verify", action="store_true",
                   help="skip the verification SOP runs with the start and the tuned gains")
    a.set_defaults(func=_auto)


def _margins(args) -> int:
    from controllers import gains as gainsets
    from controllers.analysis import analyse_loop, axis_loop
    from protocols.outputs import prepare
    from protocols.tuning_runs import axis_mode, check_force, operating_point
    from rig.axes import AXES, axis_index
    ax = AXES[axis_index(args.axis)]
    if args.at_force_n is not None:
        check_force(args.at_force_n)
    bode_path = _check_out(args.bode, "--bode", ".png", args.overwrite)
    gs = gainsets.load(args.gains)
    if bode_path is not None:
        prepare(bode_path)
    mode = axis_mode(args.setup, ax)
    op = operating_point(args.setup, args.specimen, args.material, gs, args.at_force_n)
    k = op.axis_stiffness(ax)
    loop = axis_loop(gs, mode, ax, k, op.servo)
    res = analyse_loop(loop)
    out = dict(res.to_dict(), axis=ax, mode=mode, setup=args.setup, specimen=args.specimen,
               stiffness=k, at_force_n=op.force_n, operating_point=op.label, gains=gs.name)
    if args.bode:
        from protocols.tune_plots import bode
        bode(loop, res, args.bode, f"{args.setup.upper()} {ax} ({mode} mode), {args.specimen} "
             f"at {op.force_n:.0f} N, {gs.name}")
        out["bode"] = args.bode
    print(json.dumps(out) if args.json else _margins_text(out))
    return 0


def _margins_text(d: dict) -> str:
    unit = "N/m" if d["axis"] in ("AP", "ML", "SI") else "N.m/rad"
    lines = [f"{d['setup'].upper()} {d['axis']} loop ({d['mode']} mode), {d['specimen']} at "
             f"{d['at_force_n']:.1f} N ({d['operating_point']}), tangent {d['stiffness']:.4g} {unit}",
             f"  gain margin        {d['gm_db']:9.2f} dB   at {d['wpc_hz']:.2f} Hz",
             f"  phase margin       {d['pm_deg']:9.2f} deg  at {d['wgc_hz']:.2f} Hz",
             f"  closed-loop bandwidth {d['bandwidth_hz']:6.2f} Hz",
             f"  step overshoot     {d['overshoot_pct']:9.2f} %",
             f"  settling (2 %)     {d['settling_s']:9.3f} s",
             f"  closed loop        {'stable' if d['stable'] else 'UNSTABLE'}"]
    return "\n".join(lines)


def _check_out(path, flag: str, suffix: str, overwrite: bool):
    """The output rule (protocols/outputs.py), checked before the runs; returns the
    path or None (its folder is made with outputs.prepare once every input passed)."""
    from protocols.outputs import check_file
    return None if path is None else check_file(flag, path, overwrite, suffixes=(suffix,))


def _auto(args) -> int:
    from controllers import gains as gainsets
    from protocols.autotune import auto_tune, tuned_toml
    from protocols.outputs import prepare
    from protocols.tuning_runs import check_force
    check_force(args.at_force_n)
    out_path = _check_out(args.out, "--out", ".toml", args.overwrite)
    start = gainsets.load(args.gains)
    if out_path is not None:
        prepare(out_path)
    res = auto_tune(args.setup, args.axis, args.pm_deg, args.specimen, args.material, start,
                    args.at_force_n, verify=not args.no_verify)
    if args.out:
        Path(args.out).write_text(tuned_toml(res))
    d = res.to_dict()
    d["out"] = args.out
    print(json.dumps(d) if args.json else _auto_text(d))
    return 0


def _auto_text(d: dict) -> str:
    r = d["relay"]
    lines = [f"{d['setup'].upper()} {d['axis']}: relay with integrator at {d['at_force_n']:g} N: "
             f"{r['wu_hz']:.2f} Hz over {r['periods']} periods, load amplitude "
             f"{r['load_amplitude']:.3g}, identified stiffness {r['identified_stiffness']:.4g} "
             f"(specimen tangent {d['tangent_stiffness']:.4g}), model phase error "
             f"{r['model_phase_error_deg']:.2f} deg",
             f"design: factor {d['factor']:.4g} on the start gains for "
             f"{d['pm_target_deg']:g} deg phase margin on the identified loop "
             f"({d['identified_margins']['pm_deg']:.2f} deg)",
             f"{'':34s}{'start':>14s}{'tuned':>14s}"]
    for key, label in (("kp", "kp"), ("ki", "ki"), ("kd", "kd")):
        lines.append(f"{label:34s}{d['start_gains'][key]:14.4g}{d['tuned_gains'][key]:14.4g}")
    for key, label in (("pm_deg", "phase margin, tangent loop (deg)"), ("gm_db", "gain margin (dB)"),
                       ("wgc_hz", "crossover (Hz)"), ("bandwidth_hz", "bandwidth (Hz)"),
                       ("overshoot_pct", "step overshoot (%)")):
        lines.append(f"{label:34s}{d['start']['margins'][key]:14.3f}{d['tuned']['margins'][key]:14.3f}")
    if d["start"]["run"] is not None:
        for key, label in (("vl_rms_error_n", "SOP VL RMS tracking error (N)"),
                           ("vl_max_error_n", "SOP VL max tracking error (N)"),
                           ("fx_n", "max |Fx| (N)"), ("fy_n", "max |Fy| (N)"),
                           ("mx_nm", "max |Mx| (N.m)"), ("my_nm", "max |My| (N.m)"),
                           ("mz_nm", "max |Mz| (N.m)")):
            s, t = d["start"]["run"][key], d["tuned"]["run"][key]
            lines.append(f"{label:34s}{s:14.4f}{t:14.4f}")
        lines.append(f"{'SOP exit / off-axis within bounds':34s}"
                     f"{d['start']['run']['exit_status'] + '/' + str(d['start']['run']['offaxis_ok']):>14s}"
                     f"{d['tuned']['run']['exit_status'] + '/' + str(d['tuned']['run']['offaxis_ok']):>14s}")
    if d.get("out"):
        lines.append(f"wrote {d['out']}")
    return "\n".join(lines)

