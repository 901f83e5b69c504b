"""The shared exit-code table, progress line and output-path rule (protocols/)."""
from __future__ import annotations

import io

import pytest

from protocols import outcomes
from protocols.outputs import OutputError, check_file, check_folder, prepare
from protocols.progress import Progress, format_duration


def test_exit_codes_distinct_and_most_severe_wins():
    codes = [outcomes.EXIT_COMPLETED, outcomes.EXIT_INTERNAL, outcomes.EXIT_BAD_INPUT,
             outcomes.EXIT_EVENT_STOP, outcomes.EXIT_ABORTED, outcomes.EXIT_INTERRUPTED]
    assert len(set(codes)) == len(codes) and outcomes.EXIT_COMPLETED == 0
    assert outcomes.exit_code(["success", "success"]) == 0
    assert outcomes.exit_code(["success", "stopped"]) == 3
    assert outcomes.exit_code(["stopped", "aborted", "success"]) == 4
    assert outcomes.exit_code(["aborted", "interrupted"]) == 5
    with pytest.raises(KeyError):
        outcomes.exit_code("finished")
    for code in codes:
        assert str(code) in outcomes.EXIT_CODES_HELP


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_progress_eta_from_mean_rate_and_silence():
    clock, out = _Clock(), io.StringIO()
    bar = Progress(4000.0, "N", "FC ramp", force=True, stream=out, min_interval_s=0.0, clock=clock)
    clock.t = 30.0
    bar.update(1000.0, note="0.8 mm")        # a quarter in 30 s -> 90 s left
    assert bar.eta_s() == pytest.approx(90.0)
    line = out.getvalue().strip()
    assert "1000.0 / 4000.0 N" in line and "25%" in line and "1m30s left" in line
    assert "0.8 mm" in line
    quiet = io.StringIO()
    q = Progress(10.0, quiet=True, force=True, stream=quiet)
    q.update(5.0)
    q.close()
    assert quiet.getvalue() == ""
    notty = io.StringIO()                    # not a terminal and not forced: silent
    n = Progress(10.0, stream=notty)
    n.update(5.0)
    assert notty.getvalue() == ""
    with pytest.raises(ValueError):
        Progress(0.0)


def test_format_duration():
    assert format_duration(8.4) == "8s"
    assert format_duration(72) == "1m12s"
    assert format_duration(3 * 3600 + 5 * 60) == "3h05m"
    assert format_duration(float("inf")) == "?"


def test_output_rule(tmp_path):
    f = tmp_path / "run.h5"
    assert check_file("--out", f) == f
    f.write_bytes(b"x")
    with pytest.raises(OutputError, match=r"--out.*--overwrite"):
        check_file("--out", f)
    assert check_file("--out", f, overwrite=True) == f
    with pytest.raises(OutputError, match="folder"):
        check_file("--out", tmp_path, overwrite=True)
    with pytest.raises(OutputError, match=r"\.png"):
        check_file("--plot", tmp_path / "a.jpg", suffixes=(".png",))
    with pytest.raises(OutputError, match="--out"):
        check_folder("--out", f)
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "fc.h5").write_bytes(b"x")
    with pytest.raises(OutputError, match="fc.h5"):
        check_folder("--out", tmp_path / "d", names=("fc.h5", "bsj.h5"))
    err = io.StringIO()
    p = prepare(tmp_path / "new" / "deeper" / "x.h5", stream=err)
    assert p.parent.is_dir() and "created folder" in err.getvalue()
