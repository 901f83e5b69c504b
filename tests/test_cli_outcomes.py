"""The CLI as a user meets it: exit codes, one output rule, compare's --out folder,
options that do not apply, help text, run figures and CSV export (subprocesses of
`python -m protocols.cli`, as a user runs the command)."""
import csv
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

ROOT = Path(__file__).resolve().parents[1]
FAST = ["--speedup", "100"]


def vb(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "protocols.cli", *map(str, argv)],
                          capture_output=True, text=True, cwd=cwd or ROOT)


def test_a_hard_stop_run_exits_3_and_writes_its_figure_and_file(tmp_path):
    out, png = tmp_path / "new" / "fc.h5", tmp_path / "new" / "fc.png"
    p = vb("run", "FC", *FAST, "--stop-mm", "3", "--out", out, "--plot", png)
    assert p.returncode == 3, p.stderr
    assert "VL hard stop +/-3 mm" in p.stdout and "stopped" in p.stdout
    assert f"created folder {out.parent}" in p.stderr          # said, not silent
    assert png.stat().st_size > 20_000 and out.exists()
    with h5py.File(out, "r") as f:
        assert f["status"][-1]["exit_status"].decode() == "stopped"
    # the same outputs again: refused before any work, naming the flag
    p = vb("run", "fc", *FAST, "--out", out)
    assert p.returncode == 2 and "--out" in p.stderr and "--overwrite" in p.stderr
    assert "Traceback" not in p.stderr
    # a folder where a file is wanted, even with --overwrite: one line, exit 2
    p = vb("run", "fc", *FAST, "--out", tmp_path, "--overwrite")
    assert p.returncode == 2 and "folder" in p.stderr and "Traceback" not in p.stderr
    # export: curves per step and a summary row; the series table grows by one row per file
    p = vb("export", out, "--csv", tmp_path / "csv", "--append", tmp_path / "series.csv")
    assert p.returncode == 0, p.stderr
    names = sorted(x.name for x in (tmp_path / "csv").iterdir())
    assert "fc_summary.csv" in names and any("ramp" in n for n in names)
    ramp = next(x for x in (tmp_path / "csv").iterdir() if "ramp" in x.name)
    assert ramp.read_text().splitlines()[0].startswith("time_s,load_Fx_n")
    assert "cage_SI_m" in ramp.read_text().splitlines()[0]
    p = vb("export", out, "--append", tmp_path / "series.csv")
    rows = list(csv.DictReader((tmp_path / "series.csv").open()))
    assert len(rows) == 2 and rows[0]["exit_status"] == "stopped"
    assert float(rows[0]["axial_subsidence_mm"]) == pytest.approx(3.0, abs=0.1)
    p = vb("export", out, "--csv", tmp_path / "csv")          # existing curves: refused
    assert p.returncode == 2 and "--csv" in p.stderr


def test_compare_out_is_a_folder_checked_before_any_work(tmp_path):
    d = tmp_path / "A"
    d.mkdir()
    (d / "bsj.h5").write_bytes(b"")
    p = vb("compare", *FAST, "--specimen", "linear", "--out", d)
    assert p.returncode == 2 and "bsj.h5" in p.stderr and "--out" in p.stderr
    assert not (d / "fc.h5").exists()                          # nothing ran
    p = vb("compare", *FAST, "--out", tmp_path / "x.h5")
    assert p.returncode == 2 and "a folder" in p.stderr
    p = vb("compare", *FAST, "--specimen", "linear", "--out", tmp_path / "B")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "B" / "fc.h5").exists() and (tmp_path / "B" / "bsj.h5").exists()


def test_options_that_do_not_apply_are_errors_or_stated_notes(capsys):
    # in-process (protocols.cli.main, as tests/test_protocols_cli.py): each is refused
    # before any work, so a subprocess per case would only add interpreter start-ups
    from protocols.cli import main
    for argv, flag in ((["run", "fc", "--astm-pushrod"], "--astm-pushrod"),
                       (["run", "bsj", "--coordinates", "grood_suntay"], "--coordinates"),
                       (["run", "fc", "--tick-ms", "0"], "--tick-ms"),
                       (["run", "fc", "--peak-n", "9000"], "--peak-n"),
                       (["run", "fc", "--specimen", "linear", "--weak-material", "CF-Schulze-20"],
                        "--specimen winkler")):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert flag in err and "tick_s" not in err, (argv, err)


def test_help_documents_exit_codes_defaults_and_examples():
    top = " ".join(vb("--help").stdout.split())
    assert "3 stopped by an event monitor" in top and "2 bad input" in top
    assert vb("--version").stdout.startswith("vivo-bench ")
    run = " ".join(vb("run", "--help").stdout.split())
    assert "examples:" in run and "exit status:" in run
    for flag in ("--stop-mm", "--cycle-hz", "--weak-material", "--plot"):
        assert flag in run
    assert "(default: 9)" in run and "default: 0.0065" in run
    shown = vb("gains", "show")
    assert shown.returncode == 0 and "force" in shown.stdout and "SI" in shown.stdout


def test_a_material_toml_drives_either_foam_half(tmp_path):
    """A fitted or user material (TOML, as `material fit --out` writes it) for one half
    of the foam pair, validated as `material show` validates it."""
    import json
    from dataclasses import replace

    from solver.materials import preset
    from solver.materials.library import foam_to_toml
    soft = replace(preset("CF-Schulze-20"), name="my-foam", source="test")
    toml = tmp_path / "my-foam.toml"
    toml.write_text(foam_to_toml(soft))
    out = tmp_path / "fc.h5"
    # the default specimen (macro-element) is calibrated per family: a material file
    # needs the bed built from material properties, and the error says so
    p = vb("run", "fc", *FAST, "--weak-material", toml)
    assert p.returncode == 2 and "--specimen winkler" in p.stderr
    p = vb("run", "fc", *FAST, "--specimen", "winkler", "--weak-material", toml, "--out", out,
           "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["material"] == "my-foam/CF-Issa-30"
    from protocols.recording import metadata, open_run
    with open_run(out) as f:
        spec = metadata(f)["specimen"]
        assert spec["weak_material"] == "my-foam" and spec["strong_material"] == "CF-Issa-30"
    # the softer 20 PCF half subsides more than the shipped one (6.44 mm, CF-Issa)
    assert s["axial_subsidence_mm"] > 6.5
    bad = tmp_path / "bad.toml"
    bad.write_text('["x"]\nmodel = "crushable_foam"\nyoungs_modulus_mpa = -1\n')
    p = vb("run", "fc", "--weak-material", bad)
    assert p.returncode == 2 and "--weak-material" in p.stderr and "Traceback" not in p.stderr
    p = vb("run", "fc", "--material", "cf-schulze", "--strong-material", "CF-Schulze-20")
    assert p.returncode == 2 and "weaker" in p.stderr
