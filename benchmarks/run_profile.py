"""Where an SOP plan's CPU goes (issue 9): perf samples of the compiled functions by name.

Runs `run_sop(SETUP, trackers=False)` (nothing recorded, as bench_run.py --plan-only)
REPEATS times under `perf record`, after a warm-up that compiles the numba functions
into a fresh cache folder (numba's cached code carries no symbols, so it is compiled
here and its functions' addresses written to /tmp/perf-PID.map, the map perf reads for
JIT code). Only the samples of the timed plans count (`perf report --time`). Groups:

- rig tick loop: `rig.tick_loop.run_segment` itself (load cell and its noise, the
  six axes' PID and servo, monitors, the raw record; the specimen dispatch inlined);
- macro-element: `solver.macro_element._wrench` and the libm exp / sincos it calls;
- BSJ joint solve: `solver.ball_joint.respond_bsj`, `_foam_moment`, `_joint_torque`,
  `_cage_pose`, `_measure_jacobian`;
- record filter: `rig.acquisition._filter_block`;
- numba runtime (NRT_*), Python and the rest.

Run `python benchmarks/run_profile.py [fc|bsj] [--repeats 40] [--json FILE]` (needs
`perf`; the machine being shared shows as other processes, not in these shares).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GROUPS = (
    ("rig tick loop", r"tick_loop\d+run_segment"),
    ("macro-element", r"macro_element\d+_wrench|__ieee754_exp|^exp@|__sincos|exp@plt"),
    ("BSJ joint solve", r"ball_joint\d+(respond_bsj|_foam_moment|_joint_torque|_cage_pose|"
                        r"_measure_jacobian)"),
    ("record filter", r"acquisition\d+_filter_block"),
    ("numba runtime", r"NRT_"),
)


def _map_jit_functions() -> int:
    """Write /tmp/perf-PID.map for the functions compiled into the loop's and the filter's
    libraries (their linked callees included); returns how many."""
    import rig.acquisition as acq
    import rig.tick_loop as loop
    entries = set()
    for disp in (loop.run_segment, acq._filter_block):
        for ov in disp.overloads.values():
            lib = ov.library
            for f in lib._final_module.functions:
                if not f.is_declaration:
                    addr = lib.get_pointer_to_function(f.name)
                    if addr:
                        entries.add((addr, f.name.split("B3v")[0].split("B2v")[0]))
    rows = sorted(entries)
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for k, (a, name) in enumerate(rows):
            size = rows[k + 1][0] - a if k + 1 < len(rows) else 1 << 16
            fh.write(f"{a:x} {size:x} {name}\n")
    return len(rows)


def child(setup: str, repeats: int, window: str) -> None:
    """Under perf: warm up (compile), map, then the timed plans; their CLOCK_MONOTONIC
    window to `window`."""
    from protocols.sop import run_sop
    run_sop(setup, trackers=False)
    if not _map_jit_functions():
        raise SystemExit("no compiled functions to map (was the numba cache used?)")
    t0 = time.clock_gettime(time.CLOCK_MONOTONIC)
    c = time.process_time()
    for _ in range(repeats):
        run_sop(setup, trackers=False)
    cpu = (time.process_time() - c) / repeats
    t1 = time.clock_gettime(time.CLOCK_MONOTONIC)
    Path(window).write_text(json.dumps({"start": t0, "stop": t1, "cpu_per_plan_s": cpu,
                                        "pid": os.getpid()}))


def profile(setup: str, repeats: int) -> dict:
    if shutil.which("perf") is None:
        raise SystemExit("perf is not installed")
    with tempfile.TemporaryDirectory() as d:
        data, window = str(Path(d) / "perf.data"), str(Path(d) / "window.json")
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(d) / "numba"))
        subprocess.run(["perf", "record", "-q", "-k", "mono", "-F", "2000", "-o", data,
                        sys.executable, __file__, setup, "--repeats", str(repeats),
                        "--child", window], env=env, check=True)
        w = json.loads(Path(window).read_text())
        rep = subprocess.run(["perf", "report", "-i", data, "--stdio", "--sort", "sym",
                              "--time", f"{w['start']:.6f},{w['stop']:.6f}"],
                             capture_output=True, text=True, check=True).stdout
        Path(f"/tmp/perf-{w['pid']}.map").unlink(missing_ok=True)   # read: not needed now
    shares = {g: 0.0 for g, _ in GROUPS}
    shares["Python and the rest"] = 0.0
    for line in rep.splitlines():
        m = re.match(r"\s*([\d.]+)%\s+\[[.k]\]\s+(\S+)", line)
        if not m:
            continue
        pct, sym = float(m.group(1)), m.group(2)
        for g, pat in GROUPS:
            if re.search(pat, sym):
                shares[g] += pct
                break
        else:
            shares["Python and the rest"] += pct
    return {"setup": setup, "repeats": repeats, "cpu_per_plan_s": round(w["cpu_per_plan_s"], 4),
            "percent_of_samples": {g: round(v, 1) for g, v in shares.items()}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("setups", nargs="*", default=["fc", "bsj"])
    ap.add_argument("--repeats", type=int, default=40)
    ap.add_argument("--json", default=None, metavar="FILE")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.setups[0], args.repeats, args.child)
        return 0
    out = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "load_before": [round(x, 2) for x in os.getloadavg()], "profiles": []}
    for s in args.setups:
        p = profile(s, args.repeats)
        out["profiles"].append(p)
        print(f"{s.upper()} plan ({p['cpu_per_plan_s']:.3f} s CPU each, {args.repeats} plans): "
              + ", ".join(f"{g} {v:.1f} %" for g, v in p["percent_of_samples"].items()),
              flush=True)
    out["load_after"] = [round(x, 2) for x in os.getloadavg()]
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
