"""SIGINT / SIGTERM during a real `vivo-bench run`: the rig holds, the file says why, exit 5."""
import json
import signal
import subprocess
import sys
import time

import pytest

from protocols.outcomes import EXIT_INTERRUPTED
from protocols.recording import documents, open_run, run_status


def _steps(path):
    try:
        with open_run(path) as f:
            return [d["name"] for d in documents(f, "steps")]
    except (OSError, KeyError):
        return []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_ramp_interrupts_the_run_and_the_file_records_it(tmp_path, sig):
    out = tmp_path / "run.h5"
    # speedup 0.25: the ramp is 615 s of rig time, long enough to be caught in it
    p = subprocess.Popen([sys.executable, "-m", "protocols.cli", "run", "fc", "--speedup",
                          "0.25", "--out", str(out), "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while "ramp" not in _steps(out) and p.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    assert p.poll() is None, p.communicate()
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == EXIT_INTERRUPTED
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted" in lines[0] and sig.name in lines[0]
    s = json.loads(stdout)
    assert s["exit_status"] == "interrupted"
    with open_run(out) as f:
        st = run_status(f)
        raw = f["raw"][:]
        modes = f["modes"][:]
    assert st["exit_status"] == "interrupted" and st["reason"] == f"{sig.name} received"
    assert st["step"] == "ramp"
    # the stop's rig time is the last recorded tick, inside the 615 s ramp
    assert st["rig_time_s"] == pytest.approx(float(raw[-1, 0]), abs=1e-3)
    assert 0.0 < st["rig_time_s"] < 600.0
    # stopped short of the 4 kN peak
    assert raw[:, 3].max() < 3900.0
    assert modes.shape[0] > 0


def test_an_interrupted_compare_stops_before_bsj_and_writes_no_report(tmp_path):
    d = tmp_path / "cmp"
    p = subprocess.Popen([sys.executable, "-m", "protocols.cli", "compare", "--speedup", "0.25",
                          "--out", str(d)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    t0 = time.monotonic()
    while "ramp" not in _steps(d / "fc.h5") and p.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    _, stderr = p.communicate(timeout=60)
    assert p.returncode == EXIT_INTERRUPTED and "Traceback" not in stderr
    assert "fc run interrupted (SIGINT received)" in stderr
    with open_run(d / "fc.h5") as f:
        assert run_status(f)["exit_status"] == "interrupted"
    assert sorted(x.name for x in d.iterdir()) == ["fc.h5"]
