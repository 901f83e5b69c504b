"""The console driven through a pipe, as a script or a test drives it."""
import subprocess
import sys

import numpy as np
import pytest

from controllers.gains import load
from protocols.recording import documents, open_run, run_status

SOP_STEPS = ["warm-up", "fixture set-up", "specimen", "rig settings", "control parameters",
             "ramp", "return"]


def console(tmp_path, script, *args):
    out = tmp_path / "console.h5"
    p = subprocess.run([sys.executable, "-m", "protocols.cli", "console", *args, "--out", str(out)],
                       input=script, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    return p, out


def test_every_sop_step_in_order_with_refusals_a_jog_and_a_gain_change(tmp_path):
    script = "\n".join([
        "status", "next",
        "next ramp",                      # refused: before auto-zero and pre-load
        "mode SI force",                  # refused: force control before auto-zero
        "jog SI 0.2", "jog SI -0.2",
        "jog SI 80",                      # refused: past the 50 mm SI travel
        "next", "next", "next",
        "gains SI ki=1e-4", "n",          # the linear analysis says unstable: declined
        "gains SI kp=1e-6",               # stable: applied
        "next", "status", "next", "plot", "next",
        f"save {tmp_path / 'g.toml'}", "quit", ""])
    p, out = console(tmp_path, script, "fc", "--speedup", "10")
    assert p.returncode == 0, p.stdout + p.stderr
    text = p.stdout
    heads = [ln for ln in text.splitlines() if ln.startswith("step ")]
    assert heads == [f"step {k}/7: {n}" for k, n in enumerate(SOP_STEPS, 1)]
    refused = [ln for ln in text.splitlines() if ln.startswith("refused:")]
    assert len(refused) == 3
    assert "auto-zero and pre-load" in refused[0] and "next is step 2/7" in refused[0]
    assert "auto_zero" in refused[1] and "travel of SI" in refused[2]
    assert "the linear analysis says this loop is unstable" in text and "gains unchanged" in text
    assert "jog SI: 0.0000 mm -> 0.20" in text
    assert "AP   │ force" in text and "VL hard stop +/-9 mm: pose.SI" in text
    assert "run ended: success" in text and "closed (status success" in text
    assert (tmp_path / "console-plot1.png").stat().st_size > 10_000
    saved = load(tmp_path / "g.toml")
    assert saved.table[1, 2, 0] == 1e-6                          # force.SI.kp
    assert saved.table[1, 2, 1] == load().table[1, 2, 1]         # ki unchanged (declined)
    with open_run(out) as f:
        st = run_status(f)
        steps = [d["name"] for d in documents(f, "steps") if d["name"] != "mount"]
        rec = f["recorded"][:]
    assert st["exit_status"] == "success" and steps == SOP_STEPS
    assert rec[:, 3].max() == pytest.approx(4000.0, abs=5.0)     # the ramp reached 4 kN
    # the jogs are recorded: SI position 0.2 mm up before the pre-load
    assert np.abs(rec[rec[:, 0] < 1.2, 9]).max() == pytest.approx(2e-4, abs=2e-5)


def test_quitting_mid_run_holds_the_rig_and_closes_the_file_complete(tmp_path):
    p, out = console(tmp_path, "next\nnext\nnext\nnext\nquit\n", "bsj", "--speedup", "10")
    assert p.returncode == 4, p.stdout + p.stderr                # aborted (outcomes.py)
    assert "quit before the end (step 5/7: control parameters): the rig holds" in p.stdout
    with open_run(out) as f:
        st = run_status(f)
        assert f["raw"].shape[0] > 0
    assert st["exit_status"] == "aborted" and "operator quit" in st["reason"]


def test_realtime_paces_rig_time_to_the_wall_clock(tmp_path):
    import time
    t0 = time.monotonic()
    p, _ = console(tmp_path, "jog SI 1\njog SI -1\nquit\n", "fc", "--realtime")
    wall = time.monotonic() - t0
    assert p.returncode == 4
    # two 1 s jogs plus their settling: at least 2 s of rig time, hence of wall time
    t = float(p.stdout.split("rig time ")[-1].split(" s")[0])
    assert t >= 2.0 and wall >= t
