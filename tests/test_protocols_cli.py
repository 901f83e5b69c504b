"""The CLI contract: `vivo-bench run fc|bsj ... --json` and `vivo-bench compare`."""
import json
import time

import h5py
import pytest

from protocols.cli import main
from protocols.recording import run_status

KEYS = {"setup", "specimen", "material", "peak_force_n", "axial_subsidence_mm", "rotation_deg",
        "max_rotation_deg", "offaxis_max", "events", "sim_s", "wall_s", "realtime_factor", "out"}


def test_run_json_prints_the_contract(capsys, tmp_path):
    out = tmp_path / "bsj.h5"
    t0 = time.perf_counter()
    assert main(["run", "bsj", "--speedup", "100", "--json", "--out", str(out)]) == 0
    elapsed = time.perf_counter() - t0
    s = json.loads(capsys.readouterr().out)
    assert KEYS <= set(s)
    assert set(s["offaxis_max"]) == {"fx_n", "fy_n", "mx_nm", "my_nm", "mz_nm"}
    assert s["setup"] == "bsj" and s["out"] == str(out) and out.exists()
    assert abs(s["peak_force_n"] - 4000.0) < 2.0
    # rig time is every recorded tick; the run's wall time lies between the runner's
    # own (in the file's stop record) and the whole call's, which bounds the
    # real-time factor from both sides without restating its formula
    with h5py.File(out, "r") as f:
        assert s["sim_s"] == pytest.approx(f["raw"].shape[0] * 1e-3, rel=1e-9)
        engine_wall_s = run_status(f)["wall_s"]
    assert 0.0 < engine_wall_s <= s["wall_s"] <= elapsed
    assert s["sim_s"] / elapsed <= s["realtime_factor"] <= s["sim_s"] / engine_wall_s


def test_compare_prints_fc_and_bsj_side_by_side(capsys):
    assert main(["compare", "--speedup", "100", "--specimen", "linear"]) == 0
    text = capsys.readouterr().out
    header = [line for line in text.splitlines() if "FC" in line and "BSJ" in line]
    assert header and "axial subsidence (mm)" in text and "specimen linear" in text


def test_bad_input_exits_2_with_a_named_error(capsys):
    assert main(["run", "fc", "--preload-n", "5000"]) == 2
    assert "--preload-n" in capsys.readouterr().err
    assert main(["run", "fc", "--speedup", "0"]) == 2
    assert "--speedup" in capsys.readouterr().err


def test_grood_suntay_on_fc_is_a_stated_note_and_shows_in_the_table(capsys):
    """--coordinates changed only the JSON, silently; now it says what it changes and
    the table prints the cage angles in that setting."""
    assert main(["run", "fc", "--speedup", "100", "--specimen", "linear",
                 "--coordinates", "grood_suntay"]) == 0
    cap = capsys.readouterr()
    assert "note: --coordinates grood_suntay" in cap.err and "stay Cartesian" in cap.err
    assert "FC cage angles at peak (grood_suntay, deg): AA" in cap.out
