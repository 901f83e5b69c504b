"""What the sensitivity study reads off one cage force ramp (solver.sph.drivers History).

Frames and signs: the SPH rig frame (z up, origin at the foam's top-surface centre);
subsidence is the cage bottom-face centre's descent (mm, + down); tilt is the
rotation that lowers the cage's end over the weak half (deg, + into the weak foam),
from the cage's rotation vector w and the unit vector d towards the weak half:
tilt = -(w x d)_z. The force is the load applied to the cage (N, + compressive: what
a test machine's load cell reads; the foam's contact force follows it within a few
percent in a quasi-static ramp), taken through its running maximum so that a value
"at 2 kN" is where the load first reached 2 kN (within REACH_TOLERANCE at the peak).

- at_forces: subsidence and tilt where the load first reaches 1, 2, 3, 4 kN (None
  beyond the ramp's peak).
- steepening: the force (N) where the tilt's slope d(tilt)/dF jumps most, on a 100 N
  grid; None where the tilt stays below TILT_FLOOR_DEG (nothing to steepen).
- reversal: the largest fall of the tilt below its running peak (deg); the tilt
  "reverses" when that exceeds REVERSAL_SHARE of the peak and REVERSAL_FLOOR_DEG.
- instantaneous centre of rotation over the last quarter of the load (from 0.75 to
  1.0 of the peak): in the plane of d and z, a rigid cage whose bottom centre sinks by
  ds while tilting by dphi (rad) turns about the point ds / dphi from its middle,
  towards the strong side (0: the middle, +8 mm: the strong-side edge of the 16 mm
  cage, large: mostly sinking); None where dphi is below ICR_MIN_TILT_RAD.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

FORCES_N = (1000.0, 2000.0, 3000.0, 4000.0)
GRID_N = 100.0
TILT_FLOOR_DEG = 0.1
REVERSAL_SHARE = 0.1
REVERSAL_FLOOR_DEG = 0.1
ICR_FROM = 0.75
ICR_MIN_TILT_RAD = 1e-4
#: Half the cage's length (mm) along the interface normal of the 'across' layout.
CAGE_HALF_LENGTH_MM = 8.0


@dataclass
class RampMetrics:
    """One ramp's figures (mm, deg, N); None where a figure does not exist."""

    peak_force_n: float
    subsidence_end_mm: float     # at the end of the ramp (its peak load)
    tilt_end_deg: float
    subsidence_mm: dict          # "1kN" .. "4kN" -> mm or None
    tilt_deg: dict               # "1kN" .. "4kN" -> deg or None
    tilt_steepens_at_n: float | None
    tilt_reversal_deg: float
    tilt_reverses: bool
    icr_toward_strong_mm: float | None
    icr_where: str
    max_ke_ratio: float

    def to_dict(self) -> dict:
        return asdict(self)


def tilt_deg(pose: np.ndarray, weak_direction) -> np.ndarray:
    """Tilt into the weak side (deg) of each pose row (x, y, z, rx, ry, rz)."""
    w = np.asarray(pose)[:, 3:6]
    d = np.asarray(weak_direction, dtype=float)
    return -np.degrees(np.cross(w, d)[:, 2])


#: A load counts as reached within this share of it (a ramp sampled short of its peak).
REACH_TOLERANCE = 1e-3


def _first_reach(top: np.ndarray, f: float) -> int | None:
    if top.size == 0 or top[-1] < f * (1.0 - REACH_TOLERANCE):
        return None
    return int(np.argmax(top >= min(f, top[-1])))


def icr_label(icr_mm: float | None, half_length_mm: float = CAGE_HALF_LENGTH_MM) -> str:
    """Words for the centre of rotation's place along the cage (strong side +)."""
    if icr_mm is None:
        return "none (no tilt)"
    a = abs(icr_mm)
    if a <= 0.25 * half_length_mm:
        return "near the middle"
    if icr_mm > 0 and 0.75 * half_length_mm <= a <= 1.25 * half_length_mm:
        return "near the strong-side edge"
    if icr_mm < 0 and 0.75 * half_length_mm <= a <= 1.25 * half_length_mm:
        return "near the weak-side edge"
    if a > 1.25 * half_length_mm:
        return "beyond the strong-side edge (mostly sinking)" if icr_mm > 0 else \
            "beyond the weak-side edge"
    return "between the middle and the strong-side edge" if icr_mm > 0 else \
        "between the middle and the weak-side edge"


def ramp_metrics(force_n, pose, weak_direction, max_ke_ratio: float = 0.0,
                 half_length_mm: float = CAGE_HALF_LENGTH_MM) -> RampMetrics:
    """The figures of one ramp from its sampled contact force (N) and cage pose (m, rad)."""
    f = np.asarray(force_n, dtype=float)
    pose = np.asarray(pose, dtype=float)
    sub = -pose[:, 2] * 1e3
    tilt = tilt_deg(pose, weak_direction)
    top = np.maximum.accumulate(f) if f.size else f
    peak = float(top[-1]) if f.size else 0.0
    at_sub, at_tilt = {}, {}
    for F in FORCES_N:
        key = f"{F / 1e3:g}kN"
        k = _first_reach(top, F)
        at_sub[key] = None if k is None else float(sub[k])
        at_tilt[key] = None if k is None else float(tilt[k])
    # tilt on a 100 N grid of the running-peak load
    grid = np.arange(GRID_N, peak + 1e-9, GRID_N)
    idx = [_first_reach(top, g) for g in grid]
    tg = np.array([tilt[i] for i in idx]) if grid.size else np.zeros(0)
    steep = None
    if tg.size >= 4 and np.max(np.abs(tg)) >= TILT_FLOOR_DEG:
        sign = 1.0 if tg[-1] >= 0 else -1.0
        slope = np.diff(sign * tg) / GRID_N
        steep = float(grid[int(np.argmax(np.diff(slope))) + 1])
    # reversal: fall below the running peak of |tilt| in the final tilt's direction
    sign = 1.0 if tilt.size == 0 or tilt[-1] >= 0 else -1.0
    st = sign * tilt
    run_peak = np.maximum.accumulate(st) if st.size else st
    fall = float(np.max(run_peak - st)) if st.size else 0.0
    peak_tilt = float(np.max(run_peak)) if st.size else 0.0
    reverses = fall > max(REVERSAL_FLOOR_DEG, REVERSAL_SHARE * peak_tilt)
    # instantaneous centre of rotation over the last quarter of the load
    icr = None
    k0 = _first_reach(top, ICR_FROM * peak)
    if k0 is not None and f.size:
        dphi = np.radians(tilt[-1] - tilt[k0])
        dsub = sub[-1] - sub[k0]
        if abs(dphi) >= ICR_MIN_TILT_RAD:
            icr = float(dsub / dphi)
    return RampMetrics(peak, float(sub[-1]) if f.size else 0.0,
                       float(tilt[-1]) if f.size else 0.0, at_sub, at_tilt, steep, fall, bool(reverses), icr,
                       icr_label(icr, half_length_mm), float(max_ke_ratio))
