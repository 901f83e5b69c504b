"""Coordinate settings for commanding and reporting poses: Cartesian and Grood & Suntay.

Internally a pose is (x, y, z, rx, ry, rz): translations along the rig axes and the
Cartesian-setting angles, rotations about the fixed rig axes x (AA), then y (FE),
then z (IE): R = Rz(rz) Ry(ry) Rx(rx). For the small rotations of these tests the
angles equal the small-angle components the specimen uses.

Grood & Suntay joint coordinate system (JCS), as the rig offers it: e1 = the fixed
body's y axis (flexion-extension, FE), e3 = the moving body's z axis (internal-
external rotation, IE), e2 = e3 x e1 normalised (the floating axis, AA):
R = Ry(fe) Rx(aa) Rz(ie). Translations are the components along e1, e2 and e3
(AP-like, floating and SI-like). Rotations about one axis read the same in both
settings; combined rotations differ at second order.
"""
from __future__ import annotations

import numpy as np

from rig.errors import RigError

SETTINGS = ("cartesian", "grood_suntay")


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def matrix(rot, setting: str = "cartesian") -> np.ndarray:
    """Rotation matrix of three angles (rad) given in a setting: (AA, FE, IE) order."""
    aa, fe, ie = (float(v) for v in rot)
    if setting == "cartesian":
        return _rz(ie) @ _ry(fe) @ _rx(aa)
    if setting == "grood_suntay":
        return _ry(fe) @ _rx(aa) @ _rz(ie)
    raise RigError("coordinates", setting, " | ".join(SETTINGS))


def angles(R: np.ndarray, setting: str = "cartesian") -> np.ndarray:
    """(AA, FE, IE) angles (rad) of a rotation matrix in a setting."""
    if setting == "cartesian":
        fe = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
        return np.array([np.arctan2(R[2, 1], R[2, 2]), fe, np.arctan2(R[1, 0], R[0, 0])])
    if setting == "grood_suntay":
        aa = -np.arcsin(np.clip(R[1, 2], -1.0, 1.0))
        return np.array([aa, np.arctan2(R[0, 2], R[2, 2]), np.arctan2(R[1, 0], R[1, 1])])
    raise RigError("coordinates", setting, " | ".join(SETTINGS))


def jcs_axes(R: np.ndarray) -> np.ndarray:
    """Rows e1 (fixed y), e2 (floating), e3 (moving z) of the JCS for rotation R."""
    e1 = np.array([0.0, 1.0, 0.0])
    e3 = R[:, 2]
    e2 = np.cross(e3, e1)
    n = np.linalg.norm(e2)
    if n < 1e-12:
        raise RigError("pose", "gimbal lock", "|AA| < 90 deg for the Grood & Suntay setting")
    return np.vstack([e1, e2 / n, e3])


def to_setting(pose, setting: str) -> np.ndarray:
    """An internal (Cartesian) pose expressed in `setting`: translations, then angles."""
    p = np.asarray(pose, dtype=float)
    if setting == "cartesian":
        return p.copy()
    R = matrix(p[3:], "cartesian")
    out = np.empty(6)
    out[:3] = jcs_axes(R) @ p[:3]
    out[3:] = angles(R, setting)
    return out


def from_setting(pose, setting: str) -> np.ndarray:
    """The internal (Cartesian) pose of a pose given in `setting` (inverse of to_setting)."""
    q = np.asarray(pose, dtype=float)
    if setting == "cartesian":
        return q.copy()
    R = matrix(q[3:], setting)
    out = np.empty(6)
    out[:3] = np.linalg.solve(jcs_axes(R), q[:3])
    out[3:] = angles(R, "cartesian")
    return out
