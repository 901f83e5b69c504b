"""How the SPH rig run's cost grows with resolution, and what the whole SOP costs at 32
and 64 per edge: a fit of the study's rows and the 32-per-edge cost run.

    .venv/bin/python benchmarks/sph_cost_fit.py [--out benchmarks/results/sph_cost_fit.json]
        [--pair BASE.json VARIANT.json ...]

Reads the FC and BSJ study rows (benchmarks/results/sph_{fc,bsj}_<N>*.json, SOP to the
peak hold, `ROWS`), fits power laws in the particles per edge N to their SPH steps,
re-solves and steps per re-solve (least squares in log-log), and takes from the
32-per-edge cost run (sph_cost_fc_32.jsonl, benchmarks/sph_cost.py, stopped after its
first re-solves) the steps per re-solve and seconds per step there; the toe (the
load below 100 N, where that run got to) is compared with the rows' by the re-solves
they took to reach 50 N. The whole-SOP estimate = steps to the peak (fit) x the whole SOP's share over
the peak's (`WHOLE_OVER_PEAK`, FC 8 and FC 12 measured) x seconds per step: on one
thread from the 32 run (this shared machine's load as it was), on two from the quiet
benchmark's 1-to-2-thread ratio (bench_sph_ab_s7_final.json, main's code: 0.182 M and
0.272 M particle-steps/s at 32^3), at 64 per edge x 8 particles a step.
With `--pair`: sph_study.py runs of one set-up and resolution, main's options against a
variant's (e.g. a settle option); the estimates are given again with the whole SOP's
steps times the variant's step ratio of the pair with the most particles (the ratio
grows with resolution where the variant acts on the toe's share; each pair's ratio is
listed).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

RES = Path(__file__).parent / "results"

#: The rows fitted: (set-up, particles per edge) -> result file (to the peak hold).
ROWS = {("fc", 8): "sph_band_8/fc.json", ("fc", 12): "sph_fc_12.json",
        ("fc", 16): "sph_fc_16_s5.json", ("fc", 20): "sph_fc_20_s6.json",
        ("bsj", 8): "sph_band_8/bsj_mu0.08_implant.json", ("bsj", 12): "sph_bsj_12.json",
        ("bsj", 16): "sph_bsj_16_s5.json", ("bsj", 20): "sph_bsj_20_s7.json"}

#: Whole SOP (ramp, peak hold, SOP 13's return) over the steps to the peak hold,
#: measured at FC 8 (15.4 k / 10.7 k) and FC 12 (25.2 k / 17.8 k).
WHOLE_OVER_PEAK = (1.415, 1.44)

#: Quiet 32^3 benchmark, main's code (bench_sph_ab_s7_final.json): particle-steps/s.
BENCH_1, BENCH_2 = 181_732.0, 271_951.0

TOE_N = 100.0       # the toe: axial load below this (N)
TEN_MINUTES_S = 600.0


def powerlaw(n, y):
    """y = a N^p by least squares in log-log: (a, p)."""
    p, loga = np.polyfit(np.log(n), np.log(y), 1)
    return float(np.exp(loga)), float(p)


def row(path: Path) -> dict:
    d = json.loads(path.read_text())
    s = d["summary"]
    fz = np.maximum.accumulate(np.asarray(d["resolve_fz_n"]))
    steps = np.asarray(d["resolve_steps"])
    toe = fz < TOE_N
    return {"file": str(path.relative_to(RES)), "code": d.get("code"),
            "particles": s["particles"], "sph_steps": s["sph_steps"], "resolves": s["resolves"],
            "steps_per_resolve_median": float(np.median(steps)),
            "hold_share": (float(np.sum(d["resolve_settle_steps"]) / np.sum(steps))
                           if d.get("resolve_settle_steps") else None),
            "toe_resolves": int(toe.sum()), "toe_steps": int(steps[toe].sum()),
            "resolves_to_50n": int(np.argmax(fz >= 50.0)) + 1,
            "sph_s_per_step": d["sph_wall_s"] / s["sph_steps"],
            "us_per_particle_step": 1e6 * d["sph_wall_s"] / s["sph_steps"] / s["particles"]}


def cost_run(path: Path) -> dict | None:
    if not path.exists():
        return None
    rows = [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]
    if len(rows) < 3:
        return None
    later = rows[1:]            # the first holds the set-up and the approach to contact
    steps = np.array([r["steps"] for r in later])
    wall = np.array([r["sph_wall_s"] for r in later])
    return {"resolves": len(rows), "sph_steps": rows[-1]["sph_steps"],
            "fz_reached_n": max(r["fz_n"] for r in rows),
            "elapsed_s": rows[-1]["t_s"],
            "first_resolve": {k: rows[0][k] for k in ("steps", "windows", "sph_wall_s", "fz_n")},
            "steps_per_resolve_median": float(np.median(steps)),
            "windows_median": float(np.median([r["windows"] for r in later])),
            "hold_share": float(np.sum([r["settle_steps"] for r in later]) / steps.sum()),
            "s_per_step_median": float(np.median(wall / steps)),
            "s_per_step_range": [float(np.min(wall / steps)), float(np.max(wall / steps))],
            "load_1min_range": [min(r["load1"] for r in rows), max(r["load1"] for r in rows)],
            "resolves_to_50n": next((r["k"] for r in rows if r["fz_n"] >= 50.0), None),
            "toe_n_per_resolve": float((rows[-1]["fz_n"] - rows[0]["fz_n"]) / (len(rows) - 1))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(RES / "sph_cost_fit.json"))
    ap.add_argument("--pair", nargs=2, action="append", default=[], metavar=("BASE", "VARIANT"),
                    help="sph_study.py JSON of main's options and of a variant, same run")
    a = ap.parse_args(argv)
    pairs = []
    for fb, fv in a.pair:
        b, v = (json.loads(Path(f).read_text()) for f in (fb, fv))
        if b["summary"]["particles"] != v["summary"]["particles"]:
            ap.error(f"--pair {fb} {fv}: different particle counts")
        pairs.append({"base": fb, "variant": fv, "particles": b["summary"]["particles"],
                      "steps": [b["summary"]["sph_steps"], v["summary"]["sph_steps"]],
                      "resolves": [b["summary"]["resolves"], v["summary"]["resolves"]],
                      "steps_ratio": v["summary"]["sph_steps"] / b["summary"]["sph_steps"]})
    rows = {f"{k[0]} {k[1]}": row(RES / f) for k, f in ROWS.items() if (RES / f).exists()}
    fits = {}
    for setup in ("fc", "bsj"):
        ns = np.array([k[1] for k in ROWS if k[0] == setup and f"{setup} {k[1]}" in rows], float)
        rr = [rows[f"{setup} {int(n)}"] for n in ns]
        fits[setup] = {q: dict(zip(("a", "p"), powerlaw(ns, [r[q] for r in rr])))
                       for q in ("sph_steps", "resolves", "steps_per_resolve_median", "toe_resolves")}
    c32 = cost_run(RES / "sph_cost_fc_32.jsonl")
    f = fits["fc"]["sph_steps"]
    est = {}
    for n in (32, 64):
        peak = f["a"] * n ** f["p"]
        whole = [peak * w for w in WHOLE_OVER_PEAK]
        # one thread: the 32 run's own seconds a step (loaded as it was), x 8 at 64;
        # two threads: that over the quiet benchmark's 2-thread gain
        s1 = (c32["s_per_step_median"] if c32 else 1.27 * 32 ** 3 / BENCH_1) * (n / 32) ** 3
        s2 = s1 * BENCH_1 / BENCH_2
        s1q = 1.27 * n ** 3 / BENCH_1          # quiet: the rig step 1.27x the benchmark's
        s2q = 1.27 * n ** 3 / BENCH_2
        est[str(n)] = {"steps_to_peak": peak, "steps_whole_sop": whole,
                       "resolves_to_peak": fits["fc"]["resolves"]["a"] * n ** fits["fc"]["resolves"]["p"],
                       "s_per_step": {"1_thread_as_loaded": s1, "2_threads_as_loaded": s2,
                                      "1_thread_quiet": s1q, "2_threads_quiet": s2q},
                       "whole_sop_h": {k: [w * v / 3600.0 for w in whole] for k, v in
                                       (("1_thread_as_loaded", s1), ("2_threads_as_loaded", s2),
                                        ("1_thread_quiet", s1q), ("2_threads_quiet", s2q))},
                       "factor_over_10_min_2_threads_quiet": [w * s2q / TEN_MINUTES_S for w in whole]}
        if pairs:
            r = max(pairs, key=lambda q: q["particles"])["steps_ratio"]
            est[str(n)]["with_variant"] = {
                "steps_ratio": r, "steps_whole_sop": [w * r for w in whole],
                "whole_sop_h_2_threads_quiet": [w * r * s2q / 3600.0 for w in whole],
                "factor_over_10_min_2_threads_quiet": [w * r * s2q / TEN_MINUTES_S for w in whole]}
    res = {"rows": rows, "fits": fits, "cost_run_32": c32, "estimate": est, "pairs": pairs,
           "assumptions": {"whole_over_peak": WHOLE_OVER_PEAK, "bench_particle_steps_per_s":
                           {"1_thread": BENCH_1, "2_threads": BENCH_2},
                           "rig_step_over_benchmark": 1.27,
                           "step_cost": "linear in particles (pair passes, ghosts, lists)"}}
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(json.dumps({"fits": fits, "cost_run_32": c32, "estimate": est, "pairs": pairs}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
