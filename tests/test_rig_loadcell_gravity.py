"""Gravity of the fixture mass in the load cell, all six channels, by hand.

Fixture mass m = 0.5 kg with its centre of mass at r = (10, -20, 30) mm in the cell
frame, zeroed upright. Tilted by AA = 0.05 rad and FE = 0.1 rad (small angles) the
weight seen in the cell frame is F = m g (ry, -rx, -1) (rx, ry: the AA and FE tilt),
so the change from the zeroed reading is dF = m g (0.1, -0.05, 0) and, with the
lever arm r, dM = r x dF = (-rz dFy, rz dFx, rx dFy - ry dFx):
    dMx = -0.03 * -0.05 m g = 0.0015 m g,  dMy = 0.03 * 0.1 m g = 0.003 m g,
    dMz = (0.01 * -0.05 + 0.02 * 0.1) m g = 0.0015 m g   (N.m, r in metres).
"""
import numpy as np
import pytest

from rig.loadcell import arrays, auto_zero, read
from rig.noise import stream

MG = 0.5 * 9.80665                      # N, standard gravity
COM = (0.01, -0.02, 0.03)
TILT = np.array([0.0, 0.0, 0.0, 0.05, 0.1, 0.0])
UPRIGHT = np.zeros(6)
EXPECTED = MG * np.array([0.1, -0.05, 0.0, 0.0015, 0.003, 0.0015])


def cell(compensate):
    lcp, lcx, lcg = arrays(np.array([3.0, -2.0, 6.0, 0.05, -0.04, 0.02]), np.zeros(6), None,
                           0.5, COM, compensate)
    return lcp, lcx, lcg


def reading(lc, pose):
    out, gw = np.zeros(6), np.zeros(6)
    read(*lc, np.zeros(6), pose, stream(0, False), gw, out)
    return out


def test_uncompensated_tilt_shows_the_weight_change_on_all_six_channels():
    lc = cell(False)
    auto_zero(*lc, np.zeros(6), UPRIGHT)
    np.testing.assert_allclose(reading(lc, TILT), EXPECTED, rtol=1e-12, atol=1e-15)


def test_compensation_removes_the_weight_change_wherever_the_cell_was_zeroed():
    for zero_pose, read_pose in ((UPRIGHT, TILT), (TILT, UPRIGHT), (TILT, TILT)):
        lc = cell(True)
        auto_zero(*lc, np.zeros(6), zero_pose)
        np.testing.assert_allclose(reading(lc, read_pose), 0.0, atol=1e-12)
    # uncompensated, a cell zeroed tilted reads minus the change when set upright
    lc = cell(False)
    auto_zero(*lc, np.zeros(6), TILT)
    np.testing.assert_allclose(reading(lc, UPRIGHT), -EXPECTED, rtol=1e-12, atol=1e-15)


def test_the_specimen_load_adds_on_top_of_the_weight():
    lc = cell(False)
    auto_zero(*lc, np.zeros(6), UPRIGHT)
    w = np.array([1.0, -2.0, 300.0, 0.1, -0.2, 0.05])
    out, gw = np.zeros(6), np.zeros(6)
    read(*lc, w, TILT, stream(0, False), gw, out)
    assert out == pytest.approx(w + EXPECTED, rel=1e-12)
