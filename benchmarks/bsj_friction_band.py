"""The BSJ band over joint friction (and, on the SPH specimen, joint height) against FC.

Reduced specimens (the factory's default, the macro-element, unless named): the full FC
SOP and the BSJ SOP (joint at the implant) at mu_j = 0.05, 0.08, 0.10, 0.15;
subsidence and rotation (cage pose, rotation positive into the 20 PCF foam) on the
loading branch at 0.5-4 kN.

    .venv/bin/python benchmarks/bsj_friction_band.py [specimen]

The SPH specimen (CF-Issa, 22.4 mm): each case is one `sph_study.py` run to the peak
hold (`--no-return`, speed-up 10), its JSON kept under the output folder
(`sph_band_<N>/`); FC, BSJ at the implant over the friction band, and BSJ at the
default friction (0.08) with the joint centre 38 mm and 127 mm (the pushrod pivot)
above the cage bottom. `--held` adds the BSJ load path (implant, default friction)
driven directly on the specimen with the rig's other five axes held exactly at zero
(the cage's own degrees of freedom still the joint's): against the rig run it shows
what the rig's lateral compliance in displacement control does. `--reuse` takes a
case's JSON when it is there (a band is assembled from runs made one at a time).

    .venv/bin/python benchmarks/bsj_friction_band.py sph [--resolution 8]
        [--frictions 0.05,0.08,0.10,0.15] [--heights-mm 38,127] [--held] [--reuse]
        [--peak-n 4000] [--out-dir DIR] [--opt FIELD=VALUE ...]

Writes <out>/bsj_friction_band_<specimen>[_<N>].csv (units in the column names) and
the figure docs/bsj_friction_band_<specimen>[_<N>].png (with --out-dir: beside the CSV).
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

import numpy as np

from protocols.analysis import Collector
from protocols.run_plots import curves_from_rows, on_force_grid, plt
from protocols.sop import run_sop
from solver.errors import SpecimenError
from solver.factory import DEFAULT
from solver.sph.specimen import SphOptions, check_options

import sph_study
from results_csv import write_rows

FRICTIONS = (0.05, 0.08, 0.10, 0.15)
#: Joint-centre heights above the cage bottom (mm) the SPH band adds at the default
#: friction: one between the implant's 10 mm and the 127 mm pushrod pivot, and the pivot.
HEIGHTS_MM = (38.0, 127.0)
DEFAULT_FRICTION = 0.08            # rig/rig.toml's joint_friction
GRID_N = np.arange(500.0, 4000.0 + 1.0, 500.0)
ROOT = Path(__file__).resolve().parents[1]


def curves(setup: str, specimen: str, mu: float | None):
    col = Collector()
    opts = {} if mu is None else {"joint_friction": mu, "joint_position": "implant"}
    s = run_sop(setup, specimen=specimen, rig_options=opts, subscribers=(col,))
    rows = np.vstack(col.blocks["ramp"] + col.blocks.get("peak", []))
    c = curves_from_rows(rows, col.snapshots["reference"]["cage_pose"], -1, setup=setup)
    return s, c


def reduced(specimen: str) -> int:
    runs = [("fc", None)] + [("bsj", mu) for mu in FRICTIONS]
    table, lines = [], []
    for setup, mu in runs:
        s, c = curves(setup, specimen, mu)
        if s["exit_status"] != "success":
            print(f"{setup} mu={mu}: {s['exit_status']} ({s.get('reason')})", file=sys.stderr)
            return 1
        ax, rot = on_force_grid(c, GRID_N)
        label = "FC" if mu is None else f"BSJ mu_j {mu:.2f}"
        lines.append((label, c))
        for f, a, r in zip(GRID_N, ax, rot):
            table.append({"setup": setup, "joint_friction": "" if mu is None else mu,
                          "force_kn": f / 1e3, "axial_subsidence_mm": round(float(a), 5),
                          "rotation_deg": round(float(r), 5)})
        print(f"{label}: 4 kN {ax[-1]:.3f} mm, {rot[-1]:.3f} deg", flush=True)
    out = ROOT / "benchmarks" / "results" / f"bsj_friction_band_{specimen}.csv"
    write_rows(out, f".venv/bin/python benchmarks/bsj_friction_band.py {specimen} "
               "(CF-Issa, SOP at speed-up 1, BSJ joint at the implant; cage pose, rotation "
               "positive into the 20 PCF foam)", table)
    fig, axes = plt.subplots(1, 2, figsize=(9.2, 3.6), constrained_layout=True)
    colours = ["tab:blue"] + [plt.cm.Reds(x) for x in np.linspace(0.45, 0.95, len(FRICTIONS))]
    for (label, c), col in zip(lines, colours):
        axes[0].plot(c.force_n / 1e3, c.axial_mm, color=col, lw=1.4, label=label)
        axes[1].plot(c.force_n / 1e3, c.rotation_deg, color=col, lw=1.4, label=label)
    _axes(axes)
    fig.suptitle(f"FC vs the BSJ band over joint friction ({specimen} specimen, CF-Issa, "
                 "joint at the implant)", fontsize=10)
    png = ROOT / "docs" / f"bsj_friction_band_{specimen}.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    print(out, png)
    return 0


def _axes(axes) -> None:
    for a, yl in zip(axes, ("Axial subsidence (mm)", "Rotation into the 20 PCF foam (deg)")):
        a.set_xlabel("Axial force (kN)")
        a.set_ylabel(yl)
        a.grid(alpha=0.3)
        a.set_xlim(left=0.0)
        a.legend(fontsize=8, frameon=False)


# ---------------------------------------------------------------- the SPH specimen
def sph_cases(frictions, heights_mm) -> list[dict]:
    """FC, BSJ at the implant per friction, BSJ at the default friction per height."""
    cases = [{"name": "fc", "setup": "fc", "args": []}]
    for mu in frictions:
        cases.append({"name": f"bsj_mu{mu:.2f}_implant", "setup": "bsj",
                      "args": ["--joint-friction", f"{mu:g}", "--joint-position", "implant"]})
    for h in heights_mm:
        if abs(h - 10.0) < 1e-9 and any(abs(m - DEFAULT_FRICTION) < 1e-12 for m in frictions):
            continue                                  # the friction band's 0.08 case
        where = ["--joint-position", "pushrod"] if abs(h - 127.0) < 1e-9 else \
            ["--joint-position", "implant"] if abs(h - 10.0) < 1e-9 else \
            ["--joint-height-mm", f"{h:g}"]
        cases.append({"name": f"bsj_mu{DEFAULT_FRICTION:.2f}_h{h:g}", "setup": "bsj",
                      "args": ["--joint-friction", f"{DEFAULT_FRICTION:g}", *where]})
    return cases


def held_path(study_argv: list[str], out: Path, dz_m: float = 4e-6) -> dict:
    """The BSJ SOP's load path driven directly on the SPH specimen, the rig's AP, ML
    and three rotations held exactly at zero: the SI axis steps down by `dz_m` (m)
    until the axial force reaches the peak; at each step the specimen answers as the
    tick loop's kernel does (re-solving when its trust region is left, the BSJ snap
    followed in trust-region steps). Displacement control on SI, so where the rig's
    force control snaps through, this path passes the snap's force drop; the figures
    at 1-4 kN (first reached on the loading branch) are read as the rig run's are.
    Writes `out` (JSON, the sph_study fields that apply) and returns it as a dict; its
    `curve` holds every SI step from the first at the pre-load's 10 N on: the SI axis's
    descent (mm) and the cage's (`subsidence_mm`), both from that step, Fz (N) and the
    cage's rotation into the 20 PCF foam (deg). Ctrl-C or SIGTERM ends the path where it
    is and writes what it has (`summary.exit_status` "stopped", with the SI pose)."""
    from rig.fixtures import coupling
    from rig.config import load_config
    from solver.codes import S_CAGE
    from solver.factory import make
    ap = sph_study.parser()
    a = ap.parse_args(study_argv)
    o = sph_study.sph_options(ap, a)
    joint = sph_study.joint_options(ap, a)
    sp = make("sph", "CF-Issa", coupling("bsj", load_config(), **joint), sph_options=o)
    foam = sp.foam
    pose = np.zeros(6)
    ref = None
    fz, cage, si = [], [], []
    t0 = time.perf_counter()
    preload_n = 10.0
    k = 0
    stopped = None

    def stop(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)
    previous = signal.signal(signal.SIGTERM, stop)
    try:
        while True:
            k += 1
            for _ in range(100):                # the same pose until no re-solve is asked
                n = len(foam.records)
                w = sp.respond(pose)
                if len(foam.records) == n:
                    break
            c = sp.arrays[S_CAGE:S_CAGE + 6].copy()
            if ref is None and w[2] >= preload_n:
                ref = c
            if ref is not None:
                fz.append(float(w[2]))
                cage.append(c)
                si.append(float(pose[2]))
            if w[2] >= a.peak_n:
                break
            if k % 100 == 0:
                print(f"held: z {pose[2] * 1e3:.3f} mm Fz {w[2]:.0f} N resolves "
                      f"{len(foam.records)} steps {foam.sph_steps} wall "
                      f"{time.perf_counter() - t0:.0f} s",
                      file=sys.stderr, flush=True)
            pose[2] -= dz_m
    except KeyboardInterrupt as exc:          # Ctrl-C or SIGTERM: keep the curve so far
        stopped = f"{exc or 'SIGINT'} received at SI {pose[2] * 1e3:.3f} mm"
    finally:
        signal.signal(signal.SIGTERM, previous)
    if not fz:
        raise SystemExit(f"held: {stopped} before the pre-load: nothing written")
    m = min(len(fz), len(cage), len(si))       # a stop between the three appends
    fz = np.array(fz[:m])
    cage = np.array(cage[:m])
    si = si[:m]
    sub = -(cage[:, 2] - ref[2]) * 1e3
    rot = np.degrees((cage[:, 4] - ref[4]) * foam.weak_side)
    si_mm = -(np.array(si) - si[0]) * 1e3
    steep, rev = sph_study.steepening(fz, rot)
    res = {"command": "benchmarks/bsj_friction_band.py --held: " + " ".join(study_argv),
           "at": sph_study.at_forces(fz, sub, rot), "rotation_steepens_at_n": steep,
           "rotation_reverses": rev, "summary": {"exit_status": "stopped" if stopped else "success",
                                                 "reason": stopped,
                                                 "sph_steps": foam.sph_steps,
                                                 "resolves": len(foam.records),
                                                 "particles": foam.particles},
           "sph_wall_s": foam.wall_s, "wall_s": time.perf_counter() - t0, "dz_m": dz_m,
           "curve": {"si_descent_mm": si_mm.tolist(), "fz_n": fz.tolist(),
                     "subsidence_mm": sub.tolist(), "rotation_deg": rot.tolist()},
           "joint": sph_study.joint_of("bsj", joint), "code": sph_study.code_version()}
    out.write_text(json.dumps(res, indent=1, default=float))
    return res


def sph_band(args) -> int:
    res = args.resolution
    folder = Path(args.out_dir) if args.out_dir else ROOT / "benchmarks" / "results"
    runs = folder / f"sph_band_{res}"
    runs.mkdir(parents=True, exist_ok=True)
    cases = sph_cases(args.frictions, args.heights_mm)
    common = [str(res), "--no-return", "--peak-n", f"{args.peak_n:g}"]
    for o in args.opt:
        common += ["--opt", o]
    done = []
    for c in cases:
        path = runs / f"{c['name']}.json"
        if not (args.reuse and path.exists()):
            print(f"band: {c['name']} ...", file=sys.stderr, flush=True)
            rc = sph_study.main([c["setup"], *common, *c["args"], "--out", str(path)])
            if rc:
                return rc
        done.append((c, json.loads(path.read_text())))
    if args.held:
        c = {"name": f"bsj_mu{DEFAULT_FRICTION:.2f}_implant_held", "setup": "bsj_held"}
        path = runs / f"{c['name']}.json"
        if not (args.reuse and path.exists()):
            print("band: the held path ...", file=sys.stderr, flush=True)
            held_path(["bsj", *common, "--joint-friction", f"{DEFAULT_FRICTION:g}",
                       "--joint-position", "implant"], path)
        done.append((c, json.loads(path.read_text())))
    for c, d in done:
        why = str(d["summary"].get("reason") or "")
        stopped = why.startswith("stop_request in step 'return")     # --no-return's stop
        if not (d["summary"].get("exit_status") == "success" or stopped) or not d["at"]:
            print(f"band: {c['name']}: {d['summary'].get('exit_status')} "
                  f"({d['summary'].get('reason')})", file=sys.stderr)
    table = []
    for c, d in done:
        j = d.get("joint") or {}
        # servo error only where AP/ML are in displacement control (BSJ; FC holds zero load)
        lat = (d.get("lateral") or {}) if c["setup"] == "bsj" else {}
        for key, v in d["at"].items():
            steep = d.get("rotation_steepens_at_n")
            table.append({
                "case": c["name"], "setup": c["setup"],
                "joint_friction": j.get("joint_friction", ""),
                "joint_height_mm": "" if not j else round(j["joint_height_mm"], 3),
                "force_kn": float(key[:-2]),
                "axial_subsidence_mm": round(v["subsidence_mm"], 5),
                "rotation_deg": round(v["rotation_deg"], 5),
                "rotation_steepens_at_kn": "" if steep is None else steep / 1e3,
                "sph_steps": d["summary"].get("sph_steps"),
                "resolves": d["summary"].get("resolves"),
                "max_servo_error_ap_um": _r(lat.get("max_servo_error_AP_um")),
                "max_servo_error_ml_um": _r(lat.get("max_servo_error_ML_um")),
                "max_load_fx_n": _r(lat.get("max_load_Fx_n")),
                "max_load_fy_n": _r(lat.get("max_load_Fy_n")),
                "sph_wall_s": round(float(d.get("sph_wall_s", 0.0)), 1)})
    name = f"bsj_friction_band_sph_{res}"
    if not table:
        print("band: no case reached 1 kN: no table", file=sys.stderr)
        return 1
    out = write_rows(folder / f"{name}.csv",
                     f".venv/bin/python benchmarks/bsj_friction_band.py sph --resolution {res} "
                     f"(CF-Issa, 22.4 mm, sph_study.py --no-return at speed-up 10, to the peak "
                     f"hold; cage pose relative to the reference after the pre-load, rotation "
                     f"positive into the 20 PCF foam; servo error = encoder pose - setpoint of "
                     f"the axes held in displacement control; held = the rig's other five "
                     f"axes held exactly; assembled by {sph_study.code_version()}, each "
                     f"run's code in its JSON)", table)
    png = (folder if args.out_dir else ROOT / "docs") / f"{name}.png"
    figure(done, png, res)
    print(out, png)
    return 0


def _r(v):
    return "" if v is None else round(float(v), 3)


def figure(done, png: Path, res: int) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0), constrained_layout=True)
    mus = [c for c, _ in done if c["name"].endswith("_implant")]
    hs = [c for c, _ in done if "_h" in c["name"]]
    reds = dict(zip((c["name"] for c in mus),
                    plt.cm.Reds(np.linspace(0.45, 0.95, max(len(mus), 1)))))
    blues = dict(zip((c["name"] for c in hs),
                     plt.cm.Blues(np.linspace(0.55, 0.95, max(len(hs), 1)))))
    for c, d in done:
        cu = d["curve"]
        f = np.asarray(cu["fz_n"]) / 1e3
        j = d.get("joint") or {}
        if c["setup"] == "fc":
            style = dict(color="k", ls="--", label="FC")
        elif c["setup"] == "bsj_held":
            style = dict(color="tab:green", ls=":", lw=2.0,
                         label=f"BSJ mu_j {j['joint_friction']:.2f}, 10 mm, rig axes held exactly")
        elif c["name"] in reds:
            style = dict(color=reds[c["name"]],
                         label=f"BSJ mu_j {j['joint_friction']:.2f}, joint 10 mm (implant)")
        else:
            style = dict(color=blues[c["name"]], label=f"BSJ mu_j {j['joint_friction']:.2f}, "
                                                       f"joint {j['joint_height_mm']:g} mm")
        style.setdefault("lw", 1.4)
        axes[0].plot(f, cu["subsidence_mm"], **style)
        axes[1].plot(f, cu["rotation_deg"], **style)
    _axes(axes)
    fig.suptitle(f"FC vs BSJ over joint friction and joint height (SPH specimen, {res} particles "
                 "per edge, CF-Issa, 22.4 mm; joint height above the cage bottom)", fontsize=10)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: comma-separated numbers") from None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("specimen", nargs="?", default=DEFAULT)
    ap.add_argument("--resolution", type=int, default=None, help="sph: particles per edge (8)")
    ap.add_argument("--frictions", type=_floats, default=None,
                    help="sph: joint frictions at the implant (0.05,0.08,0.10,0.15)")
    ap.add_argument("--heights-mm", type=_floats, default=None,
                    help="sph: joint heights above the cage bottom at mu_j 0.08 (38,127; '' none)")
    ap.add_argument("--held", action="store_true", help="sph: add the exactly held load path")
    ap.add_argument("--reuse", action="store_true", help="sph: take a case's JSON when there")
    ap.add_argument("--peak-n", type=float, default=None, help="sph: peak force (N, 4000)")
    ap.add_argument("--out-dir", default=None, help="sph: CSV, figure and runs here")
    ap.add_argument("--opt", action="append", default=[], metavar="FIELD=VALUE",
                    help="sph: an SphOptions field for every case (sph_study.py --opt)")
    a = ap.parse_args(argv)
    sph_only = {"--resolution": a.resolution, "--frictions": a.frictions,
                "--heights-mm": a.heights_mm, "--held": a.held or None,
                "--reuse": a.reuse or None, "--peak-n": a.peak_n, "--out-dir": a.out_dir,
                "--opt": a.opt or None}
    if a.specimen != "sph":
        given = [k for k, v in sph_only.items() if v is not None]
        if given:
            ap.error(f"{', '.join(given)}: only with the sph specimen, not {a.specimen}")
        return reduced(a.specimen)
    a.resolution = 8 if a.resolution is None else a.resolution
    a.frictions = FRICTIONS if a.frictions is None else a.frictions
    a.heights_mm = HEIGHTS_MM if a.heights_mm is None else a.heights_mm
    a.peak_n = 4000.0 if a.peak_n is None else a.peak_n
    try:
        check_options(SphOptions(resolution=a.resolution))
    except SpecimenError as exc:
        ap.error(str(exc))
    for mu in a.frictions:
        if not 0.0 <= mu <= 1.0:
            ap.error(f"--frictions {mu:g}: joint friction in [0, 1]")
    for h in a.heights_mm:
        if not h > 0.0:
            ap.error(f"--heights-mm {h:g}: a height > 0 mm above the cage bottom")
    return sph_band(a)


if __name__ == "__main__":
    sys.exit(main())
