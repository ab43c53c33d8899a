"""Log-space inference over a sparse successor table (numpy reference).

One set of pure functions serves both sequence models of DESIGN.md ("One
kernel for two models"): the generative HMM (fixed transitions, emissions
from C64) and the conditional model over the C4 bank (time-varying
transitions, unit emissions).  :mod:`hmmgait.graph.kernels_jax` has the
same functions with the same signatures in JAX.

Inputs (S states, K successors per state, T frames)
---------------------------------------------------
successors : (S, K) int
    ``successors[i, k]`` is successor k of state i (``StateSpace.successors``:
    K = 4, the paper's order).  A dense table (``successors[i, k] = k``,
    K = S) turns every function into an ordinary dense HMM.
log_trans : (S, K) or (T, S, K) float
    ``log P(successors[i, k] | i)``; fixed or time-varying.  For the
    time-varying form ``log_trans[t]`` is used for the step t−1 → t, so row
    0 is never read.  ``-inf`` forbids a move.  NaN is rejected.
log_emit : (T, S) float
    Emission log-likelihood (up to a per-frame constant); all-zero rows =
    no evidence (the conditional model).
observed : (T,) bool or None
    False marks a missing frame: its emission row is ignored (it may be
    NaN).  None: every frame observed.
log_init : (S,) float
    ``log P(s_0)`` (before frame 0's emission).

The recursions never build an S×S matrix: each state gathers its
predecessors through the inverse table built by :func:`predecessor_table`
(4 for the paper's graph), so a frame costs O(S·K).

All outputs are natural-log or probabilities, documented per function.

One recursion of each kind: the compiled loops of :mod:`hmmgait.graph._loops`
(one Viterbi, one scaled forward, one scaled backward pass, which every
function here and the batch of :mod:`hmmgait.graph.batch` run), and for
evidence whose dynamic range underflows the scaled passes, one log-space
forward (:func:`_forward_log`) and one log-space backward step
(:func:`_backward_log_step`, also the fixed-lag windows').
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hmmgait.errors import HmmgaitError
from hmmgait.graph import _loops

__all__ = ["FilterPosterior", "SmoothPosterior", "MarginalPosterior", "ViterbiPath",
           "PredecessorTable", "predecessor_table", "prepare", "forward_filter", "backward",
           "smooth", "marginals", "viterbi", "fixed_lag_smooth", "dense_successors"]


class FilterPosterior(NamedTuple):
    """:func:`forward_filter`'s result (T frames, S states).

    log_alpha : (T, S) float — ``log P(s_t | y_0…y_t)``, rows log-normalised.
    log_likelihood : float — ``log P(y_0…y_{T−1})`` in the units of ``log_emit``.
    """

    log_alpha: np.ndarray
    log_likelihood: float


class SmoothPosterior(NamedTuple):
    """:func:`smooth`'s result (as dynamax's ``HMMPosterior``).

    marginals : (T, S) float — ``P(s_t | y_0…y_{T−1})``.
    pairwise : (T−1, S, K) float — ``P(s_t = i, s_{t+1} = successors[i, k] | y)``.
    log_likelihood : float.
    """

    marginals: np.ndarray
    pairwise: np.ndarray
    log_likelihood: float


class MarginalPosterior(NamedTuple):
    """:func:`marginals`'s result: smoothed marginals (T, S) and the log-likelihood."""

    marginals: np.ndarray
    log_likelihood: float


class ViterbiPath(NamedTuple):
    """:func:`viterbi`'s result: the MAP path (T,) int64 and ``log P(path, y)``."""

    path: np.ndarray
    log_prob: float


class PredecessorTable(NamedTuple):
    """Inverse of a successor table, padded to the largest in-degree D.

    ``src[j, d]`` is a state with j among its successors, reached through its
    column ``col[j, d]``; ``valid[j, d]`` is False on padding.
    """

    src: np.ndarray     # (S, D) int64
    col: np.ndarray     # (S, D) int64
    valid: np.ndarray   # (S, D) bool


def dense_successors(n_states: int) -> np.ndarray:
    """(S, S) table in which every state may follow every state (a dense HMM)."""
    return np.tile(np.arange(n_states), (n_states, 1))


def predecessor_table(successors) -> PredecessorTable:
    """Invert a successor table once so that every recursion is a gather.

    A successor listed twice in one row appears twice here (both moves count).
    """
    succ = np.asarray(successors)
    if succ.ndim != 2 or not np.issubdtype(succ.dtype, np.integer):
        raise HmmgaitError(f"successors must be an (n_states, K) integer table, got "
                         f"{succ.dtype} array of shape {succ.shape}")
    S, K = succ.shape
    if succ.size and (succ.min() < 0 or succ.max() >= S):
        raise HmmgaitError(f"successors must hold state indices 0…{S - 1}, "
                         f"got values {succ.min()}…{succ.max()}")
    dest = succ.ravel()
    order = np.argsort(dest, kind="stable")
    counts = np.bincount(dest, minlength=S)
    D = max(int(counts.max()) if S else 0, 1)
    src = np.zeros((S, D), np.int64)
    col = np.zeros((S, D), np.int64)
    valid = np.zeros((S, D), bool)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot = np.arange(dest.size) - np.repeat(starts, counts)   # rank within its destination
    flat = order                                               # flat (i·K + k) sorted by dest
    j = dest[flat]
    src[j, slot] = flat // K
    col[j, slot] = flat % K
    valid[j, slot] = True
    return PredecessorTable(src, col, valid)


class Prepared(NamedTuple):
    """Validated inputs in the kernels' internal layout.

    Fixed transitions are kept once (a leading axis of length 1, ``tv = 0``)
    rather than broadcast over frames: step t reads row ``t · tv``.
    """

    succ: np.ndarray        # (S, K) int64
    pred: PredecessorTable
    lt_in: np.ndarray       # (T or 1, S, D): log-prob of the d-th move *into* j, step t−1 → t
    lt_out: np.ndarray      # (T or 1, S, K): log_trans, successor layout
    emit: np.ndarray        # (T, S): emission with missing frames zeroed
    log_init: np.ndarray    # (S,)
    tv: int                 # 1: time-varying transitions, 0: fixed


def prepare(successors, log_trans, log_emit, observed=None, log_init=None,
            pred: PredecessorTable | None = None) -> Prepared:
    """Validate shapes and values; returns the arrays every kernel uses."""
    succ = np.asarray(successors)
    pred = predecessor_table(succ) if pred is None else pred
    S, K = succ.shape
    emit = np.asarray(log_emit, dtype=float)
    if emit.ndim != 2 or emit.shape[1] != S:
        raise HmmgaitError(f"log_emit must have shape (n_frames, {S}), got {emit.shape}")
    T = emit.shape[0]
    if T == 0:
        raise HmmgaitError("log_emit has no frames: nothing to decode")
    if observed is None:
        observed = np.ones(T, bool)
    observed = np.asarray(observed, dtype=bool)
    if observed.shape != (T,):
        raise HmmgaitError(f"observed must have shape ({T},), got {observed.shape}")
    emit = np.where(observed[:, None], emit, 0.0)
    if np.isnan(emit).any():
        t = int(np.flatnonzero(np.isnan(emit).any(1))[0])
        raise HmmgaitError(f"log_emit is NaN at observed frame {t + 1}: mark it missing "
                         "(observed=False) or give finite scores")
    lt = np.asarray(log_trans, dtype=float)
    tv = int(lt.ndim == 3)
    if lt.shape == (S, K):
        if np.isnan(lt).any():
            raise HmmgaitError("log_trans has NaN: every allowed move needs a log-probability "
                             "(−inf forbids it)")
        lt = lt[None]
    elif lt.shape != (T, S, K):
        raise HmmgaitError(f"log_trans must have shape ({S}, {K}) or ({T}, {S}, {K}), "
                         f"got {lt.shape}")
    if tv and T > 1 and np.isnan(lt[1:]).any():
        t = int(np.flatnonzero(np.isnan(lt[1:]).any((1, 2)))[0]) + 1
        raise HmmgaitError(f"log_trans is NaN for the step into frame {t + 1}: replace the rows "
                         "of missing frames by a prior transition row")
    lt = np.ascontiguousarray(np.where(np.isnan(lt), -np.inf, lt))      # row 0 is never read
    if log_init is None:
        log_init = np.full(S, -np.log(S))
    log_init = np.asarray(log_init, dtype=float)
    if log_init.shape != (S,) or np.isnan(log_init).any() or np.all(np.isneginf(log_init)):
        raise HmmgaitError(f"log_init must be ({S},) log-probabilities with some finite entry, "
                         f"got shape {log_init.shape}")
    lt_in = np.ascontiguousarray(np.where(pred.valid, lt[:, pred.src, pred.col], -np.inf))
    return Prepared(np.ascontiguousarray(succ, dtype=np.int64), pred, lt_in, lt,
                    np.ascontiguousarray(emit), np.ascontiguousarray(log_init), tv)


def _lse(x, axis):
    """logsumexp that returns −inf (not NaN, no warning) for all −inf input."""
    m = np.max(x, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.squeeze(m, axis) + np.log(np.sum(np.exp(x - m), axis=axis))


_ZERO_PROB = ("the observations have probability zero under the model "
              "(every state ruled out); check the successor table and log_trans")

#: A finite shift for rows that are all −inf (−inf − this = −inf, not NaN).
_FLOOR = np.finfo(float).min


# The recursions below run once per frame, so they avoid per-call overhead
# (np.errstate once per pass, a finite floor instead of isfinite/where); a
# zero-probability sequence shows up as a non-finite total and is reported
# after the loop.
def _lse_rows(x):
    m = np.maximum(x.max(axis=1), _FLOOR)
    return m + np.log(np.exp(x - m[:, None]).sum(axis=1))


def _lse_vec(v):
    m = max(v.max(), _FLOOR)
    return m + np.log(np.exp(v - m).sum())


def forward_filter(successors, log_trans, log_emit, observed=None, log_init=None):
    """Filtered state posteriors.

    Returns
    -------
    log_alpha : (T, S) float
        ``log P(s_t | y_0…y_t)`` (each row log-normalised).
    log_likelihood : float
        ``log P(y_0…y_{T−1})`` in the units of ``log_emit``.
    """
    p = prepare(successors, log_trans, log_emit, observed, log_init)
    return _forward(p)


class _Scaled(NamedTuple):
    """Probability-space inputs of the compiled loops (each row's max is 1)."""

    E: np.ndarray           # (T, S) exp(emit − row max)
    shift: float            # Σ_t row max + max log_init: what the scaling took out
    init: np.ndarray        # (S,) exp(log_init − max)


def _scaled(p: Prepared) -> _Scaled:
    m = p.emit.max(axis=1)
    mi = float(np.max(p.log_init))
    with np.errstate(invalid="ignore"):
        E = np.exp(p.emit - m[:, None])
    return _Scaled(np.ascontiguousarray(E), float(m.sum()) + mi, np.exp(p.log_init - mi))


def _passes_scaled(p: Prepared):
    """(alpha, beta, log_likelihood, scaled inputs) in probability space, rows
    normalised, or None when the evidence's dynamic range needs log space."""
    if not np.all(np.isfinite(p.emit.max(axis=1))):
        return None
    sc = _scaled(p)
    T, S = p.emit.shape
    alpha, scale, beta = np.empty((T, S)), np.empty(T), np.empty((T, S))
    with np.errstate(under="ignore"):
        p_in, p_out = np.exp(p.lt_in), np.exp(p.lt_out)
    if not (_loops.forward_scaled(p.pred.src, p_in, p.tv, sc.E, sc.init, alpha, scale)
            and _loops.backward_scaled(p.succ, p_out, p.tv, sc.E, beta)):
        return None
    return alpha, beta, float(np.log(scale).sum() + sc.shift), sc, p_out


def _forward(p: Prepared, sc: _Scaled | None = None):
    T, S = p.emit.shape
    if np.all(np.isfinite(p.emit.max(axis=1))):
        sc = _scaled(p) if sc is None else sc
        alpha, scale = np.empty((T, S)), np.empty(T)
        with np.errstate(under="ignore"):
            p_in = np.exp(p.lt_in)
        if _loops.forward_scaled(p.pred.src, p_in, p.tv, sc.E, sc.init, alpha, scale):
            with np.errstate(divide="ignore"):
                return FilterPosterior(np.log(alpha), float(np.log(scale).sum() + sc.shift))
    return _forward_log(p)


def _forward_log(p: Prepared):
    """Log-space forward pass (robust to any dynamic range; the fallback)."""
    T, S = p.emit.shape
    out = np.empty((T, S))
    cs = np.empty(T)
    src, lt_in, emit = p.pred.src, p.lt_in, p.emit
    with np.errstate(divide="ignore", invalid="ignore"):
        v = p.log_init + emit[0]
        for t in range(T):
            if t:
                v = _lse_rows(a[src] + lt_in[t * p.tv]) + emit[t]
            c = _lse_vec(v)
            a = v - c
            out[t] = a
            cs[t] = c
    if not np.all(np.isfinite(cs)):
        raise HmmgaitError(_ZERO_PROB)
    return FilterPosterior(out, float(cs.sum()))


def backward(successors, log_trans, log_emit, observed=None, log_init=None):
    """Backward messages ``log β_t(s) = log P(y_{t+1}… | s_t = s)`` up to a
    per-frame constant (each row is log-normalised; the last row is
    ``−log S``).  ``log_init`` is accepted for a uniform signature and unused.

    Returns
    -------
    log_beta : (T, S) float
    """
    p = prepare(successors, log_trans, log_emit, observed, log_init)
    return _backward(p)


def _backward(p: Prepared, sc: _Scaled | None = None):
    T, S = p.emit.shape
    if np.all(np.isfinite(p.emit.max(axis=1))):
        sc = _scaled(p) if sc is None else sc
        beta = np.empty((T, S))
        with np.errstate(under="ignore"):
            p_out = np.exp(p.lt_out)
        if _loops.backward_scaled(p.succ, p_out, p.tv, sc.E, beta):
            with np.errstate(divide="ignore"):
                return np.log(beta)
    return _backward_log(p)


def _backward_log(p: Prepared):
    """Log-space backward pass (the fallback)."""
    T, S = p.emit.shape
    out = np.empty((T, S))
    b = np.full(S, -np.log(S))
    out[T - 1] = b
    with np.errstate(divide="ignore", invalid="ignore"):
        for t in range(T - 1, 0, -1):
            b = _backward_log_step(p, t, b)
            out[t - 1] = b
    if not np.all(np.isfinite(out.max(axis=1))):
        raise HmmgaitError(_ZERO_PROB)
    return out


def _backward_log_step(p: Prepared, t: int, b):
    """One log-space backward step, β_t → β_{t−1} (log-normalised): the one
    log-space backward recursion (:func:`_backward_log`, the fixed-lag windows).
    Call under ``np.errstate(divide="ignore", invalid="ignore")``."""
    # β_{t−1}(i) = Σ_k A_t(i, k) e_t(succ[i,k]) β_t(succ[i,k])
    v = _lse_rows(p.lt_out[t * p.tv] + (p.emit[t] + b)[p.succ])
    return v - _lse_vec(v)


def smooth(successors, log_trans, log_emit, observed=None, log_init=None):
    """Forward–backward smoothing.

    Returns
    -------
    marginals : (T, S) float
        ``P(s_t | y_0…y_{T−1})``.
    pairwise : (T−1, S, K) float
        ``P(s_t = i, s_{t+1} = successors[i, k] | y)`` (sums to 1 per step).
    log_likelihood : float
    """
    p = prepare(successors, log_trans, log_emit, observed, log_init)
    fast = _passes_scaled(p)
    if fast is not None:
        alpha, beta, ll, sc, p_out = fast
        g = alpha * beta
        g /= g.sum(axis=1, keepdims=True)
        # ξ_t(i, k) ∝ α_t(i) A_{t+1}(i, k) e_{t+1}(j) β_{t+1}(j), j = succ[i, k]
        xi = alpha[:-1, :, None] * (p_out[1:] if p.tv else p_out[0][None]) \
            * (sc.E[1:] * beta[1:])[:, p.succ]
        xi /= xi.sum(axis=(1, 2))[:, None, None]
        return SmoothPosterior(g, xi, ll)
    la, ll = _forward_log(p)
    lb = _backward_log(p)
    g = la + lb
    g -= _lse(g, -1)[:, None]
    T = la.shape[0]
    # ξ_t(i, k) ∝ α_t(i) A_{t+1}(i, k) e_{t+1}(j) β_{t+1}(j), j = succ[i, k]
    xi = (la[:-1, :, None] + (p.lt_out[1:] if p.tv else p.lt_out[0][None])
          + (p.emit[1:] + lb[1:])[:, p.succ])
    xi = xi - _lse(xi.reshape(T - 1, xi.shape[1] * xi.shape[2]), -1)[:, None, None]
    return SmoothPosterior(np.exp(g), np.exp(xi), ll)


def marginals(successors, log_trans, log_emit, observed=None, log_init=None):
    """Smoothed marginals only (what hmmlearn's ``score_samples`` returns).

    Returns
    -------
    marginals : (T, S) float
    log_likelihood : float
    """
    p = prepare(successors, log_trans, log_emit, observed, log_init)
    gamma = np.empty(p.emit.shape)
    mi = float(np.max(p.log_init))
    with np.errstate(under="ignore"):
        p_in, p_out = np.exp(p.lt_in), np.exp(p.lt_out)
        ll = _loops.marginals_scaled(p.pred.src, p_in, p.succ, p_out, p.tv, p.emit,
                                     np.exp(p.log_init - mi), gamma)
    if np.isfinite(ll):
        return MarginalPosterior(gamma, float(ll + mi))
    la, ll = _forward_log(p)
    g = la + _backward_log(p)
    return MarginalPosterior(np.exp(g - _lse(g, -1)[:, None]), ll)


def viterbi(successors, log_trans, log_emit, observed=None, log_init=None):
    """Most probable state path (MAP), ties to the first predecessor.

    Returns
    -------
    path : (T,) int64
    log_prob : float
        ``log P(path, y)`` in the units of ``log_emit``/``log_trans``.
    """
    p = prepare(successors, log_trans, log_emit, observed, log_init)
    T, S = p.emit.shape
    path = np.empty(T, np.int64)
    # prepare() has zeroed the missing rows and refused NaN: every frame reads as observed
    log_prob, status = _loops.viterbi_loop(p.pred.src, p.lt_in, p.tv, p.emit, np.ones(T, bool),
                                           p.log_init, T, path, np.empty((T, S), np.int32))
    if status != _loops.VITERBI_OK:
        raise HmmgaitError("no path has non-zero probability under the model")
    return ViterbiPath(path, float(log_prob))


def fixed_lag_smooth(successors, log_trans, log_emit, observed=None, log_init=None, lag=8):
    """Online smoothing with ``lag`` frames of look-ahead.

    Row t is ``P(s_t | y_0…y_{min(t+lag, T−1)})``: what an online decoder
    knows ``lag`` frames after frame t (lag = 0 is the filter; lag ≥ T − 1
    the full smoother).

    Returns
    -------
    marginals : (T, S) float
    """
    lag = int(lag)
    if lag < 0:
        raise HmmgaitError(f"lag must be ≥ 0 frames, got {lag}")
    p = prepare(successors, log_trans, log_emit, observed, log_init)
    la, _ = _forward(p)
    T = la.shape[0]
    out = np.empty_like(la)
    for t in range(T):
        end = min(t + lag, T - 1)
        if end == t:
            out[t] = la[t]
            continue
        b = np.zeros(la.shape[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            for u in range(end, t, -1):   # β over the window only: O(lag·S·K) per frame
                b = _backward_log_step(p, u, b)
        if not np.isfinite(b.max()):
            raise HmmgaitError(_ZERO_PROB)
        out[t] = la[t] + b
    out -= _lse(out, -1)[:, None]
    return np.exp(out)
