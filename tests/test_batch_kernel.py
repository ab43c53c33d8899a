"""The batched Viterbi (hmmgait.graph.batch) is the single-sequence kernel
(hmmgait.graph.kernels.viterbi) run on each sequence: identical paths and
log-probabilities on random masked inputs with missing frames, ties, per-
sequence transitions and starts; brute force on a tiny model; JAX agrees."""
import itertools

import numpy as np
import pytest

from hmmgait.errors import HmmgaitError
from hmmgait.graph import kernels as K
from hmmgait.graph.batch import viterbi_batch
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.graph.transitions import Transitions


def _log_trans(rng, S, K_, shape=()):
    w = rng.random(shape + (S, K_)) + 0.05
    lt = np.log(w / w.sum(-1, keepdims=True))
    return lt


def _batch(rng, B=9, T=40, S=64, p_missing=0.2):
    emit = rng.normal(size=(B, T, S)) * 2.0
    observed = rng.random((B, T)) > p_missing
    emit[~observed] = np.nan                  # a missing frame's row is never read
    lengths = rng.integers(1, T + 1, size=B)
    lengths[0], lengths[1] = T, 1
    return emit, observed, lengths


def _same_as_single(got, succ, lt, emit, observed, li, lengths, per_seq_lt=False,
                    per_seq_init=False):
    for b in range(emit.shape[0]):
        n = lengths[b]
        one = K.viterbi(succ, lt[b, :n] if per_seq_lt else lt, emit[b, :n], observed[b, :n],
                        li[b] if per_seq_init else li)
        np.testing.assert_array_equal(got.path[b, :n], one.path)
        assert got.log_prob[b] == one.log_prob          # bit for bit: same additions
        assert (got.path[b, n:] == one.path[-1]).all()


def test_paper_graph_random_masked_batches_equal_the_single_kernel():
    rng = np.random.default_rng(0)
    succ = SS.successors
    lt = Transitions().log_probs(SS)
    emit, observed, lengths = _batch(rng)
    li = np.log(rng.dirichlet(np.ones(64)))
    got = viterbi_batch(succ, lt, emit, observed, li, lengths)
    assert got.path.shape == emit.shape[:2] and got.path.dtype == np.int64
    _same_as_single(got, succ, lt, emit, observed, li, lengths)
    # every path keeps to the graph
    for b in range(emit.shape[0]):
        assert not SS.path_violations(got.path[b, :lengths[b]]).any()


def test_per_sequence_time_varying_transitions_and_starts():
    rng = np.random.default_rng(1)
    succ = SS.successors
    emit, observed, lengths = _batch(rng, B=5, T=25)
    lt = _log_trans(rng, 64, 4, (5, 25))
    lt[:, 0] = np.nan                              # row 0 is never read
    lt[0, 3:7, :, 1] = -np.inf                     # some moves forbidden for a while
    li = np.log(rng.dirichlet(np.ones(64), size=5))
    got = viterbi_batch(succ, lt, emit, observed, li, lengths)
    _same_as_single(got, succ, lt, emit, observed, li, lengths, per_seq_lt=True,
                    per_seq_init=True)


def test_ties_break_as_the_single_kernel_does():
    # no evidence at all (every frame missing or flat): every path ties
    rng = np.random.default_rng(2)
    succ = SS.successors
    lt = np.log(np.full((64, 4), 0.25))
    emit = np.zeros((3, 12, 64))
    observed = np.ones((3, 12), bool)
    observed[1] = False
    lengths = np.array([12, 7, 3])
    got = viterbi_batch(succ, lt, emit, observed, None, lengths)
    _same_as_single(got, succ, lt, emit, observed, np.full(64, -np.log(64)), lengths)


def test_brute_force_on_a_tiny_dense_model():
    rng = np.random.default_rng(3)
    S, T, B = 3, 5, 4
    succ = K.dense_successors(S)
    lt = _log_trans(rng, S, S)
    emit = rng.normal(size=(B, T, S))
    observed = np.ones((B, T), bool)
    observed[2, 1] = False
    li = np.log(rng.dirichlet(np.ones(S)))
    got = viterbi_batch(succ, lt, emit, observed, li)
    for b in range(B):
        best, arg = -np.inf, None
        for path in itertools.product(range(S), repeat=T):
            v = li[path[0]] + sum(lt[path[t - 1], path[t]] for t in range(1, T))
            v += sum(emit[b, t, path[t]] for t in range(T) if observed[b, t])
            if v > best:
                best, arg = v, path
        np.testing.assert_array_equal(got.path[b], arg)
        assert got.log_prob[b] == pytest.approx(best, abs=1e-12)


def test_jax_backend_agrees():
    rng = np.random.default_rng(4)
    succ = SS.successors
    lt = Transitions().log_probs(SS)
    emit, observed, lengths = _batch(rng, B=4, T=30)
    a = viterbi_batch(succ, lt, emit, observed, None, lengths, backend="numba")
    b = viterbi_batch(succ, lt, emit, observed, None, lengths, backend="jax")
    np.testing.assert_array_equal(a.path, b.path)
    # JAX runs in float32 here (x64 off): paths equal, log-probabilities to float32 precision
    np.testing.assert_allclose(a.log_prob, b.log_prob, rtol=1e-5)
    assert viterbi_batch(succ, lt, emit, observed, None, lengths).path.tolist() == a.path.tolist()


def test_bad_inputs_name_the_sequence_and_frame():
    succ = SS.successors
    lt = Transitions().log_probs(SS)
    emit = np.zeros((3, 6, 64))
    emit[2, 4, 7] = np.nan
    with pytest.raises(HmmgaitError, match="sequence 2 is NaN at observed frame 5"):
        viterbi_batch(succ, lt, emit)
    observed = np.ones((3, 6), bool)
    observed[2, 4] = False                       # missing: its NaN is ignored
    viterbi_batch(succ, lt, emit, observed)
    viterbi_batch(succ, lt, emit, None, None, lengths=np.array([6, 6, 4]))   # past its length
    with pytest.raises(HmmgaitError, match="lengths must be"):
        viterbi_batch(succ, lt, emit, observed, None, lengths=np.array([6, 0, 2]))
    with pytest.raises(HmmgaitError, match="log_emit must have shape"):
        viterbi_batch(succ, lt, emit[0])
    with pytest.raises(HmmgaitError, match="backend must be"):
        viterbi_batch(succ, lt, emit, backend="gpu")
    forbid = np.full((64, 4), -np.inf)
    with pytest.raises(HmmgaitError, match="sequence 0: no path"):
        viterbi_batch(succ, forbid, emit, observed)
