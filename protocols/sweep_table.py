"""The sweep's result table on disk: one HDF5 file written row by row as points
finish (flushed each time, so an interrupted sweep keeps what finished), and its CSV.

Layout: root attributes `spec` (the sweep's JSON fingerprint: a resumed sweep must
match it), `created_by`; group `points` with one resizable dataset per column
(float64, bool, or UTF-8 strings), each with its `units` attribute; rows in the
order points finished, `index` giving the grid position.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import h5py
import numpy as np

from protocols.sweep import SweepError, SweepSpec, columns, feasible

_STR = h5py.string_dtype()
_TEXT = ("status", "error", "exit_status", "events")
_BOOL = ("stable", "offaxis_ok", "feasible")


class SweepTable:
    def __init__(self, path, spec: SweepSpec, resume: bool = False, overwrite: bool = False):
        """The table at `path`: continued (`resume`), or new (an existing file only with
        `overwrite`); the output rule of protocols/outputs.py, checked here as well so
        the Python API keeps it."""
        from protocols.outputs import check_file, prepare
        self.path = prepare(check_file("--out", path, overwrite, suffixes=(".h5", ".hdf5"),
                                       resume=resume))
        self.cols = columns(spec)
        fp = spec.fingerprint()
        if resume:
            self.f = h5py.File(self.path, "a")
            if self.f.attrs.get("spec") != fp:
                self.f.close()
                raise SweepError("--resume", str(path), "a file of the same sweep (set-up, axis, "
                                 "specimen, ranges and start gains)")
        else:
            self.f = h5py.File(self.path, "w")
            self.f.attrs["spec"] = fp
            self.f.attrs["created_by"] = "vivo-bench sweep"
            g = self.f.create_group("points")
            for name, unit in self.cols:
                dt = _STR if name in _TEXT else (bool if name in _BOOL else (
                    np.int64 if name == "index" else np.float64))
                d = g.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dt, chunks=(64,))
                d.attrs["units"] = unit
            self.f.flush()

    def rows(self) -> list[tuple[int, dict]]:
        """(index, row) of the points already stored (failed ones are run again)."""
        g = self.f["points"]
        n = g["index"].shape[0]
        out = []
        for i in range(n):
            row = {}
            for name, _ in self.cols:
                v = g[name][i]
                row[name] = v.decode() if isinstance(v, bytes) else (
                    bool(v) if name in _BOOL else (int(v) if name == "index" else float(v)))
            if row["status"] == "ok":
                out.append((row["index"], row))
        return out

    def append(self, row: dict) -> None:
        g = self.f["points"]
        row = dict(row, feasible=feasible(row))
        for name, _ in self.cols:
            d = g[name]
            d.resize((d.shape[0] + 1,))
            d[-1] = row.get(name, "" if name in _TEXT else math.nan)
        self.f.flush()

    def close(self) -> None:
        if self.f.id.valid:
            self.f.close()


def write_csv(path, spec: SweepSpec, rows: list[dict]) -> None:
    """The table as CSV, one row per point in grid order, units in the header."""
    cols = columns(spec)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([f"{n} ({u})" if u else n for n, u in cols])
        for r in rows:
            r = dict(r, feasible=feasible(r))
            w.writerow([r.get(n, "") for n, _ in cols])
