"""SPH specimen in the rig: one FC or BSJ SOP run, its curve and cost, as JSON.

    .venv/bin/python benchmarks/sph_study.py fc 12 [--peak-n 4000] [--speedup 10]
        [--trust-um 50] [--no-adapt] [--tag NAME] [--opt FIELD=VALUE ...]
        [--joint-friction MU] [--joint-position implant|pushrod|astm | --joint-height-mm H]

e.g. `--opt momentum_form=volume` (SphOptions.momentum_form: the SPH pair force
between the two foams' unequal particle masses).

Writes benchmarks/results/sph_<setup>_<res>[_<tag>].json: the run summary, the axial
subsidence (mm) and rotation (deg, + into the weak foam) at 1, 2, 3, 4 kN on the
ramp (relative to the reference after the pre-load), the force where the rotation
rate steepens most, whether rotation reverses, SPH steps, re-solves, wall times
(SPH share) and the command line. The machine is shared: wall times are as measured.
`--no-return` ends the run after the peak hold (SOP 13's return is not part of the
study's figures; the summary then says the run was stopped).
The BSJ joint's options are the rig's (`vivo-bench run bsj --joint-...`); the JSON's
`lateral` says how far the rig's x-y (held in displacement control under BSJ) moved
from their setpoints on the ramp and peak hold (servo error, um) under the lateral
load the foam puts on them (N).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from protocols.analysis import Collector
from protocols.sop import run_sop
from rig.layout import COLUMNS, REC_CAGE
from solver.errors import SpecimenError
from solver.sph.specimen import SphOptions, check_options

C = {n: i for i, n in enumerate(COLUMNS)}
OUT = Path(__file__).parent / "results"


def curve(col, weak_side):
    rec = np.vstack(col.blocks["ramp"] + col.blocks.get("peak", []))
    ref = np.asarray(col.snapshots["reference"]["cage_pose"])
    fz = rec[:, C["load_Fz_n"]]
    sub = -(rec[:, REC_CAGE + 2] - ref[2]) * 1e3
    rot = np.degrees((rec[:, REC_CAGE + 4] - ref[4]) * weak_side)
    return fz, sub, rot


def joint_of(setup: str, joint: dict) -> dict | None:
    """The BSJ joint the run used (position, height above the cage bottom in mm,
    friction), as the rig builds it; None under FC."""
    if setup != "bsj":
        return None
    from rig.config import load_config
    from rig.fixtures import coupling
    fx = coupling("bsj", load_config(), **joint)
    return {"joint_position": fx.joint_position, "joint_height_mm": fx.joint_height_m * 1e3,
            "joint_friction": fx.joint_friction}


def lateral(col) -> dict:
    """Largest servo error of the rig's AP/ML axes (pose - setpoint, um) and largest
    lateral load (N) on the ramp and peak hold; the encoder pose's largest excursion
    too (um). Only meaningful for axes in displacement control (BSJ: all but SI)."""
    rec = np.vstack(col.blocks["ramp"] + col.blocks.get("peak", []))
    out = {}
    for ax, f in (("AP", "Fx"), ("ML", "Fy")):
        err = rec[:, C[f"pose_{ax}"]] - rec[:, C[f"setpoint_{ax}"]]
        out[f"max_servo_error_{ax}_um"] = float(np.max(np.abs(err)) * 1e6)
        out[f"max_pose_{ax}_um"] = float(np.max(np.abs(rec[:, C[f"pose_{ax}"]])) * 1e6)
        out[f"max_load_{f}_n"] = float(np.max(np.abs(rec[:, C[f"load_{f}_n"]])))
    return out


def at_forces(fz, sub, rot, forces=(1000.0, 2000.0, 3000.0, 4000.0)):
    out = {}
    top = np.maximum.accumulate(fz)
    for f in forces:
        if top[-1] < f - 5.0:
            continue
        k = int(np.argmax(top >= min(f, top[-1])))
        out[f"{f / 1e3:g}kN"] = {"subsidence_mm": float(sub[k]), "rotation_deg": float(rot[k])}
    return out


def steepening(fz, rot):
    """Force (N) where d(rotation)/d(force) jumps most (rotation binned on 100 N steps)."""
    grid = np.arange(100.0, float(np.max(fz)), 100.0)
    if grid.size < 4:
        return None, False
    top = np.maximum.accumulate(fz)
    r = np.array([rot[int(np.argmax(top >= g))] for g in grid])
    slope = np.diff(r) / np.diff(grid)
    jump = np.diff(slope)
    k = int(np.argmax(jump))
    reverses = bool(np.any(np.diff(r) < -0.02))
    return float(grid[k + 1]), reverses


def code_version() -> str:
    """The commit the run was made with ('+' when the tree had uncommitted changes)."""
    import subprocess
    root = Path(__file__).parent.parent
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+" if dirty else "")


def sph_options(ap, a) -> SphOptions:
    """The SphOptions of parsed arguments `a` (bad --opt values named through `ap`)."""
    kw = dict(resolution=a.resolution, trust_m=a.trust_um * 1e-6, trust_rad=a.trust_um * 1e-6 / 8e-3,
              adapt=not a.no_adapt, trust_min_m=min(10e-6, a.trust_um * 1e-6),
              trust_max_m=max(200e-6, a.trust_um * 1e-6))
    if a.speed_fraction:
        kw["speed_fraction"] = a.speed_fraction
    for item in a.opt:
        k, _, v = item.partition("=")
        if k not in SphOptions.__dataclass_fields__:
            ap.error(f"--opt {item}: no SphOptions field {k!r}")
        typ = type(getattr(SphOptions(), k))
        try:
            kw[k] = v.lower() in ("1", "true", "yes") if typ is bool else typ(v)
        except ValueError:
            ap.error(f"--opt {item}: {k} takes a {typ.__name__}")
    o = SphOptions(**kw)
    try:
        check_options(o)        # a bad --opt value is named before the rig starts
    except SpecimenError as exc:
        ap.error(f"--opt: {exc}")
    return o


def run_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The arguments every SPH rig-run script shares: set-up, resolution, peak, pace,
    the proxy's region and `--opt` (sph_options reads them)."""
    ap.add_argument("setup", choices=("fc", "bsj"))
    ap.add_argument("resolution", type=int)
    ap.add_argument("--peak-n", type=float, default=4000.0)
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--trust-um", type=float, default=50.0)
    ap.add_argument("--no-adapt", action="store_true")
    ap.add_argument("--speed-fraction", type=float, default=None)
    ap.add_argument("--tag", default="")
    ap.add_argument("--opt", action="append", default=[], metavar="FIELD=VALUE",
                    help="any other SphOptions field, e.g. --opt kinetic_damping=true")
    return ap


def parser() -> argparse.ArgumentParser:
    ap = run_arguments(argparse.ArgumentParser())
    ap.add_argument("--cycle-hz", type=float, default=None,
                    help="the rig's ramp rate as one cycle's frequency (Hz; default the SOP's "
                         "0.0065): half of it is the 2x slower rig ramp")
    ap.add_argument("--out", default=None, help="JSON path (default benchmarks/results/...)")
    ap.add_argument("--no-return", action="store_true",
                    help="stop after the peak hold (the study's figures are all on the ramp)")
    ap.add_argument("--joint-friction", type=float, default=None, metavar="MU",
                    help="BSJ joint friction (default the rig's 0.08)")
    ap.add_argument("--joint-position", choices=("implant", "pushrod", "astm"), default=None,
                    help="BSJ joint centre (default the rig's: implant)")
    ap.add_argument("--joint-height-mm", type=float, default=None, metavar="H",
                    help="BSJ joint centre this far above the cage bottom (mm)")
    return ap


def joint_options(ap, a) -> dict:
    """The rig's BSJ joint options of parsed arguments `a` (SI)."""
    joint = {k: v for k, v in (("joint_friction", a.joint_friction),
                               ("joint_position", a.joint_position),
                               ("joint_height_m", None if a.joint_height_mm is None
                                else a.joint_height_mm * 1e-3)) if v is not None}
    if joint and a.setup != "bsj":
        ap.error(f"--joint-*: only with bsj (the FC weld has no joint), not {a.setup}")
    if a.joint_position and a.joint_height_mm is not None:
        ap.error("--joint-position and --joint-height-mm: one or the other")
    return joint


def main(argv=None) -> int:
    ap = parser()
    a = ap.parse_args(argv)
    joint = joint_options(ap, a)
    o = sph_options(ap, a)
    code = code_version()       # at the start: the code this process runs
    col = Collector()
    seen = {"plan_step": None, "plan_steps": []}

    def hook(engine):
        seen["rig"] = engine.rig
        t0 = time.time()

        def step_name(name, doc):
            if name == "samples":
                seen["plan_step"] = doc.get("step")
        engine.subscribe(step_name)

        def cb(foam, rec):
            seen["plan_steps"].append(seen["plan_step"])
            if len(foam.records) % 10 == 0:
                print(f"{a.setup} {a.resolution}: resolve {len(foam.records)} step {foam.sph_steps} "
                      f"Fz {rec.wrench[2]:.0f} N wall {time.time() - t0:.0f} s", file=sys.stderr,
                      flush=True)
        seen["foam"] = engine.rig.watch_specimen_resolves(cb)
        if a.no_return:
            def stop_after_peak(name, doc):
                # a stop asked between segments is cleared when the next starts: ask
                # at the return's first data chunk
                if name == "samples" and str(doc.get("step", "")).startswith("return"):
                    engine.rig.request_stop()
            engine.subscribe(stop_after_peak)

    t = time.perf_counter()
    extra = {} if a.cycle_hz is None else {"cycle_hz": a.cycle_hz}
    s = run_sop(a.setup, specimen="sph", speedup=a.speedup, peak_n=a.peak_n, subscribers=(col,),
                **extra,
                rig_options={"specimen_options": {"sph_options": o}, **joint}, engine_hook=hook)
    wall = time.perf_counter() - t
    foam = seen["foam"]
    fz, sub, rot = curve(col, foam.weak_side)
    steep, rev = steepening(fz, rot)
    res = {"command": "benchmarks/sph_study.py " + " ".join(sys.argv[1:] if argv is None else argv),
           "summary": s, "at": at_forces(fz, sub, rot), "rotation_steepens_at_n": steep,
           "rotation_reverses": rev, "wall_s": wall, "sph_wall_s": foam.wall_s,
           "resolve_steps": [r.steps for r in foam.records],
           "resolve_windows": [r.windows for r in foam.records],
           "resolve_settle_steps": [r.settle_steps for r in foam.records],
           "resolve_plan_step": seen["plan_steps"],
           "resolve_predictor_scale": [r.predictor_scale for r in foam.records],
           "jump_n": [float(abs(r.jump[2])) for r in foam.records],
           "resolve_fz_n": [float(r.wrench[2]) for r in foam.records],
           "resolve_z_mm": [float(r.pose[2] * 1e3) for r in foam.records],
           "resolve_region_use": [list(r.region_use) for r in foam.records],
           "resolve_trust_um": [r.trust_m * 1e6 for r in foam.records],
           "curve": {"fz_n": fz[::10].tolist(), "subsidence_mm": sub[::10].tolist(),
                     "rotation_deg": rot[::10].tolist()},
           "lateral": lateral(col) if a.setup == "bsj" else None,   # FC: AP/ML in force control
           "joint": joint_of(a.setup, joint),
           "return_skipped": a.no_return,
           "code": code, "sph_options": {k: getattr(o, k) for k in o.__dataclass_fields__},
           "machine": "shared 2-core machine, other engineers' jobs running (wall times as measured)"}
    name = f"sph_{a.setup}_{a.resolution}" + (f"_{a.tag}" if a.tag else "") + ".json"
    (Path(a.out) if a.out else OUT / name).write_text(json.dumps(res, indent=1, default=float))
    print(json.dumps({k: res[k] for k in ("at", "rotation_steepens_at_n", "rotation_reverses",
                                          "wall_s", "sph_wall_s")}), flush=True)
    print({k: s.get(k) for k in ("exit_status", "particles", "sph_steps", "resolves",
                                 "max_ke_ratio")})
    return 0


if __name__ == "__main__":
    sys.exit(main())
