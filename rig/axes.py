"""The six axes of the rig: names, order, units, travel limits and capacities.

This is the one place that names the axes and fixes their order; solver/ uses the
same order on plain 6-arrays (solver/specimen.py). Index: 0 AP (x), 1 ML (y),
2 SI (z, whose force channel is VL), 3 AA (rx), 4 FE (ry), 5 IE (rz). Translations
in m, rotations in rad; forces in N, moments in N.m. Compressive VL is reported
positive (+Fz: the specimen pushes the rig up).

Capacities are the published ones (source study section 1): axial +/-4500 N, AP and
ML +/-1000 N, moments FE +/-80, AA +/-60, IE +/-50 N.m. Travel limits are not given;
the defaults below are assumptions sized for a benchtop joint simulator with the
fixture datum at the specimen (change them in rig.toml).
"""
from __future__ import annotations

import math

import numpy as np

from rig.errors import RigError

AXES = ("AP", "ML", "SI", "AA", "FE", "IE")
#: Load-cell channel of each axis, same order.
CHANNELS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
#: Frame component of each axis, same order (solver's names).
COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")
ROTATIONAL = np.array([False, False, False, True, True, True])
POSE_UNITS = ("m", "m", "m", "rad", "rad", "rad")
LOAD_UNITS = ("N", "N", "N", "N.m", "N.m", "N.m")

#: Published load capacity per axis (N, N.m).
CAPACITY = np.array([1000.0, 1000.0, 4500.0, 60.0, 80.0, 50.0])
#: Default travel (+/-) per axis about the fixture datum (m, rad); assumptions.
TRAVEL = np.array([0.025, 0.025, 0.050, math.radians(20.0), math.radians(120.0),
                   math.radians(45.0)])

MODES = ("displacement", "force")
DISPLACEMENT, FORCE = 0, 1

_ALIASES = {"VL": "SI", "FZ": "SI", "FX": "AP", "FY": "ML", "MX": "AA", "MY": "FE", "MZ": "IE"}


def axis_index(name: str) -> int:
    """Index of an axis by name (AP, ML, SI/VL, AA, FE, IE or its load channel)."""
    key = str(name).upper()
    key = _ALIASES.get(key, key)
    if key not in AXES:
        raise RigError("axis", name, " | ".join(AXES) + " (VL = SI)")
    return AXES.index(key)


def mode_index(name: str) -> int:
    if name not in MODES:
        raise RigError("mode", name, " | ".join(MODES))
    return MODES.index(name)


def check_pose(pose, travel: np.ndarray = TRAVEL, what: str = "pose") -> np.ndarray:
    """A finite 6-pose within the travel limits, else RigError."""
    p = np.asarray(pose, dtype=float)
    if p.shape != (6,) or not np.isfinite(p).all():
        raise RigError(what, pose, "six finite numbers (m, rad)")
    bad = np.flatnonzero(np.abs(p) > travel)
    if bad.size:
        i = bad[0]
        raise RigError(f"{what}.{AXES[i]}", float(p[i]), f"|value| <= {travel[i]:g} {POSE_UNITS[i]}")
    return p


def check_load(axis: int, value: float, capacity: np.ndarray = CAPACITY) -> float:
    v = float(value)
    if not math.isfinite(v) or abs(v) > capacity[axis]:
        raise RigError(f"load.{AXES[axis]}", value,
                       f"|value| <= {capacity[axis]:g} {LOAD_UNITS[axis]} (capacity)")
    return v
