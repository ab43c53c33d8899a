"""The discrete particle filter ``pf`` against an independent dense forward filter."""
import numpy as np
import pytest
from scipy.special import log_softmax

from hmmgait.decode import registry
from hmmgait.graph.transitions import Transitions
from hmmgait.decode.particle.discrete import graph_map_path, particle_filter
from hmmgait.graph.model import DEFAULT_MODEL
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

S = SS.n_states


# ---------------------------------------------------------------- references
def dense_matrices(W):
    """(T, S, S) dense transition weights M_t[i, j] = Σ_k exp W_t[i, k] over succ[i, k] = j."""
    T = W.shape[0]
    M = np.zeros((T, S, S))
    for t in range(T):
        for i in range(S):
            for k in range(4):
                M[t, i, SS.successors[i, k]] += np.exp(W[t, i, k])
    return M


def dense_forward_backward(W, log_init):
    """Exact filtered and smoothed marginals and the log-likelihood, dense numpy."""
    M = dense_matrices(W)
    T = W.shape[0]
    alpha = np.zeros((T, S))
    a = np.exp(log_init - log_init.max())
    loglik = np.log(a.sum()) + log_init.max()
    alpha[0] = a / a.sum()
    for t in range(1, T):
        a = alpha[t - 1] @ M[t]
        loglik += np.log(a.sum())
        alpha[t] = a / a.sum()
    beta = np.ones(S)
    smoothed = np.zeros((T, S))
    smoothed[-1] = alpha[-1]
    for t in range(T - 2, -1, -1):
        beta = M[t + 1] @ beta
        beta /= beta.sum()
        g = alpha[t] * beta
        smoothed[t] = g / g.sum()
    return alpha, smoothed, loglik


def random_scores(T=30, seed=0, missing=(), c64=True, peak=2.0):
    """Scores whose evidence follows a walking-like path, with noise, some frames missing."""
    rng = np.random.default_rng(seed)
    miss = np.zeros(T, bool)
    miss[list(missing)] = True
    # a plausible true path on the graph so the filter has something to track
    s, path = 36, []
    for _ in range(T):
        path.append(s)
        s = SS.successors[s, rng.choice(4, p=[0.6, 0.3, 0.05, 0.05])]
    c64_loss = rng.normal(size=(T, S))
    c64_loss[np.arange(T), path] -= peak
    c4_loss = rng.normal(size=(T, S, 4))
    for t in range(1, T):
        k = SS.successor_kind(path[t - 1], path[t])
        c4_loss[t, path[t - 1], k] -= peak
    return ArrayScores(c4_loss=c4_loss, c64_loss=c64_loss if c64 else None, missing=miss), path


def tv_error(est, exact):
    """Mean over frames of the total-variation distance between two (T, S) marginals."""
    return float(np.mean(0.5 * np.abs(est - exact).sum(axis=1)))


# ----------------------------------------------------------------- convergence
@pytest.mark.parametrize("evidence,proposal", [("c64", "optimal"), ("c64", "bootstrap"),
                                               ("c4", "optimal")])
def test_filter_converges_to_exact_forward_filter(evidence, proposal):
    scores, _ = random_scores(T=25, seed=1, missing=(7, 8, 9), c64=True)
    W, log_init, log_A, log_pi, _ = DEFAULT_MODEL.particle_targets(scores, evidence=evidence)
    exact, _, exact_ll = dense_forward_backward(W, log_init)
    errs, ll_errs = [], []
    for n in (100, 1000, 10000):
        e, le = [], []
        for seed in range(4):
            r = particle_filter(SS.successors, W, log_init, n_particles=n, seed=seed,
                                proposal=proposal, log_proposal=log_A, log_proposal_init=log_pi)
            e.append(tv_error(r.marginals, exact))
            le.append(abs(r.log_likelihood - exact_ll))
        errs.append(np.mean(e))
        ll_errs.append(np.mean(le))
    assert errs[0] > errs[1] > errs[2], errs
    # Monte Carlo error ~ 1/√N: 100× the particles should cut it by ~10×; ask for > 4×
    assert errs[0] / errs[2] > 4, errs
    assert errs[2] < 0.05, errs
    if evidence == "c4":
        # locally normalised C4 probabilities: the exact likelihood is 1, and
        # the optimal proposal's weights are exact (every increment is log 1)
        assert exact_ll == pytest.approx(0.0, abs=1e-9) and max(ll_errs) < 1e-9
    else:
        assert ll_errs[0] / ll_errs[2] > 4 and ll_errs[2] < 0.25, ll_errs


def test_smoother_converges_to_exact_forward_backward():
    scores, _ = random_scores(T=20, seed=2, missing=(5, 6))
    W, log_init, *_ = DEFAULT_MODEL.particle_targets(scores)
    _, exact, _ = dense_forward_backward(W, log_init)
    errs = []
    for n in (100, 1000, 10000):
        errs.append(np.mean([tv_error(registry.decode("pf", scores, n_particles=n, smooth=True,
                                                      seed=seed).marginals, exact)
                             for seed in range(3)]))
    assert errs[0] > errs[1] > errs[2], errs
    assert errs[0] / errs[2] > 4 and errs[2] < 0.04, errs


@pytest.mark.parametrize("resampler", ["systematic", "stratified", "residual", "multinomial"])
def test_every_filterpy_resampler_converges(resampler):
    scores, _ = random_scores(T=20, seed=3)
    W, log_init, *_ = DEFAULT_MODEL.particle_targets(scores)
    exact, _, _ = dense_forward_backward(W, log_init)
    d = registry.decode("pf", scores, n_particles=5000, resampler=resampler, ess_threshold=1.0)
    # threshold 1: every frame with unequal weights resamples — frames 2…19
    # (frame 1 is drawn from its exact posterior, equal weights; the last
    # frame is never resampled)
    assert d.info["resample_count"] == 18
    assert tv_error(d.marginals, exact) < 0.05


# ------------------------------------------------------------------ hand cases
def test_stay_only_graph_keeps_the_initial_state():
    scores, _ = random_scores(T=12, seed=4)
    A = Transitions(p_stay=1.0).log_probs(SS)
    for proposal in ("optimal", "bootstrap"):
        d = registry.decode("pf", scores, init_state=20, transition_log_probs=A,
                            n_particles=50, proposal=proposal)
        assert np.all(d.states == 20)
        np.testing.assert_allclose(d.marginals[:, 20], 1.0)
        np.testing.assert_allclose(d.confidence, 1.0)


def test_one_hot_evidence_is_followed_exactly():
    """Evidence that rules out all but one state per frame pins the filter to it."""
    path = [36, 37, 37, 38, 47, 47, 40]          # on the graph (P5V5 → P6V5 → … → P1V6)
    assert SS.path_violations(path).size == 0
    lp = np.full((len(path), S), -50.0)
    lp[np.arange(len(path)), path] = 0.0
    d = registry.decode("pf", ArrayScores(c64_log_proba=lp), n_particles=200)
    np.testing.assert_array_equal(d.states, path)
    assert np.all(d.confidence > 0.999)


# -------------------------------------------------------------- paths, seeds, gaps
@pytest.mark.parametrize("c64", [True, False])
@pytest.mark.parametrize("smooth", [False, True])
def test_path_stays_on_graph(c64, smooth):
    scores, _ = random_scores(T=120, seed=5, missing=range(40, 60), c64=c64, peak=1.0)
    d = registry.decode("pf", scores, n_particles=300, smooth=smooth)
    assert SS.path_violations(d.states).size == 0
    np.testing.assert_allclose(d.marginals.sum(axis=1), 1.0)
    np.testing.assert_allclose(d.confidence, d.marginals[np.arange(120), d.states])


def test_same_seed_same_output_and_global_rng_untouched():
    scores, _ = random_scores(T=40, seed=6)
    np.random.seed(123)
    before = np.random.random(3)
    np.random.seed(123)
    a = registry.decode("pf", scores, n_particles=200, seed=7, smooth=True)
    after = np.random.random(3)
    b = registry.decode("pf", scores, n_particles=200, seed=7, smooth=True)
    c = registry.decode("pf", scores, n_particles=200, seed=8, smooth=True)
    np.testing.assert_array_equal(before, after)   # filterpy's global draws were isolated
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.marginals, b.marginals)
    assert a.log_prob == b.log_prob
    assert not np.array_equal(a.marginals, c.marginals)


def test_missing_run_is_predicted_and_the_pose_keeps_advancing():
    gap = range(20, 40)
    scores, _ = random_scores(T=60, seed=7, missing=gap)
    d = registry.decode("pf", scores, n_particles=2000, init_state=36)
    assert d.missing[20:40].all() and not d.missing[:20].any()
    # predict-only through the gap: the path (on the graph) still walks forward
    assert np.count_nonzero(np.diff(d.poses[19:40])) >= 2
    # and the marginals there are the exact prediction
    W, log_init, *_ = DEFAULT_MODEL.particle_targets(scores, init_state=36)
    exact, _, _ = dense_forward_backward(W, log_init)
    # (over the 8 poses: the gap spreads the views over many states, whose
    # 64-state TV error at 2000 particles is mostly sampling noise)
    pose_marg = lambda m: m.reshape(-1, SS.n_views, SS.n_poses).sum(axis=1)  # noqa: E731
    assert tv_error(pose_marg(d.marginals[20:40]), pose_marg(exact[20:40])) < 0.03


def test_graph_map_path_is_brute_force_optimum():
    from hmmgait.graph.states import StateSpace
    tiny = StateSpace(3, 3)
    rng = np.random.default_rng(0)
    sc = rng.normal(size=(4, tiny.n_states))
    best, best_val = None, -np.inf
    import itertools
    for p in itertools.product(range(tiny.n_states), repeat=4):
        if tiny.path_violations(list(p)).size == 0:
            v = sc[np.arange(4), list(p)].sum()
            if v > best_val:
                best, best_val = p, v
    np.testing.assert_array_equal(graph_map_path(sc, tiny.successors), best)


# -------------------------------------------------------------------- bad input
@pytest.mark.parametrize("opts,needle", [
    ({"n_particles": 0}, "n_particles"), ({"ess_threshold": 2}, "ess_threshold"),
    ({"resampler": "bogus"}, "resampler"), ({"proposal": "x"}, "proposal"),
    ({"transition_log_probs": np.zeros((3, 4))}, "transition_log_probs"),
    ({"init_state": 64}, "init_state"), ({"evidence": "c64"}, "C64"),
    ({"frobnicate": 1}, "frobnicate"), ({"path": "x"}, "path")])
def test_bad_options_raise_named_errors(opts, needle):
    scores, _ = random_scores(T=5, c64=False)
    with pytest.raises(HmmgaitError, match=needle):
        registry.decode("pf", scores, **opts)


def test_impossible_evidence_names_the_frame():
    lp = log_softmax(np.zeros((3, S)), axis=1)
    lp[2] = -np.inf                    # frame 3 rules out every state
    lp[2, 0] = 0.0
    with pytest.raises(HmmgaitError, match="frame 3"):
        registry.decode("pf", ArrayScores(c64_log_proba=lp), init_state=36, n_particles=20)


@pytest.mark.parametrize("resampler", ["systematic", "stratified", "residual", "multinomial"])
def test_resamplers_are_unbiased(resampler):
    """Every resampler gives particle i N·w_i copies on average (known answer)."""
    from hmmgait.decode.particle import RESAMPLERS, resample_indices
    w = np.repeat([0.5, 0.3, 0.15, 0.05], 25) / 25          # 100 particles
    counts = np.zeros(100)
    rng = np.random.default_rng(0)
    for _ in range(6000):       # 0.08 is > 4 standard errors of a multinomial count
        counts += np.bincount(resample_indices(RESAMPLERS[resampler], w, rng), minlength=100)
    np.testing.assert_allclose(counts / 6000, 100 * w, atol=0.08)


def test_systematic_resampling_gives_floor_or_ceil_copies():
    """Systematic resampling gives each particle ⌊N·w⌋ or ⌈N·w⌉ copies (known
    property of one offset and N evenly spaced positions), and no resampler
    touches numpy's global generator."""
    from hmmgait.decode.particle import RESAMPLERS, resample_indices
    w = np.repeat([0.5, 0.3, 0.15, 0.05], 25) / 25
    before = np.random.get_state()[1].copy()
    rng = np.random.default_rng(1)
    for _ in range(50):
        c = np.bincount(resample_indices(RESAMPLERS["systematic"], w, rng), minlength=100)
        assert c.sum() == 100
        assert np.all(np.abs(c - 100 * w) < 1 + 1e-9)
        for name in RESAMPLERS:
            resample_indices(RESAMPLERS[name], w, rng)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


# ----------------------------------------------- agreement with the exact decoders
def test_converges_to_hmm_filter_with_shared_transitions():
    """An independent implementation (the HMM's sparse kernels), same model:
    GraphTransitions, init_state before frame 1, missing frames."""
    hmm = pytest.importorskip("hmmgait.decode.hmm")
    tr = hmm.GraphTransitions(p_stay=0.6, p_turn_minus=0.1, p_turn_plus=0.2)
    scores, _ = random_scores(T=40, seed=8, missing=range(10, 16))
    exact = registry.decode("hmm-filter", scores, init_state=36, transitions=tr)
    errs = [np.mean([tv_error(registry.decode("pf", scores, init_state=36, transitions=tr,
                                              n_particles=n, seed=s).marginals, exact.marginals)
                     for s in range(3)]) for n in (200, 20000)]
    assert errs[1] < errs[0] / 5 and errs[1] < 0.03, errs


def test_c4_smoother_converges_to_cond_smooth():
    """C4 evidence, no C64 (the authors' case): the FFBS marginals approach the
    conditional model's exact smoother."""
    pytest.importorskip("hmmgait.decode.conditional")
    scores, _ = random_scores(T=30, seed=9, c64=False, missing=(12, 13))
    exact = registry.decode("cond-smooth", scores, init_state=36)
    errs = [np.mean([tv_error(registry.decode("pf", scores, init_state=36, smooth=True,
                                              n_particles=n, seed=s).marginals, exact.marginals)
                     for s in range(3)]) for n in (200, 20000)]
    assert errs[1] < errs[0] / 5 and errs[1] < 0.03, errs


def test_leaky_transitions_are_refused():
    hmm = pytest.importorskip("hmmgait.decode.hmm")
    scores, _ = random_scores(T=5)
    with pytest.raises(HmmgaitError, match="leak"):
        registry.decode("pf", scores, transitions=hmm.GraphTransitions(leak=0.01))


def test_filter_is_online():
    """The filter's output for frames 1…k does not depend on later frames: decoding
    a prefix gives the same path, marginals and confidence (same seed)."""
    scores, _ = random_scores(T=50, seed=10, missing=(30, 31))
    full = registry.decode("pf", scores, n_particles=300, seed=2)
    k = 35
    prefix = ArrayScores(c4_loss=scores._c4_loss[:k], c64_loss=scores._c64_loss[:k],
                         missing=scores.missing[:k])
    part = registry.decode("pf", prefix, n_particles=300, seed=2)
    np.testing.assert_array_equal(part.states, full.states[:k])
    np.testing.assert_allclose(part.marginals, full.marginals[:k])


def test_online_path_rejoins_the_cloud_after_a_wrong_first_frame():
    """Frame 1 slightly favours a far state B (P1V1) over the truth (P5V5); from
    frame 2 on only the truth's continuation has evidence.  The cloud drops B at
    once; the on-graph path, which had to start at B, must walk back to the
    cloud (graph distance 4: about 4 frames), not wander on local evidence."""
    T = 40
    truth = [36]
    for t in range(1, T):
        truth.append(int(SS.successors[truth[-1], 1]) if t % 4 == 0 else truth[-1])
    lp = np.full((T, S), -8.0)
    lp[np.arange(T), truth] = 0.0
    lp[0, 0] = 0.5
    d = registry.decode("pf", ArrayScores(c64_log_proba=log_softmax(lp, axis=1)),
                        n_particles=1000)
    assert d.states[0] == 0                              # frame 1: B, as its evidence says
    np.testing.assert_array_equal(d.states[10:], truth[10:])
    assert SS.path_violations(d.states).size == 0


def test_graph_map_path_reaches_the_optimum_through_ties_and_refuses_all_minus_inf():
    """Integer scores tie many paths: the one Viterbi still returns an on-graph
    path of the brute-force best value; scores that are −inf on every path
    (zero mass somewhere on each) are refused instead of giving a garbage path."""
    import itertools

    from hmmgait.errors import HmmgaitError
    from hmmgait.graph.states import StateSpace
    tiny = StateSpace(3, 3)
    rng = np.random.default_rng(1)
    sc = rng.integers(0, 2, size=(4, tiny.n_states)).astype(float)
    best_val = max(sc[np.arange(4), list(p)].sum()
                   for p in itertools.product(range(tiny.n_states), repeat=4)
                   if tiny.path_violations(list(p)).size == 0)
    got = graph_map_path(sc, tiny.successors)
    assert tiny.path_violations(list(got)).size == 0
    assert sc[np.arange(4), got].sum() == best_val
    dead = np.zeros((4, tiny.n_states))
    dead[2] = -np.inf
    with pytest.raises(HmmgaitError, match="−inf score"):
        graph_map_path(dead, tiny.successors)
