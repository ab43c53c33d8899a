"""JAX versions of :mod:`hmmgait.graph.kernels` (same signatures, same meaning).

Every recursion is a ``lax.scan`` over frames under ``jit``, and there is one
of each: one forward step (:func:`_forward_step`) and one backward step
(:func:`_backward_step`), which the filter, the backward pass, the fused
forward–backward and the fixed-lag windows all run, and one Viterbi
(:func:`_viterbi_core`, videos on the last axis; one video is a batch of 1).
The batched functions (``*_batch``) ``vmap`` the same kernels (the Viterbi
batches itself) over a batch of videos of
different lengths, padded to a common T and masked by ``lengths``: frames
at or after a video's length change nothing (filters and messages are
carried through unchanged, the Viterbi back-pointer there is the identity),
so a padded video gives exactly its unpadded answer on its first
``lengths[b]`` frames.

Precision follows JAX's default dtype: float32 unless 64-bit mode is on.
This module never flips the global flag; wrap calls in
``with jax.enable_x64(True):`` for float64 (the tests do).

Where the numpy reference raises (a zero-probability observation
sequence), the JAX kernels return NaN/−inf: they cannot raise inside
``jit``.  Shape and NaN checks run before the kernels, in numpy.
"""
from __future__ import annotations

from functools import lru_cache, partial

import numpy as np
import jax
import jax.numpy as jnp
from jax import lax
from jax.scipy.special import logsumexp

from hmmgait.errors import HmmgaitError

from hmmgait.graph.kernels import (FilterPosterior, MarginalPosterior, SmoothPosterior,  # noqa: F401
                                   ViterbiPath, dense_successors, predecessor_table)

__all__ = ["forward_filter", "backward", "smooth", "marginals", "viterbi", "fixed_lag_smooth",
           "forward_filter_batch", "smooth_batch", "marginals_batch", "viterbi_batch",
           "fixed_lag_smooth_batch"]


#: Scan unrolling.  Measured with the (since folded) benchmarks/bench_decoders.py on CPU:
#: unroll 8 was no faster than 1 and compiled ~1.5× slower, so 1.
UNROLL = 1

# ----------------------------------------------------------------- helpers
@lru_cache(maxsize=16)
def _tables(succ_bytes: bytes, shape: tuple):
    succ = np.frombuffer(succ_bytes, dtype=np.int64).reshape(shape)
    pred = predecessor_table(succ)
    return succ, pred.src, pred.col, pred.valid


def _graph(successors):
    succ = np.ascontiguousarray(np.asarray(successors), dtype=np.int64)
    if succ.ndim != 2:
        raise HmmgaitError(f"successors must be an (n_states, K) integer table, "
                         f"got shape {succ.shape}")
    return _tables(succ.tobytes(), succ.shape)


def _lse(x, axis=-1):
    # jax's logsumexp already gives −inf for all −inf input
    return logsumexp(x, axis=axis)


def _check(succ, log_trans, log_emit, observed, log_init, batched):
    """numpy-side validation; returns arrays with time-varying log_trans."""
    S, K = succ.shape
    emit = np.asarray(log_emit)
    if not np.issubdtype(emit.dtype, np.floating):
        emit = emit.astype(float)        # float32 input stays float32 (batches are large)
    lead = emit.shape[:-2] if batched else ()
    if emit.ndim != 2 + batched or emit.shape[-1] != S:
        want = "(n_videos, n_frames, %d)" % S if batched else "(n_frames, %d)" % S
        raise HmmgaitError(f"log_emit must have shape {want}, got {emit.shape}")
    T = emit.shape[-2]
    if T == 0:
        raise HmmgaitError("log_emit has no frames: nothing to decode")
    obs = (np.ones(emit.shape[:-1], bool) if observed is None
           else np.asarray(observed, dtype=bool))
    if obs.shape != emit.shape[:-1]:
        raise HmmgaitError(f"observed must have shape {emit.shape[:-1]}, got {obs.shape}")
    if observed is not None:
        emit = np.where(obs[..., None], emit, 0.0)
    if np.isnan(emit).any():
        raise HmmgaitError("log_emit is NaN at an observed frame: mark it missing "
                         "(observed=False) or give finite scores")
    lt = np.asarray(log_trans, dtype=float)
    if lt.shape != (S, K) and lt.shape != lead + (T, S, K):
        raise HmmgaitError(f"log_trans must have shape ({S}, {K}) or {lead + (T, S, K)}, "
                         f"got {lt.shape}")
    if lt.ndim > 2:
        if np.isnan(lt[..., 1:, :, :]).any():
            raise HmmgaitError("log_trans is NaN for some step: replace the rows of missing "
                             "frames by a prior transition row")
        lt = np.where(np.isnan(lt), -np.inf, lt)
    if log_init is None:
        log_init = np.full(S, -np.log(S))
    li = np.asarray(log_init, dtype=float)
    if li.shape not in ((S,), lead + (S,)) or np.isnan(li).any():
        raise HmmgaitError(f"log_init must be ({S},) log-probabilities, got shape {li.shape}")
    return lt, emit, obs, li


def _full_lt(lt, T):
    return jnp.broadcast_to(lt, (T,) + lt.shape[-2:]) if lt.ndim == 2 else lt


# ------------------------------------------------------------------ kernels
# The scans carry max-shifted log-messages (max 0 per frame) and add the
# shifts up outside: a max is cheaper than a full log-normalisation inside
# the loop, and rows are log-normalised afterwards in one vectorised pass.
def _lse_small(m):
    """logsumexp over the last axis of a few values; −inf rows stay −inf."""
    mx = jnp.max(m, axis=-1)
    safe = jnp.where(jnp.isfinite(mx), mx, 0.0)
    return jnp.log(jnp.sum(jnp.exp(m - safe[..., None]), axis=-1)) + safe


def _keep(t, length):
    """Is step t inside the video?  ``length`` None (a single unpadded video):
    always — the select then compiles away."""
    return True if length is None else t < length


def _where(keep, new, old):
    return new if keep is True else jnp.where(keep, new, old)


def _shift(v):
    c = jnp.max(v)
    c = jnp.where(jnp.isfinite(c), c, 0.0)
    return v - c, c


def _forward_step(src, length):
    """The one forward recursion of the JAX backend: (α_{t−1}, offset) → (α_t,
    offset) for the step into frame t, max-shifted; frames at or past
    ``length`` leave both unchanged."""
    def step(a, off, lti, e, t):
        new, c = _shift(_lse_small(a[src] + lti) + e)
        keep = _keep(t, length)
        return _where(keep, new, a), off + _where(keep, c, 0.0)
    return step


def _backward_step(succ, length):
    """The one backward recursion of the JAX backend: β_t → β_{t−1} through the
    step into frame t (transitions ``ltt``, emissions ``e`` of frame t),
    max-shifted; unchanged at or past ``length``."""
    def step(b, ltt, e, t):
        new, _ = _shift(_lse_small(ltt + (e + b)[succ]))
        return _where(_keep(t, length), new, b)
    return step


def _forward_core(src, col, valid, lt, emit, log_init, length):
    T = emit.shape[0]
    lt = _full_lt(lt, T)
    lt_in = jnp.where(valid, lt[:, src, col], -jnp.inf)            # (T, S, D)
    a0, c0 = _shift(log_init + emit[0])
    fwd = _forward_step(src, length)

    def step(carry, x):
        a, off = fwd(*carry, *x)
        return (a, off), a

    (a, off), rest = lax.scan(step, (a0, c0), (lt_in[1:], emit[1:], jnp.arange(1, T)),
                              unroll=UNROLL)
    la = jnp.concatenate([a0[None], rest])
    return la - _lse(la)[:, None], off + _lse(a)


def _backward_core(succ, lt, emit, length):
    T, S = emit.shape
    lt = _full_lt(lt, T)
    b_last = jnp.zeros(S, dtype=emit.dtype)
    bwd = _backward_step(succ, length)

    def step(b, x):
        b = bwd(b, *x)
        return b, b                                   # β_{t−1}

    _, rest = lax.scan(step, b_last, (lt[1:], emit[1:], jnp.arange(1, T)), reverse=True,
                       unroll=UNROLL)
    lb = jnp.concatenate([rest, b_last[None]])
    return lb - _lse(lb)[:, None]


def _forward_backward(succ, src, col, valid, lt, emit, log_init, length):
    """Forward and backward recursions fused into one scan (half the loop
    iterations of running them one after the other): the same two steps as
    :func:`_forward_core` and :func:`_backward_core`."""
    T, S = emit.shape
    ltf = _full_lt(lt, T)
    lt_in = jnp.where(valid, ltf[:, src, col], -jnp.inf)
    a0, c0 = _shift(log_init + emit[0])
    b_last = jnp.zeros(S, dtype=emit.dtype)
    ts = jnp.arange(1, T)
    fwd, bwd = _forward_step(src, length), _backward_step(succ, length)

    def step(carry, x):
        a, off, b = carry
        lti, e, t, ltu, eu, u = x
        a, off = fwd(a, off, lti, e, t)
        b = bwd(b, ltu, eu, u)
        return (a, off, b), (a, b)

    xs = (lt_in[1:], emit[1:], ts, ltf[1:][::-1], emit[1:][::-1], ts[::-1])
    (a, off, _), (fa, fb) = lax.scan(step, (a0, c0, b_last), xs, unroll=UNROLL)
    la = jnp.concatenate([a0[None], fa])
    lb = jnp.concatenate([fb[::-1], b_last[None]])
    return la - _lse(la)[:, None], off + _lse(a), lb - _lse(lb)[:, None]


def _smooth_core(succ, src, col, valid, lt, emit, log_init, length):
    la, ll, lb = _forward_backward(succ, src, col, valid, lt, emit, log_init, length)
    T = emit.shape[0]
    ltf = _full_lt(lt, T)
    g = la + lb
    g = g - _lse(g)[:, None]
    xi = la[:-1, :, None] + ltf[1:] + (emit[1:] + lb[1:])[:, succ]
    xi = xi - _lse(xi.reshape(T - 1, xi.shape[1] * xi.shape[2]))[:, None, None]
    if length is not None:    # steps past the end of a padded video carry no probability
        xi = jnp.where((jnp.arange(1, T) < length)[:, None, None], xi, -jnp.inf)
    return jnp.exp(g), jnp.exp(xi), ll


def _marginals_core(succ, src, col, valid, lt, emit, log_init, length):
    la, ll, lb = _forward_backward(succ, src, col, valid, lt, emit, log_init, length)
    g = la + lb
    return jnp.exp(g - _lse(g)[:, None]), ll


def _lag_core(succ, src, col, valid, lt, emit, log_init, length, lag):
    T, S = emit.shape
    la, _ = _forward_core(src, col, valid, lt, emit, log_init, length)
    ltf = _full_lt(lt, T)
    if lag == 0:
        return jnp.exp(la)
    pad_lt = jnp.concatenate([ltf, jnp.zeros((lag,) + ltf.shape[1:], ltf.dtype)])
    pad_e = jnp.concatenate([emit, jnp.zeros((lag, S), emit.dtype)])
    last = T - 1 if length is None else jnp.minimum(length, T) - 1
    bwd = _backward_step(succ, None)          # the window's own end masks the steps

    def one(t):
        end = jnp.minimum(t + lag, last)
        wl = lax.dynamic_slice_in_dim(pad_lt, t + 1, lag)
        we = lax.dynamic_slice_in_dim(pad_e, t + 1, lag)

        def step(b, x):
            ltu, eu, u = x
            return jnp.where(u <= end, bwd(b, ltu, eu, u), b), None

        b, _ = lax.scan(step, jnp.zeros(S, emit.dtype),
                        (wl, we, t + 1 + jnp.arange(lag)), reverse=True)
        return la[t] + b

    out = jax.vmap(one)(jnp.arange(T))
    return jnp.exp(out - _lse(out)[:, None])


_forward_jit = jax.jit(_forward_core)
_backward_jit = jax.jit(_backward_core)
_smooth_jit = jax.jit(_smooth_core)
_marginals_jit = jax.jit(_marginals_core)
_lag_jit = jax.jit(_lag_core, static_argnames="lag")


def _batched(core, n_graph, lt, li, static=None):
    """vmap ``core`` over videos; graph tables (first ``n_graph`` args) are shared."""
    lt_axis = 0 if lt.ndim == 4 else None
    li_axis = 0 if li.ndim == 2 else None
    axes = (None,) * n_graph + (lt_axis, 0, li_axis, 0)
    fn = core if static is None else partial(core, lag=static)
    return jax.jit(jax.vmap(fn, in_axes=axes))


@lru_cache(maxsize=64)
def _batched_cached(name, lt_nd, li_nd, lag):
    core, n = {"forward": (_forward_core, 3), "smooth": (_smooth_core, 4),
               "marginals": (_marginals_core, 4),
               "lag": (_lag_core, 4)}[name]
    return _batched(core, n, np.zeros((1,) * lt_nd), np.zeros((1,) * li_nd), lag)


# ------------------------------------------------------------- public API
def forward_filter(successors, log_trans, log_emit, observed=None, log_init=None):
    """See :func:`hmmgait.graph.kernels.forward_filter`; returns jax arrays."""
    succ, src, col, valid = _graph(successors)
    lt, emit, _, li = _check(succ, log_trans, log_emit, observed, log_init, False)
    return FilterPosterior(*_forward_jit(src, col, valid, jnp.asarray(lt), jnp.asarray(emit),
                                         jnp.asarray(li), None))


def backward(successors, log_trans, log_emit, observed=None, log_init=None):
    """See :func:`hmmgait.graph.kernels.backward`."""
    succ, *_ = _graph(successors)
    lt, emit, _, _ = _check(succ, log_trans, log_emit, observed, log_init, False)
    return _backward_jit(succ, jnp.asarray(lt), jnp.asarray(emit), None)


def smooth(successors, log_trans, log_emit, observed=None, log_init=None):
    """See :func:`hmmgait.graph.kernels.smooth` → (marginals, pairwise, log_likelihood)."""
    succ, src, col, valid = _graph(successors)
    lt, emit, _, li = _check(succ, log_trans, log_emit, observed, log_init, False)
    return SmoothPosterior(*_smooth_jit(succ, src, col, valid, jnp.asarray(lt),
                                        jnp.asarray(emit), jnp.asarray(li), None))


def marginals(successors, log_trans, log_emit, observed=None, log_init=None):
    """See :func:`hmmgait.graph.kernels.marginals` → (marginals, log_likelihood)."""
    succ, src, col, valid = _graph(successors)
    lt, emit, _, li = _check(succ, log_trans, log_emit, observed, log_init, False)
    return MarginalPosterior(*_marginals_jit(succ, src, col, valid, jnp.asarray(lt),
                                             jnp.asarray(emit), jnp.asarray(li), None))


def viterbi(successors, log_trans, log_emit, observed=None, log_init=None):
    """See :func:`hmmgait.graph.kernels.viterbi` → (path, log_prob)."""
    succ, src, col, valid = _graph(successors)
    lt, emit, _, li = _check(succ, log_trans, log_emit, observed, log_init, False)
    lt = lt if lt.ndim == 2 else lt[None]           # one video of the batch kernel
    paths, lp = _viterbi_jit(src, col, valid, jnp.asarray(lt), jnp.asarray(emit)[None],
                             jnp.asarray(li), jnp.asarray([emit.shape[0]]))
    return ViterbiPath(paths[0], lp[0])


def fixed_lag_smooth(successors, log_trans, log_emit, observed=None, log_init=None, lag=8):
    """See :func:`hmmgait.graph.kernels.fixed_lag_smooth`."""
    lag = int(lag)
    if lag < 0:
        raise HmmgaitError(f"lag must be ≥ 0 frames, got {lag}")
    succ, src, col, valid = _graph(successors)
    lt, emit, _, li = _check(succ, log_trans, log_emit, observed, log_init, False)
    # a look-ahead past the end changes nothing; clamping bounds the (T, lag, …) windows
    return _lag_jit(succ, src, col, valid, jnp.asarray(lt), jnp.asarray(emit), jnp.asarray(li),
                    None, lag=min(lag, emit.shape[0] - 1))


def _batch_args(successors, log_trans, log_emit, observed, log_init, lengths):
    succ, src, col, valid = _graph(successors)
    lt, emit, _, li = _check(succ, log_trans, log_emit, observed, log_init, True)
    B, T = emit.shape[:2]
    lengths = np.full(B, T) if lengths is None else np.asarray(lengths)
    if lengths.shape != (B,) or lengths.min() < 1 or lengths.max() > T:
        raise HmmgaitError(f"lengths must be ({B},) integers in 1…{T}, got {lengths}")
    return succ, src, col, valid, jnp.asarray(lt), jnp.asarray(emit), jnp.asarray(li), \
        jnp.asarray(lengths)


def forward_filter_batch(successors, log_trans, log_emit, observed=None, log_init=None,
                         lengths=None):
    """Batched filter.  ``log_emit`` (B, T, S) padded, ``observed`` (B, T),
    ``log_trans`` (S, K) shared or (B, T, S, K), ``log_init`` (S,) or (B, S),
    ``lengths`` (B,) frames per video (None: all T).
    Returns log_alpha (B, T, S) and log_likelihood (B,)."""
    succ, src, col, valid, lt, emit, li, n = _batch_args(successors, log_trans, log_emit,
                                                         observed, log_init, lengths)
    return FilterPosterior(*_batched_cached("forward", lt.ndim, li.ndim, None)(
        src, col, valid, lt, emit, li, n))


def smooth_batch(successors, log_trans, log_emit, observed=None, log_init=None, lengths=None):
    """Batched :func:`smooth` → marginals (B, T, S), pairwise (B, T−1, S, K),
    log_likelihood (B,).  Rows past a video's length are meaningless."""
    succ, src, col, valid, lt, emit, li, n = _batch_args(successors, log_trans, log_emit,
                                                         observed, log_init, lengths)
    return SmoothPosterior(*_batched_cached("smooth", lt.ndim, li.ndim, None)(
        succ, src, col, valid, lt, emit, li, n))


def marginals_batch(successors, log_trans, log_emit, observed=None, log_init=None,
                    lengths=None):
    """Batched :func:`marginals` → marginals (B, T, S), log_likelihood (B,)
    (no pairwise array: a (B, T, S, K) output is large for long batches)."""
    succ, src, col, valid, lt, emit, li, n = _batch_args(successors, log_trans, log_emit,
                                                         observed, log_init, lengths)
    return MarginalPosterior(*_batched_cached("marginals", lt.ndim, li.ndim, None)(
        succ, src, col, valid, lt, emit, li, n))


def _viterbi_core(src, col, valid, lt, emit, log_init, length):
    """The one Viterbi of the JAX backend: B videos at once (B = 1 for
    :func:`viterbi`), with the videos on the last axis.

    ``emit`` (B, T, S) is turned into (T, S, B) inside the jit, so each step
    gathers whole rows of B contiguous values per predecessor instead of B
    separate (S, D) gathers (what ``vmap`` of a single-video kernel does).
    ``lt`` (S, K) is shared by every video and frame, or (B, T, S, K) per
    video and step; ``log_init`` (S,) or (B, S); ``length`` (B,).  Ties go
    to the first predecessor in table order (as the numba kernel).
    Returns paths (B, T) (past a video's length: its last state), log_prob (B,).
    """
    B, T, S = emit.shape
    E = jnp.transpose(emit, (1, 2, 0))                               # (T, S, B)
    D = src.shape[1]
    fixed = lt.ndim == 2          # static: fixed transitions are not broadcast over frames
    if fixed:
        LT = jnp.where(valid, lt[src, col], -jnp.inf)[:, :, None]          # (S, D, 1)
    else:
        LT = jnp.transpose(jnp.where(valid, lt[..., src, col], -jnp.inf),
                           (1, 2, 3, 0))                                   # (T, S, D, B)
    # back-pointers as the predecessor's column q (int8: a quarter of the memory
    # traffic of state indices); −1 marks a step past the video's end
    idx = jnp.int8 if D < 127 else jnp.int32

    def step(carry, x):
        d, off = carry
        e, t, lti = x if not fixed else x + (LT,)
        best = d[src[:, 0]] + lti[:, 0]
        arg = jnp.zeros(best.shape, idx)
        for q in range(1, D):                       # D = 4 on the paper's graph
            c = d[src[:, q]] + lti[:, q]
            arg = jnp.where(c > best, jnp.asarray(q, idx), arg)     # ties: the first
            best = jnp.maximum(c, best)
        new = best + e
        c = jnp.max(new, axis=0)
        c = jnp.where(jnp.isfinite(c), c, 0.0)
        keep = t < length                                            # (B,)
        return ((jnp.where(keep, new - c, d), off + jnp.where(keep, c, 0.0)),
                jnp.where(keep, arg, jnp.asarray(-1, idx)))

    d0 = log_init.T + E[0] if log_init.ndim == 2 else log_init[:, None] + E[0]
    c0 = jnp.max(d0, axis=0)
    c0 = jnp.where(jnp.isfinite(c0), c0, 0.0)
    xs = (E[1:], jnp.arange(1, T)) if fixed else (E[1:], jnp.arange(1, T), LT[1:])
    (d, off), back = lax.scan(step, (d0 - c0, c0), xs, unroll=UNROLL)
    last = jnp.argmax(d, axis=0)                                     # (B,)
    cols = jnp.arange(B)

    def trace(s, bq):
        q = bq[s, cols]
        prev = jnp.where(q >= 0, src[s, jnp.maximum(q, 0).astype(jnp.int32)], s)
        return prev, prev

    _, earlier = lax.scan(trace, last, back, reverse=True, unroll=UNROLL)   # (T−1, B)
    paths = jnp.concatenate([earlier, last[None]]).T
    return paths, d[last, cols] + off


_viterbi_jit = jax.jit(_viterbi_core)


def viterbi_batch(successors, log_trans, log_emit, observed=None, log_init=None, lengths=None):
    """Batched :func:`viterbi` → paths (B, T) (past a video's length: its last
    state repeated), log_prob (B,): the one JAX Viterbi (:func:`_viterbi_core`,
    videos on the last axis), with shared transitions (S, K) or per-video
    ones (B, T, S, K)."""
    succ, src, col, valid, lt, emit, li, n = _batch_args(successors, log_trans, log_emit,
                                                         observed, log_init, lengths)
    return ViterbiPath(*_viterbi_jit(src, col, valid, lt, emit, li, n))


def fixed_lag_smooth_batch(successors, log_trans, log_emit, observed=None, log_init=None,
                           lengths=None, lag=8):
    """Batched :func:`fixed_lag_smooth` → (B, T, S)."""
    succ, src, col, valid, lt, emit, li, n = _batch_args(successors, log_trans, log_emit,
                                                         observed, log_init, lengths)
    lag = int(lag)
    if lag < 0:
        raise HmmgaitError(f"lag must be ≥ 0 frames, got {lag}")
    lag = min(lag, emit.shape[1] - 1)
    return _batched_cached("lag", lt.ndim, li.ndim, lag)(succ, src, col, valid, lt, emit, li, n)
