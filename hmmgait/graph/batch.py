"""Viterbi over many sequences at once (the per-track case: a video gives one
short sequence per person).

:func:`viterbi_batch` takes the padded layout of
:func:`hmmgait.graph.kernels_jax.viterbi_batch` — ``log_emit`` (B, T, S),
``observed`` (B, T), ``lengths`` (B,) — and returns, for every sequence,
exactly what the single-sequence :func:`hmmgait.graph.kernels.viterbi`
returns for its first ``lengths[b]`` frames: the same path (ties to the
first predecessor) and the same log-probability, bit for bit, because both
run the one compiled recursion, :func:`hmmgait.graph._loops.viterbi_loop`.  Past a
sequence's length its path repeats its last state (as the JAX batch does).

Backends, chosen at run time (``backend=``):

* ``"numba"`` — one compiled loop per sequence, sequences spread over the
  cores with ``prange`` (threads, no copies of the inputs: missing frames
  and NaN checks are handled inside the loop, so a 216 MB batch of
  emissions is read once);
* ``"jax"`` — :func:`hmmgait.graph.kernels_jax.viterbi_batch` (videos on
  the last axis of one XLA scan; float32 unless JAX's x64 mode is on, so its
  log-probabilities agree to float32 precision only);
* ``"auto"`` (default) — numba: on this project's 2-core CPUs it decodes
  256 × 1652 frames several times faster than the XLA scan, whose per-step
  cost (130–200 µs) dominates short frames of 64 states.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from hmmgait.errors import HmmgaitError
from hmmgait.graph._loops import VITERBI_NAN_EMIT, viterbi_loop
from hmmgait.graph.kernels import ViterbiPath, predecessor_table

__all__ = ["viterbi_batch", "BACKENDS"]

BACKENDS = ("auto", "numba", "jax")

@njit(cache=True, parallel=True)
def _viterbi_many(src, lt_in, tv, emit, observed, log_init, lengths, paths, log_probs,
                  status):  # pragma: no cover - compiled
    """``lt_in`` (1 or B, 1 or T, S, D); ``log_init`` (1 or B, S); one sequence per
    ``prange`` iteration of the one numba Viterbi (:func:`hmmgait.graph._loops.viterbi_loop`),
    each with its own back-pointer table."""
    B, T, S = emit.shape
    shared_lt = lt_in.shape[0] == 1
    shared_init = log_init.shape[0] == 1
    for b in prange(B):
        back = np.empty((T, S), np.int32)
        lt = lt_in[0] if shared_lt else lt_in[b]
        li = log_init[0] if shared_init else log_init[b]
        lp, st = viterbi_loop(src, lt, tv, emit[b], observed[b], li, lengths[b], paths[b], back)
        log_probs[b] = lp
        status[b] = st


def _check(successors, log_trans, log_emit, observed, log_init, lengths):
    succ = np.asarray(successors)
    pred = predecessor_table(succ)
    S, K = succ.shape
    emit = np.asarray(log_emit)
    if emit.ndim != 3 or emit.shape[2] != S:
        raise HmmgaitError(f"log_emit must have shape (n_sequences, n_frames, {S}), "
                           f"got {emit.shape}")
    emit = np.ascontiguousarray(emit, dtype=np.float64)       # no copy when it already is
    B, T, _ = emit.shape
    if B == 0 or T == 0:
        raise HmmgaitError(f"log_emit has shape {emit.shape}: nothing to decode")
    if observed is None:
        observed = np.ones((B, T), bool)
    observed = np.ascontiguousarray(observed, dtype=bool)
    if observed.shape != (B, T):
        raise HmmgaitError(f"observed must have shape ({B}, {T}), got {observed.shape}")
    n = np.full(B, T, np.int64) if lengths is None else np.asarray(lengths)
    if n.shape != (B,) or not np.issubdtype(n.dtype, np.integer) or n.min() < 1 or n.max() > T:
        raise HmmgaitError(f"lengths must be ({B},) integers in 1…{T}, got {lengths}")
    lt = np.asarray(log_trans, dtype=float)
    if lt.shape == (S, K):
        lt, tv = lt[None, None], 0
    elif lt.shape == (B, T, S, K):
        tv = 1
    else:
        raise HmmgaitError(f"log_trans must have shape ({S}, {K}) (shared) or "
                           f"({B}, {T}, {S}, {K}) (per sequence, time-varying), got {lt.shape}")
    if tv:
        # row 0 of each sequence is never read; past its length neither
        live = np.arange(T)[None, :] < n[:, None]
        live[:, 0] = False
        bad = np.isnan(lt).any((2, 3)) & live
        if bad.any():
            b, t = map(int, np.argwhere(bad)[0])
            raise HmmgaitError(f"log_trans is NaN for sequence {b}'s step into frame {t + 1}")
    elif np.isnan(lt).any():
        raise HmmgaitError("log_trans has NaN: every allowed move needs a log-probability "
                           "(−inf forbids it)")
    lt = np.where(np.isnan(lt), -np.inf, lt)
    lt_in = np.ascontiguousarray(np.where(pred.valid, lt[..., pred.src, pred.col], -np.inf))
    li = np.full(S, -np.log(S)) if log_init is None else np.asarray(log_init, dtype=float)
    if li.shape not in ((S,), (B, S)):
        raise HmmgaitError(f"log_init must have shape ({S},) or ({B}, {S}), got {li.shape}")
    li = np.ascontiguousarray(li.reshape(-1, S))
    if np.isnan(li).any() or np.isneginf(li).all(axis=1).any():
        raise HmmgaitError("log_init must be log-probabilities with some finite entry "
                           "(per sequence)")
    return (np.ascontiguousarray(pred.src, dtype=np.int64), lt_in, tv, emit, observed, li,
            np.ascontiguousarray(n, dtype=np.int64))


def viterbi_batch(successors, log_trans, log_emit, observed=None, log_init=None, lengths=None,
                  backend: str = "auto") -> ViterbiPath:
    """Most probable path of every sequence of a padded batch.

    Parameters
    ----------
    successors : (S, K) int — the successor table (as :mod:`hmmgait.graph.kernels`).
    log_trans : (S, K) shared, or (B, T, S, K) per sequence and step.
    log_emit : (B, T, S) float — padded emissions (padding is never read).
    observed : (B, T) bool or None — False: missing frame (its row is ignored
        and may be NaN).
    log_init : (S,) or (B, S) float or None (uniform).
    lengths : (B,) int or None — frames per sequence (None: all T).
    backend : "auto", "numba" or "jax" (see the module docstring).

    Returns
    -------
    ViterbiPath — ``path`` (B, T) int64 (past a length: the last state
    repeated) and ``log_prob`` (B,) float, each equal to
    :func:`hmmgait.graph.kernels.viterbi` on that sequence alone.

    Raises
    ------
    HmmgaitError naming the sequence (and frame) when an observed emission
    is NaN or no path has non-zero probability.
    """
    if backend not in BACKENDS:
        raise HmmgaitError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "jax":
        from hmmgait.graph import kernels_jax
        got = kernels_jax.viterbi_batch(successors, log_trans, log_emit, observed, log_init,
                                        lengths)
        return ViterbiPath(np.asarray(got.path, np.int64), np.asarray(got.log_prob, float))
    src, lt_in, tv, emit, obs, li, n = _check(successors, log_trans, log_emit, observed,
                                              log_init, lengths)
    B, T, _ = emit.shape
    paths = np.empty((B, T), np.int64)
    log_probs = np.empty(B)
    status = np.empty(B, np.int64)
    _viterbi_many(src, lt_in, tv, emit, obs, li, n, paths, log_probs, status)
    if status.any():
        b = int(np.flatnonzero(status)[0])
        if status[b] == VITERBI_NAN_EMIT:
            bad = np.isnan(emit[b, :n[b]]).any(1) & obs[b, :n[b]]
            t = int(np.flatnonzero(bad)[0]) if bad.any() else 0
            raise HmmgaitError(f"log_emit of sequence {b} is NaN at observed frame {t + 1}: "
                               "mark it missing (observed=False) or give finite scores")
        raise HmmgaitError(f"sequence {b}: no path has non-zero probability under the model")
    return ViterbiPath(paths, log_probs)
