"""Run analysis: the summary a run prints (peak force, axial and rotational subsidence,
off-axis loads) from the filtered record.

- `peak_force_n`: the largest filtered VL of the ramp and peak hold.
- `axial_subsidence_mm`, `rotation_deg`: the cage relative to the foam surface at
  that peak, relative to the reference (after the pre-load): subsidence = descent
  of the cage's bottom-face centre; rotation about the interface axis (FE, y),
  positive towards the weaker foam. `max_rotation_deg`: the largest such rotation
  during ramp and hold.
- `offaxis_max`: the largest |filtered| Fx, Fy (N), Mx, My, Mz (N.m) during the ramp
  and hold (meaningful in FC, where those axes hold zero load).
"""
from __future__ import annotations

import math

import numpy as np

from protocols.run_engine import COLUMNS

_I = {name: i for i, name in enumerate(COLUMNS)}
LOADED_ROLES = ("ramp", "peak")


class Collector:
    """Subscriber that keeps the documents needed for the summary."""

    def __init__(self):
        self.start: dict = {}
        self.stop: dict = {}
        self.events: list[dict] = []
        self.blocks: dict[str, list[np.ndarray]] = {}
        self.snapshots: dict[str, dict] = {}
        self.steps: list[str] = []

    def __call__(self, name: str, doc: dict) -> None:
        if name == "start":
            self.start = doc
        elif name == "stop":
            self.stop = doc
        elif name == "event":
            self.events.append(doc)
        elif name == "step":
            self.steps.append(doc["name"])
        elif name == "snapshot":
            self.snapshots[doc["label"]] = doc
        elif name == "samples":
            self.blocks.setdefault(doc["role"], []).append(doc["recorded"])

    def recorded(self, roles=LOADED_ROLES) -> np.ndarray:
        parts = [b for r in roles for b in self.blocks.get(r, [])]
        return np.vstack(parts) if parts else np.zeros((0, len(COLUMNS)))


#: Summary keys of the off-axis loads and their record columns.
OFFAXIS_COLUMNS = (("fx_n", "load_Fx_n"), ("fy_n", "load_Fy_n"), ("mx_nm", "load_Mx_nm"),
                   ("my_nm", "load_My_nm"), ("mz_nm", "load_Mz_nm"))


def offaxis_max(rec: np.ndarray) -> dict:
    """The largest |filtered| Fx, Fy (N), Mx, My, Mz (N.m) over recorded rows (NaN
    when there are none)."""
    if not len(rec):
        return {key: math.nan for key, _ in OFFAXIS_COLUMNS}
    return {key: float(np.max(np.abs(rec[:, _I[c]]))) for key, c in OFFAXIS_COLUMNS}


def weak_side_of(start: dict) -> int:
    """The side of the weaker foam half (-1: x < 0, +1: x > 0) from a run's start
    document (the run engine's `weak_side`, the rig's answer). Not the specimen's own
    description: the SPH options write theirs as "-x" / "+x", and the macro-element has
    none."""
    return int(start.get("weak_side", -1))


def summarize(col: Collector, weak_side: int, reference_cage: np.ndarray | None = None) -> dict:
    """The run summary (edge units labelled) from a Collector."""
    rec = col.recorded()
    ref = np.zeros(6) if reference_cage is None else reference_cage
    out = {"peak_force_n": math.nan, "axial_subsidence_mm": math.nan, "rotation_deg": math.nan,
           "max_rotation_deg": math.nan,
           "offaxis_max": dict.fromkeys(("fx_n", "fy_n", "mx_nm", "my_nm", "mz_nm"), math.nan)}
    if len(rec):
        vl = rec[:, _I["load_Fz_n"]]
        k = int(np.argmax(vl))
        z = rec[:, _I["cage_SI"]] - ref[2]
        rot = (rec[:, _I["cage_FE"]] - ref[4]) * weak_side
        out.update(peak_force_n=float(vl[k]), axial_subsidence_mm=float(-z[k] * 1e3),
                   rotation_deg=float(np.degrees(rot[k])),
                   max_rotation_deg=float(np.degrees(np.max(np.abs(rot)))))
        out["offaxis_max"] = offaxis_max(rec)
    out["events"] = [{k: v for k, v in e.items() if k in ("name", "action", "step", "rig_time_s")}
                     for e in col.events]
    return out

