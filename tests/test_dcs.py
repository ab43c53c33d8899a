"""DCS (Algorithm 1) and per-frame C64 on scripted score sources."""
import numpy as np
import pytest

from hmmgait.decode.registry import decode
from hmmgait.decode.scores import ArrayScores
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

S = SS.n_states


def _scripted_walk(T, start, rng):
    path = [start]
    for _ in range(T - 1):
        path.append(int(SS.successors[path[-1], rng.integers(4)]))
    return np.array(path)


def _losses_for(path, init, rng, noise=0.1):
    """C4 losses in which, from the true previous state, the true next state wins."""
    T = len(path)
    c4 = rng.uniform(0.5, 1.0, size=(T, S, 4))
    prev = init
    for t in range(T):
        k = int(np.flatnonzero(SS.successors[prev] == path[t])[0])
        c4[t, prev, k] = rng.uniform(0.0, noise)
        prev = path[t]
    return c4


def test_follows_the_graph_and_runs_one_c4_per_frame():
    rng = np.random.default_rng(0)
    T = 60
    c4 = rng.uniform(size=(T, S, 4))
    sc = ArrayScores(c4_loss=c4)
    d = decode("dcs", sc, init_state=36)
    # brute force: replay Algorithm 1 by hand
    prev, want = 36, []
    for t in range(T):
        prev = int(SS.successors[prev, np.argmin(c4[t, prev])])
        want.append(prev)
    np.testing.assert_array_equal(d.states, want)
    assert SS.path_violations(np.r_[36, d.states]).size == 0
    np.testing.assert_array_equal(d.binary_evaluations, np.full(T, 6))   # one C4 (6 SVMs)
    assert d.confidence is None and d.decoder == "dcs"


def test_recovers_a_scripted_walk_exactly():
    rng = np.random.default_rng(1)
    path = _scripted_walk(80, 5, rng)
    init = 4
    while not SS.allowed(init, path[0]):
        init = int(rng.integers(S))
    d = decode("dcs", ArrayScores(c4_loss=_losses_for(path, init, rng)), init_state=init)
    np.testing.assert_array_equal(d.states, path)


def test_exact_ties_take_the_first_successor():
    T = 5
    d = decode("dcs", ArrayScores(c4_loss=np.zeros((T, S, 4))), init_state=10)
    np.testing.assert_array_equal(d.states, np.full(T, 10))               # "stay" is first
    c4 = np.ones((T, S, 4))
    c4[:, :, 1:] = 0.0                                                    # advance/turns tie
    d = decode("dcs", ArrayScores(c4_loss=c4), init_state=10)
    np.testing.assert_array_equal(d.states, [11, 12, 13, 14, 15])         # "advance" wins


def test_missing_frames_hold_the_state_and_cost_nothing():
    rng = np.random.default_rng(2)
    T = 12
    missing = np.zeros(T, bool)
    missing[[0, 4, 5, 11]] = True
    c4 = rng.uniform(size=(T, S, 4))
    c4[missing] = np.nan                  # a decoder must never look at them
    d = decode("dcs", ArrayScores(c4_loss=c4, missing=missing), init_state=20)
    assert d.states[0] == 20
    assert d.states[4] == d.states[3] and d.states[5] == d.states[3]
    assert d.states[11] == d.states[10]
    np.testing.assert_array_equal(d.binary_evaluations, np.where(missing, 0, 6))
    np.testing.assert_array_equal(d.missing, missing)


def test_without_c64_or_initial_state_the_error_says_what_to_pass():
    sc = ArrayScores(c4_loss=np.zeros((3, S, 4)))
    with pytest.raises(ValueError, match="init-label"):
        decode("dcs", sc)
    with pytest.raises(ValueError, match="C64"):
        decode("c64", sc)


def test_first_q_frames_by_c64_then_c4():
    rng = np.random.default_rng(3)
    T, q = 10, 3
    c64 = rng.uniform(size=(T, S))
    c4 = rng.uniform(size=(T, S, 4))
    sc = ArrayScores(c4_loss=c4, c64_loss=c64)
    d = decode("dcs", sc, q=q)
    np.testing.assert_array_equal(d.states[:q], np.argmin(c64[:q], axis=1))
    prev = d.states[q - 1]
    for t in range(q, T):
        prev = SS.successors[prev, np.argmin(c4[t, prev])]
        assert d.states[t] == prev
    np.testing.assert_array_equal(d.binary_evaluations, [2016] * q + [6] * (T - q))
    assert d.info["c64_frames"] == [1, 2, 3]


def test_reinitialisation_every_n_frames_and_on_low_margin():
    rng = np.random.default_rng(4)
    T = 12
    c64 = rng.uniform(size=(T, S))
    c4 = rng.uniform(size=(T, S, 4))
    d = decode("dcs", ArrayScores(c4_loss=c4, c64_loss=c64), reinit_every=4)
    assert d.info["c64_frames"] == [1, 5, 9]
    for t in (0, 4, 8):
        assert d.states[t] == np.argmin(c64[t])
    # a margin no C4 can beat: every frame falls back to C64 (and pays for C4 + C64)
    d = decode("dcs", ArrayScores(c4_loss=c4, c64_loss=c64), init_state=0, reinit_margin=2.0)
    np.testing.assert_array_equal(d.states, np.argmin(c64, axis=1))
    np.testing.assert_array_equal(d.binary_evaluations, np.full(T, 6 + 2016))
    with pytest.raises(ValueError, match="C64"):
        decode("dcs", ArrayScores(c4_loss=c4), init_state=0, reinit_every=3)


def test_c64_decoder_is_per_frame_argmin_holding_on_missing():
    rng = np.random.default_rng(5)
    T = 8
    c64 = rng.uniform(size=(T, S))
    missing = np.zeros(T, bool)
    missing[[0, 3]] = True
    d = decode("c64", ArrayScores(c64_loss=c64, missing=missing))
    want = np.argmin(c64, axis=1)
    want[3] = want[2]
    want[0] = want[1]
    np.testing.assert_array_equal(d.states, want)
