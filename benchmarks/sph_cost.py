"""What one SPH rig run costs, re-solve by re-solve, in a run that may be stopped.

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/sph_cost.py fc 32 [--speedup 10]
        [--out-h5 FILE.h5] [--tag NAME] [--opt FIELD=VALUE ...]

The whole SOP through the rig (`run_sop`, as `vivo-bench run fc --specimen sph
--resolution N --out FILE.h5` runs it, SIGINT / SIGTERM handled the same way), with
every re-solve appended to benchmarks/results/sph_cost_<setup>_<N>[_<tag>].jsonl as it
ends (SPH steps, half-transit windows, settle steps, SPH wall s, axial force N, cage
descent mm, wrench jump N, KE/IE, plan step, seconds since the start): a run stopped
with SIGTERM after a bounded time keeps every finished re-solve. At the end (completed,
aborted or interrupted) the summary goes to the .json of the same name, with what the
HDF5 file holds (samples recorded against rig time at 1 kHz, the stop reason): whether
the file kept everything.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from sph_study import code_version, run_arguments, sph_options   # the study's arguments
from protocols.outcomes import exit_code
from protocols.sop import run_sop

OUT = Path(__file__).parent / "results"


def parser() -> argparse.ArgumentParser:
    ap = run_arguments(argparse.ArgumentParser())
    ap.add_argument("--out-h5", default=None, help="the run's HDF5 file (default: none)")
    ap.add_argument("--results", default=str(OUT), metavar="DIR",
                    help="folder of the .jsonl and .json (default benchmarks/results)")
    return ap


def h5_contents(path: Path) -> dict:
    """What the closed run file holds: raw (1 kHz) and recorded rows and the rig time
    they reach, the status row (exit status, reason), the plan steps begun."""
    import h5py
    with h5py.File(path, "r") as f:
        raw, rec = f["raw"], f["recorded"]
        st = f["status"][:]
        return {"path": str(path), "raw_rows": int(raw.shape[0]),
                "raw_last_time_s": float(raw[-1, 0]) if raw.shape[0] else None,
                "recorded_rows": int(rec.shape[0]),
                "status": [{"exit_status": r["exit_status"].decode(), "reason": r["reason"].decode(),
                            "rig_time_s": float(r["rig_time_s"])} for r in st],
                "steps": [r["name"].decode() for r in f["steps"][:]]}


def main(argv=None) -> int:
    ap = parser()
    a = ap.parse_args(argv)
    o = sph_options(ap, a)
    name = f"sph_cost_{a.setup}_{a.resolution}" + (f"_{a.tag}" if a.tag else "")
    log = Path(a.results) / f"{name}.jsonl"
    log.write_text("")
    code = code_version()
    t0 = time.time()
    seen = {"plan_step": None}

    def hook(engine):
        def step_name(name, doc):
            if name == "samples":
                seen["plan_step"] = doc.get("step")
        engine.subscribe(step_name)

        def cb(foam, rec):
            row = {"k": len(foam.records), "t_s": time.time() - t0, "steps": rec.steps,
                   "windows": rec.windows, "settle_steps": rec.settle_steps,
                   "sph_wall_s": rec.wall_s, "fz_n": float(rec.wrench[2]),
                   "z_mm": float(rec.pose[2] * 1e3), "jump_n": float(abs(rec.jump[2])),
                   "ke_ratio": float(rec.ke_ratio), "sph_steps": foam.sph_steps,
                   "plan_step": seen["plan_step"], "load1": os.getloadavg()[0]}
            with log.open("a") as f:
                f.write(json.dumps(row) + "\n")
        seen["foam"] = engine.rig.watch_specimen_resolves(cb)

    out = Path(a.out_h5) if a.out_h5 else None
    s = run_sop(a.setup, specimen="sph", speedup=a.speedup, peak_n=a.peak_n, out=out,
                overwrite=True, rig_options={"specimen_options": {"sph_options": o}},
                engine_hook=hook, handle_signals=True)
    foam = seen["foam"]
    res = {"command": "benchmarks/sph_cost.py " + " ".join(sys.argv[1:] if argv is None else argv),
           "summary": s, "wall_s": time.time() - t0, "sph_wall_s": foam.wall_s,
           "h5": h5_contents(out) if out is not None else None, "code": code,
           "threads": os.environ.get("NUMBA_NUM_THREADS", "all"),
           "machine": "shared 2-core machine, the lead's two SPH runs and other jobs running"}
    (Path(a.results) / f"{name}.json").write_text(json.dumps(res, indent=1, default=str))
    print({k: s.get(k) for k in ("exit_status", "reason", "particles", "sph_steps", "resolves")})
    return exit_code(s["exit_status"])


if __name__ == "__main__":
    sys.exit(main())
