"""Where a rig-driven SPH run's steps go: the cage's move against the hold's settle
windows, from the per-re-solve counts `sph_study.py` keeps in its JSON
(`resolve_steps`, `resolve_settle_steps`, `resolve_windows`).

    .venv/bin/python benchmarks/sph_resolve_split.py [RUN.json ...]

Without arguments: every benchmarks/results/sph_{fc,bsj}_*.json that has the counts.
Writes benchmarks/results/sph_resolve_split.csv (one row a run; counts are SPH steps,
shares of the run's steps, windows of settle_window_transits P-wave transits each).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from results_csv import write_rows

RESULTS = Path(__file__).parent / "results"


def split(path: Path) -> dict | None:
    d = json.loads(path.read_text())
    if "resolve_settle_steps" not in d:
        return None
    steps = np.asarray(d["resolve_steps"])
    hold = np.asarray(d["resolve_settle_steps"])
    windows = np.asarray(d["resolve_windows"])
    solved = steps > 0                    # free-flight answers take no SPH step
    move = steps - hold
    total = int(steps.sum())
    win = windows[solved]
    return {"run": path.stem, "code": d.get("code", ""),
            "predictor": (d.get("sph_options") or {}).get("predictor", "none"),
            "resolves": int(solved.sum()), "sph_steps": total,
            "move_steps": int(move.sum()), "move_share": round(move.sum() / max(total, 1), 4),
            "hold_steps": int(hold.sum()), "hold_share": round(hold.sum() / max(total, 1), 4),
            "median_move_steps": float(np.median(move[solved])),
            "median_hold_steps": float(np.median(hold[solved])),
            "mean_windows": round(float(win.mean()), 3),
            "resolves_2_windows": int((win == 2).sum()),
            "resolves_3_windows": int((win == 3).sum()),
            "resolves_4plus_windows": int((win >= 4).sum())}


def main(argv: list[str]) -> int:
    paths = [Path(p) for p in argv] or sorted(RESULTS.glob("sph_fc_*.json")) + \
        sorted(RESULTS.glob("sph_bsj_*.json"))
    rows = [r for r in map(split, paths) if r is not None]
    if not rows:
        print("no run JSON with per-re-solve counts", file=sys.stderr)
        return 1
    out = write_rows(RESULTS / "sph_resolve_split.csv",
                     ".venv/bin/python benchmarks/sph_resolve_split.py "
                     + " ".join(argv) + " (counts in SPH steps, shares of the run's steps, "
                     "windows of half a P-wave transit)", rows)
    for r in rows:
        print(f"{r['run']}: {r['sph_steps']} steps, move {r['move_share']:.0%}, "
              f"hold {r['hold_share']:.0%}, mean {r['mean_windows']} windows")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
