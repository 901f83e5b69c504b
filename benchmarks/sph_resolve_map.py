"""Where a rig-driven SPH run's re-solves and steps go, by SOP step and load band, and
what bounded the proxy's region in each band: the map for cutting steps per load path.

    .venv/bin/python benchmarks/sph_resolve_map.py [RUN.json ...]

Without arguments: the FC and BSJ runs at 8-24 per edge in benchmarks/results/ that
keep per-re-solve counts (main's options; at 8 and 12 also settle_max_windows = 3).
Bands by the re-solve's answered |Fz|: toe (< 100 N), 0.1-1, 1-2, 2-3, 3-4 kN, then the snap (the rotation-steepening re-solves: within
+-0.15 kN of `rotation_steepens_at_n`, a band of its own, taken out of the kN bands)
and the peak hold (SOP step "peak hold"). Per band: re-solves, SPH steps (move and
hold), mean settle windows, the median axial move between re-solves (um), the median
axial force change (N) and, as shares of the re-solves, which test bounded the region
(from `resolve_region_use` where the run JSON has it: how far the committed pose had
gone through the translation radius, rotation radius and force region when the tick
loop asked for the re-solve, the largest of the three the bound; otherwise inferred
from the axial pose, force and jump, which is all the older runs kept):

- `force`: the force changed by the force region's size (0.03-0.4 of max(|Fz|, 50 N),
  sized with the translation region; inferred: the axial change at least half the
  replayed region) before the move reached the translation radius;
- `radius`: the move reached the translation radius (inferred: the axial move at least
  0.8 of the radius replayed from the jumps by the same sizing rule, solver/sph/
  specimen.py `_size_region`, with the axial jump only, so an upper bound of the radius);
- `trust_max`: as `radius` with the radius at trust_max_m;
- `rotation` (recorded only): the rotation reached the rotation radius;
- `rig`: recorded, none of the three was reached (the rig asked, e.g. at a segment's
  end); inferred, neither axial test explains the move (a lateral or rotation bound);
- `jump_shrank`: the jump exceeded the tolerance (the region was halved after it).

Writes benchmarks/results/sph_resolve_map.csv (one row a run and band).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from results_csv import write_rows

RESULTS = Path(__file__).parent / "results"
DEFAULT_RUNS = ("sph_fc_8_s9main", "sph_fc_8_s9x_cap3", "sph_bsj_8_s9main", "sph_bsj_8_s9x_cap3",
                "sph_fc_12_s9main", "sph_fc_12_s9x_cap3", "sph_bsj_12_s9main",
                "sph_bsj_12_s9x_cap3", "sph_fc_16_s5", "sph_bsj_16_s5",
                "sph_fc_20_s6", "sph_bsj_20_s7", "sph_fc_24_s8", "sph_bsj_24_s8")
BANDS_KN = ((0.0, 0.1, "toe <0.1 kN"), (0.1, 1.0, "ramp 0.1-1 kN"), (1.0, 2.0, "ramp 1-2 kN"),
            (2.0, 3.0, "ramp 2-3 kN"), (3.0, 4.0, "ramp 3-4 kN"), (4.0, 1e9, "ramp >4 kN"))
SNAP_HALF_N = 150.0


def replay_regions(d: dict, fz: np.ndarray, jump: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation radius (m) and force region (N) in force during each re-solve's move,
    replayed with `_size_region`'s rule from the recorded axial jumps."""
    o = d["sph_options"]
    t, frac = o["trust_m"], o["trust_force_fraction"]
    lo = o["trust_force_fraction"] * o["trust_min_m"] / o["trust_m"]
    radius, force = np.empty(len(fz)), np.empty(len(fz))
    force_region = frac * o["jump_floor_n"]
    peak = 0.0
    for i in range(len(fz)):
        radius[i], force[i] = t, force_region
        scale = max(abs(fz[i]), o["jump_floor_n"])
        if o.get("scale_from_peak") and abs(fz[i]) < o["unload_share"] * peak:
            scale = max(scale, peak)
        err = abs(jump[i]) / scale / o["jump_tolerance"]
        f = 0.5 if err > 1.0 else (1.5 if err < 0.25 else 1.0)
        if i > 0 and o.get("adapt", True):     # the first (approach) re-solve sizes nothing
            t = min(max(t * f, o["trust_min_m"]), o["trust_max_m"])
            if o["trust_force_max_fraction"] > o["trust_force_fraction"]:
                frac = min(max(frac * f, lo), o["trust_force_max_fraction"])
        force_region = max(frac * scale, o.get("trust_force_floor_n", 0.0))
        peak = max(peak, abs(fz[i]))
    return radius, force


def band_of(fz_n: float, step: str, snap_n: float | None) -> str:
    if step == "peak hold":
        return "peak hold"
    if step not in ("ramp", "pre-load"):
        return step
    if snap_n is not None and abs(fz_n - snap_n) <= SNAP_HALF_N:
        return "snap"
    f = abs(fz_n) / 1e3
    return next(name for lo, hi, name in BANDS_KN if lo <= f < hi)


def run_map(path: Path) -> list[dict]:
    d = json.loads(path.read_text())
    steps = np.asarray(d["resolve_steps"])
    hold = np.asarray(d["resolve_settle_steps"])
    win = np.asarray(d["resolve_windows"])
    fz = np.asarray(d["resolve_fz_n"])
    jump = np.asarray(d["jump_n"])
    z = np.asarray(d["resolve_z_mm"]) * 1e-3
    plan = d["resolve_plan_step"]
    o = d["sph_options"]
    radius, region = replay_regions(d, fz, jump)
    dz = np.abs(np.diff(z, prepend=z[0]))
    dfz = np.abs(np.diff(fz, prepend=fz[0]))
    scale = np.maximum(np.abs(fz), o["jump_floor_n"])
    err = jump / scale / o["jump_tolerance"]
    snap = d.get("rotation_steepens_at_n")
    bands = [band_of(f, s, snap) for f, s in zip(fz, plan)]
    total = int(steps.sum())
    rows = []
    order = [name for *_, name in BANDS_KN] + ["snap", "peak hold"]
    for b in order + sorted(set(bands) - set(order)):
        idx = np.array([i for i, x in enumerate(bands) if x == b and i > 0 and steps[i] > 0])
        if idx.size == 0:
            continue
        if "resolve_region_use" in d:
            use = np.asarray(d["resolve_region_use"])[idx]
            top = use.argmax(1)
            reached = use.max(1) >= 0.999
            by_radius = reached & (top == 0)
            at_max = by_radius & (np.asarray(d["resolve_trust_um"])[idx] >= o["trust_max_m"] * 1e6 * 0.999)
            by_force = reached & (top == 2)
            by_rotation = reached & (top == 1)
            by_rig = ~reached
        else:
            by_radius = dz[idx] >= 0.8 * radius[idx]
            at_max = by_radius & (radius[idx] >= o["trust_max_m"] * 0.999)
            by_force = ~by_radius & (dfz[idx] >= 0.5 * region[idx])
            by_rotation = np.zeros(idx.size, bool)
            by_rig = ~(by_radius | by_force)      # not told by the axial data
        rows.append({
            "run": path.stem, "code": d.get("code", ""), "band": b, "resolves": int(idx.size),
            "sph_steps": int(steps[idx].sum()), "share_of_run_steps": round(steps[idx].sum() / total, 4),
            "move_steps": int((steps[idx] - hold[idx]).sum()), "hold_steps": int(hold[idx].sum()),
            "mean_windows": round(float(win[idx].mean()), 2),
            "median_steps_per_resolve": float(np.median(steps[idx])),
            "median_dz_um": round(float(np.median(dz[idx])) * 1e6, 2),
            "median_dfz_n": round(float(np.median(dfz[idx])), 2),
            "median_jump_over_tolerance": round(float(np.median(err[idx])), 3),
            "share_jump_below_quarter_tolerance": round(float(np.mean(err[idx] < 0.25)), 3),
            "share_bound_force": round(float(np.mean(by_force)), 3),
            "share_bound_radius": round(float(np.mean(by_radius & ~at_max)), 3),
            "share_bound_trust_max": round(float(np.mean(at_max)), 3),
            "share_bound_rotation": round(float(np.mean(by_rotation)), 3),
            "share_asked_by_rig": round(float(np.mean(by_rig)), 3),
            "bound_from": "recorded" if "resolve_region_use" in d else "inferred (axial data)",
            "share_jump_shrank": round(float(np.mean(err[idx] > 1.0)), 3)})
    return rows


def main(argv: list[str]) -> int:
    paths = [Path(p) for p in argv] or [RESULTS / f"{r}.json" for r in DEFAULT_RUNS
                                        if (RESULTS / f"{r}.json").exists()]
    rows = [r for p in paths for r in run_map(p)]
    if not rows:
        print("no run JSON with per-re-solve counts", file=sys.stderr)
        return 1
    out = write_rows(RESULTS / "sph_resolve_map.csv",
                     ".venv/bin/python benchmarks/sph_resolve_map.py " + " ".join(argv)
                     + " (steps: SPH steps; dz: um; dfz, jump: N; shares of the band's re-solves)",
                     rows)
    run = None
    for r in rows:
        if r["run"] != run:
            run = r["run"]
            print(f"\n{run} ({r['code']}; bounds {r['bound_from']})")
            print(f"  {'band':15s} {'re-solves':>9s} {'steps':>7s} {'share':>6s} {'move':>6s} "
                  f"{'win':>5s} {'dz um':>7s} {'dFz N':>7s} {'jump/tol':>8s} force/radius/max/rotation/rig/shrank")
        print(f"  {r['band']:15s} {r['resolves']:9d} {r['sph_steps']:7d} {r['share_of_run_steps']:6.1%} "
              f"{r['move_steps'] / max(r['sph_steps'], 1):6.1%} {r['mean_windows']:5.2f} "
              f"{r['median_dz_um']:7.2f} {r['median_dfz_n']:7.2f} {r['median_jump_over_tolerance']:8.3f} "
              f"{r['share_bound_force']:.2f}/{r['share_bound_radius']:.2f}/"
              f"{r['share_bound_trust_max']:.2f}/{r['share_bound_rotation']:.2f}/"
              f"{r['share_asked_by_rig']:.2f}/{r['share_jump_shrank']:.2f}")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
