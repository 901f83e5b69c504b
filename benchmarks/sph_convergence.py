"""Convergence of the rig-driven SPH runs: figure and table from the study's JSON files.

    .venv/bin/python benchmarks/sph_convergence.py [--results DIR]

Reads benchmarks/results/sph_<fc|bsj>_<N>[_<tag>].json (written by sph_study.py)
and writes, beside them:
- sph_convergence.png: axial subsidence (mm) and rotation (deg, + into the 20 PCF
  half) against the axial force (kN) on the ramp, one line per set-up and
  resolution (FC solid, BSJ dashed; runs tagged as variants dotted, CODE_TAGS not);
- sph_convergence.csv: one row per run: set-up, particles per edge, tag, exit status,
  whether SOP 13's return was run (sph_study.py --no-return skips it), subsidence and rotation at 1-4 kN, the force where rotation steepens, whether it
  reverses, particles, SPH steps, re-solves, wall and SPH wall (s, as measured on the
  shared machine), and the code that made it (`code`: a commit).
"""
from __future__ import annotations

import argparse
import csv
import json
import re
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
NAME = re.compile(r"^sph_(fc|bsj)_(\d+)(?:_(.+))?\.json$")
FORCES = ("1kN", "2kN", "3kN", "4kN")
#: Tags that name the code a run was made with (a stop's rerun, the snap fix), not a
#: variant of the run: drawn like the untagged runs (FC solid, BSJ dashed), not dotted.
CODE_TAGS = ("s4", "s5", "s6", "s7", "s8", "snap")


def load(results: Path) -> list[dict]:
    runs = []
    for p in sorted(results.glob("sph_*.json")):
        m = NAME.match(p.name)
        if not m:
            continue
        d = json.loads(p.read_text())
        if "curve" not in d:
            continue
        runs.append({"setup": m.group(1), "resolution": int(m.group(2)), "tag": m.group(3) or "",
                     "data": d, "file": p.name})
    runs.sort(key=lambda r: (r["setup"], r["tag"], r["resolution"]))
    return runs


def table_rows(runs: list[dict]) -> list[dict]:
    rows = []
    for r in runs:
        d, s = r["data"], r["data"]["summary"]
        skipped = bool(d.get("return_skipped"))
        stopped = [e["name"] for e in s.get("events", [])] == ["stop_request"]
        row = {"setup": r["setup"], "per_edge": r["resolution"], "tag": r["tag"],
               # a --no-return run ends with the stop it asked for after the peak hold
               "exit_status": "stopped after peak" if skipped and stopped else s.get("exit_status"),
               "sop_return_run": not skipped}
        for f in FORCES:
            at = d["at"].get(f)
            row[f"subsidence_{f}_mm"] = round(at["subsidence_mm"], 4) if at else ""
            row[f"rotation_{f}_deg"] = round(at["rotation_deg"], 4) if at else ""
        steep = d.get("rotation_steepens_at_n")
        row["rotation_steepens_at_kn"] = "" if steep is None else steep / 1e3
        row["rotation_reverses"] = d.get("rotation_reverses")
        for k in ("particles", "sph_steps", "resolves"):
            row[k] = s.get(k)
        row["wall_s"] = round(d["wall_s"], 1)
        row["sph_wall_s"] = round(d["sph_wall_s"], 1)
        # the commit that made the row ('+': uncommitted changes); files written before
        # sph_study.py recorded it came from mains up to fc6c3a1 (the defaults then)
        row["code"] = d.get("code", "main <= fc6c3a1")
        rows.append(row)
    return rows


def figure(runs: list[dict], path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.4))
    res = sorted({r["resolution"] for r in runs})
    cmap = plt.get_cmap("viridis")
    for r in runs:
        c = r["data"]["curve"]
        fz = [f / 1e3 for f in c["fz_n"]]
        colour = cmap(res.index(r["resolution"]) / max(1, len(res) - 1))
        style = ":" if r["tag"] and r["tag"] not in CODE_TAGS else ("-" if r["setup"] == "fc" else "--")
        label = f"{r['setup'].upper()} {r['resolution']}/edge" + (f" ({r['tag']})" if r["tag"] else "")
        a1.plot(fz, c["subsidence_mm"], style, color=colour, label=label)
        a2.plot(fz, c["rotation_deg"], style, color=colour, label=label)
    a1.set_xlabel("axial force Fz (kN)")
    a1.set_ylabel("axial subsidence of the cage (mm)")
    a2.set_xlabel("axial force Fz (kN)")
    a2.set_ylabel("cage rotation into the 20 PCF half (deg)")
    a1.set_title("subsidence vs force (ramp)")
    a2.set_title("rotation vs force (ramp)")
    a2.legend(fontsize=7, loc="upper left")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.suptitle("SPH specimen in the rig: FC (solid) and BSJ (dashed) by particles per edge")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    runs = load(a.results)
    rows = table_rows(runs)
    with open(a.results / "sph_convergence.csv", "w", newline="") as fh:
        fh.write("# subsidence mm, rotation deg (+ into the 20 PCF half), force kN; wall times "
                 "in s on the shared 2-core machine (as measured)\n")
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    figure(runs, a.results / "sph_convergence.png")
    for row in rows:
        print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
