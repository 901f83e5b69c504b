"""What the plastic-kinematic bone's failure strain does to the chapter-3 indentation.

    PYTHONPATH=. python benchmarks/mpk_failure.py [--resolutions 6,8] [--tips flat,sharp]
        [--variants failure,no-failure] [--tag NAME]

SB-MPK (solver/materials/plastic_kinematic.py) erodes a point whose equivalent
plastic strain reaches 0.095: it carries no stress afterwards but keeps its mass and
stays in the kernel sums. Each run is the Kulper protocol (`drivers.indent`, all-bone
prism, default pacing) with SB-MPK ("failure") or the same material without the
failure strain ("no-failure"), counting the failed points at every sample, so a fall
of the force can be set beside the failures that caused it, in the ramps and in the
holds, at more than one resolution.

Writes benchmarks/results/mpk_failure[_tag].csv (per run and increment: loading and
hold force, the failed points at the ramp's end and the hold's end, the peak; units in
the first line with the command), .json (per run the sampled time, depth, force and
failed count; wall time and load) and .png (force and failed share against time, one
panel per tip). Rows are written as each run ends; a rerun skips the runs done.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.marrow_study import read_csv, write_csv
from benchmarks.results_csv import save_figure
from solver.materials.layout import S_FAILED
from solver.materials.library import _preset_tables
from solver.sph import drivers

OUT = Path(__file__).parent / "results"
MATERIAL = "SB-MPK"
VARIANTS = ("failure", "no-failure")
UNITS = {"tip": "-", "variant": "-", "resolution": "per 10 mm", "particles": "-",
         "depth_mm": "mm", "ramp_force_n": "N", "hold_force_n": "N",
         "failed_at_ramp_end": "-", "failed_at_hold_end": "-", "increment_ke_work_ratio": "-",
         "peak_force_n": "N", "peak_depth_mm": "mm", "sph_steps": "-", "wall_s": "s",
         "load_1min": "-"}


def material_for(variant: str, folder: Path) -> str:
    """The material argument of `drivers.indent` for a variant: the preset, or a TOML of
    the same table without its failure strain (written into `folder`)."""
    if variant == "failure":
        return MATERIAL
    table = {k: v for k, v in _preset_tables()[MATERIAL].items() if k != "failure_strain"}
    lines = [f"[{MATERIAL}-no-failure]"] + [
        f"{k} = {json.dumps(v)}" for k, v in table.items()]
    path = folder / "sb_mpk_no_failure.toml"
    path.write_text("\n".join(lines) + "\n")
    return f"{path}:{MATERIAL}-no-failure"


def failed_at_increments(depth_m, failed, depth_step: float = 2e-3) -> list[tuple[int, int]]:
    """(failed points when the ramp first reaches k steps, at the last sample before the
    next ramp leaves it) per increment k = 1, 2, ...; `depth_m` and `failed` per sample."""
    d = np.asarray(depth_m)
    out = []
    for k in range(1, int(round(d.max() / depth_step)) + 1):
        at = np.flatnonzero(d >= k * depth_step - 1e-9 * depth_step)
        held = at[d[at] <= k * depth_step + 1e-9 * depth_step]
        out.append((int(failed[at[0]]), int(failed[held[-1]])))
    return out


def run(tip: str, variant: str, n: int, folder: Path) -> tuple[list[dict], dict]:
    failed: list[int] = []
    t0 = time.perf_counter()
    r = drivers.indent(tip, material_for(variant, folder), resolution=n,
                       on_sample=lambda sim, hist: failed.append(
                           int(np.count_nonzero(sim.p.state[:, S_FAILED] > 0.5))))
    wall, load = time.perf_counter() - t0, os.getloadavg()[0]
    h = r.history
    i_peak = int(np.argmax(h.force_n))
    counts = failed_at_increments(h.depth_m, failed)
    rows = [{"tip": tip, "variant": variant, "resolution": n, "particles": int(r.sim.p.mat.size),
             "depth_mm": inc["depth_mm"], "ramp_force_n": inc["ramp_force_n"],
             "hold_force_n": inc["hold_force_n"], "failed_at_ramp_end": c[0],
             "failed_at_hold_end": c[1], "increment_ke_work_ratio": inc.get("ke_work_ratio", ""),
             "peak_force_n": r.peak_force_n, "peak_depth_mm": float(h.depth_m[i_peak]) * 1e3,
             "sph_steps": r.sim.steps, "wall_s": wall, "load_1min": load}
            for inc, c in zip(r.increments, counts)]
    record = {"tip": tip, "variant": variant, "resolution": n, "particles": int(r.sim.p.mat.size),
              "wall_s": wall, "load_1min": load, "time_s": list(map(float, h.time_s)),
              "depth_m": list(map(float, h.depth_m)), "force_n": list(map(float, h.force_n)),
              "failed_points": failed}
    return rows, record


def figure(records: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tips = sorted({r["tip"] for r in records})
    fig, axes = plt.subplots(2, len(tips), figsize=(6.0 * len(tips), 7.0), squeeze=False,
                             sharex="col")
    for j, tip in enumerate(tips):
        for rec in (r for r in records if r["tip"] == tip):
            label = f"{rec['variant']}, {rec['resolution']} per 10 mm"
            t = np.asarray(rec["time_s"]) / rec["time_s"][-1]
            axes[0][j].plot(t, rec["force_n"], lw=1, label=label)
            axes[1][j].plot(t, np.asarray(rec["failed_points"]) / rec["particles"], lw=1,
                            label=label)
        axes[0][j].set_title(f"SB-MPK, {tip} tip (2 mm ramps with holds, to 10 mm)")
        axes[0][j].set_ylabel("indenter force (N)")
        axes[1][j].set_ylabel("failed share of the particles (-)")
        axes[1][j].set_xlabel("time over the run's duration (-)")
    save_figure(fig, axes, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", default="6,8")
    ap.add_argument("--tips", default="flat,sharp")
    ap.add_argument("--variants", default="failure,no-failure")
    ap.add_argument("--tag", default="")
    a = ap.parse_args(argv)
    cmd = "benchmarks/mpk_failure.py " + " ".join(argv if argv is not None else sys.argv[1:])
    try:
        resolutions = [int(v) for v in a.resolutions.split(",")]
    except ValueError:
        ap.error(f"--resolutions: {a.resolutions!r} is not comma-separated integers")
    if any(n < 2 for n in resolutions):
        ap.error(f"--resolutions: {a.resolutions!r} (allowed: integers >= 2)")
    tips, variants = a.tips.split(","), a.variants.split(",")
    if any(t not in drivers.TIPS for t in tips):
        ap.error(f"--tips: {a.tips!r} (allowed: {', '.join(drivers.TIPS)})")
    if any(v not in VARIANTS for v in variants):
        ap.error(f"--variants: {a.variants!r} (allowed: {', '.join(VARIANTS)})")
    tag = f"_{a.tag}" if a.tag else ""
    table, meta_path = OUT / f"mpk_failure{tag}.csv", OUT / f"mpk_failure{tag}.json"
    rows = read_csv(table)
    meta = json.loads(meta_path.read_text()) if meta_path.exists() and rows else {"runs": []}
    done = {(r["tip"], r["variant"], int(r["resolution"])) for r in rows}
    todo = [(t, v, n) for n in resolutions for v in variants for t in tips
            if (t, v, n) not in done]
    meta["command"] = cmd
    with tempfile.TemporaryDirectory() as folder:
        for k, (tip, variant, n) in enumerate(todo):
            new, record = run(tip, variant, n, Path(folder))
            rows += new
            meta["runs"].append(record)
            write_csv(table, cmd, UNITS, rows)
            meta_path.write_text(json.dumps(meta))
            print(f"[{k + 1}/{len(todo)}] {tip} {variant} {n} per 10 mm: peak "
                  f"{new[0]['peak_force_n']:.0f} N at {new[0]['peak_depth_mm']:.2f} mm, "
                  f"{record['wall_s']:.0f} s", file=sys.stderr, flush=True)
    if meta["runs"]:
        figure(meta["runs"], OUT / f"mpk_failure{tag}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
