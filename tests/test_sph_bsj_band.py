"""The BSJ band on the SPH specimen as a user runs it (benchmarks/bsj_friction_band.py
sph, benchmarks/sph_study.py's joint flags): a tiny case, and bad input named."""
import csv
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def script(name, *args, cwd=ROOT):
    return subprocess.run([sys.executable, str(ROOT / "benchmarks" / name), *args],
                          capture_output=True, text=True, timeout=900, cwd=cwd)


@pytest.mark.parametrize("args, flag, says", [
    (("macro", "--resolution", "8"), "--resolution", "only with the sph specimen"),
    (("sph", "--frictions", "0.05,1.5"), "--frictions", "[0, 1]"),
])
def test_bad_band_input_is_named_before_any_run(args, flag, says, tmp_path):
    r = script("bsj_friction_band.py", *args, "--out-dir", str(tmp_path)) if args[0] == "sph" \
        else script("bsj_friction_band.py", *args)
    assert r.returncode == 2 and flag in r.stderr and says in r.stderr, r.stderr
    assert not list(tmp_path.iterdir())                 # nothing was run or written


def test_joint_flags_are_bsj_only_in_the_study_script(tmp_path):
    r = script("sph_study.py", "fc", "6", "--joint-friction", "0.1", "--out",
               str(tmp_path / "x.json"))
    assert r.returncode == 2 and "--joint-" in r.stderr and "only with bsj" in r.stderr
    assert not (tmp_path / "x.json").exists()


@pytest.mark.slow
def test_a_tiny_band_runs_as_a_user_runs_it(tmp_path):
    """FC, BSJ at mu_j 0.10 at the implant and the exactly held BSJ path, 6 per edge to
    1.05 kN: the table has each case at 1 kN with units in the header and a figure;
    FC tilts far more than BSJ (0.45 against 0.003 deg measured: the joint holds the
    cage level before the snap); the rig's AP/ML drives, position servos, do not move
    under the foam's lateral load (servo error below the 1 um encoder step); the held
    path, displacement-driven on SI, gives the rig run's 1 kN subsidence within 10 %
    (measured 4.7 %: the two control modes and their re-solve paths differ)."""
    r = script("bsj_friction_band.py", "sph", "--resolution", "6", "--frictions", "0.1",
               "--heights-mm", "", "--held", "--peak-n", "1050", "--out-dir", str(tmp_path))
    assert r.returncode == 0, r.stderr[-2000:]
    out = tmp_path / "bsj_friction_band_sph_6.csv"
    assert (tmp_path / "bsj_friction_band_sph_6.png").stat().st_size > 10_000
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# made by:") and "rotation positive into the 20 PCF" in lines[0]
    rows = {row["case"]: row for row in csv.DictReader(lines[1:])}
    assert set(rows) == {"fc", "bsj_mu0.10_implant", "bsj_mu0.08_implant_held"}
    assert all(float(row["force_kn"]) == 1.0 for row in rows.values())
    assert {"axial_subsidence_mm", "rotation_deg", "max_servo_error_ap_um",
            "max_load_fx_n", "joint_height_mm"} <= set(rows["fc"])
    fc, bsj, held = rows["fc"], rows["bsj_mu0.10_implant"], rows["bsj_mu0.08_implant_held"]
    assert float(bsj["joint_height_mm"]) == 10.0 and float(bsj["joint_friction"]) == 0.1
    assert abs(float(fc["rotation_deg"])) > 20 * abs(float(bsj["rotation_deg"]))
    assert float(bsj["max_servo_error_ap_um"]) < 1.0 and float(bsj["max_servo_error_ml_um"]) < 1.0
    assert float(held["axial_subsidence_mm"]) == pytest.approx(float(bsj["axial_subsidence_mm"]),
                                                                rel=0.10)
    assert len(list((tmp_path / "sph_band_6").glob("*.json"))) == 3


@pytest.mark.parametrize("args, flag, says", [
    (("--resolutions", "8,7.5"), "--resolutions 7.5", "whole particles per edge"),
    (("--resolutions", "2"), "--resolutions 2", "resolution"),
    (("--peak-n", "-5"), "--peak-n -5", "> 0 N"),
])
def test_bad_held_convergence_input_is_named_before_any_run(args, flag, says, tmp_path):
    r = script("bsj_held_convergence.py", *args, "--out-dir", str(tmp_path))
    assert r.returncode == 2 and flag in r.stderr and says in r.stderr, r.stderr
    assert not list(tmp_path.iterdir())                 # nothing was run or written


def test_held_convergence_summary_with_no_run_says_so(tmp_path):
    r = script("bsj_held_convergence.py", "--summary-only", "--resolutions", "8",
               "--out-dir", str(tmp_path))
    assert r.returncode == 1 and "nothing to draw" in r.stderr, r.stderr
    assert not (tmp_path / "bsj_held_convergence.csv").exists()


def test_the_collapse_is_the_deepest_fall_below_the_running_peak():
    """A displacement-controlled curve rising to 2.5 kN at 1.0 mm, falling to 1.6 kN at
    1.2 mm (the foam's collapse) after a 50 N wobble earlier, then rising to 4 kN: the
    collapse is the 2.5 kN peak and its 0.9 kN fall, not the wobble, and the tilt read
    at a descent is the first sample at or past it."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bsj_held_convergence import collapse, first_reached
    sub = [0.0, 0.3, 0.5, 0.6, 1.0, 1.1, 1.2, 1.6, 2.2]
    fz = [0.0, 1000.0, 950.0, 1200.0, 2500.0, 2000.0, 1600.0, 2600.0, 4000.0]
    c = collapse(fz, sub)
    assert (c["peak_n"], c["peak_descent_mm"]) == (2500.0, 1.0)
    assert (c["valley_n"], c["valley_descent_mm"], c["fall_n"]) == (1600.0, 1.2, 900.0)
    assert first_reached(sub, 1.05) == 5 and first_reached(fz, 4000.0) == 8
    assert first_reached(fz, 4000.1) is None
