"""The laboratory's pose analysis (Appendix C of the thesis, source study section 6).

From three digitised points A, B, D on the foam top surface (in the Apple1 frame)
and the tracker frames of Apple1 and Apple2, the cage pose relative to the foam
surface:

- foam ("Sawbones", SB) frame in Apple1: y = unit(AD x AB) (inferior), z = unit(AB),
  x = y x z, origin D (`foam_frame`);
- T_A1_A2 per frame (NDI's rotation vector in deg and translation in mm of each tool;
  `tool_transforms`), the cage frame fixed to Apple2 with the SB axes and origin D
  at the first frame: T_A2_CG = inv(T_A1_A2(0)) T_A1_SB;
- T_SB_CG = inv(T_A1_SB) T_A1_A2 T_A2_CG (`cage_in_foam`), read as rotation-vector
  components (deg) and translations (mm) in SB axes, relative to the first frame.

Axial subsidence is the translation along y_SB (positive: the cage sinks);
rotational subsidence the rotation about z_SB, the axis along AB that lies in the
interface plane on the top surface (the rig's FE axis). Dropped frames (tool not
visible) are left out. SI inside (m, rad); mm and deg at the edges, as named.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    if not n > 0:
        raise ValueError(f"digitised points are degenerate (a zero-length axis {v!r})")
    return v / n


def foam_frame(A, B, D) -> np.ndarray:
    """T_A1_SB (4x4, m) from the digitised points A, B, D (m, Apple1 frame)."""
    A, B, D = (np.asarray(p, float) for p in (A, B, D))
    y = _unit(np.cross(D - A, B - A))
    z = _unit(B - A)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, D
    return T


def tool_transforms(rotvec_deg: np.ndarray, trans_mm: np.ndarray) -> np.ndarray:
    """(n, 4, 4) transforms (m) from NDI rows: rotation vector (deg), translation (mm)."""
    rotvec_deg, trans_mm = np.atleast_2d(rotvec_deg), np.atleast_2d(trans_mm)
    T = np.tile(np.eye(4), (len(rotvec_deg), 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()
    T[:, :3, 3] = trans_mm * 1e-3
    return T


def cage_in_foam(T_A1_SB: np.ndarray, T_A1_A2: np.ndarray) -> np.ndarray:
    """(n, 4, 4) T_SB_CG: the cage relative to the foam surface, identity at frame 0."""
    T_A2_CG = np.linalg.inv(T_A1_A2[0]) @ T_A1_SB
    return np.linalg.inv(T_A1_SB) @ T_A1_A2 @ T_A2_CG


@dataclass
class TrackerSubsidence:
    """The Appendix C result per visible frame (edge units in the names)."""
    time_s: np.ndarray
    rotvec_deg: np.ndarray       # (n, 3) rotation-vector components in SB axes
    translation_mm: np.ndarray   # (n, 3) translation of the cage origin in SB axes
    dropped: int                 # frames left out (a tool not visible)

    @property
    def axial_mm(self) -> np.ndarray:
        """Axial subsidence (mm): along y_SB, inferior positive."""
        return self.translation_mm[:, 1]

    @property
    def rotation_deg(self) -> np.ndarray:
        """Rotational subsidence (deg): about z_SB (along AB, the rig's FE axis)."""
        return self.rotvec_deg[:, 2]


def subsidence_from_frames(points_mm: np.ndarray, time_s: np.ndarray, a1: np.ndarray,
                           a2: np.ndarray, visible: np.ndarray | None = None) -> TrackerSubsidence:
    """Appendix C from digitised A, B, D (3, 3) mm in Apple1 and per-frame tool poses
    a1, a2 (n, 6): rotation vector (deg), translation (mm), both in the camera frame."""
    keep = np.all(np.isfinite(a1), axis=1) & np.all(np.isfinite(a2), axis=1)
    if visible is not None:
        keep &= np.asarray(visible, bool)
    if not keep.any():
        raise ValueError("no tracker frame with both tools visible")
    T_C_A1 = tool_transforms(a1[keep, :3], a1[keep, 3:])
    T_C_A2 = tool_transforms(a2[keep, :3], a2[keep, 3:])
    T_A1_A2 = np.linalg.inv(T_C_A1) @ T_C_A2
    pts = np.asarray(points_mm, float) * 1e-3
    T = cage_in_foam(foam_frame(*pts), T_A1_A2)
    rot = np.degrees(Rotation.from_matrix(T[:, :3, :3]).as_rotvec())
    trans = T[:, :3, 3] * 1e3
    # also relative to the first frame, as the laboratory's script reports them
    return TrackerSubsidence(np.asarray(time_s)[keep], rot - rot[0], trans - trans[0],
                             int((~keep).sum()))


def tracker_subsidence(f) -> TrackerSubsidence | None:
    """Appendix C on an open run file's `tracker` group (None when nothing recorded)."""
    g = f.get("tracker")
    if g is None or g["frames"].shape[0] == 0 or g["digitised_mm"].shape[0] < 3:
        return None
    rows = g["frames"][:]
    cols = list(g["frames"].attrs["columns"])
    i1, i2 = cols.index("Apple1_visible"), cols.index("Apple2_visible")
    vis = (rows[:, i1] > 0) & (rows[:, i2] > 0)
    return subsidence_from_frames(g["digitised_mm"][-3:], rows[:, 0], rows[:, i1 + 1:i1 + 7],
                                  rows[:, i2 + 1:i2 + 7], vis)
