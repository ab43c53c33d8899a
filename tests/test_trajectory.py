"""Algorithm 2 (the trajectory integrator) and similarity alignment."""
import numpy as np
import pytest

from hmmgait.graph.states import StateSpace
from hmmgait.path.trajectory import (align_similarity, heading_to_view, integrate, integrate_states,
                                place_skeleton, view_heading_deg)

SS = StateSpace()


def test_view_headings_follow_design():
    assert view_heading_deg(5) == 0 and view_heading_deg(7) == 90
    assert view_heading_deg(1) == -180 and view_heading_deg(3) == -90
    for v in range(1, 9):
        assert heading_to_view(view_heading_deg(v)) == v
        assert heading_to_view(view_heading_deg(v) + 22.0) == v
    assert heading_to_view(22.5) == 6 and heading_to_view(-22.5) == 5   # bin edges


def test_sixteen_pose_advances_in_v5_walk_along_x():
    poses = (np.arange(17) % 8) + 1                    # P1 … P8, P1 … P1: 16 advances
    states = SS.index(poses, np.full(17, 5))
    tr = integrate_states(states, step=0.5)
    np.testing.assert_allclose(tr.xy[-1], [8.0, 0.0], atol=1e-12)
    assert tr.n_steps == 16
    np.testing.assert_allclose(tr.xy[:, 1], 0, atol=1e-12)
    assert np.all(np.diff(tr.xy[:, 0]) > 0)
    # foot strikes at every P1 and P5 reached: 4 in 16 steps
    assert len(tr.foot_strikes()) == 4


def test_same_pose_does_not_move_and_jumps_count_k_steps():
    tr = integrate([3, 3, 3, 6], [0, 0, 0, 0])
    np.testing.assert_allclose(tr.xy[:3], 0)
    np.testing.assert_allclose(tr.xy[3], [3, 0])
    np.testing.assert_array_equal(tr.step_poses, [4, 5, 6])
    np.testing.assert_allclose(tr.step_xy, [[1, 0], [2, 0], [3, 0]])


def test_octagon_returns_near_start():
    # advance one pose per frame, change view on every advance: V5 → V6 … → V5
    views = [5, 6, 7, 8, 1, 2, 3, 4, 5]
    poses = [(i % 8) + 1 for i in range(9)]
    states = SS.index(poses, views)
    assert SS.path_violations(states).size == 0
    tr = integrate_states(states)
    # eight unit steps on the sides of a regular octagon: back to within one step
    assert np.linalg.norm(tr.xy[-1] - tr.xy[0]) < 1.0 + 1e-9
    assert np.linalg.norm(tr.xy[-2] - tr.xy[0]) < 1.0 + 1e-9
    dists = np.linalg.norm(tr.xy[1:] - tr.xy[:1], axis=1)
    assert dists.max() > 2.0    # it really went round


def test_backward_jitter_nets_out():
    tr = integrate([3, 2, 3], [0, 0, 0])
    np.testing.assert_allclose(tr.xy[-1], [0, 0], atol=1e-12)
    np.testing.assert_array_equal(tr.step_direction, [-1, 1])


def test_continuous_heading_gives_smooth_path():
    poses = (np.arange(33) % 8) + 1
    heading = np.linspace(0, 90, 33)
    tr = integrate(poses, heading)
    turn = np.diff(np.rad2deg(np.arctan2(*np.diff(tr.xy, axis=0).T[::-1])))
    assert np.all(np.abs(turn) < 5)


def test_similarity_alignment_recovers_transform():
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.normal(size=(40, 2)), axis=0)
    a = np.deg2rad(-120)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    target = 2.5 * path @ R.T + [10, 4]
    sim = align_similarity(path, target)
    assert sim.scale == pytest.approx(2.5) and sim.rotation_deg == pytest.approx(-120)
    np.testing.assert_allclose(sim.apply(path), target, atol=1e-9)


def test_place_skeleton_rotates_and_translates():
    sk = np.array([[1.0, 0, 0], [0, 0, 1.7]])
    out = place_skeleton(sk, [2, 3], 90)
    np.testing.assert_allclose(out, [[2, 4, 0], [2, 3, 1.7]], atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(poses=[1, 0], heading_deg=[0, 0]), "poses.*0"),
    (dict(poses=[1, 9], heading_deg=[0, 0]), "poses.*9"),
    (dict(poses=[1, 2, 3], heading_deg=[0, 0]), "same length"),
    (dict(poses=[1, 2], heading_deg=[0, np.nan]), "heading_deg.*nan"),
    (dict(poses=[1, 2], heading_deg=[0, 0], step=-1), "step"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        integrate(**kwargs)


def test_bad_state_path():
    with pytest.raises(ValueError, match="64"):
        integrate_states([0, 64])
