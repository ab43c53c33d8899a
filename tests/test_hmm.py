"""The generative HMM: tied transitions, fitting (supervised, EM), decoders."""
import itertools

import numpy as np
import pytest
from scipy.special import logsumexp

from hmmgait.decode import registry
from hmmgait.decode.hmm import (GraphTransitions, fit_transitions_em,
                                fit_transitions_supervised)
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import StateSpace

SS = StateSpace()


def sample_path(tr: GraphTransitions, T, rng, ss=SS):
    row = tr.row()
    s = [int(rng.integers(ss.n_states))]
    for _ in range(T - 1):
        s.append(int(ss.successors[s[-1], rng.choice(4, p=row / row.sum())]))
    return np.array(s)


def noisy_emissions(path, rng, hit=0.5, S=64):
    """Observed symbol = true state w.p. ``hit`` else uniform; exact log P(y | s)."""
    T = len(path)
    y = np.where(rng.random(T) < hit, path, rng.integers(S, size=T))
    lik = np.full((T, S), (1 - hit) / S)
    lik[np.arange(T), y] += hit
    return np.log(lik)


def test_row_is_the_hand_computed_one():
    tr = GraphTransitions(p_stay=0.7, p_turn_minus=0.1, p_turn_plus=0.2)
    np.testing.assert_allclose(tr.row(), [0.7, 0.3 * 0.7, 0.3 * 0.1, 0.3 * 0.2])
    lp = tr.log_probs(SS)
    assert lp.shape == (64, 4)
    np.testing.assert_allclose(np.exp(lp).sum(1), 1.0)


def test_leak_matrix():
    tr = GraphTransitions(p_stay=0.6, leak=0.06)
    A = tr.matrix(SS)
    np.testing.assert_allclose(A.sum(1), 1.0)
    off = ~SS.mask
    np.testing.assert_allclose(A[off], 0.06 / 60)
    # by hand: stay 0.6, advance 0.4·(1 − 0.05 − 0.05), turns 0.4·0.05 each, all × (1 − leak)
    np.testing.assert_allclose(A[0, SS.successors[0]],
                               0.94 * np.array([0.6, 0.4 * 0.9, 0.4 * 0.05, 0.4 * 0.05]))
    succ, lt = tr.table(SS)
    assert succ.shape == (64, 64)
    np.testing.assert_allclose(np.exp(lt), A)
    with pytest.raises(HmmgaitError, match="p_stay"):
        GraphTransitions(p_stay=1.5)
    with pytest.raises(HmmgaitError, match="p_turn_minus \\+ p_turn_plus"):
        GraphTransitions(p_turn_minus=0.7, p_turn_plus=0.6)


def test_supervised_fit_counts_moves():
    s = SS.index
    # P1V5 stay, stay, advance, turn+, stay, turn− : 3 stays, 1 advance, 1 turn+, 1 turn−
    seq = [s(1, 5), s(1, 5), s(1, 5), s(2, 5), s(3, 6), s(3, 6), s(4, 5)]
    tr = fit_transitions_supervised([seq], SS, pseudo_count=0.0)
    assert tr.p_stay == pytest.approx(3 / 6)
    assert tr.p_turn_minus == pytest.approx(1 / 3)
    assert tr.p_turn_plus == pytest.approx(1 / 3)
    # an off-graph jump: ignored, or counted as leak
    bad = seq + [s(8, 1)]
    assert fit_transitions_supervised([bad], SS, pseudo_count=0.0).p_stay == pytest.approx(0.5)
    assert fit_transitions_supervised([bad], SS, pseudo_count=0.0,
                                      fit_leak=True).leak == pytest.approx(1 / 7)
    with pytest.raises(HmmgaitError, match="at least one sequence"):
        fit_transitions_supervised([[3]], SS)


def test_em_recovers_a_known_stay_probability():
    rng = np.random.default_rng(0)
    true = GraphTransitions(p_stay=0.8, p_turn_minus=0.1, p_turn_plus=0.2)
    emits = []
    for _ in range(8):
        emits.append(noisy_emissions(sample_path(true, 300, rng), rng))
    fitted, hist = fit_transitions_em(emits, init=GraphTransitions(p_stay=0.4), state_space=SS,
                                      n_iter=60, tol=1e-7)
    assert fitted.p_stay == pytest.approx(0.8, abs=0.03)
    assert fitted.p_turn_plus == pytest.approx(0.2, abs=0.06)
    assert fitted.p_turn_minus == pytest.approx(0.1, abs=0.06)
    assert np.all(np.diff(hist) > -1e-6), "Baum–Welch must not lower the likelihood"
    # a different cadence gives a different answer (EM adapts to it)
    slow = GraphTransitions(p_stay=0.5)
    emits2 = [noisy_emissions(sample_path(slow, 300, rng), rng) for _ in range(8)]
    fitted2, _ = fit_transitions_em(emits2, init=GraphTransitions(p_stay=0.9), state_space=SS,
                                    n_iter=60)
    assert fitted2.p_stay == pytest.approx(0.5, abs=0.04)


def tiny_scores(rng, T=5, missing=()):
    ss = StateSpace(3, 3)
    c64 = rng.normal(scale=1.5, size=(T, 9))
    miss = np.zeros(T, bool)
    miss[list(missing)] = True
    return ss, ArrayScores(c64_loss=c64, c4_loss=rng.normal(size=(T, 9, 4)), missing=miss,
                           state_space=ss)


@pytest.mark.parametrize("init_state", [None, 4])
def test_hmm_viterbi_is_the_brute_force_map_path(init_state):
    rng = np.random.default_rng(2)
    ss, sc = tiny_scores(rng, missing=(2,))
    tr = GraphTransitions(p_stay=0.6, p_turn_minus=0.2, p_turn_plus=0.1)
    dec = registry.decode("hmm-viterbi", sc, state_space=ss, init_state=init_state,
                          transitions=tr)
    emit = sc.emission_log_probs()
    emit[np.isnan(emit)] = 0.0
    A = np.log(tr.matrix(ss) + 1e-300)
    # init_state is the state before frame 1: frame 1 is one transition from it
    init = np.full(9, -np.log(9)) if init_state is None else A[init_state]
    best, best_lp, lps = None, -np.inf, []
    for p in itertools.product(range(9), repeat=5):
        lp = init[p[0]] + emit[0, p[0]] + sum(A[p[t - 1], p[t]] + emit[t, p[t]]
                                              for t in range(1, 5))
        lps.append(lp)
        if lp > best_lp:
            best, best_lp = p, lp
    np.testing.assert_array_equal(dec.states, best)
    assert dec.log_prob == pytest.approx(best_lp)
    assert dec.missing.tolist() == [False, False, True, False, False]
    assert ss.path_violations(dec.states).size == 0
    # smoothed marginals by enumeration
    sm = registry.decode("hmm-smooth", sc, state_space=ss, init_state=init_state, transitions=tr)
    lps = np.array(lps)
    paths = np.array(list(itertools.product(range(9), repeat=5)))
    w = np.exp(lps - logsumexp(lps))
    for t in range(5):
        want = np.bincount(paths[:, t], weights=w, minlength=9)
        np.testing.assert_allclose(sm.marginals[t], want, atol=1e-9)
    np.testing.assert_array_equal(sm.states, sm.marginals.argmax(1))
    np.testing.assert_allclose(sm.confidence, sm.marginals.max(1))


def test_decoders_run_on_the_paper_graph_numpy_and_jax_agree():
    rng = np.random.default_rng(4)
    true = sample_path(GraphTransitions(p_stay=0.7), 120, rng)
    # continuous scores: discrete ones make tied paths that float32 breaks differently
    c64 = -noisy_emissions(true, rng, hit=0.4) + rng.normal(scale=0.3, size=(120, 64))
    miss = np.zeros(120, bool)
    miss[40:46] = True
    sc = ArrayScores(c64_loss=c64, missing=miss)
    for name in ("hmm-viterbi", "hmm-smooth", "hmm-filter", "hmm-lag"):
        a = registry.decode(name, ArrayScores(c64_loss=c64, missing=miss), state_space=SS)
        b = registry.decode(name, sc, state_space=SS, backend="jax")
        assert a.states.shape == (120,) and a.missing[40:46].all()
        assert np.mean(a.states == b.states) > 0.99, name
        np.testing.assert_allclose(a.marginals, b.marginals, atol=1e-4)
        assert (a.binary_evaluations[~miss] == 2016).all()
        assert (a.binary_evaluations[miss] == 0).all()
        if name == "hmm-viterbi":
            assert SS.path_violations(a.states).size == 0
        # the graph prior beats the per-frame C64 arg-max (33 % here) by a wide margin
        assert np.mean(a.states == true) > 0.5, name
    # lag 0 is the filter; a long lag is the smoother
    f = registry.decode("hmm-filter", sc, state_space=SS)
    np.testing.assert_allclose(registry.decode("hmm-lag", sc, state_space=SS, lag=0).marginals,
                               f.marginals, atol=1e-12)
    np.testing.assert_allclose(registry.decode("hmm-lag", sc, state_space=SS, lag=500).marginals,
                               registry.decode("hmm-smooth", sc, state_space=SS).marginals,
                               atol=1e-10)


def test_leak_lets_the_path_leave_the_graph():
    """Evidence that jumps across the graph: a hard mask cannot follow, a leak can."""
    T = 20
    states = np.array([SS.index(1, 1)] * 10 + [SS.index(5, 5)] * 10)
    c64 = np.full((T, 64), 10.0)
    c64[np.arange(T), states] = 0.0
    sc = ArrayScores(c64_loss=c64)
    hard = registry.decode("hmm-viterbi", sc, state_space=SS)
    assert SS.path_violations(hard.states).size == 0
    soft = registry.decode("hmm-viterbi", sc, state_space=SS, leak=0.01)
    assert SS.path_violations(soft.states).size >= 1
    np.testing.assert_array_equal(soft.states, states)


def test_em_option_and_errors():
    rng = np.random.default_rng(8)
    true = sample_path(GraphTransitions(p_stay=0.85), 400, rng)
    sc = ArrayScores(c64_loss=-noisy_emissions(true, rng, hit=0.6))
    dec = registry.decode("hmm-viterbi", sc, state_space=SS, em_iters=30)
    assert dec.info["transitions"]["p_stay"] == pytest.approx(0.85, abs=0.05)
    direct, _ = fit_transitions_em(ArrayScores(c64_loss=-noisy_emissions(true, rng, hit=0.6)),
                                   state_space=SS, n_iter=30)
    assert direct.p_stay == pytest.approx(0.85, abs=0.05)
    no_c64 = ArrayScores(c4_loss=np.zeros((5, 64, 4)))
    with pytest.raises(HmmgaitError, match="needs C64"):
        registry.decode("hmm-smooth", no_c64, state_space=SS)
    with pytest.raises(HmmgaitError, match="unknown option.*bogus"):
        registry.decode("hmm-smooth", sc, state_space=SS, bogus=1)
    with pytest.raises(HmmgaitError, match="backend"):
        registry.decode("hmm-filter", sc, state_space=SS, backend="torch")
    with pytest.raises(HmmgaitError, match="init_state"):
        registry.decode("hmm-filter", sc, state_space=SS, init_state=99)


def test_leak_dense_fallback_numpy_equals_jax_and_all_decoders_are_registered():
    rng = np.random.default_rng(9)
    c64 = rng.normal(scale=2.0, size=(30, 64))
    a = registry.decode("hmm-smooth", ArrayScores(c64_loss=c64), state_space=SS, leak=0.02)
    b = registry.decode("hmm-smooth", ArrayScores(c64_loss=c64), state_space=SS, leak=0.02,
                        backend="jax")
    np.testing.assert_allclose(a.marginals, b.marginals, atol=1e-4)
    assert a.info["transitions"]["leak"] == 0.02
    names = set(registry.available())
    assert {"hmm-viterbi", "hmm-smooth", "hmm-filter", "hmm-lag", "cond-viterbi", "cond-smooth",
            "beam"} <= names


def test_filter_and_lag_are_online():
    """Frame t of hmm-filter uses frames ≤ t only; of hmm-lag, frames ≤ t + lag."""
    rng = np.random.default_rng(10)
    c64 = rng.normal(scale=2.0, size=(60, 64))
    full_f = registry.decode("hmm-filter", ArrayScores(c64_loss=c64), state_space=SS)
    full_l = registry.decode("hmm-lag", ArrayScores(c64_loss=c64), state_space=SS, lag=5)
    for n in (10, 33):
        pre_f = registry.decode("hmm-filter", ArrayScores(c64_loss=c64[:n]), state_space=SS)
        np.testing.assert_allclose(pre_f.marginals, full_f.marginals[:n], atol=1e-12)
        pre_l = registry.decode("hmm-lag", ArrayScores(c64_loss=c64[:n + 5]), state_space=SS,
                                lag=5)
        np.testing.assert_allclose(pre_l.marginals[:n], full_l.marginals[:n], atol=1e-12)
    # and the look-ahead matters: without it frame t differs
    assert np.abs(full_l.marginals - full_f.marginals).max() > 1e-3
