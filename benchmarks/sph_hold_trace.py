"""What a re-solve's hold does window by window, and where the settle test stops it.

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/sph_hold_trace.py [--resolution 8]
        [--settle-damping-ratio 0.2] [--windows 8] [--tag NAME]

The rig's SPH specimen (FC weld, CF-Issa, 22.4 mm) pressed by re-solves to 20, 60, ...
460 um and then tilted 2, 4, 6 mrad at 460 um, each hold run for `--windows` half-transit
windows whatever the settle test says (settle tolerance set to nothing), so the last
window's mean wrench is the reference the earlier windows are compared with. Per window:
the mean wrench (N, N.m), the foam's linear and angular momentum (kg m/s, about the cage's
bottom-face centre, kg m^2/s) at the window's start and end, the kinetic energy (J). Per
hold: the window where the default settle test (two successive window means within 1 %
of the load, KE/IE below 0.05) would have stopped, and that window's axial force error
against the reference (% of the load scale, max(|Fz|, 50 N)), and the same for the
default test with a momentum condition added (`momentum_stop`). Writes
benchmarks/results/sph_hold_trace_<N>[_<tag>].json; `--rescore TRACE.json` scores the
stop rules again on a written trace without running the SPH.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from solver.sph.specimen import LEVER_M, SphFoam, SphOptions

OUT = Path(__file__).parent / "results"
DEPTHS_UM = (20, 60, 100, 140, 180, 220, 260, 300, 340, 400, 460)
TILTS_RAD = (0.002, 0.004, 0.006)


def window_test(ws: list[dict], k: int) -> bool:
    """SphOptions' default settle test at window k (0-based, k >= 1): the window means of
    k - 1 and k within 1 % of the load (moments over the lever), KE/IE below 0.05."""
    d = SphOptions()
    w, prev = np.asarray(ws[k]["w"]), np.asarray(ws[k - 1]["w"])
    tol = d.settle_tolerance * max(abs(w[2]), d.jump_floor_n)
    loaded = abs(w[2]) > d.jump_floor_n
    return bool(np.all(np.abs(w[:3] - prev[:3]) <= tol) and np.all(np.abs(w[3:] - prev[3:]) <= tol * LEVER_M)
                and (ws[k]["ke_ratio"] <= d.ke_ratio_max or not loaded))


def default_stop(ws: list[dict]) -> int:
    """1-based window where the default settle test ends the hold (0: none)."""
    return next((k + 1 for k in range(1, len(ws)) if window_test(ws, k)), 0)


def momentum_stop(ws: list[dict], omega: float, share: float) -> int:
    """1-based window where the default test AND a momentum condition would stop the
    hold (0: none): omega |P_z| + |dP_z| / T within `share` of the load scale, P_z the
    foam's axial momentum at the window's ends (the larger), dP_z its change over the
    window of length T. The column mode's force error and the foam's momentum are in
    quadrature, so the pair is small only when the oscillation is, not at its turning
    point where the window-to-window change vanishes."""
    d = SphOptions()
    for k in range(1, len(ws)):
        if not window_test(ws, k):
            continue
        w = ws[k]
        p0, p1 = w["P0"][2], w["P1"][2]
        est = omega * max(abs(p0), abs(p1)) + abs(p1 - p0) / w["duration_s"]
        if est <= share * max(abs(w["w"][2]), d.jump_floor_n):
            return k + 1
    return 0


def aitken(ws: list[dict], k: int) -> np.ndarray:
    """Aitken's limit of the window means k-2, k-1, k (0-based): w_k - d_k^2 / (d_k - d_k-1),
    per wrench component (a component whose changes do not shrink keeps w_k)."""
    w = np.array([ws[i]["w"] for i in (k - 2, k - 1, k)])
    d1, d2 = w[1] - w[0], w[2] - w[1]
    den = d2 - d1
    ok = np.abs(den) > 1e-12 * (np.abs(w[2]) + 1.0)
    return np.where(ok, w[2] - d2 * d2 / np.where(ok, den, 1.0), w[2])


def mode_fit(ws: list[dict], k: int, omega: float, decay: float) -> np.ndarray:
    """The equilibrium wrench from the window means k-2, k-1, k (0-based): each fitted
    exactly by w_inf + a c(t) + b s(t), c and s the window means of the column mode's
    ring-down exp(-decay t) cos / sin(omega t) (mass-proportional damping: every mode
    decays at half the damping rate)."""
    rows, t = [], 0.0
    for i in range(k + 1):
        T = ws[i]["duration_s"]
        tt = np.linspace(t, t + T, 65)
        e = np.exp(-decay * tt)
        rows.append([1.0, float(np.mean(e * np.cos(omega * tt))), float(np.mean(e * np.sin(omega * tt)))])
        t += T
    A = np.array(rows[k - 2:k + 1])
    W = np.array([ws[i]["w"] for i in (k - 2, k - 1, k)])
    try:
        return np.linalg.solve(A, W)[0]
    except np.linalg.LinAlgError:
        return W[-1]


def extrapolated_stop(ws: list[dict], limit, first: int) -> tuple[int, np.ndarray | None]:
    """1-based window where the default test's tolerance, applied to two successive
    extrapolated limits `limit(ws, k)` (windows from `first`, 0-based, on), ends the hold,
    and that limit (0, None: none)."""
    d = SphOptions()
    prev = None
    for k in range(first + 2, len(ws)):
        w = limit(ws, k)
        tol = d.settle_tolerance * max(abs(w[2]), d.jump_floor_n)
        if prev is not None and np.all(np.abs(w[:3] - prev[:3]) <= tol) and \
                np.all(np.abs(w[3:] - prev[3:]) <= tol * LEVER_M):
            return k + 1, w
        prev = w
    return 0, None


def stop_rules(res: dict, shares=(0.03, 0.05)) -> dict:
    """The default test against it with the momentum condition at `shares`, and the
    default tolerance on two successive extrapolated limits (Aitken's, and the column
    mode's ring-down fitted to three windows, from the first or the second window),
    scored on the trace's holds (the first left out; a stop at the last window, the
    reference, does not count): holds scored, median stop window, median and max
    |Fz error| (%, of max(|Fz|, 50 N) against the last window)."""
    out = {}
    rules = [("default", default_stop)] + \
        [(f"momentum {s:g}", lambda ws, s=s: momentum_stop(ws, res["column_mode_rad_s"], s))
         for s in shares]
    omega = res["column_mode_rad_s"]
    decay = 0.5 * res["hold_damping_per_s"]
    omega_d = math.sqrt(max(omega * omega - decay * decay, 0.0))
    extrapolated = [("aitken", lambda ws, k: aitken(ws, k), 0),
                    ("column-mode fit from window 1", lambda ws, k: mode_fit(ws, k, omega_d, decay), 0),
                    ("column-mode fit from window 2", lambda ws, k: mode_fit(ws, k, omega_d, decay), 1)]
    for name, rule in rules:
        ks, errs = [], []
        for h in res["holds"][1:]:
            k = rule(h["windows"])
            if 0 < k < len(h["windows"]):
                ks.append(k)
                errs.append(abs(h["fz_error_pct_by_window"][k - 1]))
        out[name] = {"holds": len(ks), "stop_window_median": float(np.median(ks)) if ks else None,
                     "abs_fz_error_pct_median": float(np.median(errs)) if errs else None,
                     "abs_fz_error_pct_max": float(np.max(errs)) if errs else None}
    for name, limit, first in extrapolated:
        ks, errs = [], []
        for h in res["holds"][1:]:
            ws = h["windows"]
            k, w = extrapolated_stop(ws, limit, first)
            if 0 < k < len(ws):
                ks.append(k)
                ref = h["fz_reference_n"]
                errs.append(100.0 * abs(w[2] - ref) / max(abs(ref), SphOptions().jump_floor_n))
        out[name] = {"holds": len(ks), "stop_window_median": float(np.median(ks)) if ks else None,
                     "abs_fz_error_pct_median": float(np.median(errs)) if errs else None,
                     "abs_fz_error_pct_max": float(np.max(errs)) if errs else None}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", type=int, default=8)
    ap.add_argument("--settle-damping-ratio", type=float, default=SphOptions().settle_damping_ratio)
    ap.add_argument("--windows", type=int, default=8)
    ap.add_argument("--tag", default="")
    ap.add_argument("--rescore", default=None, metavar="TRACE.json",
                    help="only score the stop rules on a trace this script wrote (no SPH)")
    a = ap.parse_args(argv)
    if a.rescore:
        path = Path(a.rescore)
        res = json.loads(path.read_text())
        res["summary"]["stop_rules"] = stop_rules(res)
        path.write_text(json.dumps(res, indent=1))
        print(json.dumps(res["summary"]["stop_rules"], indent=1))
        return 0
    if a.windows < 3:
        ap.error(f"--windows {a.windows}: at least 3 (the last is the reference)")
    log: list[dict] = []
    window_mean = SphFoam._window_mean

    def traced(self, duration):
        sim, c = self.sim, self.body.position

        def momenta():
            p = sim.p
            return ((p.mass[:, None] * p.v).sum(0).tolist(),
                    (p.mass[:, None] * np.cross(p.x - c, p.v)).sum(0).tolist())
        P0, L0 = momenta()
        t0 = sim.t
        w, ke = window_mean(self, duration)
        P1, L1 = momenta()
        log.append({"resolve": len(self.records), "duration_s": sim.t - t0, "w": w.tolist(),
                    "P0": P0, "P1": P1, "L0": L0, "L1": L1, "ke_ratio": ke,
                    "kinetic_j": sim.kinetic_j})
        return w, ke
    SphFoam._window_mean = traced
    o = SphOptions(resolution=a.resolution, settle_tolerance=1e-12, settle_max_windows=a.windows,
                   settle_damping_ratio=a.settle_damping_ratio)
    foam = SphFoam("CF-Issa", o)
    block = foam.initial_state()
    poses = [[0.0, 0.0, -d * 1e-6, 0.0, 0.0, 0.0] for d in DEPTHS_UM] + \
        [[0.0, 0.0, -DEPTHS_UM[-1] * 1e-6, 0.0, r, 0.0] for r in TILTS_RAD]
    t = time.perf_counter()
    for q in poses:
        foam.resolve(block, np.array(q))
    SphFoam._window_mean = window_mean
    holds = []
    for r in range(len(poses)):
        ws = [e for e in log if e["resolve"] == r]
        W = np.array([e["w"] for e in ws])
        scale = max(abs(W[-1, 2]), SphOptions().jump_floor_n)
        err = 100.0 * (W[:, 2] - W[-1, 2]) / scale
        k = default_stop(ws)
        holds.append({"pose": poses[r], "fz_reference_n": float(W[-1, 2]),
                      "fz_error_pct_by_window": err.tolist(),
                      "default_test_stops_at_window": k,
                      "fz_error_pct_there": float(err[k - 1]) if k else None,
                      "windows": ws})
    stops = [h["default_test_stops_at_window"] for h in holds[1:] if h["default_test_stops_at_window"]]
    errs = [abs(h["fz_error_pct_there"]) for h in holds[1:] if h["fz_error_pct_there"] is not None]
    E = np.abs(np.array([h["fz_error_pct_by_window"] for h in holds[1:]]))
    res = {"command": "benchmarks/sph_hold_trace.py " + " ".join(argv or []),
           "resolution": a.resolution, "settle_damping_ratio": a.settle_damping_ratio,
           "transit_s": foam.transit_s, "window_s": o.settle_window_transits * foam.transit_s,
           "hold_damping_per_s": foam.hold_damping_per_s,
           "column_mode_rad_s": math.pi * foam.wave_speed / (2.0 * o.edge_m),
           "summary": {"holds": len(holds) - 1, "note": "the first hold (the approach) left out",
                       "median_abs_fz_error_pct_by_window": np.median(E, 0).tolist(),
                       "max_abs_fz_error_pct_by_window": E.max(0).tolist(),
                       "default_stop_window_median": float(np.median(stops)) if stops else None,
                       "default_stop_abs_error_pct_median": float(np.median(errs)) if errs else None,
                       "default_stop_abs_error_pct_max": float(np.max(errs)) if errs else None},
           "holds": holds, "wall_s": time.perf_counter() - t, "load_1min": os.getloadavg()[0]}
    res["summary"]["stop_rules"] = stop_rules(res)
    name = f"sph_hold_trace_{a.resolution}" + (f"_{a.tag}" if a.tag else "") + ".json"
    (OUT / name).write_text(json.dumps(res, indent=1))
    print(json.dumps(res["summary"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
