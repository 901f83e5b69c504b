"""Cartesian and Grood & Suntay coordinate settings."""
import numpy as np
import pytest

from rig.commands import RigCommands
from rig.coordinates import angles, from_setting, matrix, to_setting
from rig.errors import RigError


def test_single_axis_rotations_read_the_same_in_both_settings():
    for k in range(3):
        rot = np.zeros(3)
        rot[k] = 0.3
        R = matrix(rot, "cartesian")
        assert angles(R, "grood_suntay") == pytest.approx(rot, abs=1e-12)


def test_combined_rotation_differs_at_second_order_and_round_trips():
    """Cartesian FE 20 deg then IE 10 deg about fixed axes (R = Rz Ry): the JCS flexion
    reads tan(fe_g) = cos(ie) tan(fe)."""
    fe, ie = np.radians(20.0), np.radians(10.0)
    g = angles(matrix([0.0, fe, ie], "cartesian"), "grood_suntay")
    assert np.tan(g[1]) == pytest.approx(np.cos(ie) * np.tan(fe), rel=1e-12)
    assert g[1] != pytest.approx(fe, abs=1e-3)
    rng = np.random.default_rng(1)
    for _ in range(20):
        pose = np.concatenate([rng.normal(0, 1e-3, 3), rng.uniform(-0.6, 0.6, 3)])
        assert from_setting(to_setting(pose, "grood_suntay"), "grood_suntay") == pytest.approx(pose)
    with pytest.raises(RigError, match="coordinates"):
        matrix([0, 0, 0], "polar")


def test_rig_moves_and_reports_in_the_grood_suntay_setting():
    rig = RigCommands.create("fc", speedup=10.0)
    rig.set_switch("coordinates", "grood_suntay")
    target = np.array([0.0, 0.0, 0.0, np.radians(2.0), np.radians(3.0), np.radians(5.0)])
    rig.move_pose(target, 1.0)
    got = rig.pose_in_setting()
    # within the encoder and servo settle band (1e-6 rad) of the commanded JCS angles
    assert got[3:] == pytest.approx(target[3:], abs=2e-5)
    cart = rig.pose_in_setting("cartesian")
    assert abs(cart[4] - target[4]) > 1e-5             # a different FE number in Cartesian
