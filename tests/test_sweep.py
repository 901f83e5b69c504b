"""Gain sweeps: ranges, local and dask execution with identical results, resume,
worker deaths, an unreachable scheduler, and the exported best gains in `run`."""
import json
import math
import sys
import time
from pathlib import Path

import h5py
import pytest

from controllers.gains import G_KI, load

from protocols.cli import main
from protocols.executor import ExecutorError, run_tasks
from protocols.sweep import SweepError, make_spec, parse_range, run_sweep

sys.path.insert(0, str(Path(__file__).parent))
from sweep_tasks import sleep_then_return, square_or_die  # noqa: E402

#: Short full-SOP runs (the 4 kN ramp at 100x) on the linear specimen.
FAST = dict(specimen="linear", speedup=100.0)
SHIPPED_KI = 6e-6


def test_ranges_absolute_and_relative():
    assert parse_range("--kp", "1:4:3", 0.0) == pytest.approx([1.0, 2.0, 4.0])
    assert parse_range("--ki", "0.5x:2x:3", SHIPPED_KI) == pytest.approx(
        [3e-6, 6e-6, 12e-6])
    assert parse_range("--kd", "0:1e-9:3", 0.0) == pytest.approx([0.0, 5e-10, 1e-9])
    assert parse_range("--kp", "2e-8:2e-8:1", 0.0) == [2e-8]


@pytest.mark.parametrize("text, why", [
    ("1:1:3", "empty"), ("2:1:3", "reversed"), ("-1:1:3", ">= 0"), ("nan:1:3", "finite"),
    ("1:inf:3", "finite"), ("1:2", "A:B:N"), ("1:2:0", "N >= 1"), ("1:2:x", "whole"),
    ("ax:2:3", "multiples")])
def test_bad_ranges_name_the_flag(text, why):
    with pytest.raises(SweepError) as exc:
        parse_range("--kp", text, 1.0)
    assert exc.value.field == "--kp" and why in str(exc.value)


def test_bad_axis_and_bsj_off_axis():
    with pytest.raises(SweepError, match="--axis"):
        make_spec("fc", "XX", {"ki": "1:2:2"})
    with pytest.raises(SweepError, match="--axis"):
        make_spec("bsj", "FE", {"ki": "1:2:2"})


def rows_without_timing(res):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in res.rows]


def test_small_sweep_local_and_on_a_dask_local_cluster_agree():
    from distributed import LocalCluster
    spec = make_spec("fc", "SI", {"ki": "0.5x:2x:2", "kp": "0x:1x:2"}, **FAST)
    local = run_sweep(spec, workers=2)
    # one worker process: it imports the bench and loads the compiled kernels on start
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        remote = run_sweep(spec, scheduler=cluster.scheduler_address)
    assert len(local.rows) == 4 and local.failed == 0
    assert rows_without_timing(local) == rows_without_timing(remote)
    # more integral gain tracks the 1 kN/s ramp better: the lag is rate / (ki k)
    by_ki = sorted(local.rows, key=lambda r: r["ki"])
    assert by_ki[-1]["vl_rms_error_n"] < 0.6 * by_ki[0]["vl_rms_error_n"]
    assert local.best()["ki"] == pytest.approx(2 * SHIPPED_KI)


def test_unreachable_scheduler_fails_fast_with_a_named_error():
    t0 = time.perf_counter()
    with pytest.raises(ExecutorError, match="--scheduler"):
        run_tasks(square_or_die, [(0, (2, "", ""))], scheduler="tcp://127.0.0.1:9",
                  connect_timeout_s=2.0)
    assert time.perf_counter() - t0 < 10.0
    with pytest.raises(ExecutorError, match="tcp://HOST:PORT"):
        run_tasks(square_or_die, [(0, (2, "", ""))], scheduler="localhost:8786")


def test_cli_sweep_with_an_unreachable_scheduler_runs_and_writes_nothing(tmp_path, capsys):
    """The scheduler is tried before the operating point runs or the table is made."""
    out = tmp_path / "s.h5"
    t0 = time.perf_counter()
    rc = main(["sweep", "--setup", "fc", "--axis", "SI", "--ki", "0.5x:2x:2", "--specimen",
               "linear", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)])
    assert rc == 2 and "--scheduler" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 10.0 and not out.exists()


def test_a_dying_worker_is_retried_and_a_hopeless_task_reported(tmp_path):
    tasks = [(i, (i, str(tmp_path / f"m{i}"), "once" if i == 1 else "")) for i in range(4)]
    got = {o.key: o for o in run_tasks(square_or_die, tasks, workers=2, retries=1)}
    assert all(got[i].ok and got[i].value == i * i for i in range(4))
    tasks = [(i, (i, str(tmp_path / f"n{i}"), "always" if i == 2 else "")) for i in range(4)]
    got = {o.key: o for o in run_tasks(square_or_die, tasks, workers=2, retries=1)}
    assert not got[2].ok and "died" in got[2].error
    assert all(got[i].ok and got[i].value == i * i for i in (0, 1, 3))


def test_sigterm_stops_the_local_workers_instead_of_waiting_for_their_runs(tmp_path):
    """SIGTERM (as cli_sweep and cli_study turn it into an interrupt) ends the running
    workers: the 120 s tasks are not waited out, and no worker outlives the call."""
    import os
    import signal
    import threading

    def as_interrupt(signum, frame):
        raise KeyboardInterrupt
    old = signal.signal(signal.SIGTERM, as_interrupt)
    pids = [tmp_path / f"p{i}" for i in range(2)]
    tasks = [(i, (120.0, str(pids[i]))) for i in range(2)]

    def term_when_started():
        t0 = time.monotonic()
        while not all(p.exists() for p in pids) and time.monotonic() - t0 < 60:
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGTERM)
    threading.Thread(target=term_when_started, daemon=True).start()
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_tasks(sleep_then_return, tasks, workers=2, retries=0)
    finally:
        signal.signal(signal.SIGTERM, old)
    assert time.monotonic() - t0 < 100          # the tasks would have taken 120 s
    for p in pids:
        pid = int(p.read_text())
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)                     # the worker is gone (reaped by the pool)


def test_cli_sweep_interrupt_resume_and_best_gains_in_run(tmp_path, capsys):
    out, best, png = tmp_path / "s.h5", tmp_path / "best.toml", tmp_path / "figs" / "s.png"
    spec = make_spec("fc", "SI", {"ki": "0.5x:2x:3"}, **FAST)

    def stop_after_first(done, total, elapsed):
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, workers=1, out=out, progress=stop_after_first)
    with h5py.File(out, "r") as f:
        assert f["points/index"].shape[0] == 1
        assert f["points/vl_rms_error_n"].attrs["units"] == "N"
    args = ["sweep", "--setup", "fc", "--axis", "SI", "--ki", "0.5x:2x:3", "--specimen",
            "linear", "--speedup", "100", "--out", str(out), "--json"]
    assert main(args) == 2 and "--resume" in capsys.readouterr().err    # file exists
    assert main(args + ["--resume", "--overwrite"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(args[:-2] + [str(tmp_path / "none.h5"), "--json", "--resume"]) == 2
    assert "--resume" in capsys.readouterr().err                         # nothing to continue
    rc = main(args + ["--resume", "--workers", "1", "--best-gains", str(best), "--plot", str(png)])
    io = capsys.readouterr()
    assert f"created folder {png.parent}" in io.err      # the output rule: said, not silent
    d = json.loads(io.out)
    assert rc == 0 and d["points"] == 3 and d["resumed"] == 1 and d["table"] == str(out)
    assert {"points", "best", "wall_s", "table"} <= set(d)
    assert d["best"]["gains"]["ki"] == pytest.approx(2 * SHIPPED_KI)
    assert Path(d["csv"]).read_text().count("\n") == 4 and png.stat().st_size > 10_000
    assert main(["run", "fc", "--specimen", "linear", "--speedup", "100", "--gains", str(best),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["exit_status"] == "success" and math.isclose(s["peak_force_n"], 4000.0, abs_tol=20.0)
    # the partial file sets VL's force gains; every other axis comes from the shipped set
    tuned, shipped = load(best), load()
    assert tuned.table[1, 2, G_KI] == pytest.approx(2 * SHIPPED_KI)
    tuned.table[1, 2] = shipped.table[1, 2]
    assert (tuned.table == shipped.table).all()


@pytest.mark.parametrize("extra, flag", [
    (["--kp", "2:1:3"], "--kp"), (["--ki=-1:1:2"], "--ki"), (["--axis", "QQ"], "--axis"),
    (["--ki", "1:2:2", "--scheduler", "tcp://127.0.0.1:9", "--workers", "2"], "--workers"),
    (["--ki", "1:2:2", "--resume"], "--resume"), (["--ki", "1:2:2", "--workers", "0"], "--workers"),
    ([], "--kp/--ki/--kd")])
def test_cli_sweep_bad_input_exits_2(extra, flag, capsys):
    base = ["sweep", "--setup", "fc"] + ([] if "--axis" in extra else ["--axis", "SI"])
    assert main(base + extra) == 2
    assert flag in capsys.readouterr().err
