"""Sparse log-space kernels (numpy reference) against brute-force enumeration."""
import itertools

import numpy as np
import pytest
from scipy.special import logsumexp, log_softmax

from hmmgait.graph import kernels as K
from hmmgait.graph.states import StateSpace

SS = StateSpace(3, 3)          # 9 states, 4 successors each


def random_problem(rng, T, S=9, time_varying=False, missing=()):
    succ = SS.successors if S == 9 else K.dense_successors(S)
    k = succ.shape[1]
    lt = log_softmax(rng.normal(size=(T, S, k) if time_varying else (S, k)), axis=-1)
    emit = rng.normal(scale=1.5, size=(T, S))
    obs = np.ones(T, bool)
    obs[list(missing)] = False
    emit[~obs] = np.nan                              # must be ignored
    init = log_softmax(rng.normal(size=S))
    return succ, lt, emit, obs, init


def all_paths(succ, lt, emit, obs, init):
    """Every S**T path with its log joint probability (dense enumeration)."""
    S = succ.shape[0]
    T = emit.shape[0]
    lt = np.broadcast_to(lt, (T,) + succ.shape) if lt.ndim == 2 else lt
    # dense per-step transition matrix built independently of the kernels
    A = np.full((T, S, S), -np.inf)
    for t in range(T):
        for i in range(S):
            for k, j in enumerate(succ[i]):
                A[t, i, j] = np.logaddexp(A[t, i, j], lt[t, i, k])
    e = np.where(obs[:, None], emit, 0.0)
    paths = np.array(list(itertools.product(range(S), repeat=T)))
    lp = init[paths[:, 0]] + e[0, paths[:, 0]]
    for t in range(1, T):
        lp = lp + A[t, paths[:, t - 1], paths[:, t]] + e[t, paths[:, t]]
    return paths, lp


@pytest.mark.parametrize("time_varying", [False, True])
@pytest.mark.parametrize("missing", [(), (2,), (0, 3)])
def test_viterbi_equals_brute_force(time_varying, missing):
    rng = np.random.default_rng(len(missing) + 10 * time_varying)
    succ, lt, emit, obs, init = random_problem(rng, 5, time_varying=time_varying, missing=missing)
    paths, lp = all_paths(succ, lt, emit, obs, init)
    path, log_prob = K.viterbi(succ, lt, emit, obs, init)
    best = int(np.argmax(lp))
    np.testing.assert_array_equal(path, paths[best])
    assert log_prob == pytest.approx(lp[best], abs=1e-10)
    assert SS.path_violations(path).size == 0


@pytest.mark.parametrize("time_varying", [False, True])
@pytest.mark.parametrize("missing", [(), (1,), (4,)])
def test_smooth_and_filter_equal_enumeration(time_varying, missing):
    rng = np.random.default_rng(3 + len(missing) + 7 * time_varying)
    T, S = 5, 9
    succ, lt, emit, obs, init = random_problem(rng, T, time_varying=time_varying, missing=missing)
    paths, lp = all_paths(succ, lt, emit, obs, init)
    ll = logsumexp(lp)
    w = np.exp(lp - ll)
    want = np.zeros((T, S))
    for t in range(T):
        np.add.at(want[t], paths[:, t], w)
    marg, pair, got_ll = K.smooth(succ, lt, emit, obs, init)
    np.testing.assert_allclose(marg, want, atol=1e-10)
    assert got_ll == pytest.approx(ll, abs=1e-10)
    # pairwise: P(s_t = i, s_{t+1} = succ[i, k])
    for t in range(T - 1):
        want_pair = np.zeros((S, S))
        np.add.at(want_pair, (paths[:, t], paths[:, t + 1]), w)
        got_pair = np.zeros((S, S))
        np.add.at(got_pair, (np.repeat(np.arange(S), 4), succ.ravel()), pair[t].ravel())
        np.testing.assert_allclose(got_pair, want_pair, atol=1e-10)
    # filter at t: enumeration over the prefix (paths truncated at t)
    la, fll = K.forward_filter(succ, lt, emit, obs, init)
    assert fll == pytest.approx(ll, abs=1e-10)
    for t in range(T):
        _, lp_t = all_paths(succ, lt[: t + 1] if lt.ndim == 3 else lt, emit[: t + 1],
                            obs[: t + 1], init)
        paths_t = np.array(list(itertools.product(range(S), repeat=t + 1)))
        f = np.zeros(S)
        np.add.at(f, paths_t[:, t], np.exp(lp_t - logsumexp(lp_t)))
        np.testing.assert_allclose(np.exp(la[t]), f, atol=1e-10)


@pytest.mark.parametrize("lag", [0, 1, 2, 10])
def test_fixed_lag_equals_truncated_enumeration(lag):
    rng = np.random.default_rng(20 + lag)
    T, S = 5, 9
    succ, lt, emit, obs, init = random_problem(rng, T, time_varying=True, missing=(2,))
    got = K.fixed_lag_smooth(succ, lt, emit, obs, init, lag=lag)
    for t in range(T):
        end = min(t + lag, T - 1)
        paths, lp = all_paths(succ, lt[: end + 1], emit[: end + 1], obs[: end + 1], init)
        want = np.zeros(S)
        np.add.at(want, paths[:, t], np.exp(lp - logsumexp(lp)))
        np.testing.assert_allclose(got[t], want, atol=1e-10)


def test_predecessor_table_inverts_successors():
    ss = StateSpace()
    pred = K.predecessor_table(ss.successors)
    assert pred.valid.all() and pred.src.shape == (64, 4)
    for j in range(64):
        moves = {(int(i), int(k)) for i, k in zip(pred.src[j], pred.col[j])}
        assert moves == {(i, k) for i in range(64) for k in range(4) if ss.successors[i, k] == j}
    # a dense table: every state has S predecessors
    dense = K.predecessor_table(K.dense_successors(5))
    assert dense.src.shape == (5, 5) and dense.valid.all()


def test_missing_frames_carry_the_prediction():
    """A missing frame's marginal is the model's prediction, not NaN."""
    rng = np.random.default_rng(1)
    succ, lt, emit, obs, init = random_problem(rng, 4, missing=(1, 2, 3))
    la, _ = K.forward_filter(succ, lt, emit, obs, init)
    A = np.full((9, 9), 0.0)
    for i in range(9):
        for k, j in enumerate(succ[i]):
            A[i, j] += np.exp(lt[i, k])
    p = np.exp(la[0])
    for t in (1, 2, 3):
        p = p @ A
        np.testing.assert_allclose(np.exp(la[t]), p, atol=1e-12)
    marg, _, _ = K.smooth(succ, lt, emit, obs, init)
    assert np.isfinite(marg).all()


def test_bad_input_is_named():
    succ = SS.successors
    with pytest.raises(ValueError, match="log_emit must have shape"):
        K.viterbi(succ, np.zeros((9, 4)), np.zeros((3, 8)))
    with pytest.raises(ValueError, match="log_trans must have shape"):
        K.smooth(succ, np.zeros((9, 3)), np.zeros((3, 9)))
    with pytest.raises(ValueError, match="NaN at observed frame 2"):
        e = np.zeros((3, 9))
        e[1, 0] = np.nan
        K.forward_filter(succ, np.zeros((9, 4)), e)
    with pytest.raises(ValueError, match="step into frame 3"):
        lt = np.zeros((3, 9, 4))
        lt[2] = np.nan
        K.forward_filter(succ, lt, np.zeros((3, 9)))
    with pytest.raises(ValueError, match="lag must be"):
        K.fixed_lag_smooth(succ, np.zeros((9, 4)), np.zeros((3, 9)), lag=-1)
    with pytest.raises(ValueError, match="probability zero"):
        e = np.zeros((2, 9))
        e[1] = -np.inf
        K.forward_filter(succ, np.zeros((9, 4)), e)


@pytest.mark.parametrize("time_varying", [False, True])
def test_extreme_dynamic_range_matches_the_plain_problem(time_varying):
    """Evidence far beyond double precision's range (an unreachable state scored
    e^1000 above the rest) makes the scaled probability-space passes underflow;
    the kernels must fall back to log space and give exactly the answers of the
    same problem without that state's score (it cannot be reached, so it
    changes nothing: a known answer)."""
    ss = StateSpace(8, 8)
    rng = np.random.default_rng(11)
    T, S = 5, 64
    succ = ss.successors
    lt = log_softmax(rng.normal(size=(T, S, 4) if time_varying else (S, 4)), axis=-1)
    init = np.full(S, -np.inf)
    init[0] = 0.0                                  # P1V1: P8V8 is 7 pose steps away
    plain = rng.normal(size=(T, S))
    plain[:, 63] = -np.inf
    extreme = plain.copy()
    extreme[:, 63] = 1000.0
    for name in ("marginals", "forward_filter", "viterbi"):
        a = getattr(K, name)(succ, lt, plain, None, init)
        b = getattr(K, name)(succ, lt, extreme, None, init)
        np.testing.assert_allclose(np.asarray(b[0], float), np.asarray(a[0], float),
                                   rtol=1e-9, atol=1e-12)
        assert b[1] == pytest.approx(a[1], rel=1e-12), name
    sm_a, sm_b = K.smooth(succ, lt, plain, None, init), K.smooth(succ, lt, extreme, None, init)
    np.testing.assert_allclose(sm_b.pairwise, sm_a.pairwise, atol=1e-12)
