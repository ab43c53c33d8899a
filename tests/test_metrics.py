"""The paper's error figures and the trajectory error on hand-computed cases."""
import numpy as np
import pytest

from hmmgait.evaluation import metrics
from hmmgait.graph.states import StateSpace

SS = StateSpace()
I = SS.index


def test_error_rates_hand_computed_with_wraparound():
    true = [I(1, 1), I(8, 8), I(5, 5), I(3, 2), I(4, 4)]
    pred = [I(8, 1),   # pose off by one across the wrap (P8 vs P1): TE
            I(1, 1),   # pose P1 vs P8 (TE), view V1 vs V8 (TE)
            I(5, 5),   # right
            I(6, 5),   # pose 3 vs 6: a real error; view 2 vs 5: a real error
            I(4, 4)]   # right
    r = metrics.error_rates(true, pred)
    assert r["frames"] == 5 and r["missing"] == 0
    assert r["e_pose_te"] == pytest.approx(60.0)      # frames 1, 2, 4
    assert r["e_pose_no_te"] == pytest.approx(20.0)   # frame 4 only
    assert r["e_view_te"] == pytest.approx(40.0)      # frames 2, 4
    assert r["e_view_no_te"] == pytest.approx(20.0)   # frame 4
    assert r["missing_e_pose_te"] is None


def test_missing_frames_reported_separately():
    true = [I(1, 1), I(2, 1), I(3, 1), I(4, 1)]
    pred = [I(1, 1), I(2, 1), I(7, 1), I(7, 1)]
    r = metrics.error_rates(true, pred, missing=[False, False, True, False])
    assert r["missing"] == 1
    assert r["e_pose_te"] == pytest.approx(100 / 3)   # observed: frames 1, 2, 4
    assert r["missing_e_pose_te"] == pytest.approx(100.0)
    assert r["missing_e_view_te"] == pytest.approx(0.0)


def test_length_mismatch_and_bad_values():
    with pytest.raises(ValueError, match="same length"):
        metrics.error_rates([0, 1, 2], [0, 1])
    with pytest.raises(ValueError, match="missing"):
        metrics.error_rates([0, 1], [0, 1], missing=[True])
    with pytest.raises(ValueError, match="64"):
        metrics.error_rates([0, 64], [0, 1])


def test_confusions_and_per_class_error():
    true = [I(1, 5), I(1, 5), I(2, 6), I(2, 6)]
    pred = [I(1, 5), I(2, 5), I(2, 6), I(2, 7)]
    pc = metrics.pose_confusion(true, pred)
    assert pc[0, 0] == 1 and pc[0, 1] == 1 and pc[1, 1] == 2 and pc.sum() == 4
    vc = metrics.view_confusion(true, pred)
    assert vc[4, 4] == 2 and vc[5, 5] == 1 and vc[5, 6] == 1
    sc = metrics.state_confusion(true, pred)
    assert sc.shape == (64, 64) and sc.sum() == 4 and sc[I(2, 6), I(2, 7)] == 1
    pe = metrics.per_pose_error(true, pred)
    assert pe[0] == pytest.approx(50.0) and pe[1] == pytest.approx(0.0) and np.isnan(pe[2])
    ve = metrics.per_view_error(true, pred)
    assert ve[4] == pytest.approx(0.0) and ve[5] == pytest.approx(50.0)


def test_trajectory_error_zero_for_similar_copy():
    t = np.linspace(0, 2 * np.pi, 50)
    true = np.stack([5 * np.cos(t), 5 * np.sin(t) + 0.3 * t], 1)
    a = np.deg2rad(37)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    est = 0.4 * true @ R.T + [3, -7]
    h_true = np.rad2deg(t)
    r = metrics.trajectory_error(est, true, h_true + 37, h_true)
    assert r["trajectory_error"] == pytest.approx(0, abs=1e-9)
    assert r["scale"] == pytest.approx(1 / 0.4)
    assert r["rotation_deg"] == pytest.approx(-37)
    assert r["heading_error_deg"] == pytest.approx(0, abs=1e-9)


def test_trajectory_error_hand_computed():
    # a path squashed onto a point: best fit is the true centroid; RMS = the
    # true points' spread.  True: (0,0),(2,0) → length 2, RMS 1 → error 0.5
    r = metrics.trajectory_error([[1, 1], [1, 1]], [[0, 0], [2, 0]])
    assert r["rms"] == pytest.approx(1.0) and r["trajectory_error"] == pytest.approx(0.5)
    # walking in place: no length, no ratio
    assert metrics.trajectory_error([[0, 0], [1, 0]], [[0, 0], [0, 0]])["trajectory_error"] is None
    with pytest.raises(ValueError, match="same length"):
        metrics.trajectory_error(np.zeros((3, 2)), np.zeros((4, 2)))
