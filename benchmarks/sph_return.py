"""The whole SOP on the SPH specimen, SOP 13's return included: where the SPH steps go.

    .venv/bin/python benchmarks/sph_return.py fc|bsj N [--out FILE.json]

Runs the FC or BSJ SOP (4 kN, speed-up 10) on the SPH specimen at N particles per
edge and logs every re-solve (plan step, cage pose m/rad, SPH wrench N/N.m, wrench
jump, SPH steps, settle windows) and every rig event (with the loads, N and N.m, at
the event). Writes benchmarks/results/sph_return_<setup>_<N>.json: the summary, the
steps and re-solves per plan step, the largest |force| (N) and |moment| (N.m) the
SPH answered in each return segment, and the re-solves out of contact (|Fz| < 50 N).
SPH step and re-solve counts are deterministic; wall times are as measured on the
shared machine.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from protocols.sop import run_sop
from solver.sph.specimen import SphOptions

OUT = Path(__file__).parent / "results"


def summarize(log: dict) -> dict:
    """Steps and re-solves per plan step, and the loads of the return segments."""
    per = {}
    for r in log["resolves"]:
        p = per.setdefault(r["step"] or "", {"resolves": 0, "sph_steps": 0})
        p["resolves"] += 1
        p["sph_steps"] += r["steps"]
    ret = {}
    for name in ("return VL", "return"):
        sub = [r for r in log["resolves"] if r["step"] == name]
        if not sub:
            continue
        W = np.array([r["w"] for r in sub])
        ret[name] = {"max_abs_force_n": np.abs(W[:, :3]).max(0).tolist(),
                     "max_abs_moment_nm": np.abs(W[:, 3:]).max(0).tolist(),
                     "resolves_below_50n": int(np.sum(np.abs(W[:, 2]) < 50.0)),
                     "free_flight_resolves": int(sum(r["steps"] == 0 for r in sub))}
    return {"per_step": per, "return": ret}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("setup", choices=("fc", "bsj"))
    ap.add_argument("resolution", type=int)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    log = {"resolves": [], "events": [], "step": None}

    def hook(engine):
        def cb(foam, rec):
            log["resolves"].append({"step": log["step"], "pose": rec.pose.tolist(),
                                    "w": rec.wrench.tolist(), "jump": rec.jump.tolist(),
                                    "steps": rec.steps, "windows": rec.windows})
        engine.rig.watch_specimen_resolves(cb)

        def sub(name, doc):
            if name == "samples":
                log["step"] = doc.get("step")
            if name == "event":
                log["events"].append({k: v for k, v in doc.items()
                                      if k in ("name", "step", "rig_time_s", "loads", "pose",
                                               "action")})
        engine.subscribe(sub)

    t = time.perf_counter()
    s = run_sop(a.setup, specimen="sph", speedup=10.0, peak_n=4000.0, engine_hook=hook,
                rig_options={"specimen_options": {"sph_options": SphOptions(
                    resolution=a.resolution)}})
    res = {"command": f"benchmarks/sph_return.py {a.setup} {a.resolution}",
           "summary": {k: s.get(k) for k in ("exit_status", "reason", "particles", "sph_steps",
                                             "resolves", "axial_subsidence_mm", "rotation_deg",
                                             "max_ke_ratio", "sph_wall_s")},
           "events": log["events"], "wall_s": time.perf_counter() - t,
           "machine": "shared 2-core machine, other engineers' jobs running (wall as measured)"}
    res.update(summarize(log))
    out = a.out or OUT / f"sph_return_{a.setup}_{a.resolution}.json"
    out.write_text(json.dumps(res, indent=1, default=float))
    print(json.dumps(res["summary"]), json.dumps(res["per_step"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
