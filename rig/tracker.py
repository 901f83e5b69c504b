"""Optical tracker emulation: NDI-like frames of Apple1 and Apple2, digitised foam points.

The laboratory tracks the test with an NDI Polaris at 60 frames/s (SOP 11-12): tool
"Apple1" on the base plates (the global reference, fixed to the foam specimen),
tool "Apple2" on the indenter, and a digitiser to pick points on the foam surface.
`Tracker` is a runner subscriber: from the reference snapshot on (SOP 12: start
recording the trackers, then the test) it turns each `samples` block of the tick
record into the frames the camera would see between those ticks and emits them as
`tracker` documents; at the reference snapshot it emits the `digitised` points A, B,
D (Appendix C) in the Apple1 frame.

Frames: the specimen frame S is the cage's zero-load position on the foam surface
(solver/specimen.py: x across the interface, y along it, z up). Each pose is the
homogeneous 4x4 transform of the tool in the camera frame C, built exactly (rotation
vector -> matrix) from the cage pose columns of the record: T_C_A2 = T_C_S .
T_S_cage(t) . T_cage_A2. Apple2 follows the cage: in FC the indenter is welded to the
cage top; in BSJ we assume the tool is carried by the cage (the lab's Apple2 on the
BSJ indenter would see the pushrod, not the cage's rotation on the ball joint).

Frame rows (FRAME_COLUMNS): time_s, then per tool a visible flag, its rotation
vector (deg) and translation (mm) in the camera frame, NDI's reporting units; a
dropped frame has visible 0 and NaN values. Digitised points: (3, 3) mm in Apple1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

import numpy as np
from scipy.spatial.transform import Rotation

from rig.errors import RigError
from rig.layout import REC_CAGE, REC_TIME

TOOLS = ("Apple1", "Apple2")
FRAME_COLUMNS = ["time_s"] + [f"{tool}_{c}" for tool in TOOLS for c in
                              ("visible", "rx_deg", "ry_deg", "rz_deg", "x_mm", "y_mm", "z_mm")]
#: The digitised points in S (m): D at the implant position (the cage's bottom-face
#: centre), A and B on the surface so that AB runs along the interface (y) and
#: AD x AB points down (Appendix C: y_SB inferior, z_SB = AB).
POINT_OFFSETS_M = {"A": (0.008, -0.008, 0.0), "B": (0.008, 0.008, 0.0), "D": (0.0, 0.0, 0.0)}
#: Mounting (assumed): camera 1.6 m in front of the rig, looking at it; Apple1 on the
#: base plate 60 mm to the side of the specimen; Apple2 on the indenter 90 mm above.
T_C_S = (np.array([-90.0, 0.0, 180.0]), np.array([0.05, -0.10, 1.60]))
T_S_A1 = (np.array([0.0, 0.0, 30.0]), np.array([0.06, 0.0, -0.02]))
T_CAGE_A2 = (np.array([0.0, 0.0, -20.0]), np.array([0.0, 0.04, 0.09]))


@dataclass(frozen=True)
class TrackerConfig:
    frame_rate_hz: float = 60.0
    translation_noise_mm: float = 0.03
    rotation_noise_deg: float = 0.02
    drop_probability: float = 0.005
    digitiser_noise_mm: float = 0.05
    seed: int = 2024


_LIMITS = {"frame_rate_hz": (1.0, 1000.0), "translation_noise_mm": (0.0, 5.0),
           "rotation_noise_deg": (0.0, 5.0), "drop_probability": (0.0, 0.5),
           "digitiser_noise_mm": (0.0, 5.0)}


def load_tracker_config(path=None) -> TrackerConfig:
    """The tracker settings from TOML (default rig/tracker.toml), validated."""
    from controllers.errors import check_number, read_toml
    if path is None:
        import tomllib
        t = tomllib.loads(resources.files("rig").joinpath("tracker.toml").read_text())
    else:
        t = read_toml(path, RigError, "tracker")
    unknown = sorted(set(t) - set(_LIMITS) - {"seed"})
    if unknown:
        raise RigError("tracker." + unknown[0], t[unknown[0]], " | ".join([*_LIMITS, "seed"]))
    kw = {k: check_number(RigError, f"tracker.{k}", t[k], *lim) for k, lim in _LIMITS.items()
          if k in t}
    seed = t.get("seed", 2024)
    if not isinstance(seed, int) or seed < 0:
        raise RigError("tracker.seed", seed, "an integer >= 0")
    return TrackerConfig(**kw, seed=seed)


def transform(rotvec_deg, trans_m) -> np.ndarray:
    """4x4 homogeneous transform from a rotation vector (deg) and a translation (m)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()
    T[:3, 3] = trans_m
    return T


def cage_transforms(cage_pose: np.ndarray) -> np.ndarray:
    """(n, 4, 4) T_S_cage from (n, 6) cage poses (m, rad; rotation vector components)."""
    cage_pose = np.atleast_2d(cage_pose)
    T = np.tile(np.eye(4), (len(cage_pose), 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(cage_pose[:, 3:6]).as_matrix()
    T[:, :3, 3] = cage_pose[:, :3]
    return T


def pose_row(T: np.ndarray) -> np.ndarray:
    """(n, 6) rotation vector (deg) and translation (mm) of (n, 4, 4) transforms."""
    return np.hstack([np.degrees(Rotation.from_matrix(T[:, :3, :3]).as_rotvec()),
                      T[:, :3, 3] * 1e3])


class Tracker:
    """Runner subscriber that emits `tracker` frames and the `digitised` points via
    `emit(name, doc)` (the runner's emit, so the recorder gets them)."""

    def __init__(self, emit, config: TrackerConfig | None = None):
        self.emit = emit
        self.config = config or load_tracker_config()
        self.rng = np.random.default_rng(self.config.seed)
        self.tracking = False
        self.next_frame_s = 0.0
        self.T_C_S = transform(*T_C_S)
        self.T_C_A1 = self.T_C_S @ transform(*T_S_A1)
        self.T_cage_A2 = transform(*T_CAGE_A2)

    def __call__(self, name: str, doc: dict) -> None:
        if name == "snapshot" and doc.get("label") == "reference":
            self._digitise(np.asarray(doc["cage_pose"], float), doc["rig_time_s"])
        elif name == "samples" and self.tracking and len(doc["raw"]):
            self._frames(doc["raw"])
        elif name == "stop":
            self.tracking = False

    def _digitise(self, cage_ref: np.ndarray, t0: float) -> None:
        """SOP 11: A, B, D on the foam surface at the implant position, in Apple1 (mm)."""
        T_A1_S = np.linalg.inv(transform(*T_S_A1))
        sigma = self.config.digitiser_noise_mm * 1e-3
        pts = []
        for key in ("A", "B", "D"):
            p_s = cage_ref[:3] + np.array(POINT_OFFSETS_M[key]) + self.rng.normal(0.0, sigma, 3)
            pts.append((T_A1_S @ np.append(p_s, 1.0))[:3] * 1e3)
        self.emit("digitised", {"points_mm": np.array(pts), "names": ["A", "B", "D"],
                                "frame": "Apple1", "rig_time_s": t0})
        self.tracking = True
        self.next_frame_s = t0

    def _noisy(self, T: np.ndarray) -> np.ndarray:
        c = self.config
        n = len(T)
        dR = Rotation.from_rotvec(np.radians(self.rng.normal(0.0, c.rotation_noise_deg, (n, 3))))
        out = T.copy()
        out[:, :3, :3] = dR.as_matrix() @ T[:, :3, :3]
        out[:, :3, 3] += self.rng.normal(0.0, c.translation_noise_mm * 1e-3, (n, 3))
        return out

    def _frames(self, raw: np.ndarray) -> None:
        c = self.config
        t = raw[:, REC_TIME]
        dt = 1.0 / c.frame_rate_hz
        n = int(math.floor((t[-1] - self.next_frame_s) / dt + 1e-9)) + 1
        if n <= 0:
            return
        times = self.next_frame_s + dt * np.arange(n)
        self.next_frame_s = times[-1] + dt
        # the camera samples the pose at the last tick at or before each frame time
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)
        T_C_A2 = self.T_C_S @ cage_transforms(raw[k, REC_CAGE:REC_CAGE + 6]) @ self.T_cage_A2
        T_C_A1 = np.repeat(self.T_C_A1[None], n, axis=0)
        rows = np.empty((n, len(FRAME_COLUMNS)))
        rows[:, 0] = times
        rows[:, 1], rows[:, 2:8] = 1.0, pose_row(self._noisy(T_C_A1))
        rows[:, 8], rows[:, 9:15] = 1.0, pose_row(self._noisy(T_C_A2))
        dropped = self.rng.random(n) < c.drop_probability
        rows[dropped, 1:] = np.nan
        rows[dropped, 1] = rows[dropped, 8] = 0.0
        self.emit("tracker", {"frames": rows, "columns": FRAME_COLUMNS})
