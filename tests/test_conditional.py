"""The conditional model over the C4 bank and beam search."""
import itertools

import numpy as np
import pytest
from scipy.special import log_softmax, logsumexp

from hmmgait.decode import registry
from hmmgait.decode.hmm import GraphTransitions
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import StateSpace

SS9 = StateSpace(3, 3)
SS = StateSpace()


def enumerate_paths(ss, log_init, lt):
    """All S**T paths with log Π A_t(s_{t−1}, s_t) (dense, independent of the kernels)."""
    T = lt.shape[0]
    S = ss.n_states
    A = np.full((T, S, S), -np.inf)
    for t in range(T):
        A[t][np.arange(S)[:, None], ss.successors] = lt[t]
    paths = np.array(list(itertools.product(range(S), repeat=T)))
    lp = log_init[paths[:, 0]].copy()
    for t in range(1, T):
        lp += A[t, paths[:, t - 1], paths[:, t]]
    return paths, lp


def greedy_dcs(c4_loss, init_state, ss, missing=None):
    """DCS (Algorithm 1) written out: arg-min C4 loss, first successor on ties, a
    missing frame holds the state.  ``init_state`` is the state before frame 1."""
    T = c4_loss.shape[0]
    missing = np.zeros(T, bool) if missing is None else missing
    s, prev = [], init_state
    for t in range(T):
        if not missing[t]:
            prev = int(ss.successors[prev, np.argmin(c4_loss[t, prev])])
        s.append(prev)
    return np.array(s)


@pytest.mark.parametrize("init_state", [None, 3])
def test_cond_viterbi_and_smooth_equal_enumeration(init_state):
    rng = np.random.default_rng(0)
    T = 5
    c4 = rng.normal(scale=1.5, size=(T, 9, 4))
    sc = lambda: ArrayScores(c4_loss=c4, state_space=SS9)
    vit = registry.decode("cond-viterbi", sc(), state_space=SS9, init_state=init_state)
    sm = registry.decode("cond-smooth", sc(), state_space=SS9, init_state=init_state)
    li = np.full(9, -np.log(9))
    if init_state is not None:      # the state before frame 1: frame 1 scored by its C4
        li = np.full(9, -np.inf)
        li[SS9.successors[init_state]] = log_softmax(-c4[0, init_state])
    paths, lp = enumerate_paths(SS9, li, log_softmax(-c4, axis=2))
    np.testing.assert_array_equal(vit.states, paths[np.argmax(lp)])
    assert vit.log_prob == pytest.approx(lp.max())
    assert logsumexp(lp) == pytest.approx(0.0, abs=1e-12)      # a normalised chain
    w = np.exp(lp)
    for t in range(T):
        np.testing.assert_allclose(sm.marginals[t], np.bincount(paths[:, t], w, 9), atol=1e-10)
    # locally normalised: the smoother has no look-ahead, it equals the filter
    la = np.exp(li)
    for t in range(1, T):
        nxt = np.zeros(9)
        np.add.at(nxt, SS9.successors, la[:, None] * np.exp(log_softmax(-c4[t], axis=1)))
        la = nxt
        np.testing.assert_allclose(sm.marginals[t], la, atol=1e-10)
    assert (vit.binary_evaluations[1:] >= 6 * 9).all()
    assert SS9.path_violations(vit.states).size == 0


def test_hybrid_mode_has_look_ahead_and_equals_enumeration():
    rng = np.random.default_rng(1)
    T = 5
    c4 = rng.normal(scale=1.5, size=(T, 9, 4))
    tr = GraphTransitions(p_stay=0.6, p_turn_minus=0.1, p_turn_plus=0.2)
    opts = dict(combine="hybrid", evidence_weight=0.7, transitions=tr)
    sm = registry.decode("cond-smooth", ArrayScores(c4_loss=c4, state_space=SS9),
                         state_space=SS9, **opts)
    vit = registry.decode("cond-viterbi", ArrayScores(c4_loss=c4, state_space=SS9),
                          state_space=SS9, **opts)
    pot = tr.log_probs(SS9)[None] + log_softmax(-0.7 * c4, axis=2) + np.log(4)
    paths, lp = enumerate_paths(SS9, np.full(9, -np.log(9)), pot)
    w = np.exp(lp - logsumexp(lp))
    for t in range(T):
        np.testing.assert_allclose(sm.marginals[t], np.bincount(paths[:, t], w, 9), atol=1e-10)
    np.testing.assert_array_equal(vit.states, paths[np.argmax(lp)])


def test_prior_weight_and_missing_frames_use_the_prior_row():
    rng = np.random.default_rng(2)
    T = 6
    c4 = rng.normal(size=(T, 9, 4))
    miss = np.zeros(T, bool)
    miss[[2, 3]] = True
    tr = GraphTransitions(p_stay=0.5, p_turn_minus=0.2, p_turn_plus=0.1)
    sc = ArrayScores(c4_loss=c4, missing=miss, state_space=SS9)
    sm = registry.decode("cond-smooth", sc, state_space=SS9, init_state=0, transitions=tr,
                         prior_weight=0.5)
    assert np.isfinite(sm.marginals).all() and sm.missing.tolist() == miss.tolist()
    A = tr.matrix(SS9)
    np.testing.assert_allclose(sm.marginals[2], sm.marginals[1] @ A, atol=1e-12)
    np.testing.assert_allclose(sm.marginals[3], sm.marginals[2] @ A, atol=1e-12)
    # an observed frame: log_softmax(C4 + 0.5 · prior)
    row = log_softmax(log_softmax(-c4[4], axis=1) + 0.5 * tr.log_probs(SS9), axis=1)
    want = np.zeros(9)
    np.add.at(want, SS9.successors, sm.marginals[3][:, None] * np.exp(row))
    np.testing.assert_allclose(sm.marginals[4], want, atol=1e-12)
    # no C4 evaluated on missing frames
    assert (sm.binary_evaluations[miss] == 0).all()


def dcs_decoder():
    try:
        registry.get("dcs")
    except ValueError:
        return None
    return lambda scores, **kw: registry.decode("dcs", scores, **kw)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_beam_of_width_one_is_dcs(seed):
    rng = np.random.default_rng(seed)
    T = 200
    # coarse losses make exact ties: DCS takes the first successor, so must beam
    c4 = np.round(rng.normal(size=(T, 64, 4)), 1)
    miss = rng.random(T) < 0.05
    miss[0] = False
    init = int(rng.integers(64))
    sc = ArrayScores(c4_loss=c4, missing=miss)
    b = registry.decode("beam", sc, state_space=SS, init_state=init, width=1)
    want = greedy_dcs(c4, init, SS, miss)
    np.testing.assert_array_equal(b.states, want)
    # cost: one C4 (6 learners) per observed frame after the first, none elsewhere
    np.testing.assert_array_equal(b.binary_evaluations, np.where(miss, 0, 6))
    dcs = dcs_decoder()
    if dcs is not None:
        d = dcs(ArrayScores(c4_loss=c4, missing=miss), state_space=SS, init_state=init)
        np.testing.assert_array_equal(b.states, d.states)
        np.testing.assert_array_equal(b.binary_evaluations, d.binary_evaluations)


def test_beam_width_one_from_c64_matches_dcs_start():
    rng = np.random.default_rng(5)
    T = 50
    c4 = rng.normal(size=(T, 64, 4))
    c64 = rng.normal(size=(T, 64))
    b = registry.decode("beam", ArrayScores(c4_loss=c4, c64_loss=c64), state_space=SS, width=1)
    s0 = int(np.argmin(c64[0]))
    assert b.states[0] == s0
    np.testing.assert_array_equal(b.states[1:], greedy_dcs(c4[1:], s0, SS))
    assert b.binary_evaluations[0] == 2016 and (b.binary_evaluations[1:] == 6).all()
    dcs = dcs_decoder()
    if dcs is not None:
        d = dcs(ArrayScores(c4_loss=c4, c64_loss=c64), state_space=SS)
        np.testing.assert_array_equal(b.states, d.states)


def test_beam_width_one_is_dcs_when_the_calibration_reorders_the_c64():
    """A calibration not monotone in the loss (the default bank's coupling)
    puts another state on top of the posterior than the lowest loss; beam 1
    must still start where DCS starts (the lowest loss) and so stay DCS."""
    rng = np.random.default_rng(6)
    T = 40
    c4 = rng.normal(size=(T, 64, 4))
    c64_loss = rng.normal(size=(T, 64))
    c64_lp = log_softmax(rng.normal(size=(T, 64)) * 3, axis=1)
    c64_lp[0, np.argmin(c64_loss[0])] = -50.0          # the lowest loss is improbable
    sc = ArrayScores(c4_loss=c4, c64_loss=c64_loss, c64_log_proba=c64_lp)
    b = registry.decode("beam", sc, state_space=SS, width=1)
    s0 = int(np.argmin(c64_loss[0]))
    assert b.states[0] == s0 and "DCS" in b.info["start"]
    np.testing.assert_array_equal(b.states[1:], greedy_dcs(c4[1:], s0, SS))


def test_wide_beam_is_exact_viterbi():
    rng = np.random.default_rng(3)
    T = 60
    c4 = rng.normal(scale=2.0, size=(T, 64, 4))
    vit = registry.decode("cond-viterbi", ArrayScores(c4_loss=c4), state_space=SS)
    wide = registry.decode("beam", ArrayScores(c4_loss=c4), state_space=SS, width=64)
    np.testing.assert_array_equal(wide.states, vit.states)
    assert wide.log_prob == pytest.approx(vit.log_prob, abs=1e-9)
    narrow = registry.decode("beam", ArrayScores(c4_loss=c4), state_space=SS, width=4)
    assert narrow.log_prob <= vit.log_prob + 1e-9
    assert np.max(narrow.binary_evaluations[2:]) <= 4 * 6      # frame 2 prunes the uniform start
    for d in (vit, wide, narrow):
        assert SS.path_violations(d.states).size == 0


def test_jax_backend_agrees():
    rng = np.random.default_rng(4)
    c4 = rng.normal(scale=2.0, size=(80, 64, 4))
    a = registry.decode("cond-smooth", ArrayScores(c4_loss=c4), state_space=SS, init_state=36)
    b = registry.decode("cond-smooth", ArrayScores(c4_loss=c4), state_space=SS, init_state=36,
                        backend="jax")
    np.testing.assert_allclose(a.marginals, b.marginals, atol=1e-4)


def test_errors_are_named():
    c4 = np.zeros((4, 64, 4))
    sc = ArrayScores(c4_loss=c4)
    with pytest.raises(HmmgaitError, match="combine"):
        registry.decode("cond-viterbi", sc, state_space=SS, combine="product")
    with pytest.raises(HmmgaitError, match="width"):
        registry.decode("beam", sc, state_space=SS, width=0)
    with pytest.raises(HmmgaitError, match="start='c64'"):
        registry.decode("cond-smooth", sc, state_space=SS, start="c64")
    with pytest.raises(HmmgaitError, match="unknown option"):
        registry.decode("cond-smooth", sc, state_space=SS, lag=3)
    bad = c4.copy()
    bad[2] = np.nan
    with pytest.raises(HmmgaitError, match="frame 3 are NaN"):
        registry.decode("cond-viterbi", ArrayScores(c4_log_proba=bad), state_space=SS)


def test_evidence_weight_is_an_inverse_temperature_and_keeps_beam_one_dcs():
    rng = np.random.default_rng(6)
    T = 40
    c4 = rng.normal(size=(T, 64, 4))
    sharp = registry.decode("cond-smooth", ArrayScores(c4_loss=c4), state_space=SS,
                            init_state=5, evidence_weight=3.0)
    tempered = registry.decode("cond-smooth", ArrayScores(c4_loss=3.0 * c4), state_space=SS,
                               init_state=5)
    np.testing.assert_allclose(sharp.marginals, tempered.marginals, atol=1e-12)
    b = registry.decode("beam", ArrayScores(c4_loss=c4), state_space=SS, init_state=5, width=1,
                        evidence_weight=3.0, prior_weight=0.0)
    np.testing.assert_array_equal(b.states, greedy_dcs(c4, 5, SS))


def test_auto_evidence_weight_is_a_temperature_fit():
    """Scaling every C4 loss by 1/4 must scale the fitted inverse temperature by 4."""
    rng = np.random.default_rng(7)
    T = 150
    true = [0]
    for _ in range(T - 1):
        true.append(int(SS.successors[true[-1], rng.choice(4, p=[0.6, 0.3, 0.05, 0.05])]))
    c4 = rng.normal(size=(T, 64, 4))
    prev = np.array(true[:-1])
    kinds = SS.successor_kind(prev, np.array(true[1:]))
    c4[np.arange(1, T), prev, kinds] -= 1.5            # informative where it matters
    fits = []
    for scale in (1.0, 0.25):
        d = registry.decode("cond-smooth", ArrayScores(c4_loss=scale * c4), state_space=SS,
                            combine="hybrid", evidence_weight="auto")
        a = d.info["evidence_weight"]
        assert 2 ** -2 < a < 2 ** 6
        searched = dict(d.info["evidence_weight_search"])
        assert max(searched.values()) == pytest.approx(d.log_prob, abs=1e-3)
        fits.append(a)
    assert fits[1] / fits[0] == pytest.approx(4.0, rel=0.08)
    with pytest.raises(HmmgaitError, match="needs combine='hybrid'"):
        registry.decode("cond-smooth", ArrayScores(c4_loss=c4), state_space=SS,
                        evidence_weight="auto")


def test_beam_from_a_uniform_start_is_not_biased_to_low_states():
    """No C64 and no init_state: the first beam keeps every state, so a path
    starting at the last state is found with a narrow beam."""
    T = 30
    c4 = np.full((T, 64, 4), 1.0)
    path = [63]
    for t in range(1, T):
        k = 1 if t % 3 == 0 else 0
        c4[t, path[-1], k] = -3.0                       # a confident, consistent walk
        path.append(int(SS.successors[path[-1], k]))
    b = registry.decode("beam", ArrayScores(c4_loss=c4), state_space=SS, width=2)
    vit = registry.decode("cond-viterbi", ArrayScores(c4_loss=c4), state_space=SS)
    np.testing.assert_array_equal(vit.states, path)
    np.testing.assert_array_equal(b.states, path)
    assert b.binary_evaluations[1] == 64 * 6 and (b.binary_evaluations[2:] <= 2 * 6).all()


# ------------------------------------------------------------ C64 evidence
def _brute_force_best(lt, emit, log_init):
    """Best path of log_init[s1] + emit[1, s1] + Σ_t (lt[t, s_{t-1}, k] + emit[t, s_t])
    over every path on the graph (tiny T only)."""
    import itertools
    T = lt.shape[0]
    best, arg = -np.inf, None
    for s1 in range(64):
        for ks in itertools.product(range(4), repeat=T - 1):
            s, total, path = s1, log_init[s1] + emit[0, s1], [s1]
            for t, k in enumerate(ks, start=1):
                total += lt[t, s, k]
                s = int(SS.successors[s, k])
                total += emit[t, s]
                path.append(s)
            if total > best:
                best, arg = total, path
    return best, arg


def test_c64_weight_adds_the_tempered_c64_likelihood_brute_force():
    """cond-viterbi with c64_weight β is the best path of C4 moves plus β ×
    the C64's scaled likelihood per frame: checked over all 64·4³ paths."""
    from hmmgait.decode.conditional import conditional_inputs
    rng = np.random.default_rng(11)
    T = 4
    c4_lp = log_softmax(rng.normal(size=(T, 64, 4)) * 2, axis=2)
    c64_lp = log_softmax(rng.normal(size=(T, 64)) * 2, axis=1)
    sc = ArrayScores(c4_log_proba=c4_lp, c64_log_proba=c64_lp)
    beta = 0.7
    d = registry.decode("cond-viterbi", sc, state_space=SS, c64_weight=beta, start="uniform")
    emit = beta * (c64_lp - np.log(1 / 64))            # uniform class prior
    best, path = _brute_force_best(c4_lp, emit, np.full(64, -np.log(64)))
    np.testing.assert_array_equal(d.states, path)
    assert d.log_prob == pytest.approx(best, abs=1e-9)
    # and β = 0 is the bare conditional model
    d0 = registry.decode("cond-viterbi", sc, state_space=SS, start="uniform", c64_weight=0)
    best0, path0 = _brute_force_best(c4_lp, np.zeros((T, 64)), np.full(64, -np.log(64)))
    np.testing.assert_array_equal(d0.states, path0)
    *_, info = conditional_inputs(sc, SS, None, registry.config("cond-viterbi", c64_weight=0.5))
    assert info["c64_weight"] == 0.5


def test_c64_weight_lets_a_path_leave_the_mirrored_view():
    """Walking away (V7) but started on the front view (V3), with C4s that
    always prefer to keep the view: the bare conditional model stays on V3
    for the whole walk; with the C64 (which prefers V7) it gets there."""
    T = 120
    pose = np.arange(T) // 4 % 8                     # a pose step every 4 frames
    c4 = np.full((T, 64, 4), -3.0)
    c4[:, :, 0] = -0.2                              # stay
    for t in range(T):                              # advancing is right at pose changes
        if t and pose[t] != pose[t - 1]:
            c4[t, :, 1] = 0.0
    c4 = log_softmax(c4, axis=2)
    c64 = np.full((T, 64), -4.0)
    c64[np.arange(T), 8 * 6 + pose] = 0.0           # V7, the true pose
    c64 = log_softmax(c64, axis=1)
    sc = ArrayScores(c4_log_proba=c4, c64_log_proba=c64)
    start = 8 * 2 + 0                               # V3 P1 before frame 1
    bare = registry.decode("cond-viterbi", sc, state_space=SS, init_state=start, c64_weight=0)
    assert (SS.view(bare.states) == 3).all()
    withc64 = registry.decode("cond-viterbi", sc, state_space=SS, init_state=start, c64_weight=1.0)
    assert (SS.view(withc64.states[T // 2:]) == 7).all()
    assert SS.path_violations(withc64.states).size == 0


def test_c64_weight_needs_a_c64():
    sc = ArrayScores(c4_loss=np.zeros((5, 64, 4)))
    with pytest.raises(HmmgaitError, match="c64_weight.*C64"):
        registry.decode("cond-viterbi", sc, state_space=SS, c64_weight=1.0, start="uniform")
    with pytest.raises(HmmgaitError, match="c64_weight"):
        registry.decode("cond-viterbi", sc, state_space=SS, c64_weight=-1.0)


def test_c64_weight_auto_is_half_with_a_c64_and_zero_without():
    from hmmgait.decode.conditional import C64_WEIGHT, conditional_inputs
    rng = np.random.default_rng(2)
    c4 = rng.normal(size=(6, 64, 4))
    cfg = registry.config("cond-viterbi")
    *_, info = conditional_inputs(ArrayScores(c4_loss=c4, c64_loss=rng.normal(size=(6, 64))),
                                  SS, None, cfg)
    assert info["c64_weight"] == C64_WEIGHT == 0.5
    *_, info = conditional_inputs(ArrayScores(c4_loss=c4), SS, 3, cfg)
    assert "c64_weight" not in info            # the authors' release: the bare model
