"""HDF5 recording: contents, flushing (a SIGKILLed run keeps its data), file guards."""
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from protocols.errors import RecordingError
from protocols.recording import HDF5Recorder, documents, metadata, open_run, run_status
from protocols.sop import run_sop

ROOT = Path(__file__).resolve().parents[1]


def test_run_file_holds_metadata_raw_filtered_events_and_snapshots(tmp_path):
    out = tmp_path / "fc.h5"
    s = run_sop("fc", speedup=100.0, out=out, sample="SB-1213-02-B")
    with h5py.File(out, "r") as f:            # a completed file opens without SWMR
        meta = metadata(f)
        assert meta["sample_id"] == "SB-1213-02-B" and meta["setup"] == "fc"
        # the default specimen, its calibration's provenance with it
        assert meta["specimen"]["name"] == "macro" and meta["material"] == "CF-Issa"
        assert meta["specimen"]["calibration"] == "macro_CF-Issa.toml"
        assert meta["specimen"]["calibration_resolution_per_edge"] >= 8
        assert meta["gains"]["name"] == "pre-calibrated servo response"
        assert "numba" in meta["versions"]
        assert meta["rig_config"]["clock"]["tick_s"] == 0.001
        assert run_status(f)["exit_status"] == "success"
        n_raw, n_rec = f["raw"].shape[0], f["recorded"].shape[0]
        # every tick is in `raw`; `recorded` is the 100 Hz record of the same run
        assert n_raw == round(s["sim_s"] / 1e-3)
        assert n_rec == pytest.approx(n_raw / 10, abs=len(f["steps"]) + 10)
        assert list(f["raw"].attrs["columns"])[3] == "load_Fz_n"
        snaps = {d["label"]: d for d in documents(f, "snapshots")}
        assert set(snaps) == {"reference", "peak", "end"}
        # the element's state: one plastic settlement per quarter-footing, crushed at 4 kN
        assert len(snaps["peak"]["patch_plastic_settlement_m"]) == 4
        assert min(snaps["peak"]["patch_plastic_settlement_m"]) > 0.0
        # subsidence is the peak pose relative to the reference snapshot (2.2 um down
        # after the pre-load); the snapshot at the end of the peak hold differs from
        # the filtered peak row by ~0.1 um (VL held within 2 N): 1 um tells them apart
        snap = f["snapshot_cage_pose"][:]
        assert snap[1, 2] - snap[0, 2] == pytest.approx(-s["axial_subsidence_mm"] * 1e-3,
                                                        abs=1e-6)
        # the SOP's "50 Hz data filter", as configured for this run
        assert meta["rig_config"]["acquisition"] == {"filter_hz": 50.0, "filter_order": 2,
                                                     "record_rate_hz": 100.0}
        modes = f["modes"][:]
        # FC: pre-load with only VL in force control, the ramp with all six
        assert modes[0, 1:].tolist() == [0, 0, 1, 0, 0, 0] and (modes[1:-1, 1:] == 1).any(axis=0).all()
        steps = [d["name"] for d in documents(f, "steps")]
        assert "ramp" in steps and "return" in steps
        # the file describes itself: a unit and a sign convention per column
        cols = list(f["recorded"].attrs["columns"].astype(str))
        units = dict(zip(cols, f["recorded"].attrs["units"].astype(str)))
        assert units["time_s"] == "s" and units["load_Fz_n"] == "N"
        assert units["load_My_nm"] == "N.m" and units["cage_SI"] == "m"
        assert units["cage_FE"] == "rad" and units["pose_IE"] == "rad"
        desc = dict(zip(cols, f["recorded"].attrs["descriptions"].astype(str)))
        assert "compressive VL positive" in desc["load_Fz_n"]
        # documents are typed rows and groups, not JSON text
        assert f["steps"].dtype.names[:4] == ("name", "sop", "description", "rig_time_s")
        assert f["metadata"]["gains"]["force"]["SI"].attrs["kp"] >= 0.0
        assert f["metadata"].attrs["sample_id"] == "SB-1213-02-B"
        assert f["raw"].compression == "gzip" and f["recorded"].compression == "gzip"
        # the peak snapshot's wrench is the specimen's load at the peak (was all zeros)
        peak = f["snapshots"][1]
        assert peak["label"].decode() == "peak"
        assert peak["wrench"][2] == pytest.approx(s["peak_force_n"], rel=0.01)
        assert snaps["peak"]["wrench"][2] == pytest.approx(s["peak_force_n"], rel=0.01)
        rec = f["recorded"][:]
        assert not ((rec != 0) & (np.abs(rec) < np.finfo(float).tiny)).any()


def test_recorder_writes_hdf5_1_10_compatible_files(tmp_path):
    rec = HDF5Recorder(tmp_path / "x.h5")
    rec("start", {"uid": "u", "setup": "fc"})
    try:
        low, high = rec.f.id.get_access_plist().get_libver_bounds()
        assert low == h5py.h5f.LIBVER_V110
    finally:
        rec("stop", {"exit_status": "success", "reason": "test"})


def test_a_killed_run_keeps_everything_up_to_the_last_flush(tmp_path):
    out = tmp_path / "killed.h5"
    script = textwrap.dedent(f"""
        import sys, time
        from protocols.sop import run_sop
        def hang(name, doc):
            if name == "samples" and doc["role"] == "ramp":
                print("FLUSHED", flush=True)
                time.sleep(600)
        run_sop("fc", speedup=1.0, out={str(out)!r}, subscribers=(hang,))
    """)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, env=env)
    try:
        assert p.stdout.readline().strip() == b"FLUSHED"
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    with open_run(out) as f:
        # pre-load (1.2 s) plus the first 5 s chunk of the ramp, flushed before the hang
        assert f["raw"].shape[0] >= 6000
        assert f["raw"][-1, 3] > 100.0                       # VL already ramping
        assert "metadata" in f and run_status(f) == {}
        assert len(f["steps"]) >= 5


def test_a_file_being_recorded_is_kept_and_existing_files_are_not_replaced(tmp_path):
    out = tmp_path / "busy.h5"
    tried = []

    def second_run(name, doc):
        if name == "step" and doc["name"] == "ramp" and not tried:
            with pytest.raises(RecordingError, match="out"):
                run_sop("bsj", speedup=100.0, out=out)
            tried.append(True)
    s = run_sop("fc", speedup=100.0, out=out, subscribers=(second_run,))
    assert tried and s["exit_status"] == "success"
    with open_run(out) as f:
        assert f.attrs["setup"] == "fc" and run_status(f)["exit_status"] == "success"
    size = out.stat().st_size
    with pytest.raises(RecordingError, match="overwrite"):
        run_sop("fc", speedup=100.0, out=out)
    assert out.stat().st_size == size


@pytest.mark.skipif(shutil.which("h5ls") is None or shutil.which("h5dump") is None,
                    reason="HDF5 command-line tools (hdf5-tools) not installed")
def test_hdf5_1_10_tools_read_the_run_file(tmp_path):
    out = tmp_path / "tools.h5"
    run_sop("bsj", speedup=100.0, out=out)
    listing = subprocess.run(["h5ls", "-r", str(out)], capture_output=True, text=True, check=True)
    for name in ("/raw", "/recorded", "/steps", "/events", "/status", "/snapshots"):
        assert name in listing.stdout
    dump = subprocess.run(["h5dump", "-d", "/status", str(out)], capture_output=True, text=True,
                          check=True)
    assert '"success"' in dump.stdout and "exit_status" in dump.stdout
    # the compressed record and its per-column units read with the 1.10 tools
    dump = subprocess.run(["h5dump", "-p", "-H", "-d", "/recorded", str(out)],
                          capture_output=True, text=True, check=True)
    assert "COMPRESSION DEFLATE" in dump.stdout
    units = subprocess.run(["h5dump", "-a", "/recorded/units", str(out)], capture_output=True,
                           text=True, check=True)
    assert '"N.m"' in units.stdout and '"rad"' in units.stdout
    meta = subprocess.run(["h5dump", "-a", "/metadata/gains/force/SI/kp", str(out)],
                          capture_output=True, text=True, check=True)
    assert "kp" in meta.stdout
