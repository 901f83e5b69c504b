"""benchmarks/marrow_study.py's cases name the bone material (tip:fraction[:MATERIAL]):
the material reaches the driver and every row, an all-bone case runs once, today's
tip:fraction form still means SB-CF-187, a bad case is refused by name before any work,
and --reuse-from completes a seed study from an earlier table without rerunning it."""
import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from benchmarks import marrow_study as ms

ROOT = Path(__file__).resolve().parents[1]


def test_cases_parse_with_and_without_the_material():
    assert ms.parse_cases("flat:0.82,sharp:0:SB-MPK,flat:0:SB-CF-62") == [
        ("flat", 0.82, "SB-CF-187"), ("sharp", 0.0, "SB-MPK"), ("flat", 0.0, "SB-CF-62")]


@pytest.mark.parametrize("case, says", [
    ("flat", "is not tip:marrow_fraction or tip:marrow_fraction:MATERIAL"),
    ("flat:x", "is not tip:marrow_fraction or tip:marrow_fraction:MATERIAL"),
    ("flat:0:SB-MPK:1", "is not tip:marrow_fraction or tip:marrow_fraction:MATERIAL"),
    ("round:0.5", "tip 'round' is not one of flat, sharp"),
    ("flat:1", "marrow fraction 1 is outside [0, 1)"),
    ("flat:-0.1", "marrow fraction -0.1 is outside [0, 1)"),
    ("flat:nan", "marrow fraction nan is outside [0, 1)"),
    ("flat:0:SB-CF-99", "material 'SB-CF-99' is not one of"),
    ("flat:0.5:marrow", "material 'marrow' is not one of"),     # the filler is no specimen
])
def test_a_bad_case_is_refused_by_name(case, says):
    with pytest.raises(ValueError, match="--cases") as err:
        ms.parse_cases(case)
    assert says in str(err.value)


def test_the_command_refuses_a_bad_case_before_any_work(tmp_path):
    # as a user runs it; the error comes before the connectivity table (the first work)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "benchmarks/marrow_study.py", "--cases",
                        "flat:0.82,sharp:0:SB-CF-300", "--tag", "never_written"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert "--cases: 'sharp:0:SB-CF-300': material 'SB-CF-300' is not one of" in p.stderr
    assert "SB-MPK" in p.stderr                                        # the allowed names
    assert not (ROOT / "benchmarks/results/marrow_connectivity_never_written.csv").exists()


def test_all_bone_cases_run_once_and_each_run_once():
    cases = ms.parse_cases("flat:0:SB-CF-26,flat:0.82,flat:0:SB-CF-187")
    # the all-bone prism draws nothing: seed 0 only; the reference (SB-CF-187 all bone)
    # is already a case, so it is not run twice
    assert ms.indent_runs(cases, [6], 3, reference=True) == [
        ("flat", "SB-CF-26", 0.0, 6, 0), ("flat", "SB-CF-187", 0.82, 6, 0),
        ("flat", "SB-CF-187", 0.0, 6, 0), ("flat", "SB-CF-187", 0.82, 6, 1),
        ("flat", "SB-CF-187", 0.82, 6, 2)]


def _result(material: str) -> SimpleNamespace:
    """A stand-in for drivers.RunResult with what the study reads: one 2 mm increment."""
    d = np.linspace(0.0, 2e-3, 9)
    hist = SimpleNamespace(time_s=list(d * 10), depth_m=list(d), force_n=list(d * 1e4),
                           kinetic_j=[1e-9] * 9, internal_j=list(d * d * 5e3))
    inc = {"depth_mm": 2.0, "ramp_force_n": 18.0, "hold_force_n": 15.0, "ramp_s": 0.02,
           "ke_work_ratio": 1e-3, "max_ke_ratio": 0.01, "mean_ke_ratio": 0.005}
    # the 10 mm fields of 8 points, two past SB-MPK's failure strain (0.095)
    fields = {"position": np.zeros((8, 3)), "material_id": np.zeros(8),
              "density": np.full(8, 312.0), "plastic_strain": np.r_[np.zeros(6), 0.1, 0.2]}
    snap = SimpleNamespace(depth_m=10e-3, time_s=0.1, spacing_m=1e-3, fields=fields, body=None)
    sim = SimpleNamespace(p=SimpleNamespace(mat=np.zeros(8, dtype=int)), steps=100,
                          num=SimpleNamespace(momentum_form="mass"))
    return SimpleNamespace(history=hist, increments=[inc], peak_force_n=20.0, max_ke_ratio=0.01,
                           sim=sim, snapshots=[snap], pacing={"factor": [1.0], "factor_time_s": [0.0],
                                                          "min_factor_used": 1.0})


def test_the_material_reaches_the_driver_the_rows_and_the_records(tmp_path, monkeypatch):
    monkeypatch.setattr(ms, "OUT", tmp_path)
    monkeypatch.setattr(ms, "connectivity_rows", lambda seeds: [dict.fromkeys(ms.CONN_UNITS, 0)])
    monkeypatch.setattr(ms, "figure", lambda rows, path: None)
    calls = []

    def indent(tip, material, fraction, seed, resolution):
        calls.append((tip, material, fraction, seed))
        return _result(material)

    monkeypatch.setattr(ms.drivers, "indent", indent)
    # an earlier table (no material column: SB-CF-187) holding seed 0 of the mix
    assert ms.main(["--resolutions", "4", "--seeds", "1", "--cases", "flat:0.5",
                    "--no-reference", "--tag", "old"]) == 0
    assert calls == [("flat", "SB-CF-187", 0.5, 0)]
    calls.clear()
    argv = ["--resolutions", "4", "--seeds", "2", "--cases", "sharp:0:SB-MPK,flat:0.5",
            "--no-reference", "--tag", "new", "--reuse-from", "old"]
    assert ms.main(argv) == 0
    # SB-MPK once (all bone), the mix's seed 1 run, its seed 0 copied from the old table
    assert calls == [("sharp", "SB-MPK", 0.0, 0), ("flat", "SB-CF-187", 0.5, 1)]
    rows = ms.read_csv(tmp_path / "marrow_indent_new.csv")
    assert sorted((r["tip"], r["material"], r["seed"]) for r in rows) == [
        ("flat", "SB-CF-187", "0"), ("flat", "SB-CF-187", "1"), ("sharp", "SB-MPK", "0")]
    meta = json.loads((tmp_path / "marrow_indent_new.json").read_text())
    assert [(m["material"], m["seed"]) for m in meta["runs"]] == [("SB-MPK", 0), ("SB-CF-187", 1)]
    assert meta["reused"][0]["from"] == "marrow_indent_old.csv" and meta["reused"][0]["seed"] == 0
    runs = tmp_path / "marrow_runs_new"
    record = json.loads((runs / "sharp_SB-MPK_0_4_s0.json").read_text())
    assert record["material"] == "SB-MPK"
    assert record["snapshots"][0]["plastic_strain"][-2:] == [0.1, 0.2]   # which points failed
    assert record["snapshots"][0]["density_kg_m3"][0] == 312.0
    assert (runs / "flat_0.5_4_s0.json").exists()                      # the copied record
    spread = ms.read_csv(tmp_path / "marrow_indent_new_spread.csv")
    assert {(r["material"], r["seeds"]) for r in spread if r["tip"] == "flat"} == {("SB-CF-187", "2")}
    assert ms.main(argv) == 0
    assert len(calls) == 2                                              # nothing rerun


def test_reuse_from_must_name_another_existing_table(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ms, "OUT", tmp_path)
    with pytest.raises(SystemExit):
        ms.main(["--tag", "x", "--reuse-from", "nope"])
    assert "--reuse-from: 'nope' names no other table" in capsys.readouterr().err
