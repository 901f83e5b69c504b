"""The indentation's pacing (solver/sph/pacing.py): the staircase clock, the energy
controller, a real run it slows, and bad input named."""
import math
import subprocess
import sys

import numpy as np
import pytest

from solver.sph import drivers
from solver.sph.errors import SPHInputError
from solver.sph.pacing import FIXED, PacedStaircase, Pacing

STEP, RAMP, HOLD = 2e-3, 1.0, 0.25


def closed_form_depth(t):
    """The fixed staircase written out (the protocol's definition): 2 mm ramps of
    RAMP s, each held HOLD s, five of them."""
    k = min(int(t // (RAMP + HOLD)), 5)
    if k >= 5:
        return 10e-3
    return STEP * (k + min((t - k * (RAMP + HOLD)) / RAMP, 1.0))


def test_the_fixed_pace_is_the_protocols_staircase():
    s = PacedStaircase(STEP, 10e-3, RAMP, HOLD, FIXED)
    ts = np.arange(0.0, 6.4, 0.0137)
    got = [s.depth(t) for t in ts]
    for _ in range(20):                          # updates never move a fixed pace
        s.update(1.0, 1.0)
    assert got == [closed_form_depth(t) for t in ts]          # to the bit
    assert s.done() and s.factor == 1.0
    # the windows: [ramp start, ramp end, hold end] per increment
    assert np.allclose(s.windows, [[1.25 * k, 1.25 * k + 1.0, 1.25 * (k + 1)] for k in range(5)])
    assert s.increment_windows() is None          # never slowed: the fixed staircase's own


def test_the_energy_pacing_slows_when_the_ratio_rises_and_never_exceeds_the_fixed_pace():
    p = Pacing(ke_target=0.02, persist=1)
    s = PacedStaircase(STEP, 4e-3, RAMP, HOLD, p, from_depth=0.2e-3)
    s.depth(0.05)                                # 0.1 mm: before from_depth, ratios ignored
    s.update(kinetic_j=5.0, internal_j=1.0)
    assert s.factor == 1.0
    s.depth(0.2)                                 # 0.4 mm in
    s.update(kinetic_j=0.08, internal_j=1.0)     # 4 x the target: sqrt(1/4) = 0.5
    assert s.factor == pytest.approx(0.5)
    s.update(kinetic_j=0.0288, internal_j=1.0)   # 1.44 x: cut by 1 / 1.2
    assert s.factor == pytest.approx(0.5 / 1.2)
    s.update(kinetic_j=100.0, internal_j=1.0)    # a burst: at most a halving per sample
    assert s.factor == pytest.approx(0.25 / 1.2)
    for _ in range(50):
        s.update(kinetic_j=10.0, internal_j=1.0)
    assert s.factor == p.min_factor              # the floor holds
    # on the ramp the depth now moves at min_factor x the fixed speed (STEP / RAMP)
    d0 = s.depth(0.3)
    assert s.depth(0.4) - d0 == pytest.approx(p.min_factor * STEP * 0.1)
    for _ in range(200):                         # quiet: back up to 1, not past it
        s.update(kinetic_j=0.001, internal_j=1.0)
    assert s.factor == 1.0
    s.update(kinetic_j=0.015, internal_j=1.0)    # between recover_below x target and target
    assert s.factor == 1.0


def test_a_one_sample_burst_is_left_alone_a_sustained_rise_is_not():
    s = PacedStaircase(STEP, 4e-3, RAMP, HOLD, Pacing(ke_target=0.03), from_depth=0.2e-3)
    s.depth(0.2)
    for ratio in (0.001, 0.3, 0.004, 0.001, 0.2, 0.002):     # bursts, as at 8 per 10 mm
        s.update(kinetic_j=ratio, internal_j=1.0)
    assert s.factor == 1.0 and not s.slowed
    s.update(kinetic_j=0.12, internal_j=1.0)
    s.update(kinetic_j=0.12, internal_j=1.0)                  # two in a row: sqrt(1/4)
    assert s.factor == pytest.approx(0.5) and s.slowed


def test_a_slowed_ramp_takes_longer_and_its_hold_does_not():
    p = Pacing(ke_target=0.02, min_factor=0.25, persist=1)
    s = PacedStaircase(STEP, 4e-3, RAMP, HOLD, p)
    s.depth(0.5)                                 # half way down the first ramp
    for _ in range(5):
        s.update(kinetic_j=1.0, internal_j=1.0)
    assert s.factor == 0.25
    t, dt = 0.5, 1e-3
    while not s.done():
        t += dt
        s.depth(t)
    (r0, e0, h0), (r1, e1, h1) = s.windows
    assert e0 - r0 == pytest.approx(0.5 + 0.5 / 0.25)       # the rest at a quarter pace
    assert h0 - e0 == pytest.approx(HOLD) and h1 - e1 == pytest.approx(HOLD)
    assert e1 - r1 == pytest.approx(RAMP / 0.25)              # the factor carries on
    assert s.depth(t + 1.0) == 4e-3


@pytest.mark.parametrize("kw, field", [
    ({"ke_target": 0.2}, "ke_target"), ({"ke_target": 0.0}, "ke_target"),
    ({"ke_target": math.nan}, "ke_target"), ({"mode": "fast"}, "pacing"),
    ({"min_factor": 0.0}, "min_factor"), ({"recover_gain": 0.9}, "recover_gain"),
    ({"persist": 0}, "persist"), ({"persist": 1.5}, "persist"),
])
def test_bad_pacing_is_named(kw, field):
    with pytest.raises(SPHInputError, match=field):
        Pacing(**kw)


def test_an_indentation_too_fast_for_its_specimen_is_slowed_and_its_energy_ratio_falls():
    """The constructed case: the flat punch at ten times today's pace (0.02 of the
    P-wave speed) on the 3-per-10-mm prism, one 2 mm increment. The fixed pace carries
    a large kinetic energy through the ramp; the energy pacing must cut its own speed
    and with it the ratio (inertia goes as the speed squared), and a run that stays
    under the target (today's pace) must be left exactly as the fixed pace runs it."""
    kw = dict(resolution=3, max_depth=2e-3, speed_fraction=10 * drivers.SPEED_FRACTION)
    fast = drivers.indent("flat", pacing=FIXED, **kw)
    paced = drivers.indent("flat", pacing=Pacing(ke_target=0.03), **kw)
    assert fast.max_ke_ratio > 0.1                          # not quasi-static
    assert paced.pacing["min_factor_used"] < 0.5            # it slowed down
    assert paced.increments[0]["ramp_s"] > 1.5 * fast.increments[0]["ramp_s"]
    # over the increment the kinetic share falls with the pace (0.046 -> 0.014 when
    # written); the first-contact burst, before two samples could say so, stays the max
    assert paced.increments[0]["mean_ke_ratio"] < 0.5 * fast.increments[0]["mean_ke_ratio"]
    # today's pace (one 1 mm step, to keep it cheap): the ratio stays under the target,
    # so the pacing never acts
    kw.update(speed_fraction=drivers.SPEED_FRACTION, depth_step=1e-3, max_depth=1e-3)
    fixed = drivers.indent("flat", pacing=FIXED, **kw)
    same = drivers.indent("flat", **kw)                     # the default: energy, 0.03
    assert fixed.max_ke_ratio < 0.03 and same.pacing["min_factor_used"] == 1.0
    assert same.history.force_n == fixed.history.force_n
    assert same.sim.steps == fixed.sim.steps


@pytest.mark.parametrize("argv, allowed", [
    (["--ke-target", "0.2"], "(0, 0.05]"),
    (["--ke-target", "0"], "(0, 0.05]"),
    (["--ke-target", "nan"], "(0, 0.05]"),
    (["--pacing", "fixed", "--ke-target", "0.02"], "only with --pacing energy"),
])
def test_indent_bad_pacing_names_the_flag_before_anything_starts(tmp_path, capsys, argv,
                                                                 allowed):
    from protocols.cli import main
    out = tmp_path / "run.h5"
    assert main(["indent", "sharp", "--resolution", "3", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert "--ke-target" in err and allowed in err and "Traceback" not in err
    assert not out.exists()


def test_indent_pacing_flag_is_one_of_two():
    p = subprocess.run([sys.executable, "-m", "protocols.cli", "indent", "flat", "--pacing",
                        "slow"], capture_output=True, text=True)
    assert p.returncode == 2 and "--pacing" in p.stderr and "'energy', 'fixed'" in p.stderr


def test_snapshot_depths_must_lie_in_the_run():
    with pytest.raises(SPHInputError, match="snapshot_depths"):
        drivers.indent("flat", resolution=3, max_depth=4e-3, snapshot_depths=(0.0, 6e-3))
