"""A cadence-aware HMM on the paper's graph: pose durations set by a cadence bin.

The HMM of :mod:`hmmgait.graph.transitions` keeps a pose with probability
``p_stay`` every frame, so a pose lasts a *geometric* number of frames (at
30 fps and 1 Hz: mean 3.75, standard deviation 3.2): sitting on one pose
for 20 frames costs little, and where the C64 is confidently wrong the
exact decoders do exactly that.  Here each base state (pose, view) of the
64-state mask is expanded into sub-states (cadence bin k, sub-step d):

* cadence bin k ∈ 0…K−1 with centre ``cadences_hz[k]`` (gait cycles per
  second); a pose at that cadence lasts on average m_k = fps / (n_poses ·
  c_k) frames;
* sub-step d ∈ 0…D_k−1: every frame the walker leaves the sub-step with
  probability q_k = D_k / m_k (else stays), so a pose lasts an Erlang /
  negative-binomial number of frames — D_k geometric stages — with mean m_k
  and variance D_k (1 − q_k) / q_k² (D_k = 3, m = 3.75: sd 1.0 frame);
* leaving the last sub-step advances the pose along the graph's three
  advancing successors (same view, V⊟1, V⊞1: ``p_turn_minus`` /
  ``p_turn_plus`` as the HMM), entering sub-step 0 of a cadence bin that
  stays the same or moves ±1 with probability ``p_change`` / 2 each (the
  inward half only at the two end bins: the rest stays) — cadence drifts
  slowly, once per pose at most.

Emissions are tied: every sub-state of (pose, view) reads that base state's
emission (the HMM's calibrated C64 scaled likelihood), so the model is the
HMM's with a duration prior, and its marginals over the 64 base states and
over the K cadence bins are sums over sub-states.  Missing frames carry no
evidence.

The expanded chain is a sparse edge list (a few successors per expanded
state, :class:`CadenceGraph`); every recursion here gathers over it in log
space, O(T · edges) per pass, never a dense loop over expanded states.
This module is the numpy reference; :mod:`hmmgait.graph._cadence_loops`
has the same recursions compiled (numba, probability space with per-frame
scaling) and :func:`smooth` / :func:`viterbi` / :func:`fixed_lag` take
``backend="numba"`` (default) or ``"numpy"``.

EM (:func:`fit_em`) re-estimates the cadence prior π (the bin distribution
of the first frame) and ``p_change`` from expected counts on unlabelled
video; the emissions and durations stay fixed.

Low frame rates.  The chain moves one sub-step — so one pose — per step at
most, and its durations need a pose to last two or more steps to be an
Erlang rather than a geometric one.  At 30 fps a pose lasts 3–5 frames
(0.75–1.25 Hz), so a step is a frame; at 10 fps (the real clips) it lasts
1.0–1.7 frames.  There the chain runs on r ticks a frame
(:func:`ticks_per_frame`: the fewest that give a pose ≥ 2 ticks at the
fastest cadence; r = 2 at 10 fps, 1 at 20 fps and above), durations are in
ticks, and one frame's transition is the chain's r-step one (A^r, sparse:
the pairs r ticks apart, every one along the mask — a frame may advance up
to r poses and turn up to r heading cells, never off the graph).  The
recursions are unchanged (an edge is a frame's move), so they stay exact
and O(T · edges); A^r has ~2× the edges at r = 2.  EM counts each frame
edge's expected tick moves (``CadenceGraph.kind_counts``), so its M-step
stays exact.  Below :func:`min_fps` (two frames a gait cycle at the fastest
cadence, 2.5 fps for 1.25 Hz) the model refuses: a frame that covers half
a cycle or more cannot tell a forward walk from a backward one.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import ADVANCE, DEFAULT_STATE_SPACE, TURN_MINUS, TURN_PLUS, StateSpace
from hmmgait.graph.transitions import DEFAULT_FPS, DEFAULT_P_TURN

__all__ = ["CadenceModel", "CadenceGraph", "CadencePosterior", "CadencePath", "build_graph",
           "ticks_per_frame", "min_fps",
           "expanded_init", "forward", "smooth", "viterbi", "fixed_lag", "fit_em",
           "cadence_quantiles", "EDGE_KINDS"]

#: Edge kinds (for EM's expected counts): sub-step stay, sub-step advance,
#: pose advance keeping an interior bin, keeping an end bin, changing bin.
STAY_SUB, NEXT_SUB, KEEP_INNER, KEEP_END, CHANGE = range(5)
EDGE_KINDS = ("stay", "next-substep", "keep-bin", "keep-end-bin", "change-bin")


def _positive(v, name):
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise HmmgaitError(f"{name} must be a positive number, got {v!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise HmmgaitError(f"{name} must be a positive number, got {v!r}")
    return v


#: at most this many chain steps per frame (a frame's edges grow ~ r²)
MAX_TICKS = 16
#: a pose lasts at least this many ticks at the fastest cadence, so every bin
#: keeps two or more sub-steps (an Erlang duration, not a geometric one)
MIN_TICKS_PER_POSE = 2


def min_fps(cadence_max_hz: float) -> float:
    """The lowest frame rate the cadence model decodes (fps): above two frames
    per gait cycle at the fastest cadence (Nyquist for the gait cycle: a frame
    that covers half a cycle or more cannot tell a forward walk from a
    backward one, and the phase aliases)."""
    return 2.0 * float(cadence_max_hz)


def ticks_per_frame(fps: float, cadence_max_hz: float, n_poses: int = 8) -> int:
    """r = ⌈MIN_TICKS_PER_POSE · n_poses · c_max / fps⌉ chain steps per frame, ≥ 1.

    At 30 fps (c_max 1.25 Hz, 8 poses: a pose lasts 3 frames) r = 1, the
    chain of old; at 10 fps a pose lasts 1 frame at c_max, so r = 2 ticks of
    0.05 s keep two sub-steps a pose and let a frame advance up to two poses
    along the mask.  Raises :class:`HmmgaitError` below :func:`min_fps`.
    """
    fps, c = float(fps), float(cadence_max_hz)
    if fps <= min_fps(c):
        raise HmmgaitError(f"{fps:g} fps is too slow for a cadence of {c:g} Hz: the cadence "
                           f"model needs more than {min_fps(c):g} fps (two frames per gait "
                           f"cycle; at {fps:g} fps a frame covers {c / fps:.2f} of a cycle, "
                           "so a forward walk and a backward one look the same)")
    r = max(1, int(np.ceil(MIN_TICKS_PER_POSE * n_poses * c / fps - 1e-9)))
    if r > MAX_TICKS:
        raise HmmgaitError(f"{fps:g} fps is too slow for a cadence of {c:g} Hz: it needs "
                           f"{r} chain steps a frame, more than {MAX_TICKS}")
    return r


@dataclass(frozen=True)
class CadenceModel:
    """Parameters of the cadence-aware chain.

    Parameters
    ----------
    cadences_hz : (K,) increasing bin centres, gait cycles per second.
    substeps : (K,) int ≥ 1 — sub-steps D_k of a pose at bin k.
    advance : (K,) per-frame probability q_k ∈ (0, 1] of leaving a sub-step.
    p_change : P(cadence bin ±1) at a pose advance (split in halves).
    p_turn_minus, p_turn_plus : P(view ⊟1 / ⊞1) given the pose advances.
    prior : (K,) cadence prior π (bin distribution of the first frame),
        uniform when None.
    fps : the frame rate the durations were built for (informational).
    ticks_per_frame : int r ≥ 1 — steps of the sub-step chain per video frame
        (module docstring, "Low frame rates"): durations, ``substeps`` and
        ``advance`` are in ticks of 1 / (r · fps) s, and one frame's
        transition is the chain's r-step one.

    Use :meth:`from_gait` to build one from a frame rate and a cadence range.
    """

    cadences_hz: tuple
    substeps: tuple
    advance: tuple
    p_change: float = 0.1
    p_turn_minus: float = DEFAULT_P_TURN
    p_turn_plus: float = DEFAULT_P_TURN
    prior: tuple | None = None
    fps: float = DEFAULT_FPS
    ticks_per_frame: int = 1

    def __post_init__(self):
        c = np.asarray(self.cadences_hz, float).ravel()
        d = np.asarray(self.substeps).ravel()
        q = np.asarray(self.advance, float).ravel()
        K = c.size
        if K < 1 or d.size != K or q.size != K:
            raise HmmgaitError(f"cadences_hz, substeps and advance need one entry per bin, got "
                               f"{c.size}, {d.size}, {q.size}")
        if not np.all(np.isfinite(c)) or np.any(c <= 0) or np.any(np.diff(c) <= 0):
            raise HmmgaitError(f"cadences_hz must be positive and increasing, got {c.tolist()}")
        if np.any(d != np.round(d)) or np.any(d < 1):
            raise HmmgaitError(f"substeps must be integers ≥ 1, got {d.tolist()}")
        if not np.all((q > 0) & (q <= 1)):
            raise HmmgaitError(f"advance probabilities must be in (0, 1], got {q.tolist()}")
        for name in ("p_change", "p_turn_minus", "p_turn_plus"):
            v = float(getattr(self, name))
            if not 0.0 <= v <= 1.0:
                raise HmmgaitError(f"{name} must be in [0, 1], got {v}")
            object.__setattr__(self, name, v)
        if self.p_turn_minus + self.p_turn_plus > 1 + 1e-12:
            raise HmmgaitError("p_turn_minus + p_turn_plus must be ≤ 1")
        object.__setattr__(self, "cadences_hz", tuple(float(x) for x in c))
        object.__setattr__(self, "substeps", tuple(int(x) for x in d))
        object.__setattr__(self, "advance", tuple(float(x) for x in q))
        if self.prior is not None:
            p = np.asarray(self.prior, float).ravel()
            if p.size != K or np.any(p < 0) or not np.isfinite(p).all() or p.sum() <= 0:
                raise HmmgaitError(f"prior must be {K} non-negative weights, got {p.tolist()}")
            object.__setattr__(self, "prior", tuple(float(x) for x in p / p.sum()))
        object.__setattr__(self, "fps", _positive(self.fps, "fps"))
        r = self.ticks_per_frame
        if isinstance(r, bool) or not float(r).is_integer() or not 1 <= int(r) <= MAX_TICKS:
            raise HmmgaitError(f"ticks_per_frame must be an integer in 1…{MAX_TICKS}, got {r!r}")
        object.__setattr__(self, "ticks_per_frame", int(r))

    @classmethod
    def from_gait(cls, fps: float = DEFAULT_FPS, cadence_range=(0.75, 1.25), n_bins: int = 5,
                  regularity: float = 0.8, p_change: float = 0.1,
                  p_turn: float = DEFAULT_P_TURN, n_poses: int = 8,
                  max_substeps: int = 12) -> "CadenceModel":
        """Bins evenly spaced over ``cadence_range`` (Hz) at ``fps``.

        ``regularity`` ρ ∈ (0, 1] sets how many sub-steps a pose has:
        D_k = clip(⌈ρ · m_k⌉, 1, ⌊m_k⌋, ``max_substeps``) where m_k is the
        mean pose duration in ticks, so ρ → 0 is the HMM's geometric duration
        and ρ = 1 an (almost) fixed one; q_k = D_k / m_k keeps the mean.  The
        ticks per frame r are :func:`ticks_per_frame` (1 at 20 fps and above
        for the default range, so there a tick is a frame).
        """
        fps = _positive(fps, "fps")
        lo, hi = (_positive(x, "cadence_range") for x in cadence_range)
        n_bins = int(n_bins)
        if n_bins < 1 or hi < lo or (n_bins > 1 and hi == lo):
            raise HmmgaitError(f"need n_bins ≥ 1 and cadence_range lo < hi, got {n_bins}, "
                               f"{cadence_range}")
        rho = float(regularity)
        if not 0 < rho <= 1:
            raise HmmgaitError(f"regularity must be in (0, 1], got {regularity}")
        c = np.linspace(lo, hi, n_bins) if n_bins > 1 else np.array([lo])
        r = ticks_per_frame(fps, float(c.max()), n_poses)
        m = r * fps / (n_poses * c)                   # mean ticks per pose, ≥ 2
        # ceil, not round: a bin whose mean is just above an integer n (3.1
        # frames) then gets n near-deterministic stages rather than n − 1 loose ones
        d = np.clip(np.ceil(rho * m - 1e-9), 1, np.minimum(np.floor(m), max_substeps)).astype(int)
        return cls(tuple(c), tuple(d), tuple(np.minimum(d / m, 1.0)), p_change, p_turn, p_turn,
                   None, fps, r)

    @property
    def n_bins(self) -> int:
        return len(self.cadences_hz)

    @property
    def n_sub(self) -> int:
        """Sub-states per base state, M = Σ_k D_k."""
        return int(sum(self.substeps))

    def prior_array(self) -> np.ndarray:
        K = self.n_bins
        return np.full(K, 1.0 / K) if self.prior is None else np.asarray(self.prior)

    def mean_frames_per_pose(self) -> np.ndarray:
        return np.asarray(self.substeps) / np.asarray(self.advance) / self.ticks_per_frame

    def as_dict(self) -> dict:
        return {"cadences_hz": list(self.cadences_hz), "substeps": list(self.substeps),
                "advance": list(self.advance), "p_change": self.p_change,
                "p_turn_minus": self.p_turn_minus, "p_turn_plus": self.p_turn_plus,
                "prior": list(self.prior_array()), "fps": self.fps,
                "ticks_per_frame": self.ticks_per_frame}


class CadenceGraph(NamedTuple):
    """The expanded chain as a sparse edge list (N = S·M expanded states).

    Expanded state e = base · M + offset[k] + d (base-major, so the base
    state of e is e // M and its emission is tied).  Edges with probability
    0 are left out.  ``in_*`` are the edges sorted by destination with CSR
    pointers ``in_ptr`` (N + 1,); ``out_*`` sorted by source (``out_ptr``).
    An edge is one frame's transition: with ``ticks_per_frame`` r > 1 it is
    the chain's r-step move from ``src`` to ``dst`` (all the r-tick paths
    between them, summed); ``kind_counts[e, κ]`` is the expected number of
    single-tick moves of kind κ (:data:`EDGE_KINDS`) on edge e given that
    the frame took it (one-hot when r = 1: ``kind``), what EM counts.
    ``kind`` is then the most frequent kind (informational).
    """

    n_base: int
    n_sub: int
    bin_of_sub: np.ndarray      # (M,) cadence bin of each sub-state
    src: np.ndarray             # (E,) edge source (expanded)
    dst: np.ndarray             # (E,) edge destination
    log_p: np.ndarray           # (E,) log-probability
    kind: np.ndarray            # (E,) EDGE_KINDS index
    in_order: np.ndarray        # (E,) edge ids sorted by dst
    in_ptr: np.ndarray          # (N + 1,)
    out_order: np.ndarray       # (E,) edge ids sorted by src
    out_ptr: np.ndarray         # (N + 1,)
    kind_counts: np.ndarray | None = None   # (E, 5) expected chain moves of each kind
    ticks_per_frame: int = 1

    @property
    def n_states(self) -> int:
        return self.n_base * self.n_sub

    @property
    def n_edges(self) -> int:
        return int(self.src.size)


def _bin_moves(K: int, k: int, eps: float):
    """[(k', prob, kind)] of the bin after a pose advance from bin k."""
    if K == 1:
        return [(k, 1.0, KEEP_END)]
    end = k == 0 or k == K - 1
    out = [(k, 1.0 - (eps / 2 if end else eps), KEEP_END if end else KEEP_INNER)]
    for kk in (k - 1, k + 1):
        if 0 <= kk < K:
            out.append((kk, eps / 2, CHANGE))
    return out


def build_graph(model: CadenceModel, state_space: StateSpace = DEFAULT_STATE_SPACE
                ) -> CadenceGraph:
    """The expanded edge list of ``model`` on ``state_space``'s graph."""
    S, K = state_space.n_states, model.n_bins
    D = np.asarray(model.substeps)
    q = np.asarray(model.advance)
    off = np.concatenate([[0], np.cumsum(D)[:-1]])
    M = int(D.sum())
    bin_of_sub = np.repeat(np.arange(K), D)
    succ = state_space.successors
    pt = (1.0 - model.p_turn_minus - model.p_turn_plus, model.p_turn_minus, model.p_turn_plus)
    # one base state's edges (relative sub-state ids), then tiled over the S base states
    rel = []                                    # (sub_from, base_col or -1, sub_to, p, kind)
    for k in range(K):
        for d in range(D[k]):
            m = off[k] + d
            if q[k] < 1.0:
                rel.append((m, -1, m, 1.0 - q[k], STAY_SUB))
            if d < D[k] - 1:
                rel.append((m, -1, m + 1, q[k], NEXT_SUB))
                continue
            for col, p_view in zip((ADVANCE, TURN_MINUS, TURN_PLUS), pt):
                for kk, p_bin, kind in _bin_moves(K, k, model.p_change):
                    p = q[k] * p_view * p_bin
                    if p > 0:
                        rel.append((m, col, off[kk], p, kind))
    rel = np.array(rel, dtype=float)
    m_from, col, m_to, p, kind = (rel[:, 0].astype(np.int64), rel[:, 1].astype(np.int64),
                                  rel[:, 2].astype(np.int64), rel[:, 3], rel[:, 4].astype(np.int64))
    base = np.repeat(np.arange(S), m_from.size)
    m_from_t, m_to_t, col_t = (np.tile(m_from, S), np.tile(m_to, S), np.tile(col, S))
    base_to = np.where(col_t < 0, base, succ[base, np.maximum(col_t, 0)])
    src = base * M + m_from_t
    dst = base_to * M + m_to_t
    log_p = np.log(np.tile(p, S))
    kinds = np.tile(kind, S)
    N = S * M
    r = model.ticks_per_frame
    kind_counts = np.eye(len(EDGE_KINDS))[kinds]
    if r > 1:
        src, dst, log_p, kind_counts = _frame_edges(src, dst, np.exp(log_p), kinds, N, r)
        kinds = np.argmax(kind_counts, axis=1)
    in_order = np.argsort(dst, kind="stable")
    out_order = np.argsort(src, kind="stable")
    in_ptr = np.concatenate([[0], np.cumsum(np.bincount(dst, minlength=N))])
    out_ptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=N))])
    if np.any(np.diff(in_ptr) == 0):
        raise HmmgaitError("the cadence graph has an expanded state no edge enters")
    return CadenceGraph(S, M, bin_of_sub, src.astype(np.int64), dst.astype(np.int64), log_p,
                        kinds.astype(np.int64), in_order.astype(np.int64),
                        in_ptr.astype(np.int64), out_order.astype(np.int64),
                        out_ptr.astype(np.int64), kind_counts, r)


def _frame_edges(src, dst, p, kinds, N, r):
    """One frame of r chain ticks: the edge list of A^r (A the one-tick chain,
    sparse), and per edge the expected count of each kind of tick move given
    the frame went src → dst: Σ_s (A^s A_κ A^(r−1−s))[i, j] / A^r[i, j]
    (A_κ: A's moves of kind κ).  Sparse products: the frame's edges are the
    r-step reachable pairs, all along the mask (a tick never leaves it)."""
    import scipy.sparse as sp

    A = sp.csr_matrix((p, (src, dst)), shape=(N, N))
    powers = [sp.identity(N, format="csr"), A]
    for _ in range(r - 1):
        powers.append(powers[-1] @ A)
    P = powers[r].tocoo()
    keep = P.data > 0
    i, j, prob = P.row[keep].astype(np.int64), P.col[keep].astype(np.int64), P.data[keep]
    order = np.lexsort((j, i))                       # by source, then destination
    i, j, prob = i[order], j[order], prob[order]
    key = i * N + j
    counts = np.zeros((i.size, len(EDGE_KINDS)))
    for k in range(len(EDGE_KINDS)):
        sel = kinds == k
        if not sel.any():
            continue
        Ak = sp.csr_matrix((p[sel], (src[sel], dst[sel])), shape=(N, N))
        Ck = sum(powers[s] @ Ak @ powers[r - 1 - s] for s in range(r)).tocoo()
        ck_key = Ck.row.astype(np.int64) * N + Ck.col
        pos = np.minimum(np.searchsorted(key, ck_key), key.size - 1)
        ok = key[pos] == ck_key                      # Ck's pattern is within A^r's
        np.add.at(counts[:, k], pos[ok], Ck.data[ok])
    return i, j, np.log(prob), counts / prob[:, None]


def _sub_log_weights(model: CadenceModel) -> np.ndarray:
    """(M,) log P(sub-state) at the start: π_k spread evenly over bin k's sub-steps."""
    D = np.asarray(model.substeps)
    with np.errstate(divide="ignore"):
        return np.repeat(np.log(model.prior_array()) - np.log(D), D)


def expanded_init(model: CadenceModel, graph: CadenceGraph, log_base_init=None,
                  init_state=None) -> np.ndarray:
    """(N,) log P(expanded state of frame 1).

    ``log_base_init`` (S,) over the base states (uniform when None) times the
    cadence prior, spread over sub-steps; or, with ``init_state`` (the base
    state *before* frame 1, as ``dcs``; a sequence of states: equally likely),
    that state's sub-states weighted so, moved one step along the chain.
    """
    S, M = graph.n_base, graph.n_sub
    sub = _sub_log_weights(model)
    if init_state is None:
        lb = (np.full(S, -np.log(S)) if log_base_init is None
              else np.asarray(log_base_init, float))
        if lb.shape != (S,):
            raise HmmgaitError(f"log_base_init must have shape ({S},), got {lb.shape}")
        return (lb[:, None] + sub[None, :]).ravel()
    x = np.full(S * M, -np.inf)
    starts = np.atleast_1d(np.asarray(init_state, np.int64))
    for s0 in starts:
        x[int(s0) * M:(int(s0) + 1) * M] = sub - np.log(starts.size)
    out = np.full(S * M, -np.inf)
    ok = np.isfinite(x[graph.src])
    np.logaddexp.at(out, graph.dst[ok], x[graph.src[ok]] + graph.log_p[ok])
    return out


# ------------------------------------------------------------ inference
class CadencePosterior(NamedTuple):
    """Smoothed (or fixed-lag) posteriors.

    marginals : (T, S) — P(base state at frame t | y).
    cadence : (T, K) — P(cadence bin at frame t | y).
    log_likelihood : float — log P(y) (None for fixed-lag).
    edge_counts : (E,) — Σ_t P(edge e taken between t and t+1 | y) (smoothers).
    first : (N,) — P(expanded state at frame 1 | y) (smoothers).
    """

    marginals: np.ndarray
    cadence: np.ndarray
    log_likelihood: float | None
    edge_counts: np.ndarray | None = None
    first: np.ndarray | None = None


class CadencePath(NamedTuple):
    """Viterbi: base states (T,), cadence bins (T,), expanded states (T,), log P(path, y)."""

    states: np.ndarray
    cadence_bins: np.ndarray
    expanded: np.ndarray
    log_prob: float


def _check(graph, log_emit, observed, log_init):
    emit = np.asarray(log_emit, float)
    if emit.ndim != 2 or emit.shape[1] != graph.n_base:
        raise HmmgaitError(f"log_emit must have shape (n_frames, {graph.n_base}), got "
                           f"{emit.shape}")
    T = emit.shape[0]
    if T == 0:
        raise HmmgaitError("log_emit has no frames: nothing to decode")
    obs = np.ones(T, bool) if observed is None else np.asarray(observed, bool)
    if obs.shape != (T,):
        raise HmmgaitError(f"observed must have shape ({T},), got {obs.shape}")
    emit = np.where(obs[:, None], emit, 0.0)
    if np.isnan(emit).any():
        t = int(np.flatnonzero(np.isnan(emit).any(1))[0])
        raise HmmgaitError(f"log_emit is NaN at observed frame {t + 1}: mark it missing")
    li = np.asarray(log_init, float)
    if li.shape != (graph.n_states,) or np.isnan(li).any() or not np.isfinite(li).any():
        raise HmmgaitError(f"log_init must be ({graph.n_states},) log-probabilities with a "
                           "finite entry")
    return np.ascontiguousarray(emit), obs, np.ascontiguousarray(li)


_FLOOR = np.finfo(float).min


def _group_lse(v, ptr):
    """logsumexp of consecutive groups of ``v`` (group g = v[ptr[g]:ptr[g+1]], none empty)."""
    m = np.maximum(np.maximum.reduceat(v, ptr[:-1]), _FLOOR)
    return m + np.log(np.add.reduceat(np.exp(v - np.repeat(m, np.diff(ptr))), ptr[:-1]))


def _lse(v):
    m = max(float(v.max()), _FLOOR)
    return m + np.log(np.exp(v - m).sum())


def _forward_np(graph, emit, li):
    T = emit.shape[0]
    M = graph.n_sub
    ins = graph.in_order
    src_in, lp_in = graph.src[ins], graph.log_p[ins]
    la = np.empty((T, graph.n_states))
    ll = 0.0
    with np.errstate(divide="ignore", invalid="ignore", under="ignore"):
        v = li + np.repeat(emit[0], M)
        for t in range(T):
            if t:
                v = _group_lse(a[src_in] + lp_in, graph.in_ptr) + np.repeat(emit[t], M)
            c = _lse(v)
            if not np.isfinite(c):
                raise HmmgaitError("the observations have probability zero under the cadence "
                                   "model")
            a = v - c
            la[t] = a
            ll += c
    return la, ll


def _backward_np(graph, emit):
    T = emit.shape[0]
    M = graph.n_sub
    outs = graph.out_order
    dst_out, lp_out = graph.dst[outs], graph.log_p[outs]
    N = graph.n_states
    lb = np.empty((T, N))
    b = np.zeros(N)
    lb[T - 1] = b
    with np.errstate(divide="ignore", invalid="ignore", under="ignore"):
        for t in range(T - 1, 0, -1):
            w = np.repeat(emit[t], M) + b
            v = _group_lse(w[dst_out] + lp_out, graph.out_ptr)
            b = v - _lse(v)
            lb[t - 1] = b
    return lb


def _reduce(graph, gamma):
    """(T, N) expanded posteriors → (T, S) base and (T, K) cadence marginals."""
    from hmmgait.graph import _cadence_loops as L
    T = gamma.shape[0]
    K = int(graph.bin_of_sub.max()) + 1
    base, cad = np.empty((T, graph.n_base)), np.empty((T, K))
    L.reduce_loop(np.ascontiguousarray(gamma), graph.n_sub,
                  np.ascontiguousarray(graph.bin_of_sub, dtype=np.int64), K, base, cad)
    return base, cad


def forward(graph, log_emit, observed, log_init, backend="numba"):
    """Filtered posteriors: ``(marginals (T, S), cadence (T, K), log_likelihood)``."""
    emit, obs, li = _check(graph, log_emit, observed, log_init)
    if backend == "numba":
        from hmmgait.graph import _cadence_loops as L
        res = L.forward(graph, emit, li)
        if res is not None:
            alpha, ll = res
            b, c = _reduce(graph, alpha)
            return b, c, ll
    la, ll = _forward_np(graph, emit, li)
    b, c = _reduce(graph, np.exp(la))
    return b, c, ll


def smooth(graph, log_emit, observed, log_init, backend="numba", edge_counts: bool = True
           ) -> CadencePosterior:
    """Forward–backward: marginals over base states and cadence bins, the
    log-likelihood, and (``edge_counts``) the expected edge counts for EM
    (None otherwise: decoding skips that pass)."""
    emit, obs, li = _check(graph, log_emit, observed, log_init)
    _backend(backend)
    if backend == "numba":
        from hmmgait.graph import _cadence_loops as L
        res = L.smooth(graph, emit, li, edge_counts)
        if res is not None:
            gamma, counts, ll = res
            b, c = _reduce(graph, gamma)
            return CadencePosterior(b, c, ll, counts if edge_counts else None, gamma[0].copy())
    la, ll = _forward_np(graph, emit, li)
    lb = _backward_np(graph, emit)
    g = la + lb
    g -= np.max(g, 1, keepdims=True)
    gamma = np.exp(g)
    gamma /= gamma.sum(1, keepdims=True)
    # ξ_t(e) ∝ α_t(src) p_e e_{t+1}(dst) β_{t+1}(dst), normalised per step
    T = emit.shape[0]
    M = graph.n_sub
    counts = np.zeros(graph.n_edges) if edge_counts else None
    base_dst = graph.dst // M
    for t in range(T - 1 if edge_counts else 0):
        x = la[t, graph.src] + graph.log_p + emit[t + 1, base_dst] + lb[t + 1, graph.dst]
        counts += np.exp(x - _lse(x))
    b, c = _reduce(graph, gamma)
    return CadencePosterior(b, c, ll, counts, gamma[0].copy())


def viterbi(graph, log_emit, observed, log_init, backend="numba") -> CadencePath:
    """MAP path over the expanded chain (ties to the first edge in destination order)."""
    emit, obs, li = _check(graph, log_emit, observed, log_init)
    _backend(backend)
    T, M = emit.shape[0], graph.n_sub
    if backend == "numba":
        from hmmgait.graph import _cadence_loops as L
        path, lp = L.viterbi(graph, emit, li)
    else:
        ins = graph.in_order
        src_in, lp_in, ptr = graph.src[ins], graph.log_p[ins], graph.in_ptr
        starts = ptr[:-1]
        back = np.empty((T, graph.n_states), np.int64)
        d = li + np.repeat(emit[0], M)
        seg = np.repeat(np.arange(graph.n_states), np.diff(ptr))
        for t in range(1, T):
            v = d[src_in] + lp_in
            best = np.maximum.reduceat(v, starts)
            # first edge (in destination order) attaining the group's max
            hit = np.flatnonzero(v == best[seg])
            first = hit[np.unique(seg[hit], return_index=True)[1]]
            back[t] = src_in[first]
            d = best + np.repeat(emit[t], M)
        path = np.empty(T, np.int64)
        path[-1] = int(np.argmax(d))
        lp = float(d[path[-1]])
        for t in range(T - 1, 0, -1):
            path[t - 1] = back[t, path[t]]
    if not np.isfinite(lp):
        raise HmmgaitError("no path has non-zero probability under the cadence model")
    return CadencePath(path // M, graph.bin_of_sub[path % M], path, float(lp))


def fixed_lag(graph, log_emit, observed, log_init, lag: int = 20, backend="numba"
              ) -> CadencePosterior:
    """Row t is P(· | y_0…y_{min(t+lag, T−1)}): an online decoder ``lag`` frames late
    (lag = 0: the filter; lag ≥ T − 1: the smoother).  O(T · lag · edges)."""
    lag = int(lag)
    if lag < 0:
        raise HmmgaitError(f"lag must be ≥ 0 frames, got {lag}")
    emit, obs, li = _check(graph, log_emit, observed, log_init)
    _backend(backend)
    T, M = emit.shape[0], graph.n_sub
    if backend == "numba":
        from hmmgait.graph import _cadence_loops as L
        gamma = L.fixed_lag(graph, emit, li, lag)
        if gamma is not None:
            b, c = _reduce(graph, gamma)
            return CadencePosterior(b, c, None)
    la, _ = _forward_np(graph, emit, li)
    outs = graph.out_order
    dst_out, lp_out = graph.dst[outs], graph.log_p[outs]
    out = np.empty_like(la)
    with np.errstate(divide="ignore", invalid="ignore", under="ignore"):
        for t in range(T):
            b = np.zeros(graph.n_states)
            for u in range(min(t + lag, T - 1), t, -1):    # β over the window only
                w = np.repeat(emit[u], M) + b
                v = _group_lse(w[dst_out] + lp_out, graph.out_ptr)
                b = v - _lse(v)
            g = la[t] + b
            out[t] = np.exp(g - _lse(g))
    b, c = _reduce(graph, out)
    return CadencePosterior(b, c, None)


def _backend(backend):
    if backend not in ("numba", "numpy"):
        raise HmmgaitError(f"backend must be 'numba' or 'numpy', got {backend!r}")


# ------------------------------------------------------------------ EM
def _m_step_change(n_change, n_inner, n_end, p_min=1e-4, p_max=0.9):
    """argmax_ε n_change·log(ε/2) + n_inner·log(1−ε) + n_end·log(1−ε/2) (concave)."""
    if n_change <= 0:
        return p_min
    from scipy.optimize import brentq

    def grad(e):
        return n_change / e - n_inner / (1 - e) - n_end / (2 - e)

    if grad(p_max) >= 0:
        return p_max
    if grad(p_min) <= 0:
        return p_min
    return float(brentq(grad, p_min, p_max, xtol=1e-12))


def fit_em(model: CadenceModel, state_space: StateSpace, log_emits, observed=None,
           log_base_init=None, init_state=None, n_iter: int = 5, tol: float = 1e-8,
           backend="numba", prior_floor: float = 1e-3):
    """Re-estimate the cadence prior π and ``p_change`` from unlabelled video.

    Expected-count updates (Baum–Welch on these two parameters; emissions,
    durations and turns fixed): π_k ∝ Σ_videos P(bin k at frame 1 | y)
    (floored at ``prior_floor`` so no bin is ruled out for good), and
    ``p_change`` maximising the expected complete-data log-likelihood of
    the bin moves at pose advances.  Without ``init_state`` every step is an
    exact M-step, so the likelihood never decreases (tested); with it, π is
    updated from frame 1's posterior (an approximation: π then weights the
    state before frame 1).

    Returns ``(model, log_likelihoods)`` — one log-likelihood per iteration,
    computed before that iteration's update.
    """
    if isinstance(log_emits, np.ndarray) and log_emits.ndim == 2:
        log_emits = [log_emits]
        observed = None if observed is None else [observed]
    if observed is None:
        observed = [None] * len(log_emits)
    history = []
    for it in range(int(n_iter)):
        graph = build_graph(model, state_space)
        li = expanded_init(model, graph, log_base_init, init_state)
        counts = np.zeros(len(EDGE_KINDS))
        first_bins = np.zeros(model.n_bins)
        ll = 0.0
        for e, o in zip(log_emits, observed):
            post = smooth(graph, e, o, li, backend)
            ll += post.log_likelihood
            counts += post.edge_counts @ graph.kind_counts     # tick moves of each kind
            first_bins += post.cadence[0]
        history.append(float(ll))
        if len(history) > 1 and history[-1] - history[-2] < tol:
            break
        pi = np.maximum(first_bins / first_bins.sum(), prior_floor)
        eps = _m_step_change(counts[CHANGE], counts[KEEP_INNER], counts[KEEP_END])
        model = replace(model, prior=tuple(pi / pi.sum()), p_change=eps)
    return model, history


# ------------------------------------------------------------- cadence
def cadence_quantiles(weights, cadences_hz, qs=(0.05, 0.5, 0.95)) -> np.ndarray:
    """Quantiles (…, len(qs)) of a distribution over cadence bins.

    The bins' mass is spread uniformly over each bin's width (edges halfway
    between centres, the end bins as wide as their neighbour), so the
    interval is not stuck on bin centres.
    """
    w = np.asarray(weights, float)
    c = np.asarray(cadences_hz, float)
    if c.size == 1:
        return np.broadcast_to(c[0], w.shape[:-1] + (len(qs),)).copy()
    mid = (c[1:] + c[:-1]) / 2
    edges = np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])
    w = w / w.sum(-1, keepdims=True)
    cdf = np.concatenate([np.zeros(w.shape[:-1] + (1,)), np.cumsum(w, -1)], -1)
    flat = cdf.reshape(-1, cdf.shape[-1])
    out = np.empty((flat.shape[0], len(qs)))
    for j, q in enumerate(qs):
        # the bin the quantile falls in, then linear within it (uniform mass)
        k = np.clip((flat < q).sum(1) - 1, 0, c.size - 1)
        lo, hi = flat[np.arange(flat.shape[0]), k], flat[np.arange(flat.shape[0]), k + 1]
        frac = np.where(hi > lo, (q - lo) / np.where(hi > lo, hi - lo, 1.0), 0.5)
        out[:, j] = edges[k] + np.clip(frac, 0.0, 1.0) * (edges[k + 1] - edges[k])
    return out.reshape(w.shape[:-1] + (len(qs),))
