"""Benchmark: real-time factor of the full FC and BSJ SOP at a 1 kHz tick (issue 9).

Two definitions, each a median over repeats after one warm-up run (it compiles or
loads the numba cache), each with its spread and `uptime`'s load before and after:

- `plan`: CPU seconds of `run_sop` with nothing recorded and the optical trackers off
  (the plan, the tick loop, the record filter, the summary), as a sweep point runs;
- `cli`: wall seconds of `vivo-bench run fc|bsj` as a user runs it, a fresh process
  (`python -m protocols.cli run SETUP --json`; start-up and imports included), with
  no file and with `--out FILE.h5` (recorded, trackers on, compressed when it stops);
  the run's own wall (the summary's wall_s: the plan alone) and the process's CPU
  (user + system; on a shared machine the wall mostly measures the others) beside it.

The real-time factor is the rig time simulated (176.7 s for the FC SOP) over the
seconds measured. Never asserted in tests (the machine is shared). Run
`python benchmarks/bench_run.py [--repeats 5] [--specimen macro] [--plan-only] [--json FILE]`
(`--save-poses FILE.npz`, then `--replay FILE.npz`: the specimen kernel alone on the
SOP's recorded poses);
A/B against another tree: run this script with that tree as the working directory and
on PYTHONPATH, interleaved with this one (the script measures, the tree is measured).
"""
from __future__ import annotations

import argparse
import inspect
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from protocols.sop import run_sop

try:
    from solver.factory import DEFAULT
except ImportError:     # a tree from before the specimen factory (the Winkler bed's days)
    DEFAULT = None

SETUPS = ("fc", "bsj")


def _stats(xs: list[float], sim_s: float) -> dict:
    med = statistics.median(xs)
    return {"all_s": [round(x, 4) for x in xs], "median_s": round(med, 4),
            "min_s": round(min(xs), 4), "max_s": round(max(xs), 4),
            "realtime_factor": round(sim_s / med, 1)}


def _plan_options(specimen: str | None) -> dict:
    """run_sop's options for a plan with nothing recorded and no trackers, as far as the
    measured tree's run_sop has them: a tree from before the optical trackers (or the
    specimen option) runs its plan as it was, so an old tree can be measured beside
    today's (issue 9's host-normalised figure)."""
    params = inspect.signature(run_sop).parameters
    kw = {"trackers": False} if "trackers" in params else {}
    if specimen is not None and "specimen" in params:
        kw["specimen"] = specimen
    return kw


def plan_cpu(setup: str, specimen: str | None, repeats: int) -> dict:
    """CPU of the plan without recording or trackers (`run_sop(..., trackers=False)`)."""
    kw = _plan_options(specimen)
    run_sop(setup, **kw)                                          # warm-up
    cpu, wall, sim = [], [], 0.0
    for _ in range(repeats):
        c, w = time.process_time(), time.perf_counter()
        s = run_sop(setup, **kw)
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
        sim = s["sim_s"]
        assert s.get("exit_status", "success") == "success", s.get("reason")
    return {"sim_s": round(sim, 3), "cpu": _stats(cpu, sim), "wall": _stats(wall, sim)}


def save_poses(path: str) -> None:
    """The rig poses (m, rad) the specimen saw at every tick of an FC and a BSJ SOP (from
    the raw record, float32), for `replay`: the same inputs for every tree."""
    import h5py
    import numpy as np
    poses = {}
    with tempfile.TemporaryDirectory() as d:
        for setup in SETUPS:
            f = Path(d) / f"{setup}.h5"
            run_sop(setup, out=f, sample="SB-1217-01-A", trackers=False)
            with h5py.File(f) as h:
                cols = [str(c) for c in h["raw"].attrs["columns"]]
                i = cols.index("pose_AP")
                poses[setup] = h["raw"][:, i:i + 6].astype(np.float64)
    np.savez(path, **poses)


def replay(path: str, repeats: int) -> dict:
    """CPU of the specimen kernel alone (solver.dispatch.respond, compiled loop) on the
    saved poses, from a reset specimen each repeat: the macro-element and the BSJ joint
    solve without the rig around them (a quarter the spread of the plan on a shared host).
    The saved poses are the record's encoder readings (quantised, float32), not the
    servo positions the specimen sees in the loop: on them the BSJ joint's Newton takes
    1.41 foam evaluations a tick against 1.04 in the loop, so its replay overstates it."""
    import numpy as np
    from numba import njit

    from rig.commands import RigCommands
    from solver.dispatch import respond

    @njit
    def loop(kind, par, state, poses, w):
        for i in range(poses.shape[0]):
            respond(kind, par, state, poses[i], w)

    saved = np.load(path)
    out = {}
    for setup in SETUPS:
        sp = RigCommands.create(setup=setup).m.specimen     # the one the rig builds
        poses = np.ascontiguousarray(saved[setup])
        w = np.zeros(6)
        cpu = []
        for r in range(repeats + 1):                               # the first: warm-up
            sp.reset()
            h = sp.kernel()
            c = time.process_time()
            loop(h.kind, h.par, h.state, poses, w)
            if r:
                cpu.append(time.process_time() - c)
        out[setup] = {"ticks": int(poses.shape[0]), "cpu": _stats(cpu, poses.shape[0] / 1000.0)}
    return out


def cli_wall(setup: str, specimen: str, repeats: int, record: bool) -> dict:
    """Wall of `python -m protocols.cli run SETUP --json [--out FILE.h5]`, a new process
    each time (as a user runs it), and the run's own wall_s from its JSON."""
    walls, cpus, runs, sim = [], [], [], 0.0
    with tempfile.TemporaryDirectory() as d:
        for i in range(repeats + 1):                               # the first: warm-up
            cmd = [sys.executable, "-m", "protocols.cli", "run", setup, "--specimen", specimen,
                   "--json"] + (["--out", str(Path(d) / f"{setup}{i}.h5")] if record else [])
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t = time.perf_counter()
            r = subprocess.run(cmd, capture_output=True, text=True, check=True)
            w = time.perf_counter() - t
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            c = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
            s = json.loads(r.stdout)
            sim = s["sim_s"]
            if i:
                walls.append(w)
                cpus.append(c)
                runs.append(s["wall_s"])
    return {"sim_s": round(sim, 3), "recorded": record, "process_wall": _stats(walls, sim),
            "process_cpu": _stats(cpus, sim), "run_wall": _stats(runs, sim)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--specimen", default=DEFAULT)
    ap.add_argument("--json", default=None, metavar="FILE", help="write the results here")
    ap.add_argument("--plan-only", action="store_true",
                    help="only the plan CPU (no `vivo-bench run` processes): for A/B rounds")
    ap.add_argument("--save-poses", default=None, metavar="FILE.npz",
                    help="record an FC and a BSJ SOP's rig poses for --replay, and stop")
    ap.add_argument("--replay", default=None, metavar="FILE.npz",
                    help="only the specimen kernel on these poses (its CPU), for A/B rounds")
    args = ap.parse_args(argv)
    if args.save_poses:
        save_poses(args.save_poses)
        return 0
    out = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "cpus": os.cpu_count(), "specimen": args.specimen, "repeats": args.repeats,
           "load_before": [round(x, 2) for x in os.getloadavg()], "plan": {}, "cli": {}}
    if args.replay:
        out["kernel"] = replay(args.replay, args.repeats)
        for setup, k in out["kernel"].items():
            print(f"{setup.upper()} specimen kernel on {k['ticks']} replayed ticks: CPU median "
                  f"{k['cpu']['median_s']:.3f} s ({k['cpu']['min_s']:.3f}-{k['cpu']['max_s']:.3f})",
                  flush=True)
    for setup in SETUPS if not args.replay else ():
        p = out["plan"][setup] = plan_cpu(setup, args.specimen, args.repeats)
        print(f"{setup.upper()} plan, no recording, no trackers: CPU median "
              f"{p['cpu']['median_s']:.3f} s ({p['cpu']['min_s']:.3f}-{p['cpu']['max_s']:.3f}) "
              f"for {p['sim_s']:.1f} s -> {p['cpu']['realtime_factor']:.0f}x real time "
              f"(wall {p['wall']['median_s']:.3f} s)", flush=True)
    for setup in SETUPS if not (args.plan_only or args.replay) else ():
        for record in (False, True):
            c = cli_wall(setup, args.specimen, args.repeats, record)
            out["cli"][f"{setup}{'_out' if record else ''}"] = c
            pw, pc, rw = c["process_wall"], c["process_cpu"], c["run_wall"]
            print(f"vivo-bench run {setup}{' --out FILE.h5' if record else ''}: process wall "
                  f"median {pw['median_s']:.3f} s ({pw['min_s']:.3f}-{pw['max_s']:.3f}) -> "
                  f"{pw['realtime_factor']:.0f}x (process CPU {pc['median_s']:.3f} s -> "
                  f"{pc['realtime_factor']:.0f}x); the run itself {rw['median_s']:.3f} s -> "
                  f"{rw['realtime_factor']:.0f}x", flush=True)
    out["load_after"] = [round(x, 2) for x in os.getloadavg()]
    print(f"load average before {out['load_before']}, after {out['load_after']} "
          f"({out['cpus']} CPUs)")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
