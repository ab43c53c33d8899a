"""StateSpace: numbering, the successor graph, and the authors' 64 C4 class sets."""
import numpy as np
import pytest

from hmmgait.graph.states import ADVANCE, STAY, TURN_MINUS, TURN_PLUS, StateSpace

SS = StateSpace()


def test_numbering_matches_design():
    # DESIGN.md: s = 8(V-1) + (P-1), label = s + 1, label 37 = V5 P5
    assert SS.index(5, 5) == 36 and SS.label(36) == 37
    assert SS.index(1, 1) == 0 and SS.index(8, 8) == 63
    assert SS.pose(36) == 5 and SS.view(36) == 5
    assert SS.name(36) == "P5V5" and SS.from_name("P5V5") == 36


def test_round_trips_all_states():
    for s in range(64):
        p, v = SS.pose(s), SS.view(s)
        assert 1 <= p <= 8 and 1 <= v <= 8
        assert SS.index(p, v) == s
        assert SS.from_label(SS.label(s)) == s
        assert SS.from_name(SS.name(s)) == s
    states = np.arange(64)
    np.testing.assert_array_equal(SS.index(SS.pose(states), SS.view(states)), states)
    assert len({SS.name(s) for s in range(64)}) == 64


def test_successors_hand_computed():
    # P5V5 (label 37): stay 37, advance P6V5 = 38, turn- P6V4 = 30, turn+ P6V6 = 46
    np.testing.assert_array_equal(SS.label(SS.successors[36]), [37, 38, 30, 46])
    # wrap-around: P8V1 → P1V1, P1V8 (V1⊟1 = V8), P1V2
    s = SS.index(8, 1)
    got = [SS.name(int(x)) for x in SS.successors[s]]
    assert got == ["P8V1", "P1V1", "P1V8", "P1V2"]
    assert (STAY, ADVANCE, TURN_MINUS, TURN_PLUS) == (0, 1, 2, 3)


def test_mask_and_predecessors_consistent():
    assert SS.mask.shape == (64, 64) and SS.mask.sum() == 64 * 4
    assert np.all(SS.mask.sum(0) == 4) and np.all(SS.mask.sum(1) == 4)
    for k in range(4):
        np.testing.assert_array_equal(SS.successors[SS.predecessors[:, k], k], np.arange(64))
    assert SS.allowed(36, 45) and not SS.allowed(36, 44)
    assert SS.successor_kind(36, 29) == TURN_MINUS and SS.successor_kind(36, 0) == -1
    with pytest.raises(ValueError):
        SS.successors[0, 0] = 5  # read-only


def test_path_violations():
    path = [36, 36, 37, 46, 45, 45]   # P5V5 P5V5 P6V5 P7V6 P6V6: 46→45 steps back
    np.testing.assert_array_equal(SS.path_violations(path), [4])


def test_circular_distances_wrap():
    assert SS.pose_distance(8, 1) == 1 and SS.pose_distance(1, 8) == 1
    assert SS.view_distance(8, 1) == 1 and SS.view_distance(1, 5) == 4
    assert SS.pose_plus(8) == 1 and SS.pose_plus(1, -1) == 8
    assert SS.view_plus(1, -1) == 8 and SS.pose_advance(7, 2) == 3


def test_other_sizes():
    ss = StateSpace(4, 3)
    assert ss.n_states == 12 and ss.successors.shape == (12, 4)
    assert ss.mask.sum() == 48


@pytest.mark.parametrize("call, arg, value", [
    (lambda: SS.index(0, 1), "pose", "0"),
    (lambda: SS.index(9, 1), "pose", "9"),
    (lambda: SS.index(1, 9), "view", "9"),
    (lambda: SS.from_label(65), "label", "65"),
    (lambda: SS.from_label(0), "label", "0"),
    (lambda: SS.pose(64), "state", "64"),
    (lambda: SS.index(2.5, 1), "pose", "2.5"),
    (lambda: SS.from_name("V5P5x"), "name", "V5P5x"),
])
def test_bad_input_names_argument_and_value(call, arg, value):
    with pytest.raises(ValueError) as err:
        call()
    assert arg in str(err.value) and value in str(err.value)


def test_bad_sizes():
    with pytest.raises(ValueError, match="n_poses"):
        StateSpace(2, 8)


@pytest.mark.reference
def test_successor_sets_equal_authors_c4_class_sets(uav_h10):
    """Independent check of graph and numbering: classifierNN.mat (NN = the
    previous state's MATLAB label) holds exactly that state's successors."""
    import scipy.io as sio
    for label in range(1, 65):
        path = uav_h10 / "c4" / f"classifier{label:02d}.mat"
        m = sio.loadmat(path, squeeze_me=True, struct_as_record=False)["compactStruct"]
        names = sorted(int(x) for x in np.atleast_1d(m.ClassSummary.ClassNames))
        want = sorted(SS.label(SS.successors[SS.from_label(label)]).tolist())
        assert names == want, f"{path.name}: classes {names}, graph says {want}"
