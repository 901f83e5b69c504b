"""HDF5 recording (h5py): one file per run, flushed as it goes.

Layout:
- root attributes: `metadata` (JSON of the start document: plan, setup, specimen,
  material, gains, versions, config, sample ID) and the main fields as plain
  attributes, all written before the run starts;
- `raw` (n, 25) float32 at the control tick and `recorded` (m, 25) float64 after the
  50 Hz low-pass at the record rate; column names in the `columns` attribute, SI
  units (rig/tick_loop.py);
- `steps`, `events`, `snapshots`, `status`: JSON strings, one per step / event /
  specimen snapshot (cage pose, column fields) / stop (exit status and reason);
  `snapshot_cage_pose` (k, 6) the snapshots' cage poses;
- `modes` (b, 7): per data block its first tick time and the control mode of each
  axis (0 displacement, 1 force).

Everything is created up front and the file is then switched to SWMR mode
(single writer, multiple readers), so the writer only appends and flushes after
every data block and document: a run killed at any moment keeps everything up to
the last flush, and the file opens with `h5py.File(path, "r", swmr=True)` (or after
`h5clear -s`). A completed file opens normally. Written with libver=('v110',
'latest') so the HDF5 1.10 command-line tools (h5ls, h5dump) read it. A path another run in this process is recording is refused (RecordingError)
and that run keeps its file; an existing file is only replaced with overwrite=True.
"""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from protocols.errors import RecordingError
from rig.axes import AXES

_ACTIVE: set[str] = set()
_STR = h5py.string_dtype()


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return repr(o)


def to_json(d) -> str:
    return json.dumps(d, default=_json_default)


class HDF5Recorder:
    """Subscriber writing a run's documents to one HDF5 file."""

    def __init__(self, path: str | Path, overwrite: bool = False):
        self.path = Path(path).resolve()
        key = str(self.path)
        if key in _ACTIVE:
            raise RecordingError("out", str(path), "a file no other run is recording")
        if self.path.exists() and not overwrite:
            raise RecordingError("out", str(path), "a new file (or overwrite=True / --overwrite)")
        if not self.path.parent.is_dir():
            raise RecordingError("out", str(path), "a path in an existing directory")
        self.overwrite = overwrite
        self.f = None

    def __call__(self, name: str, doc: dict) -> None:
        if name == "start":
            self._open(doc)
        elif self.f is None:
            return
        elif name == "samples":
            self._append("raw", doc["raw"].astype(np.float32))
            self._append("recorded", doc["recorded"])
            if len(doc["raw"]):
                self._append("modes", np.concatenate([doc["raw"][:1, 0], doc["modes"]])[None, :])
        elif name in ("step", "event"):
            self._append(name + "s", np.array([to_json(doc)], dtype=object))
        elif name == "snapshot":
            self._append("snapshots", np.array([to_json(doc)], dtype=object))
            self._append("snapshot_cage_pose", np.asarray(doc["cage_pose"], float)[None, :])
        elif name in ("tracker", "digitised"):
            _append_tracker(self, name, doc)
        elif name == "stop":
            self._append("status", np.array([to_json(doc)], dtype=object))
            self.f.flush()
            self.close()
            return
        self.f.flush()

    def _open(self, doc: dict) -> None:
        _ACTIVE.add(str(self.path))
        self.f = h5py.File(self.path, "w", libver=("v110", "latest"))
        self.f.attrs["metadata"] = to_json(doc)
        for k in ("uid", "setup", "material", "sample_id", "plan"):
            if k in doc:
                self.f.attrs[k] = str(doc[k])
        self.f.attrs["specimen"] = str(doc.get("specimen", {}).get("name", ""))
        from protocols.run_engine import COLUMNS
        for name, dtype, chunk in (("raw", np.float32, 4096), ("recorded", np.float64, 256)):
            ds = self.f.create_dataset(name, shape=(0, len(COLUMNS)), maxshape=(None, len(COLUMNS)),
                                       dtype=dtype, chunks=(chunk, len(COLUMNS)))
            ds.attrs["columns"] = list(COLUMNS)
            ds.attrs["units"] = "SI: s, N, N.m, m, rad"
        for name in ("steps", "events", "snapshots", "status"):
            self.f.create_dataset(name, shape=(0,), maxshape=(None,), dtype=_STR, chunks=(64,))
        self.f.create_dataset("snapshot_cage_pose", shape=(0, 6), maxshape=(None, 6),
                              dtype=np.float64, chunks=(16, 6))
        modes = self.f.create_dataset("modes", shape=(0, 7), maxshape=(None, 7), dtype=np.float64,
                                      chunks=(64, 7))
        modes.attrs["columns"] = ["time_s"] + [f"mode_{a}" for a in AXES]
        modes.attrs["codes"] = "0 displacement, 1 force"
        _create_tracker(self.f)
        self.f.swmr_mode = True
        self.f.flush()

    def _append(self, name: str, rows: np.ndarray) -> None:
        ds = self.f[name]
        n = ds.shape[0]
        ds.resize(n + len(rows), axis=0)
        ds[n:] = rows

    def close(self) -> None:
        if self.f is not None:
            self.f.close()
            self.f = None
            _ACTIVE.discard(str(self.path))


def _create_tracker(f: h5py.File) -> None:
    """`tracker/frames` (k, 15): NDI-like frames (rig/tracker.py FRAME_COLUMNS);
    `tracker/digitised_mm` (3, 3): foam points A, B, D in the Apple1 frame (mm).
    Created up front (SWMR files cannot add datasets later), empty without a tracker."""
    from rig.tracker import FRAME_COLUMNS
    g = f.create_group("tracker")
    fr = g.create_dataset("frames", shape=(0, len(FRAME_COLUMNS)), maxshape=(None, len(FRAME_COLUMNS)),
                          dtype=np.float64, chunks=(600, len(FRAME_COLUMNS)))
    fr.attrs["columns"] = FRAME_COLUMNS
    fr.attrs["units"] = "s; visible flag (0 = dropped frame, NaN pose); rotation vector deg; mm"
    fr.attrs["frame"] = "each tool in the camera frame"
    pts = g.create_dataset("digitised_mm", shape=(0, 3), maxshape=(None, 3), dtype=np.float64,
                           chunks=(3, 3))
    pts.attrs["rows"] = ["A", "B", "D"]
    pts.attrs["units"] = "mm, Apple1 frame"


def _append_tracker(rec: "HDF5Recorder", name: str, doc: dict) -> None:
    if name == "tracker":
        rec._append("tracker/frames", np.asarray(doc["frames"], np.float64))
    else:
        rec._append("tracker/digitised_mm", np.asarray(doc["points_mm"], np.float64))


def open_run(path: str | Path) -> h5py.File:
    """Open a run file read-only; SWMR read so a killed run's file opens as well."""
    return h5py.File(path, "r", swmr=True)


def run_status(f: h5py.File) -> dict:
    """The stop document of an open run file ({} when the run never stopped)."""
    rows = f["status"].asstr()[:]
    return json.loads(rows[-1]) if len(rows) else {}


def documents(f: h5py.File, name: str) -> list[dict]:
    """The JSON documents of `steps`, `events` or `snapshots`."""
    return [json.loads(x) for x in f[name].asstr()[:]]
