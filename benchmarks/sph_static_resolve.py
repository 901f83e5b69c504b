"""A static (Newton-Krylov) re-solve of the SPH specimen against the explicit one.

For each resolution: the FC specimen's cage pressed (explicit re-solves, the default
settle test) to a committed pose and held 8 more half-transit windows; then one
re-solve increment from there, solved (a) explicitly (the rig's `_equilibrate`, the
default settle test, then 8 more windows: the reference), (b) by Newton-Krylov on
the static residual (solver/sph/static.py), without and with the pair-stiffness
preconditioner. Two states: "elastic" (committed at 60 um, to 90 um) and "plastic"
(committed at `--plastic-um`, reached by 60 um explicit re-solves, and 30 um on).
Also the cost of a residual evaluation against an explicit step (interleaved,
medians) and |r| at the committed state (the explicit hold's equilibrium).

    PYTHONPATH=. NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/sph_static_resolve.py \
        --resolutions 6,8,12 --out benchmarks/results/sph_static_resolve.json
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

from solver.factory import make
from solver.fixtures import FixtureCoupling
from solver.sph.static import StaticResidual, hold_windows, newton_krylov

HOLD_WINDOWS = 8


def pose_z(z_m: float) -> np.ndarray:
    return np.array([0.0, 0.0, z_m, 0.0, 0.0, 0.0])


def committed(n: int, depths_um) -> object:
    """The FC foam at n per edge pressed by explicit re-solves through `depths_um`
    (um, the default settle test each), then held HOLD_WINDOWS more windows."""
    foam = make("sph", "CF-Issa", FixtureCoupling("fc"), resolution=n).foam
    with foam.sim.threads():
        for d in depths_um:
            foam._equilibrate(pose_z(-d * 1e-6))
        hold_windows(foam, HOLD_WINDOWS)
    return foam


def explicit(foam, target) -> dict:
    f = copy.deepcopy(foam)
    s0, t0 = f.sim.steps, time.perf_counter()
    with f.sim.threads():
        w, windows, ke = f._equilibrate(target)
        steps = f.sim.steps - s0
        wall = time.perf_counter() - t0
        more = hold_windows(f, HOLD_WINDOWS)
        ref = more[-1]
    return {"default_steps": steps, "default_windows": windows, "default_wall_s": wall,
            "default_wrench_n_nm": w.tolist(), "reference_wrench_n_nm": ref.tolist(),
            "reference_window_fz_n": more[:, 2].tolist(),
            "reference_steps": f.sim.steps - s0}


def static(foam, target, precondition: bool, rtol: float, friction: str, shift: float) -> dict:
    f = copy.deepcopy(foam)
    p_before = f.sim.p.state.copy()
    with f.sim.threads():
        res = StaticResidual(f.sim, f.body, target, friction=friction)
        out = newton_krylov(res, precondition=precondition, rtol=rtol, shift=shift,
                            max_newton=30)
        # rows whose material state the converged increment changed (plastic flow)
        st = res.last["state"]
    plastic_rows = int(np.any(np.abs(st - f.sim.p.state) > 0.0, axis=1).sum()) if \
        p_before.shape == st.shape else -1
    return {"precondition": precondition, "rtol": rtol, "friction": friction, "shift": shift,
            "converged": out.converged, "newton": out.newton, "krylov": out.krylov,
            "evaluations": out.evaluations, "residual_n": out.residual_n,
            "wrench_n_nm": out.wrench.tolist(), "wall_s": out.wall_s, "factor_s": out.factor_s,
            "eval_s_mean": res.eval_s / max(res.evaluations, 1), "plastic_rows": plastic_rows,
            "max_u_m": float(np.abs(out.u).max()), "history": out.history}


def cost(foam, target, reps: int = 5, k: int = 10) -> dict:
    """Seconds a residual evaluation and an explicit (hold) step take, interleaved."""
    fe = copy.deepcopy(foam)
    fs = copy.deepcopy(foam)
    ev, st = [], []
    with fs.sim.threads():
        res = StaticResidual(fs.sim, fs.body, target)
        u = np.zeros((res.n, 3))
        u[:, 2] = 1e-7
        res(u)
        with fe.sim.threads():
            fe.sim.step()
            for _ in range(reps):
                t0 = time.perf_counter()
                for _ in range(k):
                    res(u)
                ev.append((time.perf_counter() - t0) / k)
                t0 = time.perf_counter()
                for _ in range(k):
                    fe.sim.step()
                st.append((time.perf_counter() - t0) / k)
    e, s = statistics.median(ev), statistics.median(st)
    return {"evaluation_s": e, "step_s": s, "evaluation_over_step": e / s,
            "evaluation_s_all": ev, "step_s_all": st}


def residual_at_commit(foam) -> dict:
    f = copy.deepcopy(foam)
    pose = np.concatenate([f.body.position, [0.0, 0.0, 0.0]])
    with f.sim.threads():
        res = StaticResidual(f.sim, f.body, pose)
        r, sc = res.evaluate(np.zeros((res.n, 3)))
    fz = float(sc["contact"][2])
    return {"residual_l2_n": float(np.linalg.norm(r)), "residual_max_n": float(np.abs(r).max()),
            "cage_fz_n": fz, "residual_over_fz": float(np.linalg.norm(r)) / abs(fz)}


def case(foam, target, label: str, args, log) -> dict:
    out = {"state": label, "target_z_m": float(target[2]),
           "from_z_m": float(foam.body.position[2]), "committed": residual_at_commit(foam),
           "explicit": explicit(foam, target), "static": []}
    log(f"  {label}: explicit {out['explicit']['default_steps']} steps, Fz "
        f"{out['explicit']['default_wrench_n_nm'][2]:.2f} N, reference "
        f"{out['explicit']['reference_wrench_n_nm'][2]:.2f} N; |r| at commit "
        f"{out['committed']['residual_l2_n']:.3g} N of {out['committed']['cage_fz_n']:.1f}")
    n = foam.options.resolution
    for pc in (False, True):
        if pc and n > args.max_precondition:
            continue
        if not pc and n > args.max_plain:
            continue
        for rtol in args.rtols:
            s = static(foam, target, pc, rtol, args.friction, args.shift)
            out["static"].append(s)
            log(f"    static pc={pc} rtol={rtol:g}: {'ok' if s['converged'] else 'NOT converged'} "
                f"newton {s['newton']} krylov {s['krylov']} evals {s['evaluations']} Fz "
                f"{s['wrench_n_nm'][2]:.2f} N, {s['wall_s']:.1f} s (factor {s['factor_s']:.1f} s), "
                f"plastic rows {s['plastic_rows']}")
    return out


#: The explicit route's figures the projection is set against (README, "Specimens in
#: the rig"): re-solves over FC's whole SOP (to the peak x 1.415), a step's wall time on
#: two quiet threads (s), and the whole SOP's explicit steps (settle-window cap 8).
EXPLICIT = {32: {"resolves": 216 * 1.415, "step_s": 0.15, "sop_steps": (62e3, 82e3)},
            64: {"resolves": 273 * 1.415, "step_s": 1.2, "sop_steps": (145e3, 190e3)}}
BUDGET_S = 600.0


def project(doc: dict) -> dict:
    """Fit evaluations per re-solve ~ a N^b over the resolutions (per state,
    preconditioner and tolerance; converged solves only) and project the FC whole SOP
    at 32 and 64 per edge: evaluations x (evaluation / step) x the explicit step's time,
    over the explicit route's re-solve count."""
    ratio = statistics.median(r["cost"]["evaluation_over_step"] for r in doc["rows"])
    groups = {}
    for row in doc["rows"]:
        for c in row["cases"]:
            for s in c["static"]:
                key = (c["state"], s["precondition"], s["rtol"])
                groups.setdefault(key, []).append((row["resolution"], s["evaluations"],
                                                   s["converged"]))
    out = {"evaluation_over_step_median": ratio, "budget_s": BUDGET_S, "fits": []}
    for (state, pc, rtol), pts in sorted(groups.items()):
        ok = [(n, e) for n, e, c in pts if c]
        fit = {"state": state, "precondition": pc, "rtol": rtol,
               "points_n_evals": [[n, e, c] for n, e, c in pts]}
        if len(ok) >= 2:
            b, loga = np.polyfit(np.log([n for n, _ in ok]), np.log([e for _, e in ok]), 1)
            fit["exponent"] = float(b)
            for n, ex in EXPLICIT.items():
                evals = float(np.exp(loga) * n ** b)
                wall = ex["resolves"] * evals * ratio * ex["step_s"]
                fit[f"evals_per_resolve_{n}"] = evals
                fit[f"sop_wall_s_{n}"] = wall
                fit[f"sop_over_budget_{n}"] = wall / BUDGET_S
                fit[f"sop_step_equivalents_{n}"] = ex["resolves"] * evals * ratio
        out["fits"].append(fit)
    for n, ex in EXPLICIT.items():
        out[f"explicit_sop_steps_{n}"] = list(ex["sop_steps"])
        out[f"explicit_sop_wall_s_{n}"] = [s * ex["step_s"] for s in ex["sop_steps"]]
        out[f"budget_step_equivalents_per_resolve_{n}"] = BUDGET_S / ex["step_s"] / ex["resolves"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolutions", default="6,8,12")
    ap.add_argument("--plastic-um", type=float, default=240.0,
                    help="committed depth (um) of the plastic state")
    ap.add_argument("--rtols", default="5e-3,1e-3,1e-4",
                    help="Newton tolerances, |r|_2 over the cage's |F|")
    ap.add_argument("--shift", type=float, default=0.1,
                    help="pseudo-transient shift (newton_krylov's `shift`)")
    ap.add_argument("--friction", default="none", choices=("none", "stick"))
    ap.add_argument("--max-precondition", type=int, default=16,
                    help="largest resolution given the splu preconditioner")
    ap.add_argument("--max-plain", type=int, default=16,
                    help="largest resolution solved without it")
    ap.add_argument("--states", default="elastic,plastic")
    ap.add_argument("--out", default="benchmarks/results/sph_static_resolve.json")
    ap.add_argument("--project", metavar="JSON",
                    help="only add the 32 / 64 per edge projection to this results file")
    args = ap.parse_args(argv)
    if args.project:
        with open(args.project) as fh:
            doc = json.load(fh)
        doc["projection"] = project(doc)
        with open(args.project, "w") as fh:
            json.dump(doc, fh, indent=1)
        for f in doc["projection"]["fits"]:
            print(f["state"], "pc" if f["precondition"] else "plain", f["rtol"],
                  " ".join(f"{k}={v:.3g}" for k, v in f.items() if isinstance(v, float)
                           and k != "rtol"))
        return 0
    args.rtols = [float(x) for x in args.rtols.split(",")]
    states = args.states.split(",")

    def log(msg):
        print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    doc = {"command": " ".join(["benchmarks/sph_static_resolve.py", *(argv or sys.argv[1:])]),
           "commit": commit, "numba_threads": os.environ.get("NUMBA_NUM_THREADS"),
           "load_start": os.getloadavg(), "rows": []}
    for n in (int(x) for x in args.resolutions.split(",")):
        log(f"{n} per edge")
        row = {"resolution": n, "particles": n ** 3, "cases": []}
        foam = committed(n, [60.0])
        row["cost"] = cost(foam, pose_z(-90e-6))
        log(f"  evaluation {row['cost']['evaluation_s'] * 1e3:.2f} ms, step "
            f"{row['cost']['step_s'] * 1e3:.2f} ms ({row['cost']['evaluation_over_step']:.2f}x)")
        row["transit_steps"] = float(foam.transit_s / foam.sim.dt)
        if "elastic" in states:
            row["cases"].append(case(foam, pose_z(-90e-6), "elastic", args, log))
        if "plastic" in states:
            depths = list(np.arange(120.0, args.plastic_um + 1e-9, 60.0))
            with foam.sim.threads():
                for d in depths:
                    foam._equilibrate(pose_z(-d * 1e-6))
                hold_windows(foam, HOLD_WINDOWS)
            row["cases"].append(case(foam, pose_z(-(args.plastic_um + 30.0) * 1e-6), "plastic",
                                     args, log))
        doc["rows"].append(row)
        doc["load_end"] = os.getloadavg()
        doc["projection"] = project(doc)
        with open(args.out, "w") as fh:
            json.dump(doc, fh, indent=1)
    log(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
