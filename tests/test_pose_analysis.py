"""Appendix C (protocols/pose_analysis.py) on hand-computed cases, on frames of a known
cage motion from the tracker emulation (rig/tracker.py), and on a recorded FC run."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from protocols.pose_analysis import (cage_in_foam, foam_frame, subsidence_from_frames,
                                     tool_transforms, tracker_subsidence)
from protocols.recording import open_run
from protocols.run_engine import COLUMNS
from protocols.run_plots import curves_from_file
from rig.tracker import FRAME_COLUMNS, Tracker, TrackerConfig


def test_foam_frame_by_hand():
    # A = (1, 0, 0), B = (1, 2, 0), D = 0: AB = (0, 2, 0) -> z = y_A1;
    # AD x AB = (-1, 0, 0) x (0, 2, 0) = (0, 0, -2) -> y = -z_A1; x = y x z = x_A1
    T = foam_frame((1.0, 0.0, 0.0), (1.0, 2.0, 0.0), (0.0, 0.0, 0.0))
    assert T[:3, :3] == pytest.approx(np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]]))
    assert T[:3, 3] == pytest.approx(np.zeros(3))
    with pytest.raises(ValueError, match="degenerate"):
        foam_frame((0, 0, 0), (0, 1, 0), (0, 2, 0))     # collinear points


def test_hand_cases_sink_and_rotate_about_the_interface_axis():
    T_A1_SB = foam_frame((1e-3, 0, 0), (1e-3, 2e-3, 0), (0, 0, 0))
    T0 = tool_transforms([[10.0, -20.0, 5.0]], [[30.0, 40.0, 90.0]])[0]   # Apple2 in A1
    # 3 mm straight down in Apple1 (-z_A1 = y_SB): axial subsidence +3 mm, no rotation
    down = np.eye(4)
    down[2, 3] = -3e-3
    T = cage_in_foam(T_A1_SB, np.stack([T0, down @ T0]))
    assert T[1, :3, 3] == pytest.approx([0.0, 3e-3, 0.0], abs=1e-12)
    assert T[1, :3, :3] == pytest.approx(np.eye(3), abs=1e-12)
    # 5 deg about the A1 y axis through D (= z_SB, along AB): rotation 5 deg about z_SB,
    # the origin D stays put
    rot = np.eye(4)
    rot[:3, :3] = Rotation.from_rotvec([0.0, np.radians(5.0), 0.0]).as_matrix()
    T = cage_in_foam(T_A1_SB, np.stack([T0, rot @ T0]))
    assert np.degrees(Rotation.from_matrix(T[1, :3, :3]).as_rotvec()) == pytest.approx(
        [0.0, 0.0, 5.0], abs=1e-9)
    assert T[1, :3, 3] == pytest.approx(np.zeros(3), abs=1e-12)


def known_motion(config, seconds=20.0, tick_s=1e-3):
    """Tracker documents for a cage that sinks 3 mm and rotates 2 deg in FE (0.3 AA)."""
    docs = []
    tr = Tracker(lambda n, d: docs.append((n, d)), config)
    tr("snapshot", {"label": "reference", "cage_pose": [0.0] * 6, "rig_time_s": 0.0})
    t = np.arange(0.0, seconds, tick_s)
    s = t / seconds
    pose = np.zeros((len(t), 6))
    pose[:, 2], pose[:, 4], pose[:, 3] = -3e-3 * s, np.radians(2.0) * s ** 2, np.radians(0.3) * s
    raw = np.zeros((len(t), len(COLUMNS)))
    raw[:, 0] = t
    raw[:, [COLUMNS.index(f"cage_{a}") for a in ("AP", "ML", "SI", "AA", "FE", "IE")]] = pose
    for k in range(0, len(t), 5000):                  # the runner streams 5 s blocks
        tr("samples", {"raw": raw[k:k + 5000], "columns": COLUMNS})
    pts = [d["points_mm"] for n, d in docs if n == "digitised"][0]
    frames = np.vstack([d["frames"] for n, d in docs if n == "tracker"])
    i1, i2 = FRAME_COLUMNS.index("Apple1_visible"), FRAME_COLUMNS.index("Apple2_visible")
    res = subsidence_from_frames(pts, frames[:, 0], frames[:, i1 + 1:i1 + 7],
                                 frames[:, i2 + 1:i2 + 7], frames[:, i1] > 0)
    # the truth at the frame times (the camera samples the last tick before each frame)
    tt = res.time_s / seconds
    return res, frames, 3.0 * tt, 2.0 * tt ** 2, 0.3 * tt


def test_exact_without_noise():
    cfg = TrackerConfig(translation_noise_mm=0.0, rotation_noise_deg=0.0, drop_probability=0.0,
                        digitiser_noise_mm=0.0)
    res, frames, axial, rot, aa = known_motion(cfg)
    assert len(frames) == 1200 and res.dropped == 0           # 60 fps for 20 s
    assert np.diff(frames[:, 0]) == pytest.approx(1.0 / 60.0)
    assert res.axial_mm == pytest.approx(axial, abs=3e-3)      # within one 1 ms tick of motion
    assert res.rotation_deg == pytest.approx(rot, abs=1e-3)
    assert res.rotvec_deg[:, 0] == pytest.approx(aa, abs=2e-3)  # AA about x_SB = x_S


def test_a_known_cage_motion_is_recovered_within_the_tracker_noise():
    cfg = TrackerConfig(drop_probability=0.02)
    res, frames, axial, rot, _ = known_motion(cfg)
    # dropped frames are flagged, NaN, and left out
    assert 5 < res.dropped < 60 and np.isnan(frames[frames[:, 1] == 0, 2]).all()
    # noise of one tool pose: 0.03 mm per axis and 0.02 deg, i.e. 0.35 mrad times a
    # lever arm of ~0.1 m = 0.035 mm; Apple2 relative to Apple1 doubles the variance and
    # the first frame's error shifts every value: RMS ~ 0.1 mm, ~0.04 deg expected
    err_a, err_r = res.axial_mm - axial, res.rotation_deg - rot
    assert np.sqrt(np.mean(err_a ** 2)) < 0.15 and np.abs(err_a).max() < 0.5
    assert np.sqrt(np.mean(err_r ** 2)) < 0.08 and np.abs(err_r).max() < 0.25
    assert np.sqrt(np.mean((err_a - err_a.mean()) ** 2)) > 0.01   # the noise is there


def test_a_run_records_the_tracker_and_its_subsidence_agrees_with_the_cage_pose(tmp_path):
    from protocols.sop import run_sop
    out = tmp_path / "fc.h5"
    s = run_sop("fc", speedup=10.0, out=out)
    with open_run(out) as f:
        ts = tracker_subsidence(f)
        assert f["tracker/digitised_mm"].shape == (3, 3)
        n = f["tracker/frames"].shape[0]
    # frames from the reference on at 60 fps of rig time, a few dropped
    assert n > 60 * 10 and 0 <= ts.dropped < 0.02 * n
    tracker, cage = curves_from_file(out), curves_from_file(out, "cage")
    assert tracker.source == "tracker" and cage.source == "cage pose"
    assert np.sqrt(np.mean((tracker.axial_mm - cage.axial_mm) ** 2)) < 0.1
    assert np.sqrt(np.mean((tracker.rotation_deg - cage.rotation_deg) ** 2)) < 0.05
    k = np.argmax(cage.force_n)
    assert cage.axial_mm[k] == pytest.approx(s["axial_subsidence_mm"], abs=1e-9)
    assert tracker.axial_mm[k] == pytest.approx(s["axial_subsidence_mm"], abs=0.2)


def test_tracker_settings_are_validated(tmp_path):
    from rig.errors import RigError
    from rig.tracker import load_tracker_config
    assert load_tracker_config().frame_rate_hz == 60.0
    p = tmp_path / "t.toml"
    p.write_text("frame_rate_hz = 0.0\n")
    with pytest.raises(RigError, match="tracker.frame_rate_hz"):
        load_tracker_config(p)
    p.write_text("fps = 60\n")
    with pytest.raises(RigError, match="tracker.fps"):
        load_tracker_config(p)
