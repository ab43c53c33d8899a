"""Compiled recursions of :mod:`hmmgait.graph.cadence` (numba).

The expanded chain has ~1000 states and a few thousand edges; a frame is a
gather over the edges.  Forward, backward, the expected edge counts and
fixed-lag smoothing run in probability space with per-frame scaling
(emission rows divided by their maximum, so no exp/log inside the loops);
they return None when a frame's total underflows and the caller falls back
to the numpy log-space reference.  Viterbi runs in log space (max-plus
never underflows).  Same conventions as the reference: expanded state e
has base state e // M; edges sorted by destination (``in_*``) or by source
(``out_*``) with CSR pointers.
"""
from __future__ import annotations

import numpy as np
from numba import njit

#: probabilities below this (relative to the frame's total) are set to 0: far
#: from the evidence the expanded chain's mass decays into subnormal numbers,
#: whose arithmetic is ~100× slower, for a change far below 1e-200 relative
TINY = 1e-200


def _arrays(graph):
    ins, outs = graph.in_order, graph.out_order
    return (np.ascontiguousarray(graph.src[ins]), np.ascontiguousarray(np.exp(graph.log_p[ins])),
            np.ascontiguousarray(graph.log_p[ins]), graph.in_ptr,
            np.ascontiguousarray(graph.dst[outs]), np.ascontiguousarray(np.exp(graph.log_p[outs])),
            graph.out_ptr, outs)


def _scaled_emit(emit):
    m = emit.max(axis=1)
    if not np.all(np.isfinite(m)):
        return None, 0.0
    return np.ascontiguousarray(np.exp(emit - m[:, None])), float(m.sum())


def _scaled_init(li):
    mi = float(np.max(li))
    return np.ascontiguousarray(np.exp(li - mi)), mi


@njit(cache=True, nogil=True)
def _forward_loop(in_src, in_p, in_ptr, M, E, init, alpha, scale):  # pragma: no cover
    T = E.shape[0]
    N = init.shape[0]
    c = 0.0
    for j in range(N):
        v = init[j] * E[0, j // M]
        alpha[0, j] = v
        c += v
    if not (c > 0.0 and c < np.inf):
        return False
    for j in range(N):
        alpha[0, j] /= c
    scale[0] = c
    for t in range(1, T):
        c = 0.0
        for j in range(N):
            acc = 0.0
            for e in range(in_ptr[j], in_ptr[j + 1]):
                acc += alpha[t - 1, in_src[e]] * in_p[e]
            v = acc * E[t, j // M]
            alpha[t, j] = v
            c += v
        if not (c > 0.0 and c < np.inf):
            return False
        inv = 1.0 / c
        for j in range(N):
            v = alpha[t, j] * inv
            alpha[t, j] = v if v > TINY else 0.0
        scale[t] = c
    return True


@njit(cache=True, nogil=True)
def _beta_step(out_dst, out_p, out_ptr, M, Et, beta_next, beta, w):  # pragma: no cover
    """beta[i] ∝ Σ_{e: i→j} p_e E_t(j) β_next(j), normalised; False on underflow."""
    N = beta.shape[0]
    for j in range(N):
        w[j] = Et[j // M] * beta_next[j]
    c = 0.0
    for i in range(N):
        acc = 0.0
        for e in range(out_ptr[i], out_ptr[i + 1]):
            acc += out_p[e] * w[out_dst[e]]
        beta[i] = acc
        c += acc
    if not (c > 0.0 and c < np.inf):
        return False
    inv = 1.0 / c
    for i in range(N):
        v = beta[i] * inv
        beta[i] = v if v > TINY else 0.0
    return True


@njit(cache=True, nogil=True)
def _smooth_loop(in_src, in_p, in_ptr, out_dst, out_p, out_ptr, M, E, init, gamma,
                 counts, want_counts):  # pragma: no cover
    """Forward into ``gamma``, then backward row by row turning it into α·β
    normalised and accumulating the expected counts of each edge (out-edge
    order) into ``counts``.  Returns Σ log scale (NaN on underflow)."""
    T = E.shape[0]
    N = init.shape[0]
    scale = np.empty(T)
    if not _forward_loop(in_src, in_p, in_ptr, M, E, init, gamma, scale):
        return np.nan
    ll = 0.0
    for t in range(T):
        ll += np.log(scale[t])
    beta = np.full(N, 1.0)
    nb = np.empty(N)
    w = np.empty(N)
    for t in range(T - 1, -1, -1):
        if t < T - 1 and want_counts:
            # ξ_t(e) ∝ α_t(i) p_e E_{t+1}(j) β_{t+1}(j): beta holds β_{t+1}
            for j in range(N):
                w[j] = E[t + 1, j // M] * beta[j]
            tot = 0.0
            for i in range(N):
                a = gamma[t, i]
                for e in range(out_ptr[i], out_ptr[i + 1]):
                    tot += a * out_p[e] * w[out_dst[e]]
            if not (tot > 0.0):
                return np.nan
            inv = 1.0 / tot
            for i in range(N):
                a = gamma[t, i] * inv
                for e in range(out_ptr[i], out_ptr[i + 1]):
                    counts[e] += a * out_p[e] * w[out_dst[e]]
        if t < T - 1:
            if not _beta_step(out_dst, out_p, out_ptr, M, E[t + 1], beta, nb, w):
                return np.nan
            for i in range(N):
                beta[i] = nb[i]
        c = 0.0
        for j in range(N):
            g = gamma[t, j] * beta[j]
            gamma[t, j] = g
            c += g
        if not (c > 0.0):
            return np.nan
        inv = 1.0 / c
        for j in range(N):
            gamma[t, j] *= inv
    return ll


@njit(cache=True, nogil=True)
def _viterbi_loop(in_src, in_lp, in_ptr, M, emit, li, path):  # pragma: no cover
    T = emit.shape[0]
    N = li.shape[0]
    back = np.empty((T, N), np.int32)       # half the memory of int64 (N < 2**31)
    d = np.empty(N)
    nd = np.empty(N)
    for j in range(N):
        d[j] = li[j] + emit[0, j // M]
    for t in range(1, T):
        for j in range(N):
            best = -np.inf
            arg = in_src[in_ptr[j]]
            for e in range(in_ptr[j], in_ptr[j + 1]):
                c = d[in_src[e]] + in_lp[e]
                if c > best:
                    best = c
                    arg = in_src[e]
            nd[j] = best + emit[t, j // M]
            back[t, j] = arg
        for j in range(N):
            d[j] = nd[j]
    b = 0
    for j in range(1, N):
        if d[j] > d[b]:
            b = j
    path[T - 1] = b
    for t in range(T - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    return d[b]


@njit(cache=True, nogil=True)
def _fixed_lag_loop(out_dst, out_p, out_ptr, M, E, alpha, lag, out):  # pragma: no cover
    T, N = alpha.shape
    beta = np.empty(N)
    nb = np.empty(N)
    w = np.empty(N)
    for t in range(T):
        for i in range(N):
            beta[i] = 1.0
        end = min(t + lag, T - 1)
        for u in range(end, t, -1):
            if not _beta_step(out_dst, out_p, out_ptr, M, E[u], beta, nb, w):
                return False
            for i in range(N):
                beta[i] = nb[i]
        c = 0.0
        for j in range(N):
            g = alpha[t, j] * beta[j]
            out[t, j] = g
            c += g
        if not (c > 0.0):
            return False
        for j in range(N):
            out[t, j] /= c
    return True


@njit(cache=True, nogil=True)
def reduce_loop(gamma, M, bin_of_sub, n_bins, base, cad):  # pragma: no cover
    """(T, S·M) expanded posteriors → ``base`` (T, S) and ``cad`` (T, K) sums."""
    T, N = gamma.shape
    S = N // M
    for t in range(T):
        for k in range(n_bins):
            cad[t, k] = 0.0
        for s in range(S):
            acc = 0.0
            for m in range(M):
                g = gamma[t, s * M + m]
                acc += g
                cad[t, bin_of_sub[m]] += g
            base[t, s] = acc


# ------------------------------------------------------------- wrappers
def forward(graph, emit, li):
    """(alpha (T, N) normalised rows, log-likelihood) or None on underflow."""
    in_src, in_p, _, in_ptr, *_ = _arrays(graph)
    E, shift = _scaled_emit(emit)
    if E is None:
        return None
    init, mi = _scaled_init(li)
    T, N = E.shape[0], li.shape[0]
    alpha, scale = np.empty((T, N)), np.empty(T)
    if not _forward_loop(in_src, in_p, in_ptr, graph.n_sub, E, init, alpha, scale):
        return None
    return alpha, float(np.log(scale).sum() + shift + mi)


def smooth(graph, emit, li, want_counts=True):
    """(gamma (T, N), edge counts (E,) in the graph's edge order (zeros unless
    ``want_counts``), log-likelihood) or None."""
    in_src, in_p, _, in_ptr, out_dst, out_p, out_ptr, outs = _arrays(graph)
    E, shift = _scaled_emit(emit)
    if E is None:
        return None
    init, mi = _scaled_init(li)
    T, N = E.shape[0], li.shape[0]
    gamma = np.empty((T, N))
    c_out = np.zeros(out_dst.size)
    ll = _smooth_loop(in_src, in_p, in_ptr, out_dst, out_p, out_ptr, graph.n_sub, E, init,
                      gamma, c_out, bool(want_counts))
    if not np.isfinite(ll):
        return None
    counts = np.empty_like(c_out)
    counts[outs] = c_out
    return gamma, counts, float(ll + shift + mi)


def viterbi(graph, emit, li):
    """(expanded path (T,), log P(path, y))."""
    in_src, _, in_lp, in_ptr, *_ = _arrays(graph)
    path = np.empty(emit.shape[0], np.int64)
    lp = _viterbi_loop(in_src, in_lp, in_ptr, graph.n_sub, np.ascontiguousarray(emit),
                       np.ascontiguousarray(li), path)
    return path, float(lp)


def fixed_lag(graph, emit, li, lag):
    """(T, N) fixed-lag posteriors or None on underflow."""
    res = forward(graph, emit, li)
    if res is None:
        return None
    alpha, _ = res
    _, _, _, _, out_dst, out_p, out_ptr, _ = _arrays(graph)
    E, _ = _scaled_emit(emit)
    out = np.empty_like(alpha)
    if not _fixed_lag_loop(out_dst, out_p, out_ptr, graph.n_sub, E, alpha, int(lag), out):
        return None
    return out


@njit(cache=True, nogil=True)
def ring_smooth(L, p_move, gamma):  # pragma: no cover
    """Forward–backward of a ring of H cells (stay 1 − 2p, ±1 cell p each per
    frame, uniform start) with per-frame likelihoods ``L`` (T, H) into ``gamma``."""
    T, H = L.shape
    alpha = np.empty((T, H))
    tmp = np.empty(H)
    c = 0.0
    for h in range(H):
        alpha[0, h] = L[0, h]
        c += L[0, h]
    for h in range(H):
        alpha[0, h] /= c
    q = 1.0 - 2.0 * p_move
    for t in range(1, T):
        c = 0.0
        for h in range(H):
            v = (q * alpha[t - 1, h] + p_move * (alpha[t - 1, (h - 1) % H]
                                                 + alpha[t - 1, (h + 1) % H])) * L[t, h]
            alpha[t, h] = v
            c += v
        for h in range(H):
            alpha[t, h] /= c
    b = np.ones(H)
    for h in range(H):
        gamma[T - 1, h] = alpha[T - 1, h]
    for t in range(T - 2, -1, -1):
        for h in range(H):
            tmp[h] = L[t + 1, h] * b[h]
        c = 0.0
        for h in range(H):
            v = q * tmp[h] + p_move * (tmp[(h - 1) % H] + tmp[(h + 1) % H])
            b[h] = v
            c += v
        g = 0.0
        for h in range(H):
            b[h] /= c
            gamma[t, h] = alpha[t, h] * b[h]
            g += gamma[t, h]
        for h in range(H):
            gamma[t, h] /= g
