"""JAX kernels equal the numpy reference; batched padding; hmmlearn agreement."""
import numpy as np
import pytest
from scipy.special import log_softmax

import jax

from hmmgait.graph import kernels as K
from hmmgait.graph import kernels_jax as KJ
from hmmgait.graph.states import StateSpace


def problem(rng, T, ss=StateSpace(), time_varying=True, n_missing=3):
    S = ss.n_states
    lt = log_softmax(rng.normal(size=(T, S, 4) if time_varying else (S, 4)), axis=-1)
    emit = rng.normal(scale=2.0, size=(T, S))
    obs = np.ones(T, bool)
    obs[rng.choice(T, n_missing, replace=False)] = False
    emit[~obs] = np.nan
    init = log_softmax(rng.normal(size=S))
    return ss.successors, lt, emit, obs, init


@pytest.mark.parametrize("time_varying", [False, True])
def test_jax_equals_numpy(time_varying):
    rng = np.random.default_rng(5)
    args = problem(rng, 40, time_varying=time_varying)
    with jax.enable_x64(True):
        la_j, ll_j = KJ.forward_filter(*args)
        lb_j = KJ.backward(*args)
        m_j, p_j, sll_j = KJ.smooth(*args)
        mm_j, mll_j = KJ.marginals(*args)
        path_j, lp_j = KJ.viterbi(*args)
        lag_j = KJ.fixed_lag_smooth(*args, lag=5)
    la, ll = K.forward_filter(*args)
    np.testing.assert_allclose(np.asarray(la_j), la, atol=1e-6)
    assert float(ll_j) == pytest.approx(ll, abs=1e-6)
    np.testing.assert_allclose(np.asarray(lb_j), K.backward(*args), atol=1e-6)
    m, p, sll = K.smooth(*args)
    np.testing.assert_allclose(np.asarray(m_j), m, atol=1e-6)
    np.testing.assert_allclose(np.asarray(p_j), p, atol=1e-6)
    assert float(sll_j) == pytest.approx(sll, abs=1e-6)
    mm, mll = K.marginals(*args)
    np.testing.assert_allclose(mm, m, atol=1e-12)
    assert mll == pytest.approx(sll, abs=1e-12)
    np.testing.assert_allclose(np.asarray(mm_j), m, atol=1e-6)
    assert float(mll_j) == pytest.approx(sll, abs=1e-6)
    path, lp = K.viterbi(*args)
    np.testing.assert_array_equal(np.asarray(path_j), path)
    assert float(lp_j) == pytest.approx(lp, abs=1e-6)
    np.testing.assert_allclose(np.asarray(lag_j), K.fixed_lag_smooth(*args, lag=5), atol=1e-6)


def test_float32_default_is_close():
    """Without 64-bit mode the kernels run in float32 and stay close."""
    rng = np.random.default_rng(6)
    args = problem(rng, 30)
    m_j, _, _ = KJ.smooth(*args)
    assert np.asarray(m_j).dtype == np.float32
    np.testing.assert_allclose(np.asarray(m_j), K.smooth(*args)[0], atol=1e-4)


def test_batch_of_different_lengths_matches_single_videos():
    rng = np.random.default_rng(7)
    lengths = [12, 30, 1, 25]
    T = max(lengths)
    ss = StateSpace()
    items = [problem(rng, n, n_missing=min(2, n - 1) if n > 1 else 0) for n in lengths]
    B, S = len(lengths), ss.n_states
    lt = np.zeros((B, T, S, 4))
    emit = np.zeros((B, T, S))
    obs = np.zeros((B, T), bool)
    init = np.zeros((B, S))
    for b, (succ, l, e, o, i) in enumerate(items):
        n = lengths[b]
        lt[b, :n], emit[b, :n], obs[b, :n], init[b] = l, e, o, i
        lt[b, n:] = rng.normal(size=(T - n, S, 4))     # garbage past the end must not matter
        emit[b, n:] = rng.normal(size=(T - n, S))
        obs[b, n:] = True
    emit = np.where(obs[..., None], emit, np.nan)
    with jax.enable_x64(True):
        la, ll = KJ.forward_filter_batch(ss.successors, lt, emit, obs, init, lengths)
        marg, pair, sll = KJ.smooth_batch(ss.successors, lt, emit, obs, init, lengths)
        mm, mll = KJ.marginals_batch(ss.successors, lt, emit, obs, init, lengths)
        paths, lps = KJ.viterbi_batch(ss.successors, lt, emit, obs, init, lengths)
        lag = KJ.fixed_lag_smooth_batch(ss.successors, lt, emit, obs, init, lengths, lag=4)
    for b, args in enumerate(items):
        n = lengths[b]
        ref_la, ref_ll = K.forward_filter(*args)
        np.testing.assert_allclose(np.asarray(la)[b, :n], ref_la, atol=1e-6)
        assert float(ll[b]) == pytest.approx(ref_ll, abs=1e-6)
        ref_m, ref_p, ref_sll = K.smooth(*args)
        np.testing.assert_allclose(np.asarray(marg)[b, :n], ref_m, atol=1e-6)
        np.testing.assert_allclose(np.asarray(pair)[b, :n - 1], ref_p, atol=1e-6)
        assert float(sll[b]) == pytest.approx(ref_sll, abs=1e-6)
        np.testing.assert_allclose(np.asarray(mm)[b, :n], ref_m, atol=1e-6)
        assert float(mll[b]) == pytest.approx(ref_sll, abs=1e-6)
        ref_path, ref_lp = K.viterbi(*args)
        np.testing.assert_array_equal(np.asarray(paths)[b, :n], ref_path)
        assert float(lps[b]) == pytest.approx(ref_lp, abs=1e-6)
        np.testing.assert_allclose(np.asarray(lag)[b, :n], K.fixed_lag_smooth(*args, lag=4),
                                   atol=1e-6)


@pytest.mark.parametrize("shared_init", [True, False])
def test_batch_viterbi_with_shared_transitions_matches_single_videos(shared_init):
    """The videos-on-the-last-axis Viterbi (shared (S, 4) transitions): each
    video's path and log-probability equal the numpy kernel's on that video
    alone, missing frames included; past its length a path repeats its last
    state (documented)."""
    rng = np.random.default_rng(9)
    ss = StateSpace()
    S, lengths = ss.n_states, [20, 7, 1, 13]
    B, T = len(lengths), max(lengths)
    lt = log_softmax(rng.normal(size=(S, 4)), axis=-1)
    lt[:, 3] = -np.inf                                   # a forbidden move
    emit = rng.normal(scale=2.0, size=(B, T, S))
    obs = rng.random((B, T)) > 0.2
    init = (log_softmax(rng.normal(size=S)) if shared_init
            else log_softmax(rng.normal(size=(B, S)), axis=-1))
    with jax.enable_x64(True):
        paths, lps = KJ.viterbi_batch(ss.successors, lt, np.where(obs[..., None], emit, np.nan),
                                      obs, init, lengths)
    paths = np.asarray(paths)
    for b, n in enumerate(lengths):
        li = init if shared_init else init[b]
        ref_path, ref_lp = K.viterbi(ss.successors, lt, emit[b, :n], obs[b, :n], li)
        np.testing.assert_array_equal(paths[b, :n], ref_path)
        assert float(lps[b]) == pytest.approx(ref_lp, abs=1e-9)
        assert (paths[b, n:] == ref_path[-1]).all()


def test_batch_bad_lengths():
    ss = StateSpace()
    with pytest.raises(ValueError, match="lengths must be"):
        KJ.viterbi_batch(ss.successors, np.zeros((64, 4)), np.zeros((2, 5, 64)), lengths=[5, 6])


# ------------------------------------------------------------------ hmmlearn
hmmlearn_base = pytest.importorskip("hmmlearn.base")


class FixedEmissionHMM(hmmlearn_base.BaseHMM):
    """hmmlearn HMM whose emission log-likelihoods are given per frame: the
    'observation' of frame t is the integer t."""

    def __init__(self, log_emit, **kw):
        super().__init__(n_components=log_emit.shape[1], **kw)
        self.log_emit = log_emit

    def _compute_log_likelihood(self, X):
        return self.log_emit[np.asarray(X, dtype=int).ravel()]

    def _get_n_fit_scalars_per_param(self):
        return {}

    def _init(self, X, lengths=None):
        pass

    def _check(self):
        pass


def dense_hmm(rng, S, T):
    A = rng.dirichlet(np.ones(S), size=S)
    pi = rng.dirichlet(np.ones(S))
    emit = rng.normal(scale=2.0, size=(T, S))
    return A, pi, emit


@pytest.mark.parametrize("impl", ["log", "scaling"])
def test_dense_table_agrees_with_hmmlearn(impl):
    """With an all-ones mask (a dense successor table) our kernels are an
    ordinary HMM: hmmlearn's Viterbi, forward–backward and likelihood agree."""
    rng = np.random.default_rng(11)
    S, T = 6, 50
    A, pi, emit = dense_hmm(rng, S, T)
    model = FixedEmissionHMM(emit, implementation=impl)
    model.startprob_, model.transmat_ = pi, A
    X = np.arange(T)[:, None]
    succ = K.dense_successors(S)
    want_lp, want_path = model.decode(X, algorithm="viterbi")
    want_ll, want_post = model.score_samples(X)
    for lib in (K, KJ):
        with jax.enable_x64(True):
            path, lp = lib.viterbi(succ, np.log(A), emit, None, np.log(pi))
            marg, _, ll = lib.smooth(succ, np.log(A), emit, None, np.log(pi))
        np.testing.assert_array_equal(np.asarray(path), want_path)
        assert float(lp) == pytest.approx(want_lp, abs=1e-8)
        np.testing.assert_allclose(np.asarray(marg), want_post, atol=1e-8)
        assert float(ll) == pytest.approx(want_ll, abs=1e-8)


def test_sparse_graph_agrees_with_hmmlearn_on_the_masked_matrix():
    """The 64-state graph through hmmlearn's dense code (zeros off the graph)."""
    rng = np.random.default_rng(12)
    ss = StateSpace()
    lt = log_softmax(rng.normal(size=(64, 4)), axis=-1)
    A = np.zeros((64, 64))
    A[np.arange(64)[:, None], ss.successors] = np.exp(lt)
    emit = rng.normal(scale=2.0, size=(80, 64))
    pi = np.full(64, 1 / 64)
    model = FixedEmissionHMM(emit, implementation="log")
    model.startprob_, model.transmat_ = pi, A
    X = np.arange(80)[:, None]
    want_lp, want_path = model.decode(X, algorithm="viterbi")
    want_ll, want_post = model.score_samples(X)
    path, lp = K.viterbi(ss.successors, lt, emit, None, np.log(pi))
    marg, _, ll = K.smooth(ss.successors, lt, emit, None, np.log(pi))
    np.testing.assert_array_equal(path, want_path)
    assert lp == pytest.approx(want_lp, abs=1e-8)
    np.testing.assert_allclose(marg, want_post, atol=1e-8)
    assert ll == pytest.approx(want_ll, abs=1e-8)
    assert ss.path_violations(path).size == 0
