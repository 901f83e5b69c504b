"""The quasi-static test (solver/sph/quasi_static.py) on a recorded `vivo-bench indent --json`
result, without rerunning it.

    PYTHONPATH=. python benchmarks/indent_reevaluate.py RESULT.json [--rerun BURST.json]
        [--out NAME.json]

The CLI's JSON keeps the force and depth of every sample, so the indenter's work at each
increment's end is exact; it keeps the kinetic energy only as each increment's largest
sample ratio KE / IE. Where --rerun (benchmarks/indent_contact_burst.py's JSON of the
same case, bit-identical to the recorded run over its increments: checked here on the
loading force and the sample ratio) covers an increment, its test figure is exact.
Elsewhere the largest KE is max_ke_ratio x IE at that sample, IE unknown: the figure
given is max_ke_ratio x (IE / W) at the largest IE / W the rerun saw, an estimate,
marked so.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from benchmarks.results_csv import print_json
from solver.sph.quasi_static import QUASI_STATIC_LIMIT, TEST, increment_energy, indenter_work

OUT = Path(__file__).parent / "results"


def reevaluate(result: dict, rerun: dict | None) -> dict:
    d = np.asarray(result["depth_mm"]) * 1e-3
    w = indenter_work(d, result["force_n"])
    rows, ie_over_w = [], None
    samples = rerun["samples"] if rerun else []
    if samples:
        g = {k: np.array([s[k] for s in samples]) for k in
             ("depth_mm", "force_n", "kinetic_j", "internal_j", "indenter_work_j")}
        rw = indenter_work(g["depth_mm"] * 1e-3, g["force_n"])
        ok = rw > 0
        ie_over_w = float(np.max(g["internal_j"][ok] / rw[ok])) if ok.any() else None
    for k, inc in enumerate(result["increments"]):
        end = int(np.flatnonzero(d <= inc["depth_mm"] * 1e-3 + 1e-9)[-1])
        row = {"depth_mm": inc["depth_mm"], "work_j": float(w[end]),
               "sample_max_ke_ratio": inc.get("max_ke_ratio")}
        done = [i for i in (rerun or {}).get("increments", []) if i["depth_mm"] == inc["depth_mm"]]
        if done and samples:
            same = (done[0]["ramp_force_n"] == inc["ramp_force_n"]
                    and done[0]["max_ke_ratio"] == inc["max_ke_ratio"])
            if not same:
                raise SystemExit(f"--rerun: the increment to {inc['depth_mm']} mm differs from "
                                 f"the recorded run's: not the same case")
            lo = (inc["depth_mm"] - 2.0) * 1e-3
            sel = (g["depth_mm"] * 1e-3 >= lo - 1e-12)
            e = increment_energy(sel, g["depth_mm"] * 1e-3, g["force_n"], g["kinetic_j"],
                                 g["internal_j"])
            row.update({"how": "exact (rerun, bit-identical over this increment)", **e.as_dict()})
        elif ie_over_w is not None and inc.get("max_ke_ratio") is not None:
            row.update({"how": f"estimate: sample max KE/IE x IE/W, IE/W <= {ie_over_w:.3g} as "
                               f"in the rerun's increments (not measured here)",
                        "ke_work_ratio": inc["max_ke_ratio"] * ie_over_w})
        else:
            row["how"] = "no kinetic energy recorded: no figure"
        rows.append(row)
    figs = [r["ke_work_ratio"] for r in rows if "ke_work_ratio" in r]
    return {"test": TEST, "limit": QUASI_STATIC_LIMIT, "increments": rows,
            "ke_work_ratio_max": max(figs) if figs else None,
            "quasi_static": bool(figs and len(figs) == len(rows) and max(figs) <= QUASI_STATIC_LIMIT),
            "old_test_sample_max_ke_ratio": result.get("max_ke_ratio"),
            "old_test_quasi_static": result.get("quasi_static")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("result", type=Path)
    ap.add_argument("--rerun", type=Path, default=None)
    ap.add_argument("--out", default=None, help="file name under benchmarks/results/")
    a = ap.parse_args(argv)
    result = json.loads(a.result.read_text())
    rerun = json.loads(a.rerun.read_text())["runs"][0] if a.rerun else None
    out = {"command": "benchmarks/indent_reevaluate.py " + " ".join(argv or sys.argv[1:]),
           **reevaluate(result, rerun)}
    print_json(out, OUT / a.out if a.out else None)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
