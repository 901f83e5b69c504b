"""The run summary on a made-up history, and the printed compare table against --json."""
import json
import math

import numpy as np
import pytest

from protocols.analysis import Collector, summarize
from protocols.cli import main
from protocols.run_engine import COLUMNS

C = {n: i for i, n in enumerate(COLUMNS)}


def history():
    """Five recorded rows of a ramp and a peak hold. The reference (after the
    pre-load) has the cage 0.5 mm down and tilted +0.01 rad in FE; the 20 PCF half is
    at x > 0 (weak side +1). The VL peak (4000 N) is row 2; the cage rotates the
    wrong way (negative) most at row 3 and a little the right way at row 1; the
    last row has sunk further than at the peak."""
    ref = np.array([0.0, 0.0, -0.5e-3, 0.0, 0.01, 0.0])
    rows = np.zeros((5, len(COLUMNS)))
    rows[:, C["load_Fz_n"]] = [1000.0, 2500.0, 4000.0, 3990.0, 3995.0]
    rows[:, C["cage_SI"]] = [-0.8e-3, -1.5e-3, -2.5e-3, -2.6e-3, -2.7e-3]
    rows[:, C["cage_FE"]] = [0.01, 0.012, 0.0, -0.02, -0.01]
    rows[:, C["load_Fx_n"]] = [0.2, -1.3, 0.4, 0.1, 0.0]
    rows[:, C["load_Mz_nm"]] = [0.0, 0.01, -0.04, 0.02, 0.0]
    col = Collector()
    col("samples", {"role": "preload", "recorded": rows * 0.0 + 99.0})   # not loaded: ignored
    col("samples", {"role": "ramp", "recorded": rows[:3]})
    col("samples", {"role": "peak", "recorded": rows[3:]})
    col("event", {"name": "VL hard stop +/-9 mm", "action": "stop_hold", "step": "ramp",
                  "rig_time_s": 12.5, "loads": [0.0] * 6})
    return col, ref


def test_summary_of_a_made_up_history_by_hand():
    col, ref = history()
    s = summarize(col, +1, ref)
    assert s["peak_force_n"] == 4000.0
    # at the peak row: the cage is 2.5 mm down, 2.0 mm below the reference
    assert s["axial_subsidence_mm"] == pytest.approx(2.0, abs=1e-12)
    # FE 0.0 against the reference's 0.01 rad: -0.01 rad (away from the weak side)
    assert s["rotation_deg"] == pytest.approx(math.degrees(-0.01), rel=1e-12)
    # largest |rotation| in ramp and hold: row 3, |-0.02 - 0.01| = 0.03 rad
    assert s["max_rotation_deg"] == pytest.approx(math.degrees(0.03), rel=1e-12)
    assert s["offaxis_max"]["fx_n"] == 1.3 and s["offaxis_max"]["mz_nm"] == 0.04
    assert s["events"] == [{"name": "VL hard stop +/-9 mm", "action": "stop_hold",
                            "step": "ramp", "rig_time_s": 12.5}]
    # the other weak side flips the rotation, not its size
    s2 = summarize(col, -1, ref)
    assert s2["rotation_deg"] == pytest.approx(math.degrees(0.01), rel=1e-12)
    assert s2["max_rotation_deg"] == pytest.approx(math.degrees(0.03), rel=1e-12)


def test_summary_without_loaded_rows_is_not_a_number():
    s = summarize(Collector(), +1, None)
    assert math.isnan(s["peak_force_n"]) and math.isnan(s["axial_subsidence_mm"])


#: Rows of the printed table and their --json key (deterministic: the noise is seeded).
TABLE_ROWS = {"peak force (N)": ("peak_force_n", "{:.1f}"),
              "axial subsidence (mm)": ("axial_subsidence_mm", "{:.3f}"),
              "rotation at peak (deg, + = weaker foam)": ("rotation_deg", "{:.3f}"),
              "max |Fx| (N)": ("offaxis_max.fx_n", "{:.3f}"),
              "max |My| (N.m)": ("offaxis_max.my_nm", "{:.4f}")}


def _value(d, dotted):
    for k in dotted.split("."):
        d = d[k]
    return d


def test_compare_table_columns_are_the_json_values(capsys):
    args = ["compare", "--speedup", "100", "--specimen", "linear"]
    assert main(args + ["--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    header = next(line for line in lines if "FC" in line and "BSJ" in line)
    assert header.split() == ["FC", "BSJ"]
    differ = 0
    for label, (key, fmt) in TABLE_ROWS.items():
        line = next(line for line in lines if line.startswith(label))
        cells = line[len(label):].split()
        assert cells == [fmt.format(_value(res[s], key)) for s in ("fc", "bsj")], label
        differ += cells[0] != cells[1]
    assert differ >= 2            # the two set-ups do differ: the columns are not copies
