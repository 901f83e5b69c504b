"""HDF5 recording (h5py): one file per run, flushed as it goes, describing itself.

Layout (every name and unit readable with h5dump / HDFView, no JSON to parse):
- root attributes: `layout` (this layout's name), uid, plan, setup, specimen,
  material, sample_id; group `/metadata`: the whole start document (plan, set-up,
  specimen, material, gains, versions, rig config) as attributes, one sub-group per
  nested table (`/metadata/gains/force/SI` has kp, ki, ...);
- `raw` (n, 25) float32 at the control tick and `recorded` (m, 25) float64 after the
  50 Hz low-pass at the record rate; per column the attributes `columns` (name),
  `units` (s, N, N.m, m, rad) and `descriptions` (what it is and its sign convention);
  chunked, and compressed once the run stops (gzip level 1 with byte shuffle: the
  standard filter every HDF5 1.10 tool reads);
- `steps`, `events`, `status` (stop document), `snapshots`: compound datasets, one
  row per document, with their numbers as typed fields (rig_time_s, loads (6),
  pose (6), cage_pose (6), wrench (6), ...) and an `extra` text field for the few
  keys a document may add; `/snapshot_fields/<label>/<field>`: the specimen's
  per-column fields of each snapshot (written when the run stops);
- `modes` (b, 7): per data block its first tick time and the control mode of each
  axis (0 displacement, 1 force).

Everything is created up front and the file is then switched to SWMR mode
(single writer, multiple readers), so the writer only appends and flushes after
every data block and document: a run killed at any moment keeps everything up to
the last flush, and the file opens with `h5py.File(path, "r", swmr=True)` (or after
`h5clear -s`). When the run stops the file is rewritten once, compressed and with the
snapshot fields added (SWMR forbids new objects; see `_finalize`); a killed run's
file stays as it was flushed, uncompressed. Written with libver=('v110', 'latest')
so the HDF5 1.10 command-line tools (h5ls, h5dump) read it. A path another run in
this process is recording is refused (RecordingError) and that run keeps its file;
an existing file is only replaced with overwrite=True. `metadata(f)`,
`documents(f, name)` and `run_status(f)` read the documents back as dicts.
"""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from protocols.errors import RecordingError
from rig.axes import AXES, CHANNELS, LOAD_UNITS, POSE_UNITS

LAYOUT = "vivo-bench run v2"
_ACTIVE: set[str] = set()
_STR = h5py.string_dtype()
_LIBVER = ("v110", "latest")
#: gzip (deflate) level 1 with shuffle. The raw record's float32 noise hardly compresses:
#: on a full FC run (166 k ticks, 20.2 MB uncompressed) level 4 gave 11.7 MB in 1.11 s of
#: CPU, level 1 with 16384-row chunks 12.1 MB in 0.81 s; compressing is most of what
#: recording a run costs, so the faster level.
COMPRESSION = {"compression": "gzip", "compression_opts": 1, "shuffle": True}
#: Rows per chunk of the record datasets (raw at the tick, recorded at the record rate).
_CHUNK_ROWS = {"raw": 16384, "recorded": 512}

_V6 = (np.float64, (6,))
STEP_DTYPE = np.dtype([("name", _STR), ("sop", _STR), ("description", _STR),
                       ("rig_time_s", np.float64), ("extra", _STR)])
EVENT_DTYPE = np.dtype([("name", _STR), ("action", _STR), ("step", _STR),
                        ("rig_time_s", np.float64), ("loads", _V6), ("pose", _V6),
                        ("extra", _STR)])
STATUS_DTYPE = np.dtype([("exit_status", _STR), ("reason", _STR), ("rig_time_s", np.float64),
                         ("wall_s", np.float64), ("extra", _STR)])
SNAPSHOT_DTYPE = np.dtype([("label", _STR), ("rig_time_s", np.float64), ("cage_pose", _V6),
                           ("wrench", _V6)])
_DOC_DTYPES = {"steps": STEP_DTYPE, "events": EVENT_DTYPE, "status": STATUS_DTYPE,
               "snapshots": SNAPSHOT_DTYPE}
_FIELD_UNITS = {"loads": "N, N, N, N.m, N.m, N.m (Fx Fy Fz Mx My Mz)",
                "pose": "m, m, m, rad, rad, rad (AP ML SI AA FE IE)",
                "cage_pose": "m, m, m, rad, rad, rad (AP ML SI AA FE IE)",
                "wrench": "N, N, N, N.m, N.m, N.m (on the rig, Fx Fy Fz Mx My Mz)",
                "rig_time_s": "s", "wall_s": "s"}

_FRAME = ("rig frame: x AP, y ML, z SI (up), rotations AA about x, FE about y, IE about z, "
          "right-handed")


def column_info(name: str) -> tuple[str, str]:
    """(unit, description with sign convention) of a record column name."""
    if name == "time_s":
        return "s", "rig time since the first tick"
    kind, _, rest = name.partition("_")
    if kind == "load":
        ch = rest.split("_")[0]
        a = CHANNELS.index(ch)
        return LOAD_UNITS[a], (f"load cell {ch} ({AXES[a]} axis), the specimen's load on the "
                               f"rig; compressive VL positive (+Fz pushes the rig up); {_FRAME}")
    if rest in AXES:
        a = AXES.index(rest)
        what = {"pose": "actuator position (encoder) about the fixture datum",
                "setpoint": "controller setpoint (a position, or a load in N / N.m while the "
                            "axis is in force control: see /modes)",
                "cage": "cage pose relative to the foam surface (cage_SI < 0: subsidence)"}[kind]
        unit = POSE_UNITS[a] if kind != "setpoint" else f"{POSE_UNITS[a]} or {LOAD_UNITS[a]}"
        return unit, f"{rest} {what}; {_FRAME}"
    return "", ""


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return repr(o)


def to_json(d) -> str:
    return json.dumps(d, default=_json_default)


def _attr_value(v):
    """A value h5py stores as a plain attribute, or None (then it becomes a sub-group)."""
    if v is None:
        return "none"
    if isinstance(v, (bool, np.bool_)):
        return np.bool_(v)
    if isinstance(v, (int, float, np.integer, np.floating, str)):
        return v
    if isinstance(v, (list, tuple, np.ndarray)):
        a = np.asarray(v) if len(v) else np.zeros(0)
        if a.dtype.kind in "fiub":
            return a
        if all(isinstance(x, str) for x in v):
            return np.array(list(v), dtype=_STR)
        return to_json(v)
    return None if isinstance(v, dict) else repr(v)


def write_attrs(group: h5py.Group, d: dict) -> None:
    """A nested dict as attributes of `group`, one sub-group per nested dict."""
    for k, v in d.items():
        val = _attr_value(v)
        if val is None:
            write_attrs(group.require_group(str(k)), v)
        else:
            group.attrs[str(k)] = val


def read_attrs(group: h5py.Group) -> dict:
    """The inverse of write_attrs (arrays as lists, the 'none' marker as None)."""
    out = {}
    for k, v in group.attrs.items():
        if isinstance(v, bytes):
            v = v.decode()
        if isinstance(v, np.ndarray):
            v = [x.decode() if isinstance(x, bytes) else x for x in v.tolist()]
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = None if v == "none" else v
    for k, g in group.items():
        if isinstance(g, h5py.Group):
            out[k] = read_attrs(g)
    return out


def _v6(x) -> np.ndarray:
    a = np.zeros(6) if x is None else np.asarray(x, float).ravel()
    return a if a.size == 6 else np.full(6, np.nan)


def _row(name: str, doc: dict) -> np.ndarray:
    dt = _DOC_DTYPES[name]
    row = np.zeros(1, dtype=dt)
    fixed = [f for f in dt.names if f != "extra"]
    for f in fixed:
        v = doc.get(f)
        if dt[f].shape == (6,):
            row[f] = _v6(v)
        elif dt[f] == np.float64:
            row[f] = np.nan if v is None else float(v)
        else:
            row[f] = "" if v is None else str(v)
    if "extra" in dt.names:
        row["extra"] = to_json({k: v for k, v in doc.items() if k not in fixed})
    return row


def _doc(name: str, rec) -> dict:
    dt = _DOC_DTYPES[name]
    d = {}
    for f in dt.names:
        v = rec[f]
        if f == "extra":
            d.update(json.loads(v.decode() if isinstance(v, bytes) else v))
        elif dt[f].shape == (6,):
            d[f] = np.asarray(v).tolist()
        elif dt[f] == np.float64:
            d[f] = float(v)
        else:
            d[f] = v.decode() if isinstance(v, bytes) else str(v)
    return d


class HDF5Recorder:
    """Subscriber writing a run's documents to one HDF5 file."""

    def __init__(self, path: str | Path, overwrite: bool = False):
        self.path = Path(path).resolve()
        key = str(self.path)
        if key in _ACTIVE:
            raise RecordingError("out", str(path), "a file no other run is recording")
        if self.path.is_dir():
            raise RecordingError("out", str(path), "a file path (this is a folder)")
        if self.path.exists() and not overwrite:
            raise RecordingError("out", str(path), "a new file (or --overwrite)")
        if not self.path.parent.is_dir():
            raise RecordingError("out", str(path), "a path in an existing folder")
        self.overwrite = overwrite
        self.f = None
        self._fields: dict[str, dict] = {}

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
            self._append(name + "s", _row(name + "s", doc))
        elif name == "snapshot":
            self._append("snapshots", _row("snapshots", doc))
            self._append("snapshot_cage_pose", np.asarray(doc["cage_pose"], float)[None, :])
            self._fields[str(doc.get("label", len(self._fields)))] = {
                k: np.asarray(v) for k, v in doc.items()
                if k not in SNAPSHOT_DTYPE.names and np.ndim(v) >= 1}
        elif name in ("tracker", "digitised"):
            _append_tracker(self, name, doc)
        elif name == "stop":
            self._append("status", _row("status", doc))
            self.f.flush()
            self.close()
            return
        self.f.flush()

    def _open(self, doc: dict) -> None:
        _ACTIVE.add(str(self.path))
        self.f = h5py.File(self.path, "w", libver=_LIBVER)
        f = self.f
        f.attrs["layout"] = LAYOUT
        for k in ("uid", "setup", "material", "sample_id", "plan"):
            if k in doc:
                f.attrs[k] = str(doc[k])
        f.attrs["specimen"] = str(doc.get("specimen", {}).get("name", ""))
        write_attrs(f.create_group("metadata"), doc)
        from protocols.run_engine import COLUMNS
        info = [column_info(c) for c in COLUMNS]
        for name, dtype, what in (
                ("raw", np.float32, "every control tick, unfiltered"),
                ("recorded", np.float64, "after the 50 Hz low-pass, at the record rate")):
            ds = f.create_dataset(name, shape=(0, len(COLUMNS)), maxshape=(None, len(COLUMNS)),
                                  dtype=dtype, chunks=(_CHUNK_ROWS[name], len(COLUMNS)))
            ds.attrs["description"] = f"one row per sample ({what}); columns below, SI units"
            ds.attrs["columns"] = np.array(list(COLUMNS), dtype=_STR)
            ds.attrs["units"] = np.array([u for u, _ in info], dtype=_STR)
            ds.attrs["descriptions"] = np.array([d for _, d in info], dtype=_STR)
        for name, dt in _DOC_DTYPES.items():
            ds = f.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dt, chunks=(64,))
            ds.attrs["units"] = np.array([f"{n}: {_FIELD_UNITS[n]}" for n in dt.names
                                          if n in _FIELD_UNITS], dtype=_STR)
        ds = f.create_dataset("snapshot_cage_pose", shape=(0, 6), maxshape=(None, 6),
                              dtype=np.float64, chunks=(16, 6))
        ds.attrs["units"] = np.array(POSE_UNITS, dtype=_STR)
        ds.attrs["columns"] = np.array(AXES, dtype=_STR)
        modes = f.create_dataset("modes", shape=(0, 7), maxshape=(None, 7), dtype=np.float64,
                                 chunks=(64, 7))
        modes.attrs["columns"] = np.array(["time_s"] + [f"mode_{a}" for a in AXES], dtype=_STR)
        modes.attrs["codes"] = "0 displacement, 1 force"
        _create_tracker(f)
        f.swmr_mode = True
        f.flush()

    def _append(self, name: str, rows: np.ndarray) -> None:
        ds = self.f[name]
        n = ds.shape[0]
        ds.resize(n + len(rows), axis=0)
        ds[n:] = rows

    def close(self) -> None:
        if self.f is None:
            return
        self.f.close()
        self.f = None
        try:
            _finalize(self.path, self._fields)
        finally:
            _ACTIVE.discard(str(self.path))


def _finalize(path: Path, fields: dict[str, dict]) -> None:
    """Rewrite a stopped run's file compactly: `raw` and `recorded` compressed in whole
    chunks, the snapshot fields added (SWMR forbids new objects while recording).

    While recording, rows are appended uncompressed after every block so a killed run
    keeps them; compressing those growing chunks would rewrite each chunk at every
    flush and leave the old copies as dead space (a compressed SWMR file came out
    larger than an uncompressed one). The new file replaces the old one atomically."""
    import os
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(path, "r") as src, h5py.File(tmp, "w", libver=_LIBVER) as dst:
        for k, v in src.attrs.items():
            dst.attrs[k] = v
        for name, obj in src.items():
            if name in ("raw", "recorded"):
                data = obj[:]
                chunk = (max(1, min(len(data), _CHUNK_ROWS[name])), data.shape[1])
                ds = dst.create_dataset(name, data=data, maxshape=(None, data.shape[1]),
                                        chunks=chunk, **COMPRESSION)
                for k, v in obj.attrs.items():
                    ds.attrs[k] = v
            else:
                src.copy(obj, dst, name=name)
        if fields:
            top = dst.create_group("snapshot_fields")
            top.attrs["description"] = ("the specimen's state fields at each snapshot "
                                        "(per column of the reduced specimen)")
            for label, fd in fields.items():
                g = top.require_group(label)
                for k, v in fd.items():
                    g.create_dataset(k, data=v)
    os.replace(tmp, path)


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


def metadata(f: h5py.File) -> dict:
    """The start document of an open run file, as written (nested dicts)."""
    return read_attrs(f["metadata"])


def run_status(f: h5py.File) -> dict:
    """The stop document of an open run file ({} when the run never stopped)."""
    ds = f["status"]
    return _doc("status", ds[-1]) if len(ds) else {}


def documents(f: h5py.File, name: str) -> list[dict]:
    """The documents of `steps`, `events` or `snapshots` (a snapshot with its fields)."""
    docs = [_doc(name, r) for r in f[name][:]]
    if name == "snapshots" and "snapshot_fields" in f:
        for d in docs:
            g = f["snapshot_fields"].get(d["label"])
            if g is not None:
                d.update({k: ds[()].tolist() for k, ds in g.items()})
    return docs
