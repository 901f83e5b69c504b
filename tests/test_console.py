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
        f"save {tmp_path / 'g.toml'}",
        f"save {tmp_path / 'g.toml'}",    # refused: the file exists (no --overwrite)
        "quit", ""])
    p, out = console(tmp_path, script, "fc", "--speedup", "10")
    assert p.returncode == 0, p.stdout + p.stderr
    text = p.stdout
    heads = [ln for ln in text.splitlines() if ln.startswith("step ")]
    assert heads == [f"step {k}/7: {n}" for k, n in enumerate(SOP_STEPS, 1)]
    refused = [ln for ln in text.splitlines() if ln.startswith("refused:")]
    assert len(refused) == 4 and "overwrite" in refused[3]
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


def test_a_signal_mid_ramp_interrupts_the_console_run(tmp_path):
    import signal
    import time
    from protocols.outcomes import EXIT_INTERRUPTED
    out = tmp_path / "c.h5"
    p = subprocess.Popen([sys.executable, "-m", "protocols.cli", "console", "fc", "--speedup",
                          "0.25", "--out", str(out)], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdin.write("next\n" * 6)
    p.stdin.flush()
    t0 = time.monotonic()
    names = []
    while "ramp" not in names and p.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.1)
        try:
            with open_run(out) as f:
                names = [d["name"] for d in documents(f, "steps")]
        except (OSError, KeyError):
            pass
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == EXIT_INTERRUPTED, stdout + stderr
    assert "Traceback" not in stderr
    assert "interrupted (SIGINT received): the rig holds" in stdout
    with open_run(out) as f:
        st = run_status(f)
    assert st["exit_status"] == "interrupted" and st["step"] == "ramp"


def test_at_a_terminal_run_goes_on_in_the_background_and_pause_holds_at_a_step(tmp_path):
    import io
    import time
    from protocols.console import Console
    con = Console("fc", out=tmp_path / "t.h5", speedup=1.0, stdout=io.StringIO())
    con.tty = True                          # what a terminal session does, minus the prompt
    con.handle("run")
    t0 = time.monotonic()
    while con.engine.current_step != "ramp" and time.monotonic() - t0 < 60:
        time.sleep(0.01)
    con.handle("status")                    # answered while the ramp runs
    con.handle("jog SI 0.1")                # refused while a step runs
    con.handle("pause")
    con._worker.join(timeout=120)
    text = con.out.file.getvalue()
    assert "pausing at the next step boundary" in text
    assert "refused: a step is running" in text
    assert con.engine.state == "paused" and con.engine.next_step == "return"
    con.handle("resume")
    con._worker.join(timeout=120)
    assert con.engine.exit_status == "success"
    con.recorder.close()


@pytest.mark.skipif(__import__("shutil").which("tmux") is None, reason="tmux not installed")
def test_at_a_real_terminal_with_tmux(tmp_path):
    """The prompt_toolkit console as a person uses it: tmux types, capture-pane reads."""
    import time
    out = tmp_path / "tty.h5"
    name = f"vivo{id(out)}"
    cmd = (f"cd {tmp_path} && {sys.executable} -m protocols.cli console bsj --speedup 20 "
           f"--out {out}; echo EXIT=$? > {tmp_path / 'rc'}")
    subprocess.run(["tmux", "new-session", "-d", "-s", name, "-x", "120", "-y", "50", cmd],
                   check=True, env={**__import__("os").environ, "HOME": str(tmp_path)})

    def screen():
        return subprocess.run(["tmux", "capture-pane", "-p", "-t", name], capture_output=True,
                              text=True).stdout

    def wait_for(text, timeout=120):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            s = screen()
            if text in s:
                return s
            time.sleep(0.2)
        raise AssertionError(f"{text!r} not on screen:\n{screen()}")

    last_screen = [""]
    try:
        wait_for("vivo>")
        for k in range(1, 8):
            subprocess.run(["tmux", "send-keys", "-t", name, "next", "Enter"], check=True)
            last_screen[0] = wait_for(f"step {k}/7")
        subprocess.run(["tmux", "send-keys", "-t", name, "quit", "Enter"], check=True)
        t0 = time.monotonic()
        while not (tmp_path / "rc").exists() and time.monotonic() - t0 < 60:
            time.sleep(0.2)
        assert (tmp_path / "rc").read_text().strip() == "EXIT=0"
    finally:
        subprocess.run(["tmux", "kill-session", "-t", name], capture_output=True)
    with open_run(out) as f:
        assert run_status(f)["exit_status"] == "success"
    # history (prompt_toolkit keeps one of repeated entries)
    hist = [ln for ln in (tmp_path / ".vivo_bench_history").read_text().splitlines()
            if ln.startswith("+")]
    assert hist == ["+next", "+quit"]
    # background output stays above the prompt: each step heading on its own line
    assert "vivo> step" not in last_screen[0] and "nextstep" not in last_screen[0]
