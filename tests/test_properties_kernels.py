"""Property-based tests of the log-space kernels against brute force over all paths.

Small random graphs (2–4 states, 1–3 distinct successors each, 1–5 frames)
with random scores — including −inf (forbidden moves / impossible states),
ties, all-equal rows, very peaked rows and missing frames — are checked
against an independent enumeration of every state path:

* the log-likelihood is the log-sum over paths, the filter/smoother
  marginals the normalised path sums, finite and summing to one;
* Viterbi's log-probability is the maximum over paths and its path scores
  exactly that, on the graph;
* fixed-lag smoothing with lag L is the smoother of the sequence cut at
  t + L;
* an impossible sequence is refused, not answered with NaN;
* the JAX kernels agree with the numpy ones (float64);
* NaN and wrong-shaped inputs are refused with an error naming the argument.
"""
import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.special import logsumexp

from hmmgait.graph import kernels as K
from hmmgait.errors import HmmgaitError

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def problems(draw, max_states=4, max_frames=5, fixed=None):
    """(successors, log_trans, log_emit, observed, log_init) of a small random HMM."""
    if fixed is None:
        S = draw(st.integers(2, max_states))
        Kk = draw(st.integers(1, min(3, S)))
        T = draw(st.integers(1, max_frames))
        time_varying = draw(st.booleans())
    else:
        S, Kk, T, time_varying = fixed
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    # a fixed problem size also fixes the graph: the JAX kernels compile once per graph
    g = np.random.default_rng(12345) if fixed is not None else rng
    succ = np.stack([g.permutation(S)[:Kk] for _ in range(S)]).astype(np.int64)
    style = draw(st.sampled_from(["normal", "ties", "equal", "peaked"]))
    p_inf = draw(st.sampled_from([0.0, 0.0, 0.2, 0.5]))
    p_missing = draw(st.sampled_from([0.0, 0.3, 0.8]))

    def values(shape):
        x = rng.normal(size=shape)
        if style == "ties":
            x = np.round(x)
        elif style == "equal":
            x = np.zeros(shape)
        elif style == "peaked":
            x = 80.0 * x
        x[rng.random(shape) < p_inf] = -np.inf
        return x

    lt = values((T, S, Kk) if time_varying else (S, Kk))
    emit = values((T, S))
    log_init = values((S,))
    if not np.isfinite(log_init).any():
        log_init[rng.integers(S)] = 0.0
    observed = rng.random(T) >= p_missing
    emit[~observed] = np.nan                     # a missing frame's row is ignored
    return succ, lt, emit, observed, log_init


def path_scores(succ, lt, emit, observed, log_init, T=None):
    """{path: log P(path, y)} for every path over the first T frames (brute force)."""
    S = succ.shape[0]
    T = emit.shape[0] if T is None else T
    lt = np.broadcast_to(lt, (emit.shape[0],) + succ.shape)
    e = np.where(observed[:, None], emit, 0.0)
    trans = np.full((emit.shape[0], S, S), -np.inf)
    for t in range(emit.shape[0]):
        for i in range(S):
            trans[t, i, succ[i]] = lt[t, i]
    out = {}
    for path in itertools.product(range(S), repeat=T):
        v = log_init[path[0]] + e[0, path[0]]
        for t in range(1, T):
            v += trans[t, path[t - 1], path[t]] + e[t, path[t]]
        out[path] = v
    return out


def brute_marginals(scores, S, T):
    """(T, S) marginals and the log-likelihood from {path: score}."""
    paths = np.array(list(scores))
    vals = np.array(list(scores.values()))
    ll = logsumexp(vals)
    marg = np.zeros((T, S))
    for t in range(T):
        for s in range(S):
            sel = paths[:, t] == s
            marg[t, s] = np.exp(logsumexp(vals[sel]) - ll) if sel.any() else 0.0
    return marg, ll


def on_graph(path, succ, lt):
    lt = np.broadcast_to(lt, (len(path),) + succ.shape)
    for t in range(1, len(path)):
        k = np.flatnonzero(succ[path[t - 1]] == path[t])
        if k.size != 1 or not np.isfinite(lt[t, path[t - 1], k[0]]):
            return False
    return True


@SETTINGS
@given(problems())
def test_kernels_equal_brute_force(args):
    succ, lt, emit, observed, log_init = args
    T, S = emit.shape
    scores = path_scores(*args)
    best = max(scores.values())
    if not np.isfinite(best):                        # every path is impossible
        for fn in (K.forward_filter, K.marginals, K.smooth, K.viterbi):
            with pytest.raises(ValueError, match="probability|zero"):
                fn(*args)
        return
    marg, ll = brute_marginals(scores, S, T)

    la, fll = K.forward_filter(*args)
    assert np.all(np.isfinite(la.max(1)))
    np.testing.assert_allclose(np.exp(la).sum(1), 1.0, atol=1e-9)
    assert fll == pytest.approx(ll, rel=1e-9, abs=1e-9)
    for t in range(T):                               # filter = smoother of the prefix
        pre = path_scores(succ, lt, emit, observed, log_init, T=t + 1)
        np.testing.assert_allclose(np.exp(la[t]), brute_marginals(pre, S, t + 1)[0][t],
                                   atol=1e-9)

    m, mll = K.marginals(*args)
    assert np.all(np.isfinite(m))
    np.testing.assert_allclose(m.sum(1), 1.0, atol=1e-9)
    np.testing.assert_allclose(m, marg, atol=1e-9)
    assert mll == pytest.approx(ll, rel=1e-9, abs=1e-9)

    sm, xi, sll = K.smooth(*args)
    np.testing.assert_allclose(sm, marg, atol=1e-9)
    if T > 1:
        assert np.all(np.isfinite(xi))
        np.testing.assert_allclose(xi.sum((1, 2)), 1.0, atol=1e-9)
        np.testing.assert_allclose(xi.sum(2), sm[:-1], atol=1e-9)      # Σ_k ξ = γ_t
        into = np.zeros((T - 1, S))
        for i in range(S):
            for k in range(succ.shape[1]):
                into[:, succ[i, k]] += xi[:, i, k]
        np.testing.assert_allclose(into, sm[1:], atol=1e-9)             # → γ_{t+1}

    path, lp = K.viterbi(*args)
    assert lp == pytest.approx(best, rel=1e-12, abs=1e-12)
    assert scores[tuple(int(s) for s in path)] == pytest.approx(lp, rel=1e-12, abs=1e-12)
    assert on_graph(path, succ, lt)
    assert marg[np.arange(T), path].min() > 0        # every state on the MAP path is possible


@SETTINGS
@given(problems(), st.integers(0, 5))
def test_fixed_lag_is_the_smoother_of_the_cut_sequence(args, lag):
    succ, lt, emit, observed, log_init = args
    T, S = emit.shape
    if not np.isfinite(max(path_scores(*args).values())):
        return
    out = K.fixed_lag_smooth(*args, lag=lag)
    np.testing.assert_allclose(out.sum(1), 1.0, atol=1e-9)
    for t in range(T):
        end = min(t + lag, T - 1)
        cut = path_scores(succ, lt, emit, observed, log_init, T=end + 1)
        np.testing.assert_allclose(out[t], brute_marginals(cut, S, end + 1)[0][t], atol=1e-9)


@settings(max_examples=15, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(problems(fixed=(4, 2, 5, True)))
def test_jax_agrees_with_numpy(args):
    # one shape and one lag: each JAX kernel compiles once, the examples vary the values
    lag = 2
    jax = pytest.importorskip("jax")
    from hmmgait.graph import kernels_jax as KJ
    succ, lt, emit, observed, log_init = args
    feasible = np.isfinite(max(path_scores(*args).values()))
    with jax.enable_x64(True):
        la_j, ll_j = KJ.forward_filter(*args)
        m_j, mll_j = KJ.marginals(*args)
        path_j, lp_j = KJ.viterbi(*args)
        lag_j = KJ.fixed_lag_smooth(*args, lag=lag)
    if not feasible:
        # JAX cannot raise inside jit: it reports an impossible sequence as −inf / NaN
        assert not np.isfinite(float(ll_j)) and not np.isfinite(float(lp_j))
        return
    la, ll = K.forward_filter(*args)
    np.testing.assert_allclose(np.exp(np.asarray(la_j)), np.exp(la), atol=1e-9)
    assert float(ll_j) == pytest.approx(ll, rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(np.asarray(m_j), K.marginals(*args)[0], atol=1e-9)
    path, lp = K.viterbi(*args)
    assert float(lp_j) == pytest.approx(lp, rel=1e-9, abs=1e-9)
    scores = path_scores(*args)
    assert scores[tuple(int(s) for s in np.asarray(path_j))] == pytest.approx(lp, abs=1e-9)
    np.testing.assert_allclose(np.asarray(lag_j), K.fixed_lag_smooth(*args, lag=lag), atol=1e-9)


KERNELS = [K.forward_filter, K.backward, K.smooth, K.marginals, K.viterbi, K.fixed_lag_smooth]
try:        # the JAX kernels validate in numpy before jit: nothing compiles here
    from hmmgait.graph import kernels_jax as KJ
    KERNELS += [KJ.forward_filter, KJ.backward, KJ.smooth, KJ.marginals, KJ.viterbi,
                KJ.fixed_lag_smooth]
except ImportError:
    pass


@SETTINGS
@given(problems(), st.sampled_from(KERNELS), st.data())
def test_nan_and_wrong_shapes_are_refused_naming_the_argument(args, fn, data):
    succ, lt, emit, observed, log_init = args
    T, S = emit.shape
    bad = data.draw(st.sampled_from(["nan_emit", "emit_shape", "trans_shape", "nan_trans",
                                     "observed_shape", "init_shape", "init_nan"]))
    a = dict(successors=succ, log_trans=lt, log_emit=emit.copy(), observed=observed,
             log_init=log_init)
    if bad == "nan_emit":
        a["observed"] = np.ones(T, bool)
        a["log_emit"] = np.where(np.isnan(emit), 0.0, emit)
        a["log_emit"][data.draw(st.integers(0, T - 1)), data.draw(st.integers(0, S - 1))] = np.nan
        name = "log_emit"
    elif bad == "emit_shape":
        a["log_emit"] = np.zeros((T, S + 1))
        name = "log_emit"
    elif bad == "trans_shape":
        a["log_trans"] = np.zeros((S, succ.shape[1] + 1))
        name = "log_trans"
    elif bad == "nan_trans":
        if T < 2:
            return
        lt2 = np.array(np.broadcast_to(lt, (T,) + succ.shape))
        lt2[data.draw(st.integers(1, T - 1)), 0, 0] = np.nan
        a["log_trans"] = lt2
        name = "log_trans"
    elif bad == "observed_shape":
        a["observed"] = np.ones(T + 1, bool)
        name = "observed"
    elif bad == "init_shape":
        a["log_init"] = np.zeros(S + 1)
        name = "log_init"
    else:
        a["log_init"] = np.full(S, np.nan)
        name = "log_init"
    with pytest.raises(HmmgaitError, match=name):
        fn(**a)
