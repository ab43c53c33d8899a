"""Compiled inner loops of :mod:`hmmgait.graph.kernels` (numba).

Each frame of a recursion visits the S states and their D predecessors (or
K successors) — 64 × 4 for the paper's graph — so a frame is a few hundred
multiply-adds; a loop over frames in Python/numpy pays more in per-call
overhead than in arithmetic.  These loops run the same recursions compiled
(``cache=True``: compiled once per machine, then loaded).

Conventions as in the kernels: ``tv`` is 1 for time-varying transitions
(row t for the step t−1 → t) and 0 for fixed ones (row 0 always); the
predecessor table is padded, padding carrying log-probability −inf
(probability 0).

The forward and backward loops work in probability space with per-frame
scaling (emissions and the initial distribution arrive divided by their
maximum, so the largest entry is 1): no exp/log in the loop.  They return
False when a frame's total underflows to 0 — evidence more than e^−745
below its best state everywhere the graph allows — and the caller then
falls back to the log-space recursions.

There is one recursion of each kind here — :func:`viterbi_loop`,
:func:`forward_scaled`, :func:`backward_scaled` — and everything else calls
them: :func:`marginals_scaled` (forward then backward in one call), the
batched Viterbi of :mod:`hmmgait.graph.batch` (one :func:`viterbi_loop` per
sequence), the particle smoother's on-graph path
(:func:`hmmgait.decode.particle.discrete.graph_map_path`, through
:func:`hmmgait.graph.kernels.viterbi`).
"""
from __future__ import annotations

import numpy as np
from numba import njit


#: status codes of :func:`viterbi_loop`
VITERBI_OK, VITERBI_NAN_EMIT, VITERBI_NO_PATH = 0, 1, 2


@njit(cache=True, nogil=True)
def viterbi_loop(src, lt_in, tv, emit, observed, log_init, n, path, back):  # pragma: no cover
    """Max-product over the predecessor table: the one Viterbi recursion of the
    numba backend (one sequence: :func:`hmmgait.graph.kernels.viterbi`; a
    padded batch: :func:`hmmgait.graph.batch.viterbi_batch`, one call per
    sequence).

    Runs on the first ``n`` frames of ``emit`` (T, S), reading a frame with
    ``observed[t]`` False as carrying no evidence (its row may be NaN);
    fills ``path`` (``path[t]`` for t ≥ n repeats the last state) using
    ``back`` (≥ n, S) as the back-pointer table.  Ties go to the first
    predecessor in table order (the lowest-numbered predecessor state, as
    :func:`hmmgait.graph.kernels.predecessor_table` orders them).

    Returns (log P(path, y), status): ``VITERBI_NAN_EMIT`` when an observed
    emission is NaN, ``VITERBI_NO_PATH`` when no path has non-zero
    probability, else ``VITERBI_OK``.
    """
    S = emit.shape[1]
    D = src.shape[1]
    d = np.empty(S)
    nd = np.empty(S)
    for j in range(S):
        e = emit[0, j] if observed[0] else 0.0
        if e != e:
            return np.nan, VITERBI_NAN_EMIT
        d[j] = log_init[j] + e
    for t in range(1, n):
        r = t * tv
        obs = observed[t]
        for j in range(S):
            best = -np.inf
            arg = src[j, 0]
            for q in range(D):
                c = d[src[j, q]] + lt_in[r, j, q]
                if c > best:
                    best = c
                    arg = src[j, q]
            e = emit[t, j] if obs else 0.0
            if e != e:
                return np.nan, VITERBI_NAN_EMIT
            nd[j] = best + e
            back[t, j] = arg
        d, nd = nd, d
    b = 0
    for j in range(1, S):
        if d[j] > d[b]:
            b = j
    path[n - 1] = b
    for t in range(n - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    for t in range(n, path.shape[0]):
        path[t] = b
    lp = d[b]
    if not (lp > -np.inf and lp < np.inf):
        return lp, VITERBI_NO_PATH
    return lp, VITERBI_OK


@njit(cache=True, nogil=True)
def forward_scaled(src, p_in, tv, E, init, alpha, scale):  # pragma: no cover - compiled
    """Scaled forward pass: ``alpha`` (T, S) rows sum to 1, ``scale`` (T,)
    the per-frame totals.  False on underflow."""
    T, S = E.shape
    D = src.shape[1]
    c = 0.0
    for j in range(S):
        v = init[j] * E[0, j]
        alpha[0, j] = v
        c += v
    if not (c > 0.0 and c < np.inf):
        return False
    inv = 1.0 / c
    for j in range(S):
        alpha[0, j] *= inv
    scale[0] = c
    for t in range(1, T):
        r = t * tv
        c = 0.0
        for j in range(S):
            acc = 0.0
            for q in range(D):
                acc += alpha[t - 1, src[j, q]] * p_in[r, j, q]
            v = acc * E[t, j]
            alpha[t, j] = v
            c += v
        if not (c > 0.0 and c < np.inf):
            return False
        inv = 1.0 / c
        for j in range(S):
            alpha[t, j] *= inv
        scale[t] = c
    return True


@njit(cache=True, nogil=True)
def backward_scaled(succ, p_out, tv, E, beta):  # pragma: no cover - compiled
    """Scaled backward pass: ``beta`` (T, S) rows sum to 1 (last row 1/S).
    False on underflow."""
    T, S = E.shape
    K = succ.shape[1]
    w = np.empty(S)
    for j in range(S):
        beta[T - 1, j] = 1.0 / S
    for t in range(T - 1, 0, -1):
        r = t * tv
        for j in range(S):
            w[j] = E[t, j] * beta[t, j]
        c = 0.0
        for i in range(S):
            acc = 0.0
            for k in range(K):
                acc += p_out[r, i, k] * w[succ[i, k]]
            beta[t - 1, i] = acc
            c += acc
        if not (c > 0.0 and c < np.inf):
            return False
        inv = 1.0 / c
        for i in range(S):
            beta[t - 1, i] *= inv
    return True


@njit(cache=True, nogil=True)
def marginals_scaled(src, p_in, succ, p_out, tv, emit, init, gamma):  # pragma: no cover
    """Smoothed marginals in one compiled call: :func:`forward_scaled` into
    ``gamma`` (T, S), :func:`backward_scaled`, then each row of ``gamma``
    turned into α·β normalised.  ``emit`` (T, S) is log-space; each row is
    shifted by its max and exponentiated here.  Returns log P(y) (NaN on
    underflow: the caller falls back to log space)."""
    T, S = emit.shape
    E = np.empty((T, S))
    shift = 0.0
    for t in range(T):
        m = -np.inf
        for j in range(S):
            if emit[t, j] > m:
                m = emit[t, j]
        if not (m > -np.inf and m < np.inf):
            return np.nan
        shift += m
        for j in range(S):
            E[t, j] = np.exp(emit[t, j] - m)
    scale = np.empty(T)
    if not forward_scaled(src, p_in, tv, E, init, gamma, scale):
        return np.nan
    beta = np.empty((T, S))
    if not backward_scaled(succ, p_out, tv, E, beta):
        return np.nan
    loglik = shift
    for t in range(T):
        loglik += np.log(scale[t])
    for t in range(T):
        c = 0.0
        for j in range(S):
            g = gamma[t, j] * beta[t, j]
            gamma[t, j] = g
            c += g
        if not (c > 0.0):
            return np.nan
        inv = 1.0 / c
        for j in range(S):
            gamma[t, j] *= inv
    return loglik
