"""Gain sweeps: a grid of gain sets for one axis, each run as the full SOP (or the short
standard excitation: a force step and a ramp at the SOP's rate), scored.

A sweep varies kp, ki and/or kd of one axis's controller in the set-up's control
mode (FC: force on every axis; BSJ: force on VL). Each point is a full SOP run, or
with `excitation="step-ramp"` the short excitation (protocols/plans.py `step_ramp`),
(protocols/tuning_runs.py `scored_run`) on the chosen specimen, scored on VL
tracking, overshoot, settling, the largest off-axis loads against the maintainer's
bounds (source-study section 1), stability (the rig's oscillation detector) and
event stops, plus the linear margins of the axis loop at the pre-load operating
point (controllers/analysis.py; the tangent is taken once per sweep).

A point is feasible when the SOP completed, no oscillation was detected, every
off-axis load stayed within its bound and the linear phase margin is at least
MIN_PM_DEG; the best point is the feasible one with the smallest objective: the VL
RMS tracking error for SI, the largest |load| of the axis itself for the others
(what a zero-load axis is there to hold).

Ranges: `A:B:N` gives N values from A to B, geometrically spaced when A > 0 (gains
are scale quantities), evenly when A = 0; a bound written `0.5x` is a multiple of
the starting (shipped) gain. Execution through protocols/executor.py; results go to
an HDF5 table as each point finishes (`--resume` runs only the missing points) and
to a CSV next to it.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from itertools import product
from pathlib import Path

import numpy as np

from controllers import gains as gainsets
from controllers.gains import AXIS_ORDER, G_KD, G_KI, G_KP, MODE_ORDER, GainSet
from protocols.tuning_runs import OFFAXIS_BOUNDS, RunScore, TuneError, axis_mode

GAIN_KEYS = {"kp": G_KP, "ki": G_KI, "kd": G_KD}
MIN_PM_DEG = 30.0
MAX_POINTS = 100_000
#: The objective per axis: the score column the best point minimises.
OBJECTIVE = {"SI": "vl_rms_error_n", "AP": "fx_n", "ML": "fy_n", "AA": "mx_nm",
             "FE": "my_nm", "IE": "mz_nm"}
#: Columns of the result table, with units.
SCORE_COLUMNS = [(f.name, u) for f, u in zip(
    RunScore.__dataclass_fields__.values(),
    ("", "", "", "N", "N", "%", "s", "N", "N", "N.m", "N.m", "N.m", "", "s"))]
LINEAR_COLUMNS = [("gm_db", "dB"), ("pm_deg", "deg"), ("wgc_hz", "Hz")]


class SweepError(TuneError):
    """Bad sweep input (names the CLI flag, the value and what is allowed)."""


def gain_units(axis: str, key: str) -> str:
    rot = axis in ("AA", "FE", "IE")
    base = "rad/(N.m)" if rot else "m/N"
    return {"kp": base, "ki": base[:-1] + "N.s)" if rot else "m/(N.s)",
            "kd": "rad.s/(N.m)" if rot else "m.s/N"}[key]


def parse_range(flag: str, text: str, start_value: float) -> list[float]:
    """`A:B:N` (bounds absolute or `<f>x` times `start_value`) into N gains."""
    parts = str(text).split(":")
    if len(parts) != 3:
        raise SweepError(flag, text, "A:B:N, e.g. 1e-6:1e-5:5 or 0.5x:2x:10")
    try:
        n = int(parts[2])
    except ValueError:
        raise SweepError(flag, text, "A:B:N with N a whole number of points") from None
    bounds = []
    for p in parts[:2]:
        p = p.strip()
        try:
            v = float(p[:-1]) * start_value if p.lower().endswith("x") else float(p)
        except ValueError:
            raise SweepError(flag, text, "numbers or multiples of the start gain ('0.5x')") from None
        if not math.isfinite(v) or v < 0.0:
            raise SweepError(flag, text, f"finite gains >= 0 (a bound is {v:g})")
        bounds.append(v)
    lo, hi = bounds
    if n < 1:
        raise SweepError(flag, text, "N >= 1 points")
    if hi < lo:
        raise SweepError(flag, text, f"A <= B (got {lo:g} > {hi:g}: a reversed range)")
    if n == 1 and hi != lo:
        raise SweepError(flag, text, "N >= 2 for a range with A < B (N = 1 needs A = B)")
    if n > 1 and hi == lo:
        raise SweepError(flag, text, f"A < B for N = {n} points (an empty range)")
    if n == 1:
        return [lo]
    vals = np.geomspace(lo, hi, n) if lo > 0 else np.linspace(lo, hi, n)
    return [float(v) for v in vals]


@dataclass(frozen=True)
class SweepSpec:
    setup: str
    axis: str
    specimen: str
    material: str
    grids: dict                      # {"kp": [...], ...} swept keys only
    start_table: list = field(default_factory=list)   # (2, 6, NGAIN) of the start set
    start_name: str = ""
    speedup: float = 1.0
    excitation: str = "sop"          # "sop" | "step-ramp" (protocols/tuning_runs.py)

    @property
    def mode(self) -> str:
        return axis_mode(self.setup, self.axis)

    def points(self) -> list[dict]:
        keys = list(self.grids)
        return [dict(zip(keys, vals)) for vals in product(*(self.grids[k] for k in keys))]

    def gains_for(self, point: dict) -> GainSet:
        gs = GainSet(self.start_name, np.array(self.start_table, dtype=float), "sweep")
        for k, v in point.items():
            gs = gs.with_gain(self.mode, self.axis, k, v)
        label = ", ".join(f"{k} {v:.4g}" for k, v in point.items())
        return GainSet(f"sweep {self.axis}: {label}", gs.table, "vivo-bench sweep")

    def fingerprint(self) -> str:
        """What a resumed sweep must share with the file's (JSON)."""
        d = {k: v for k, v in asdict(self).items() if k != "start_name"}
        return json.dumps(d, sort_keys=True)


def make_spec(setup: str, axis: str, ranges: dict[str, str], specimen: str = "winkler",
              material: str = "CF-Issa", start: GainSet | None = None,
              speedup: float = 1.0, excitation: str = "sop") -> SweepSpec:
    """Validate the CLI's ranges ({"kp": "A:B:N", ...}) into a SweepSpec."""
    from protocols.tuning_runs import EXCITATIONS
    from rig.axes import AXES, axis_index
    if excitation not in EXCITATIONS:
        raise SweepError("--excitation", excitation, " | ".join(EXCITATIONS))
    try:
        ax = AXES[axis_index(axis)]
    except ValueError:
        raise SweepError("--axis", axis, " | ".join(AXIS_ORDER) + " (VL = SI)") from None
    if axis_mode(setup, ax) != "force":
        raise SweepError("--axis", axis, f"a force-controlled axis of {setup} (bsj: SI only)")
    if not ranges:
        raise SweepError("--kp/--ki/--kd", None, "at least one gain range")
    gs = start if start is not None else gainsets.load()
    m, a = MODE_ORDER.index("force"), AXIS_ORDER.index(ax)
    grids = {k: parse_range(f"--{k}", r, float(gs.table[m, a, GAIN_KEYS[k]]))
             for k, r in ranges.items()}
    n = math.prod(len(v) for v in grids.values())
    if n > MAX_POINTS:
        raise SweepError("--kp/--ki/--kd", n, f"at most {MAX_POINTS} points in all")
    return SweepSpec(setup, ax, specimen, material, grids, gs.table.tolist(), gs.name, speedup,
                     excitation)


def evaluate_point(job: tuple) -> dict:
    """One sweep point (runs in a worker): (spec, point, axis stiffness, servo) -> row."""
    from controllers.analysis import analyse_loop, axis_loop
    from protocols.tuning_runs import scored_run
    spec, point, stiffness, servo = job
    gs = spec.gains_for(point)
    score = scored_run(spec.setup, spec.specimen, spec.material, gs, spec.speedup,
                       excitation=spec.excitation)
    lin = analyse_loop(axis_loop(gs, spec.mode, spec.axis, stiffness, servo))
    row = dict(point)
    row.update(score.to_dict())
    row.update(gm_db=lin.gm_db, pm_deg=lin.pm_deg, wgc_hz=lin.wgc_hz)
    return row


def feasible(row: dict) -> bool:
    return (row.get("status") == "ok" and row["exit_status"] == "success" and row["stable"]
            and row["offaxis_ok"] and row["pm_deg"] >= MIN_PM_DEG)


@dataclass
class SweepResult:
    spec: SweepSpec
    rows: list                       # one dict per point, table order (index)
    wall_s: float
    resumed: int = 0                 # points taken from the file
    failed: int = 0

    @property
    def objective(self) -> str:
        return OBJECTIVE[self.spec.axis]

    def best(self) -> dict | None:
        ok = [r for r in self.rows if feasible(r)]
        return min(ok, key=lambda r: (r[self.objective], r["index"])) if ok else None

    def best_gains(self) -> GainSet | None:
        b = self.best()
        return None if b is None else self.spec.gains_for({k: b[k] for k in self.spec.grids})


def run_sweep(spec: SweepSpec, workers: int = 2, scheduler: str | None = None,
              out: str | Path | None = None, resume: bool = False, progress=None,
              overwrite: bool = False, retries: int = 1) -> SweepResult:
    """Run every point of `spec` not already in `out` (with `resume`), storing each row
    in `out` as it finishes (a new `out` may replace a file with `overwrite`);
    `progress(done, total, elapsed_s)` after each point."""
    from protocols.executor import check_reachable, run_tasks
    from protocols.sweep_table import SweepTable
    from protocols.tuning_runs import operating_point
    t0 = time.perf_counter()
    if scheduler is not None:
        check_reachable(scheduler)          # before the table is made or anything runs
    points = spec.points()
    table = SweepTable(out, spec, resume, overwrite) if out is not None else None
    rows = dict(table.rows()) if table is not None else {}
    resumed = len(rows)
    todo = [(i, p) for i, p in enumerate(points) if i not in rows]
    try:
        if todo:
            op = operating_point(spec.setup, spec.specimen, spec.material,
                                 spec.gains_for({}), None, 10.0)
            k = op.axis_stiffness(spec.axis)

            def store(o):
                if o.ok:
                    row = dict(o.value, index=o.key, status="ok", error="")
                else:
                    row = dict(_empty_row(points[o.key]), index=o.key, status="failed",
                               error=o.error)
                rows[o.key] = row
                if table is not None:
                    table.append(row)
                if progress is not None:
                    progress(len(rows), len(points), time.perf_counter() - t0)

            run_tasks(evaluate_point, [(i, (spec, p, k, op.servo)) for i, p in todo],
                      workers=workers, scheduler=scheduler, retries=retries, on_done=store)
    finally:
        if table is not None:
            table.close()
    ordered = [rows[i] for i in sorted(rows)]
    return SweepResult(spec, ordered, time.perf_counter() - t0, resumed,
                       sum(r["status"] != "ok" for r in ordered))


def _empty_row(point: dict) -> dict:
    row = dict(point)
    for name, _ in SCORE_COLUMNS + LINEAR_COLUMNS:
        row[name] = math.nan
    row.update(exit_status="", events="", stable=False, offaxis_ok=False)
    return row


def columns(spec: SweepSpec) -> list[tuple[str, str]]:
    """(name, unit) of every table column, in order."""
    return ([("index", ""), ("status", ""), ("error", "")]
            + [(k, gain_units(spec.axis, k)) for k in spec.grids]
            + SCORE_COLUMNS + LINEAR_COLUMNS + [("feasible", "")])


__all__ = ["OFFAXIS_BOUNDS", "SweepSpec", "SweepResult", "make_spec", "run_sweep",
           "parse_range", "evaluate_point", "feasible", "columns"]
