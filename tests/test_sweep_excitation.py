"""The short standard excitation (a VL force step and a ramp at the SOP's rate): the
plan, its scores against the closed-form ramp lag of the force loop, and the sweep
running it from the command line."""
import json
import subprocess
import sys

import numpy as np
import pytest

from controllers.gains import load
from protocols.cli import main
from protocols.errors import PlanError
from protocols.plans import step_ramp
from protocols.run_engine import RunEngine
from protocols.tuning_runs import TuneError, operating_point, scored_run
from rig.commands import RigCommands

SHIPPED_KI = 6e-6


def vl_stiffness_in_fc(specimen="linear"):
    """VL's stiffness as the FC force loop sees it: the other five axes hold zero load,
    so the specimen's VL compliance (inverse of K, SI entry) sets it."""
    op = operating_point("fc", specimen, "CF-Issa", load(), None, 10.0)
    return 1.0 / np.linalg.inv(op.stiffness)[2, 2]


def test_step_ramp_plan_is_composed_from_the_sop_sub_plans_and_checked():
    plan = step_ramp("fc")
    rig = RigCommands.create(setup="fc", specimen="linear")
    steps = RunEngine(rig, []).check(plan).steps
    assert steps == ["warm-up", "fixture set-up", "specimen", "rig settings",
                     "control parameters", "force step", "ramp", "hold"]
    p = plan.parameters
    # the SOP's loading rate: (4 kN - 10 N pre-load) in one 0.0065 Hz cycle
    assert p.rate_n_s == pytest.approx(3990.0 * 0.0065)
    assert p.end_n == pytest.approx(1000.0 + 20.0 * 3990.0 * 0.0065)
    for kw, field in (({"step_n": 5.0}, "step_n"), ({"step_n": float("nan")}, "step_n"),
                      ({"ramp_s": 0.0}, "ramp_s"), ({"step_n": 4000.0, "ramp_s": 100.0},
                                                    "ramp_s")):
        with pytest.raises(PlanError) as exc:
            step_ramp("fc", **kw)
        assert exc.value.field == field


def test_step_ramp_scores_the_type_one_ramp_lag_and_the_step():
    """PI force loop on a spring k: the steady ramp error is rate / (ki k) (a type-1
    loop; kp's setpoint weight b = 1 and no feed-forward add nothing). Over a 20 s ramp
    the start-up transient (time constant 1 / (ki k) ~ 0.04-0.08 s) and the filtered
    noise (~0.1 N) move the RMS by well under 2 %; 4 % is the tolerance."""
    k = vl_stiffness_in_fc()
    rate = step_ramp("fc").parameters.rate_n_s
    gs = load()
    for ki in (SHIPPED_KI / 2, SHIPPED_KI):
        s = scored_run("fc", "linear", "CF-Issa", gs.with_gain("force", "SI", "ki", ki),
                       excitation="step-ramp")
        assert s.exit_status == "success" and s.stable and s.events == ""
        assert s.vl_rms_error_n == pytest.approx(rate / (ki * k), rel=0.04)
        # the step settles into the 2 N band within a few loop time constants, after it
        # started: 0 < settling < 1 s, and overshoot is a percentage of the 990 N step
        assert 0.0 < s.settling_s < 1.0 and 0.0 <= s.overshoot_pct < 20.0
        assert s.offaxis_ok
    with pytest.raises(TuneError, match="--excitation"):
        scored_run("fc", "linear", "CF-Issa", gs, excitation="chirp")


def cli(*args):
    return subprocess.run([sys.executable, "-m", "protocols.cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_cli_sweep_runs_the_short_excitation_and_scores_it_the_same_way(capsys):
    r = cli("sweep", "--setup", "fc", "--axis", "SI", "--ki", "0.5x:1x:2", "--specimen",
            "linear", "--excitation", "step-ramp", "--workers", "1", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["points"] == 2 and d["excitation"] == "step-ramp" and d["failed"] == 0
    # lag ~ 1 / ki: halving ki doubles the ramp error; the larger ki is best
    assert d["best"]["gains"]["ki"] == pytest.approx(SHIPPED_KI)
    assert d["best"]["scores"]["vl_rms_error_n"] == pytest.approx(
        step_ramp("fc").parameters.rate_n_s / (SHIPPED_KI * vl_stiffness_in_fc()), rel=0.04)
    with pytest.raises(SystemExit) as exc:      # argparse's choices: exit status 2
        main(["sweep", "--setup", "fc", "--axis", "SI", "--ki", "1x:1x:1", "--excitation",
              "chirp"])
    assert exc.value.code == 2 and "--excitation" in capsys.readouterr().err
