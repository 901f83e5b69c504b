"""The `vivo-bench material` command contract (JSON keys, exit codes)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from protocols.cli import main
from solver.materials import preset, preset_names


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_list_and_show(capsys):
    assert run_json(capsys, "material", "list", "--json") == preset_names()
    d = run_json(capsys, "material", "show", "CF-Issa-30", "--json")
    assert d["youngs_modulus_mpa"] == 350.0 and d["k"] == 0.86 and d["youngs_modulus_pa"] == 350e6


def test_drive_keys_and_first_yield(capsys):
    d = run_json(capsys, "material", "drive", "CF-Issa-20", "--path", "hydrostatic",
                 "--strain", "0.1", "--steps", "50", "--json")
    assert set(d) >= {"strain", "stress_mpa", "plastic_strain", "first_yield_mpa"}
    assert len(d["strain"]) == 51
    m = preset("CF-Issa-20")
    assert d["first_yield_mpa"] == pytest.approx(m.hardening.yield_pa / m.k / 1e6, rel=1e-9)


def test_drive_plot(tmp_path, capsys):
    png = tmp_path / "d.png"
    main(["material", "drive", "SB-CF-187", "--path", "confined", "--strain", "0.3",
          "--plot", str(png)])
    assert png.stat().st_size > 5000


def test_check(capsys):
    d = run_json(capsys, "material", "check", "CF-Schulze-20", "--json")
    assert d["r2"] >= 0.9999 and d["rmse_mpa"] < 1e-6


def test_fit_writes_loadable_toml(tmp_path, capsys):
    from solver.materials.fit import uniaxial_response
    eps = np.linspace(0.002, 0.4, 100)
    sig = uniaxial_response(preset("CF-Issa-20"), eps)
    csv = tmp_path / "pu20.csv"
    np.savetxt(csv, np.c_[eps, sig / 1e6], delimiter=",", header="strain,stress_mpa")
    out = tmp_path / "pu20.toml"
    d = run_json(capsys, "material", "fit", str(csv), "--out", str(out), "--json")
    assert d["r2"] >= 0.9999 and d["e_mpa"] == pytest.approx(200.0, rel=5e-3)
    d2 = run_json(capsys, "material", "check", str(out), "--json")
    assert d2["r2"] >= 0.9999


def test_bad_input_one_line_nonzero_exit():
    p = subprocess.run([sys.executable, "-m", "protocols.cli", "material", "show", "nope"],
                       capture_output=True, text=True)
    assert p.returncode != 0
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "material" in lines[0] and "'nope'" in lines[0]


def test_fit_cli_takes_a_lab_export_reports_data_and_fit_and_plots(tmp_path):
    """A lab export starts at (0, 0) (was refused with a garbled message); the CLI
    prints the data's E and yield next to the fit's, plots, and keeps the output rule."""
    from test_materials_fit import _lab_curve
    eps, sig = _lab_curve(noise=0.01)
    csv = tmp_path / "lab.csv"
    np.savetxt(csv, np.c_[eps, sig / 1e6], delimiter=",", header="strain,stress_mpa",
               comments="")
    out, png = tmp_path / "fit" / "lab.toml", tmp_path / "fit" / "lab.png"
    cmd = [sys.executable, "-m", "protocols.cli", "material", "fit", str(csv), "--out", str(out),
           "--plot", str(png), "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["e_mpa"] == pytest.approx(150.0, rel=0.04) and d["yield_mpa"] == pytest.approx(5.0, rel=0.02)
    assert d["data_e_mpa"] == pytest.approx(150.0, rel=0.04)
    assert d["data_yield_mpa"] == pytest.approx(5.0, rel=0.02)
    assert out.exists() and png.stat().st_size > 10_000
    p = subprocess.run(cmd, capture_output=True, text=True)      # no silent overwrite
    assert p.returncode == 2 and "--out" in p.stderr and "--overwrite" in p.stderr
