"""The cadence-aware HMM (hmmgait.graph.cadence): brute force over every path of
tiny graphs, numpy against numba, the HMM as its one-bin special case, EM."""
import itertools

import numpy as np
import pytest
from scipy.special import log_softmax, logsumexp

from hmmgait.errors import HmmgaitError
from hmmgait.graph import cadence as C
from hmmgait.graph import kernels as K
from hmmgait.graph.states import ADVANCE, TURN_MINUS, TURN_PLUS, StateSpace
from hmmgait.graph.transitions import Transitions

SS = StateSpace(3, 3)


def tiny_model(prior=None, p_change=0.3):
    # bin 0: one geometric stage; bin 1: two stages (Erlang-2)
    return C.CadenceModel(cadences_hz=(0.8, 1.2), substeps=(1, 2), advance=(0.4, 0.7),
                          p_change=p_change, p_turn_minus=0.2, p_turn_plus=0.1, prior=prior)


def dense_expanded(model, ss):
    """(N, N) transition matrix and (N,) base / bin / sub-step labels, written out
    from the model's description (independently of build_graph)."""
    subs = [(k, d) for k in range(model.n_bins) for d in range(model.substeps[k])]
    M = len(subs)
    N = ss.n_states * M
    A = np.zeros((N, N))
    pv = {ADVANCE: 1 - model.p_turn_minus - model.p_turn_plus, TURN_MINUS: model.p_turn_minus,
          TURN_PLUS: model.p_turn_plus}
    Kb = model.n_bins
    for s in range(ss.n_states):
        for m, (k, d) in enumerate(subs):
            i = s * M + m
            q = model.advance[k]
            A[i, i] += 1 - q
            if d + 1 < model.substeps[k]:
                A[i, s * M + subs.index((k, d + 1))] += q
                continue
            for col, p in pv.items():
                s2 = ss.successors[s, col]
                for k2 in range(Kb):
                    if k2 == k:
                        pb = 1 - model.p_change / (2 if k in (0, Kb - 1) else 1)
                    elif abs(k2 - k) == 1:
                        pb = model.p_change / 2
                    else:
                        continue
                    A[i, s2 * M + subs.index((k2, 0))] += q * p * pb
    base = np.repeat(np.arange(ss.n_states), M)
    bins = np.tile([k for k, _ in subs], ss.n_states)
    return A, base, bins


def enumerate_paths(A, base, emit, obs, log_init):
    T = emit.shape[0]
    N = A.shape[0]
    with np.errstate(divide="ignore"):
        LA = np.log(A)
    e = np.where(obs[:, None], emit, 0.0)[:, base]
    paths = np.array(list(itertools.product(range(N), repeat=T)))
    lp = log_init[paths[:, 0]] + e[0, paths[:, 0]]
    for t in range(1, T):
        lp = lp + LA[paths[:, t - 1], paths[:, t]] + e[t, paths[:, t]]
    return paths, lp


def problem(seed, T, missing=()):
    rng = np.random.default_rng(seed)
    emit = log_softmax(rng.normal(scale=1.5, size=(T, SS.n_states)), axis=1)
    obs = np.ones(T, bool)
    obs[list(missing)] = False
    emit[~obs] = np.nan
    return emit, obs


def test_rows_of_the_expanded_chain_sum_to_one_and_match_the_written_out_matrix():
    model = tiny_model()
    g = C.build_graph(model, SS)
    A, _, _ = dense_expanded(model, SS)
    B = np.zeros_like(A)
    np.add.at(B, (g.src, g.dst), np.exp(g.log_p))
    np.testing.assert_allclose(B, A, atol=1e-15)
    np.testing.assert_allclose(A.sum(1), 1.0, atol=1e-12)
    # sparse: a few successors per expanded state, not N
    assert g.n_edges <= 10 * g.n_states


@pytest.mark.parametrize("backend,r", [("numpy", 2), ("numba", 3)])
def test_several_ticks_a_frame_equal_brute_force_over_the_r_step_chain(backend, r):
    """ticks_per_frame r (low frame rates): a frame's transition is the one-tick
    chain's r-th power, written out densely here; smoothing, Viterbi and the
    likelihood match enumeration over every frame-level path, EM's expected
    tick moves sum to r per frame, and every frame move is r steps along the mask."""
    from dataclasses import replace
    model = replace(tiny_model(prior=(0.4, 0.6)), ticks_per_frame=r)
    g = C.build_graph(model, SS)
    A1, base, bins = dense_expanded(tiny_model(prior=(0.4, 0.6)), SS)
    A = np.linalg.matrix_power(A1, r)
    B = np.zeros_like(A)
    np.add.at(B, (g.src, g.dst), np.exp(g.log_p))
    np.testing.assert_allclose(B, A, atol=1e-15)
    np.testing.assert_allclose(g.kind_counts.sum(1), r, atol=1e-12)
    # base moves: within r poses along the successor chain
    reach = np.linalg.matrix_power(_one_step(SS), r) > 0
    assert reach[g.src // g.n_sub, g.dst // g.n_sub].all()
    emit, obs = problem(7, 3, (1,))
    li = C.expanded_init(model, g)
    paths, lp = enumerate_paths(A, base, emit, obs, li)
    post = C.smooth(g, emit, obs, li, backend)
    assert post.log_likelihood == pytest.approx(logsumexp(lp), abs=1e-10)
    w = np.exp(lp - logsumexp(lp))
    for t in range(3):
        np.testing.assert_allclose(post.marginals[t], np.bincount(base[paths[:, t]], weights=w,
                                                                  minlength=9), atol=1e-12)
    vit = C.viterbi(g, emit, obs, li, backend)
    best = int(np.argmax(lp))
    np.testing.assert_array_equal(vit.expanded, paths[best])
    assert vit.log_prob == pytest.approx(lp[best], abs=1e-10)
    fitted, hist = C.fit_em(model, SS, [problem(s, 12)[0] for s in range(3)], n_iter=4,
                            backend=backend)
    assert np.all(np.diff(hist) >= -1e-9) and fitted.ticks_per_frame == r


def _one_step(ss):
    """(S, S) 0/1: j is i itself or one of i's successors on the mask."""
    m = np.eye(ss.n_states, dtype=int)
    for i in range(ss.n_states):
        m[i, ss.successors[i]] = 1
    return m


@pytest.mark.parametrize("backend,T,missing", [("numpy", 3, ()), ("numba", 3, ()),
                                               ("numpy", 3, (1,)), ("numba", 3, (0,)),
                                               ("numba", 4, (0, 3))])
def test_smooth_viterbi_and_likelihood_equal_brute_force(backend, T, missing):
    model = tiny_model(prior=(0.3, 0.7))
    g = C.build_graph(model, SS)
    A, base, bins = dense_expanded(model, SS)
    emit, obs = problem(len(missing), T, missing)
    li = C.expanded_init(model, g, log_softmax(np.random.default_rng(5).normal(size=9)))
    paths, lp = enumerate_paths(A, base, emit, obs, li)
    post = C.smooth(g, emit, obs, li, backend)
    assert post.log_likelihood == pytest.approx(logsumexp(lp), abs=1e-10)
    w = np.exp(lp - logsumexp(lp))
    for t in range(T):
        want = np.bincount(base[paths[:, t]], weights=w, minlength=9)
        np.testing.assert_allclose(post.marginals[t], want, atol=1e-12)
        want_bins = np.bincount(bins[paths[:, t]], weights=w, minlength=2)
        np.testing.assert_allclose(post.cadence[t], want_bins, atol=1e-12)
    # expected edge counts: Σ_t P(x_t = i, x_{t+1} = j | y), summed over edges i → j
    pair = np.zeros((A.shape[0], A.shape[0]))
    for t in range(T - 1):
        np.add.at(pair, (paths[:, t], paths[:, t + 1]), w)
    got = np.zeros_like(pair)
    np.add.at(got, (g.src, g.dst), post.edge_counts)
    np.testing.assert_allclose(got, pair, atol=1e-12)
    vit = C.viterbi(g, emit, obs, li, backend)
    best = int(np.argmax(lp))
    np.testing.assert_array_equal(vit.expanded, paths[best])
    np.testing.assert_array_equal(vit.states, base[paths[best]])
    assert vit.log_prob == pytest.approx(lp[best], abs=1e-10)
    # filtering: P(state at t | y_0..t) by enumeration of the prefix
    filt, cad_f, ll_f = C.forward(g, emit, obs, li, backend)
    assert ll_f == pytest.approx(post.log_likelihood, abs=1e-10)
    for t in range(T):
        pp, lpp = enumerate_paths(A, base, emit[:t + 1], obs[:t + 1], li)
        ww = np.exp(lpp - logsumexp(lpp))
        np.testing.assert_allclose(filt[t], np.bincount(base[pp[:, t]], weights=ww,
                                                        minlength=9), atol=1e-12)


def test_init_state_is_the_state_before_frame_one():
    model = tiny_model()
    g = C.build_graph(model, SS)
    A, base, _ = dense_expanded(model, SS)
    li = C.expanded_init(model, g, init_state=4)
    M = g.n_sub
    x = np.zeros(A.shape[0])
    x[4 * M:5 * M] = np.repeat(np.asarray(model.prior_array()) / model.substeps, model.substeps)
    np.testing.assert_allclose(np.exp(li), x @ A, atol=1e-15)
    # frame 1 is one graph step from state 4: only 4 and its successors
    assert set(base[np.isfinite(li)]) <= {4, *SS.successors[4]}


def test_one_bin_one_substep_is_the_geometric_hmm():
    ss = StateSpace()
    tr = Transitions(p_stay=0.7, p_turn_minus=0.1, p_turn_plus=0.05)
    model = C.CadenceModel((1.0,), (1,), (1 - tr.p_stay,), 0.0, tr.p_turn_minus,
                           tr.p_turn_plus)
    g = C.build_graph(model, ss)
    rng = np.random.default_rng(3)
    emit = log_softmax(rng.normal(scale=2, size=(60, 64)), axis=1)
    obs = rng.random(60) > 0.1
    li = C.expanded_init(model, g)
    post = C.smooth(g, emit, obs, li)
    ref = K.marginals(ss.successors, tr.log_probs(ss), emit, obs)
    np.testing.assert_allclose(post.marginals, ref.marginals, atol=1e-10)
    assert post.log_likelihood == pytest.approx(ref.log_likelihood, abs=1e-8)
    vit = C.viterbi(g, emit, obs, li)
    hv = K.viterbi(ss.successors, tr.log_probs(ss), emit, obs)
    assert vit.log_prob == pytest.approx(hv.log_prob, abs=1e-8)
    np.testing.assert_array_equal(vit.states, hv.path)


def realistic(T=400, seed=0, missing_frac=0.1):
    ss = StateSpace()
    rng = np.random.default_rng(seed)
    model = C.CadenceModel.from_gait(30.0)
    s = [int(rng.integers(64))]
    for t in range(T - 1):
        s.append(int(ss.successors[s[-1], 1]) if t % 4 == 3 else s[-1])
    emit = rng.normal(size=(T, 64))
    emit[np.arange(T), s] += 2.5
    emit = log_softmax(emit, axis=1)
    obs = rng.random(T) > missing_frac
    return ss, model, emit, obs, np.asarray(s)


def test_numpy_and_numba_agree_to_1e9_on_the_paper_graph():
    ss, model, emit, obs, _ = realistic(T=150)
    g = C.build_graph(model, ss)
    li = C.expanded_init(model, g, init_state=10)
    a, b = C.smooth(g, emit, obs, li, "numpy"), C.smooth(g, emit, obs, li, "numba")
    np.testing.assert_allclose(a.marginals, b.marginals, atol=1e-9)
    np.testing.assert_allclose(a.cadence, b.cadence, atol=1e-9)
    np.testing.assert_allclose(a.edge_counts, b.edge_counts, atol=1e-9)
    assert a.log_likelihood == pytest.approx(b.log_likelihood, abs=1e-9)
    va, vb = C.viterbi(g, emit, obs, li, "numpy"), C.viterbi(g, emit, obs, li, "numba")
    np.testing.assert_array_equal(va.expanded, vb.expanded)
    assert va.log_prob == pytest.approx(vb.log_prob, abs=1e-9)
    fa, fb = C.fixed_lag(g, emit, obs, li, 7, "numpy"), C.fixed_lag(g, emit, obs, li, 7, "numba")
    np.testing.assert_allclose(fa.marginals, fb.marginals, atol=1e-9)
    ffa, _, lla = C.forward(g, emit, obs, li, "numpy")
    ffb, _, llb = C.forward(g, emit, obs, li, "numba")
    np.testing.assert_allclose(ffa, ffb, atol=1e-9)
    assert lla == pytest.approx(llb, abs=1e-9)
    # deterministic: same input, same output
    again = C.smooth(g, emit, obs, li, "numba")
    np.testing.assert_array_equal(again.marginals, b.marginals)


def test_viterbi_path_stays_on_the_mask_and_is_not_stuck():
    ss, model, emit, obs, truth = realistic(T=300, missing_frac=0.0)
    g = C.build_graph(model, ss)
    vit = C.viterbi(g, emit, obs, C.expanded_init(model, g))
    assert ss.path_violations(vit.states).size == 0
    # a pose lasts 4 frames in the scripted walk; no run of one pose much longer
    runs = np.diff(np.flatnonzero(np.diff(np.r_[-1, vit.states, -1]) != 0))
    assert runs.max() <= 8


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_fixed_lag_at_full_lag_is_the_smoother_and_lag_zero_the_filter(backend):
    ss, model, emit, obs, _ = realistic(T=40)
    g = C.build_graph(model, ss)
    li = C.expanded_init(model, g)
    sm = C.smooth(g, emit, obs, li, backend)
    full = C.fixed_lag(g, emit, obs, li, 39, backend)
    np.testing.assert_allclose(full.marginals, sm.marginals, atol=1e-10)
    np.testing.assert_allclose(full.cadence, sm.cadence, atol=1e-10)
    zero = C.fixed_lag(g, emit, obs, li, 0, backend)
    filt = C.forward(g, emit, obs, li, backend)[0]
    np.testing.assert_allclose(zero.marginals, filt, atol=1e-10)


def test_numba_falls_back_to_log_space_on_underflow():
    ss, model, emit, obs, _ = realistic(T=60, missing_frac=0.0)
    emit = emit * 400.0            # evidence far beyond e^-745 between states
    g = C.build_graph(model, ss)
    li = C.expanded_init(model, g)
    a, b = C.smooth(g, emit, obs, li, "numpy"), C.smooth(g, emit, obs, li, "numba")
    assert np.isfinite(b.log_likelihood)
    np.testing.assert_allclose(a.marginals, b.marginals, atol=1e-9)


def test_em_never_lowers_the_likelihood_and_finds_the_cadence():
    ss = StateSpace()
    rng = np.random.default_rng(1)
    # a walker at 1.25 Hz (3 frames per pose) seen at 30 fps, noisy C64-like evidence
    T = 500
    s = [0]
    for t in range(T - 1):
        s.append(int(ss.successors[s[-1], 1]) if t % 3 == 2 else s[-1])
    emit = rng.normal(size=(T, 64))
    emit[np.arange(T), s] += 1.5
    emit = log_softmax(emit, axis=1)
    model = C.CadenceModel.from_gait(30.0, p_change=0.3)
    fitted, hist = C.fit_em(model, ss, emit, n_iter=6)
    assert len(hist) >= 3
    assert np.all(np.diff(hist) >= -1e-7)
    assert hist[-1] > hist[0]
    # the slow-changing cadence: fewer bin changes than the start guessed
    assert fitted.p_change < 0.3
    g = C.build_graph(fitted, ss)
    cad = C.smooth(g, emit, None, C.expanded_init(fitted, g)).cadence.mean(0)
    mean_hz = float(cad @ np.asarray(fitted.cadences_hz))
    assert 1.1 <= mean_hz <= 1.3                           # the walker's 1.25 Hz


def test_cadence_quantiles_of_known_distributions():
    c = (0.75, 1.0, 1.25)
    # all mass in the middle bin (width 0.875…1.125): uniform there
    q = C.cadence_quantiles([0, 1, 0], c, (0.05, 0.5, 0.95))
    np.testing.assert_allclose(q, [0.875 + 0.05 * 0.25, 1.0, 0.875 + 0.95 * 0.25])
    q = C.cadence_quantiles([[0.5, 0.5, 0.0]], c, (0.5,))
    np.testing.assert_allclose(q, [[0.875]])


def test_bad_parameters_are_refused_with_the_field_named():
    with pytest.raises(HmmgaitError, match="substeps"):
        C.CadenceModel((1.0,), (0,), (0.5,))
    with pytest.raises(HmmgaitError, match="increasing"):
        C.CadenceModel((1.0, 0.9), (1, 1), (0.5, 0.5))
    # at most two frames a gait cycle (1.25 Hz at 2.5 fps): forward and backward alias
    with pytest.raises(HmmgaitError, match="2.5 fps is too slow.*more than 2.5 fps"):
        C.CadenceModel.from_gait(fps=2.5)
    with pytest.raises(HmmgaitError, match="ticks_per_frame"):
        C.CadenceModel((1.0,), (1,), (0.5,), ticks_per_frame=0)
    g = C.build_graph(tiny_model(), SS)
    with pytest.raises(HmmgaitError, match="log_emit"):
        C.smooth(g, np.zeros((3, 5)), None, np.zeros(g.n_states))
    with pytest.raises(HmmgaitError, match="backend"):
        C.viterbi(g, np.zeros((3, 9)), None, np.zeros(g.n_states), backend="cuda")


def test_ring_smooth_equals_dense_forward_backward():
    from hmmgait.graph._cadence_loops import ring_smooth
    rng = np.random.default_rng(5)
    T, H, p = 30, 7, 0.1
    L = rng.uniform(0.01, 1.0, size=(T, H))
    A = (1 - 2 * p) * np.eye(H) + p * (np.roll(np.eye(H), 1, 1) + np.roll(np.eye(H), -1, 1))
    alpha = np.empty((T, H))
    alpha[0] = L[0] / H
    for t in range(1, T):
        alpha[t] = (alpha[t - 1] @ A) * L[t]
    beta = np.ones((T, H))
    for t in range(T - 2, -1, -1):
        beta[t] = A @ (L[t + 1] * beta[t + 1])
    want = alpha * beta
    want /= want.sum(1, keepdims=True)
    got = np.empty((T, H))
    ring_smooth(L, p, got)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
