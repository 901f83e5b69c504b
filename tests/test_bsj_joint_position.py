"""The BSJ joint-centre position: a parameter of its own, validated, in the run metadata."""
import json
import subprocess
import sys

import pytest

from protocols.recording import metadata, open_run

from rig.config import load_config
from rig.errors import RigError
from rig.fixtures import ASTM_F2267_PUSHROD_M, coupling


def cli(*args):
    return subprocess.run([sys.executable, "-m", "protocols.cli", *args], capture_output=True,
                          text=True, timeout=600)


def test_named_positions_and_explicit_height():
    cfg = load_config()
    assert coupling("bsj", cfg).joint_height_m == pytest.approx(0.010)   # socket on the cage top
    assert coupling("bsj", cfg, joint_position="pushrod").joint_height_m == pytest.approx(0.127)
    assert coupling("bsj", cfg, astm=True).joint_height_m == ASTM_F2267_PUSHROD_M
    fx = coupling("bsj", cfg, joint_height_m=0.05)
    assert fx.joint_height_m == 0.05 and fx.joint_position == "given"
    with pytest.raises(RigError, match="--joint-height-mm"):
        coupling("bsj", cfg, joint_height_m=2e-4)
    with pytest.raises(RigError, match="--joint-position"):
        coupling("bsj", cfg, joint_position="shoulder")


def test_cli_refuses_bad_joint_input_before_anything_runs():
    r = cli("run", "bsj", "--joint-height-mm", "0.5")
    assert r.returncode == 2 and "--joint-height-mm" in r.stderr and "[1, 1000] mm" in r.stderr
    r = cli("run", "fc", "--joint-position", "astm")
    assert r.returncode == 2 and "--joint-position" in r.stderr and "bsj" in r.stderr


def test_joint_position_is_recorded_in_the_run_metadata(tmp_path):
    out = tmp_path / "bsj.h5"
    r = cli("run", "bsj", "--speedup", "100", "--joint-position", "pushrod", "--json",
            "--out", str(out))
    assert r.returncode == 0, r.stderr
    with open_run(out) as f:
        spec = metadata(f)["specimen"]
    assert spec["joint_position"] == "pushrod" and spec["joint_height_m"] == pytest.approx(0.127)
    assert spec["fixture"] == "bsj" and spec["joint_friction"] == pytest.approx(0.08)
