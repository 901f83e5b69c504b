"""The SPH command line: JSON keys exactly as the issue asks, outputs readable."""
import json
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from protocols.cli import main


def test_bench_sph_json_keys(capsys):
    assert main(["bench", "sph", "--resolution", "6", "--steps", "3", "--repeats", "1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"particles", "steps", "threads", "particle_steps_per_s", "wall_s"}
    assert out["particles"] == 216 and out["steps"] == 3
    assert out["particle_steps_per_s"] > 0


def test_bench_sph_rejects_bad_resolution(capsys):
    assert main(["bench", "sph", "--resolution", "0", "--json"]) == 2
    assert "resolution" in capsys.readouterr().err


def test_indent_json_and_outputs(tmp_path, capsys):
    h5 = tmp_path / "run.h5"
    vtk = tmp_path / "vtk"
    png = tmp_path / "section.png"
    assert main(["indent", "flat", "--resolution", "3", "--out", str(h5), "--vtk", str(vtk),
                 "--plot", str(png), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"depth_mm", "force_n", "peak_force_n", "particles", "wall_s",
                        "max_ke_ratio", "quasi_static", "ke_ratio_limit", "momentum_form",
                        "quasi_static_test", "ke_work_ratio_max", "worst_increment_depth_mm",
                        "increments", "pacing", "snapshot_depths_mm"}
    assert out["pacing"]["mode"] == "energy" and out["pacing"]["ke_target"] == 0.03
    assert 0.0 < out["pacing"]["min_factor_used"] <= 1.0
    assert all(0.0 <= inc["max_ke_ratio"] <= out["max_ke_ratio"] for inc in out["increments"])
    # sum KE / sum IE is an IE-weighted mean of the sample ratios: never above their max
    assert all(inc["mean_ke_ratio"] <= inc["max_ke_ratio"] for inc in out["increments"])
    assert out["momentum_form"] == "mass"          # one material: the default form
    # the quasi-static test: each increment's largest KE over the indenter's work at its
    # end; the work is the force integrated over the depth the JSON itself lists
    ratios = [inc["ke_work_ratio"] for inc in out["increments"]]
    assert out["ke_work_ratio_max"] == max(ratios)
    assert out["quasi_static"] == (max(ratios) <= out["ke_ratio_limit"] == 0.05)
    d, f = np.array(out["depth_mm"]) * 1e-3, np.array(out["force_n"])
    assert out["increments"][-1]["work_j"] == pytest.approx(
        float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(d))), rel=1e-9)
    assert all(inc["max_kinetic_j"] == pytest.approx(inc["ke_work_ratio"] * inc["work_j"])
               for inc in out["increments"])
    # the chapter-3 staircase: five 2 mm increments, each with its loading and hold force
    assert [inc["depth_mm"] for inc in out["increments"]] == pytest.approx([2, 4, 6, 8, 10])
    assert all(inc["ramp_force_n"] > 0 and inc["hold_force_n"] > 0 for inc in out["increments"])
    assert out["particles"] == 3 * 3 * 6
    assert abs(max(out["depth_mm"]) - 10.0) < 1e-9
    assert out["peak_force_n"] == max(out["force_n"]) > 0
    with h5py.File(h5) as f:
        assert f["history/force_n"].shape[0] == len(out["force_n"])
        snap = f["snapshots"][sorted(f["snapshots"])[-1]]
        assert snap["von_mises"].shape == (out["particles"],)
        # the fields at 0, 6 and 10 mm, with their depth and units
        assert out["snapshot_depths_mm"] == pytest.approx([0.0, 6.0, 10.0])
        depth = f["depth_snapshots"]
        assert sorted(depth) == ["00mm", "06mm", "10mm"]
        for name, mm in (("00mm", 0.0), ("06mm", 6.0), ("10mm", 10.0)):
            assert depth[name].attrs["depth_mm"] == pytest.approx(mm)
            assert depth[name]["density"].attrs["units"] == "kg/m^3"
            assert depth[name]["plastic_strain"].attrs["units"] == "-"
        assert (depth["00mm/plastic_strain"][...] == 0).all()        # nothing pressed yet
        assert depth["10mm/plastic_strain"][...].max() > 0.05
        assert f["history/pace_factor"].shape[0] == len(out["force_n"])
    root = ET.parse(vtk / "indent_final.vtu").getroot()
    assert root.find(".//Piece").get("NumberOfPoints") == str(out["particles"])
    for name, mm in (("00mm", 0.0), ("06mm", 6.0), ("10mm", 10.0)):
        path = vtk / f"indent_depth_{name}.vtu"
        text = path.read_text()
        assert "density kg/m^3" in text and "plastic_strain -" in text
        grid = ET.parse(path).getroot()
        got = {a.get("Name"): float(a.text) for a in grid.find(".//FieldData")}
        assert got["depth_mm"] == pytest.approx(mm) and got["depth_m"] == pytest.approx(mm / 1e3)
        names = {a.get("Name") for a in grid.find(".//PointData")}
        assert {"density", "plastic_strain"} <= names
    pvd = ET.parse(vtk / "indent_depths.pvd").getroot()
    assert [float(d.get("timestep")) for d in pvd.iter("DataSet")] == [0.0, 6.0, 10.0]
    assert png.stat().st_size > 1000


def test_indent_far_beyond_the_machine_asks_for_yes_before_it_starts(tmp_path):
    import subprocess
    import sys
    out = tmp_path / "big.h5"
    p = subprocess.run([sys.executable, "-m", "protocols.cli", "indent", "flat", "--resolution",
                        "100", "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 2 and "--yes" in p.stderr and "2000000 particles" in p.stderr
    assert "h" in p.stderr.split("estimated at")[1]                # hours, not seconds
    assert not out.exists()                                   # nothing started


@pytest.mark.parametrize("argv, flag, allowed", [
    (["--marrow-fraction", "1.0"], "--marrow-fraction", "[0, 1)"),
    (["--marrow-fraction", "-0.1"], "--marrow-fraction", "[0, 1)"),
    (["--marrow-fraction", "nan"], "--marrow-fraction", "[0, 1)"),
    (["--seed", "-3"], "--seed", ">= 0"),
    (["--material", "SB-CF-999"], "--material", "SB-CF-187"),
])
def test_indent_bad_input_names_the_flag_before_anything_is_allocated(tmp_path, argv, flag,
                                                                      allowed):
    import subprocess
    import sys
    out = tmp_path / "run.h5"
    p = subprocess.run([sys.executable, "-m", "protocols.cli", "indent", "flat", "--resolution",
                        "3", "--out", str(out), *argv], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert flag in p.stderr and allowed in p.stderr and "Traceback" not in p.stderr
    assert not out.exists()                                   # nothing started


def test_indent_seed_must_be_an_integer():
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-m", "protocols.cli", "indent", "sharp", "--seed", "1.5"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--seed" in p.stderr and "invalid int value" in p.stderr
