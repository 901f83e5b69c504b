"""The auto-tuner (relay with integrator on the bench, phase-margin design) and the
`tune` commands as a user runs them."""
import json
from types import SimpleNamespace

import pytest

from protocols.autotune import auto_tune
from protocols.cli import main


@pytest.fixture
def cli(capsys):
    """The CLI's main() in-process (as tests/test_protocols_cli.py): rc, stdout, stderr."""
    def run(*args):
        rc = main(list(args))
        out = capsys.readouterr()
        return SimpleNamespace(returncode=rc, stdout=out.out, stderr=out.err)
    return run


def test_auto_tuner_reaches_its_phase_margin_on_the_linear_specimen():
    res = auto_tune("fc", "SI", 60.0, specimen="linear", verify=False)
    # the relay oscillates where the drive lags 90 deg (near the servo's 20 Hz) and the
    # drive model then explains the measured phase
    assert 15.0 < res.identification.wu_hz < 25.0
    assert abs(res.identification.model_phase_error_deg) < 2.0
    # the stiffness the relay identifies is the specimen's (constant) tangent
    assert res.identification.stiffness == pytest.approx(res.tangent_stiffness, rel=0.02)
    # on the true loop the tuned gains reach the margin asked for; 1 deg covers the
    # 2 % stiffness error (the phase margin moves ~0.5 deg per % of loop gain here)
    assert res.tuned_margins.pm_deg == pytest.approx(60.0, abs=1.0)
    assert res.tuned_margins.stable and res.start_margins.pm_deg > 70.0


def test_tune_auto_writes_gains_that_run_loads(tmp_path, cli):
    out = tmp_path / "tuned.toml"
    r = cli("tune", "auto", "--setup", "fc", "--axis", "FE", "--specimen", "linear",
            "--pm-deg", "55", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["tuned"]["margins"]["pm_deg"] == pytest.approx(55.0, abs=1.5)
    # verification runs of the full SOP with the start and the tuned gains
    assert d["start"]["run"]["exit_status"] == d["tuned"]["run"]["exit_status"] == "success"
    assert "[force.FE]" in out.read_text() and "[force.SI]" not in out.read_text()
    r = cli("run", "fc", "--specimen", "linear", "--speedup", "100", "--gains", str(out), "--json")
    assert r.returncode == 0, r.stderr
    assert abs(json.loads(r.stdout)["peak_force_n"] - 4000.0) < 2.0


def test_tune_margins_json_keys_and_bode(tmp_path, cli):
    png = tmp_path / "bode.png"
    r = cli("tune", "margins", "--setup", "fc", "--axis", "VL", "--specimen", "linear",
            "--at-force-n", "1000", "--json", "--bode", str(png))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"gm_db", "pm_deg", "wgc_hz", "wpc_hz", "bandwidth_hz", "overshoot_pct",
            "settling_s"} <= set(d)
    assert abs(d["at_force_n"] - 1000.0) < 3.0 and png.stat().st_size > 10_000
    assert d["pm_deg"] > 60.0 and d["stable"]


@pytest.mark.parametrize("args, flag", [
    (["margins", "--setup", "fc", "--axis", "SI", "--at-force-n", "5000"], "--at-force-n"),
    (["margins", "--setup", "fc", "--axis", "SI", "--bode", "x.pdf"], "--bode"),
    (["auto", "--setup", "bsj", "--axis", "FE"], "--axis"),
    (["auto", "--setup", "fc", "--axis", "SI", "--pm-deg", "95"], "--pm-deg"),
])
def test_tune_bad_input_exits_2_naming_the_flag(args, flag, cli):
    r = cli("tune", *args)
    assert r.returncode == 2 and flag in r.stderr, r.stderr


def test_tune_outputs_follow_the_output_rule_before_any_run(tmp_path, cli):
    """protocols/outputs.py: an existing file needs --overwrite, a folder is no file;
    both refused (exit 2, the flag named) before any SOP runs."""
    old = tmp_path / "g.toml"
    old.write_text("# an earlier result\n")
    base = ["tune", "auto", "--setup", "fc", "--axis", "SI", "--specimen", "linear"]
    r = cli(*base, "--out", str(old))
    assert r.returncode == 2 and "--out" in r.stderr and "--overwrite" in r.stderr
    assert old.read_text() == "# an earlier result\n"
    r = cli("tune", "margins", "--setup", "fc", "--axis", "SI", "--bode", str(tmp_path))
    assert r.returncode == 2 and "--bode" in r.stderr and "folder" in r.stderr
