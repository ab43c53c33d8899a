"""``pf``: a discrete particle filter over the states of the paper's graph.

The model is the one the exact kernels solve, written as target transition
weights over each state's 4 successors (paper order)::

    log W_t(i, k) = log A(i, k) + log e_t(successors[i, k])      (C64 evidence)
    log W_t(i, k) = log P(successor k | i, x_t)  [+ log A(i, k)]  (C4 evidence)
    log W_t(i, k) = log A(i, k)                                   (missing frame)

with A the graph's transition table (the HMM's tied ``GraphTransitions``
unless given, so ``pf`` and ``hmm-filter`` share one model: the weights are
built by :meth:`hmmgait.graph.model.GaitModel.particle_targets`) and e_t the
emission (calibrated C64 posterior over the class prior).  ``init_state``
is the state before frame 1, as for every decoder.  The exact filter is α_t(j) ∝ Σ_{i,k: succ[i,k]=j} α_{t−1}(i) W_t(i,k);
the particle filter estimates it with N particles and converges to it as N
grows (tested against an independent dense filter).

Proposals:

* ``"optimal"`` (default) — draw successor k ∝ W_t(i, k) and weight by
  Σ_k W_t(i, k): the fully adapted filter; with only 4 successors it costs
  next to nothing and has the smallest weight variance;
* ``"bootstrap"`` — draw k from A, weight by W_t(i, k) / A(i, k).

Resampling runs on a seeded numpy Generator (systematic by default; ``"residual"`` is a
corrected local version, see :func:`hmmgait.decode.particle.residual_resample`)
whenever the effective sample size falls below ``ess_threshold · N``.  The
online path never leaves the graph (:func:`online_graph_path`); the
smoother's is the on-graph path of largest smoothed marginals
(:func:`graph_map_path`).  ``smooth=True`` runs
forward-filtering backward-sampling: because particles in the same state are
interchangeable, backward sampling through the particle cloud equals
backward sampling through its per-state weights, so each of the M
trajectories costs O(4) per frame instead of O(N).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hmmgait.decode.particle._common import (check_fraction, check_init_state,
                                             check_positive_int, check_resampler,
                                             check_scores, check_transition_log_probs,
                                             effective_sample_size, log_normalise,
                                             resample_indices)
from hmmgait.decode.base import (TransitionFields, choice, evidence_needs, flag, fraction,
                                 non_negative_int, optional, positive_int)
from hmmgait.decode.result import Decoding
from hmmgait.decode.scores import CostMeter
from hmmgait.graph.kernels import viterbi
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace

__all__ = ["ParticleFilterResult", "particle_filter", "backward_sample", "graph_map_path",
           "graph_distance", "online_graph_path", "ParticleFilter"]


class ParticleFilterResult(NamedTuple):
    """Output of :func:`particle_filter`.

    marginals : (T, S) float — particle estimate of P(s_t | y_0…t)
        (weights before resampling).
    log_likelihood : float — particle estimate of log p(y_0…T−1) (unbiased
        in probability, not in log).
    ess : (T,) float — effective sample size at each frame (before resampling).
    resampled : (T,) bool — frames after which the particles were resampled.
    """

    marginals: np.ndarray
    log_likelihood: float
    ess: np.ndarray
    resampled: np.ndarray


def _sample_rows(log_p: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column index per row of (M, K) unnormalised log-weights, by inversion,
    and each row's log total.

    One scalar shift for the whole matrix (not per row: numpy's row-wise
    reductions over K = 4 dominate the filter's time otherwise); a row that
    underflows lies more than e^745 below the best row, so its total is −inf
    and its particle's weight is zero to double precision anyway.  Counting
    cumulative entries ≤ u·total skips zero-probability columns (their
    cumulative value repeats the previous one).
    """
    m = np.max(log_p)
    m = m if np.isfinite(m) else 0.0
    p = np.exp(log_p - m)
    K = p.shape[1]
    cum = [p[:, 0]]
    for j in range(1, K):
        cum.append(cum[-1] + p[:, j])
    total = cum[-1]
    target = u * total
    k = np.zeros(u.shape[0], dtype=np.int64)
    for j in range(K - 1):
        k += cum[j] <= target
    with np.errstate(divide="ignore"):
        return k, m + np.log(total)


def _sample_categorical(p: np.ndarray, size: int, rng: np.random.Generator) -> np.ndarray:
    c = np.cumsum(p)
    return np.minimum(np.searchsorted(c, rng.random(size) * c[-1], side="right"), p.size - 1)


def particle_filter(successors, log_trans, log_init, *, n_particles: int = 1000,
                    seed: int = 0, proposal: str = "optimal", log_proposal=None,
                    log_proposal_init=None, resampler: str = "systematic",
                    ess_threshold: float = 0.5) -> ParticleFilterResult:
    """Discrete particle filter over a sparse successor table (pure function).

    Parameters
    ----------
    successors : (S, K) int
        ``successors[i, k]`` is successor k of state i.
    log_trans : (T, S, K) float
        Target log-weights ``log W_t(i, k)`` of the move i → successors[i, k]
        into frame t, evidence of frame t included (row 0 is not read).
        ``-inf`` forbids a move.
    log_init : (S,) float
        Target log-weights of frame 0 (prior plus frame 0's evidence).
    n_particles : int
    seed : int
        Seeds the proposal draws and the resampler.
    proposal : {"optimal", "bootstrap"}
    log_proposal : (S, K) float, bootstrap only
        Normalised proposal (the graph prior A); must cover every move the
        target allows.
    log_proposal_init : (S,) float, bootstrap only
        Normalised proposal of frame 0 (the prior π).
    resampler : {"systematic", "stratified", "residual", "multinomial"}
        resampling scheme (:data:`~hmmgait.decode.particle._common.RESAMPLERS`).
    ess_threshold : float in [0, 1]
        Resample when ESS < ess_threshold · n_particles (1: every frame,
        0: never).

    Returns
    -------
    ParticleFilterResult
    """
    succ = np.asarray(successors, dtype=np.int64)
    W = np.asarray(log_trans, dtype=float)
    S, K = succ.shape
    if W.ndim != 3 or W.shape[1:] != (S, K):
        raise HmmgaitError(f"log_trans must have shape (T, {S}, {K}), got {W.shape}")
    T = W.shape[0]
    log_init = np.asarray(log_init, dtype=float)
    if log_init.shape != (S,):
        raise HmmgaitError(f"log_init must have shape ({S},), got {log_init.shape}")
    if np.isnan(W[1:]).any() or np.isnan(log_init).any():
        raise HmmgaitError("log_trans / log_init contain NaN (missing frames must be given "
                           "as prior-only rows)")
    N = check_positive_int(n_particles, "n_particles")
    ess_threshold = check_fraction(ess_threshold, "ess_threshold")
    resample_fn = check_resampler(resampler)
    if proposal not in ("optimal", "bootstrap"):
        raise HmmgaitError(f"proposal must be 'optimal' or 'bootstrap', got {proposal!r}")
    if proposal == "bootstrap":
        if log_proposal is None or log_proposal_init is None:
            raise HmmgaitError("the bootstrap proposal needs log_proposal and log_proposal_init")
        log_prop = np.asarray(log_proposal, dtype=float)
        log_prop0 = np.asarray(log_proposal_init, dtype=float)
        if log_prop.shape != (S, K) or log_prop0.shape != (S,):
            raise HmmgaitError(f"log_proposal must be ({S}, {K}) and log_proposal_init ({S},)")
        if (np.isfinite(W[1:]) & ~np.isfinite(log_prop)[None]).any() or \
                (np.isfinite(log_init) & ~np.isfinite(log_prop0)).any():
            raise HmmgaitError("the bootstrap proposal gives zero probability to a move the "
                               "model allows: use proposal='optimal'")

    rng = np.random.default_rng(seed)
    rows = np.arange(N)
    marginals = np.zeros((T, S))
    ess = np.zeros(T)
    resampled = np.zeros(T, dtype=bool)
    log_lik = 0.0
    # resampling draws from its own stream, derived from the seed
    resample_rng = np.random.default_rng(int(rng.integers(2 ** 32)))
    for t in range(T):
        if t == 0:
            if proposal == "optimal":
                _, lse = log_normalise(log_init)
                x = _sample_categorical(np.exp(log_init - np.max(log_init)), N, rng)
                log_w = np.full(N, -np.log(N))
                incr = None
            else:
                x = _sample_categorical(np.exp(log_prop0 - np.max(log_prop0)), N, rng)
                incr = log_init[x] - log_prop0[x]
                log_w = np.full(N, -np.log(N))
        else:
            w_rows = W[t][x]                                           # (N, K)
            if proposal == "optimal":
                k, incr = _sample_rows(w_rows, rng.random(N))
            else:
                p_rows = log_prop[x]
                k, _ = _sample_rows(p_rows, rng.random(N))
                incr = w_rows[rows, k] - p_rows[rows, k]
            x = succ[x, k]
        if incr is not None:
            log_w, lse = log_normalise(log_w + incr)
        if not np.isfinite(lse):
            raise HmmgaitError(f"frame {t + 1}: every particle has zero weight (the "
                               f"evidence rules out every state the graph allows)")
        log_lik += lse
        w = np.exp(log_w)
        marginals[t] = np.bincount(x, weights=w, minlength=S)
        ess[t] = effective_sample_size(w)
        if ess[t] < ess_threshold * N and t < T - 1:
            x = x[resample_indices(resample_fn, w / w.sum(), resample_rng)]
            log_w = np.full(N, -np.log(N))
            resampled[t] = True
    return ParticleFilterResult(marginals, float(log_lik), ess, resampled)


def backward_sample(successors, log_trans, marginals, *, n_trajectories: int = 1000,
                    seed: int = 0) -> np.ndarray:
    """Forward-filtering backward-sampling through a particle filter's output.

    Parameters
    ----------
    successors : (S, K) int — each column a permutation of the states (the
        paper's graph: each state has exactly one predecessor per column).
    log_trans : (T, S, K) float — as for :func:`particle_filter`.
    marginals : (T, S) float — the filter's per-state particle weights.
    n_trajectories : int
    seed : int

    Returns
    -------
    (M, T) int64 state trajectories, each a path on the graph, drawn from the
    particle approximation of P(s_0…T−1 | y_0…T−1).
    """
    succ = np.asarray(successors, dtype=np.int64)
    S, K = succ.shape
    pred = np.empty_like(succ)
    for k in range(K):
        if np.unique(succ[:, k]).size != S:
            raise HmmgaitError(f"successors column {k} is not a permutation of the states")
        pred[succ[:, k], k] = np.arange(S)
    W = np.asarray(log_trans, dtype=float)
    m = np.asarray(marginals, dtype=float)
    T = m.shape[0]
    M = check_positive_int(n_trajectories, "n_trajectories")
    rng = np.random.default_rng(seed)
    out = np.empty((M, T), dtype=np.int64)
    out[:, -1] = _sample_categorical(m[-1], M, rng)
    cols = np.arange(K)[None, :]
    with np.errstate(divide="ignore"):
        log_m = np.log(m)
    for t in range(T - 2, -1, -1):
        cand = pred[out[:, t + 1]]                                       # (M, K)
        lp = log_m[t][cand] + W[t + 1][cand, cols]
        out[:, t] = cand[np.arange(M), _sample_rows(lp, rng.random(M))[0]]
    return out


def graph_map_path(log_score, successors) -> np.ndarray:
    """(T,) path on the graph maximising Σ_t log_score[t, s_t]: the one Viterbi
    (:func:`hmmgait.graph.kernels.viterbi`) with every allowed move equally
    likely, so ties go as there (to the lowest-numbered predecessor, the
    last frame to the lowest state).

    Used to turn per-frame smoothed marginals into one on-graph path.

    Raises
    ------
    HmmgaitError when every path on the graph has a −inf score (zero mass
    somewhere on each); the particle smoother's marginals never do: each
    backward trajectory is such a path.
    """
    succ = np.asarray(successors, dtype=np.int64)
    sc = np.asarray(log_score, dtype=float)
    try:
        return viterbi(succ, np.zeros(succ.shape), sc,
                       log_init=np.zeros(succ.shape[0])).path
    except HmmgaitError as exc:
        raise HmmgaitError(f"graph_map_path: every path on the graph has a −inf score "
                           f"({exc})") from None


def graph_distance(state_space: StateSpace) -> np.ndarray:
    """(S, S) int: max(circular pose distance, view distance) between states —
    how many frames apart two states are for a path that moves one pose and
    one view per frame at most (and lets the cloud come to it when it is
    ahead)."""
    s = np.arange(state_space.n_states)
    dp = state_space.pose_distance(state_space.pose(s)[:, None], state_space.pose(s)[None, :])
    dv = state_space.view_distance(state_space.view(s)[:, None], state_space.view(s)[None, :])
    return np.maximum(dp, dv)


def online_graph_path(marginals, state_space: StateSpace, decay: float = 2.0) -> np.ndarray:
    """(T,) online path that never leaves the graph.

    Frame 1 takes the state of largest particle mass; frame t the successor
    j of the previous choice with the largest *nearby* mass
    Σ_s m_t(s)·exp(−decay·d(j, s)) (d: :func:`graph_distance`).  When the
    cloud holds mass on a successor that term dominates (exp(−2) per step of
    distance); when the path has fallen off the cloud — a wrong start, a
    branch the evidence later rules out — the nearby mass still points the
    way back, and since the path can move one pose per frame while a gait
    moves about a quarter of one, it catches up within a few frames.
    (Choosing by mass on the successors alone leaves a path that has lost
    the cloud with nothing to steer by: measured on the synthetic figure-8,
    72 % pose error against 28 % for the per-frame arg-max.)
    """
    m = np.asarray(marginals, dtype=float)
    succ = state_space.successors
    kernel = np.exp(-float(decay) * graph_distance(state_space))             # (S, S)
    T = m.shape[0]
    path = np.empty(T, dtype=np.int64)
    path[0] = int(np.argmax(m[0]))
    for t in range(1, T):
        cand = succ[path[t - 1]]
        path[t] = cand[int(np.argmax(kernel[cand] @ m[t]))]
    return path


@dataclass(frozen=True)
class ParticleFilter(TransitionFields):
    """Discrete particle filter (online) or FFBS particle smoother (``smooth=True``),
    registry name ``pf``.

    ``decode(scores, init_state=None)``: ``init_state`` is the 0-based state
    *before* frame 1 (as ``dcs``); None: uniform start (then frame 1's C64
    evidence, if any).

    Parameters
    ----------
    seed : int — same seed, same output.
    n_particles : int
    proposal : {"optimal", "bootstrap"}
    resampler : {"systematic", "stratified", "residual", "multinomial"}
    ess_threshold : float — resample when ESS < ess_threshold · n_particles.
    smooth : bool — forward-filtering backward-sampling (offline).
    n_trajectories : int or None — backward trajectories (default n_particles).
    evidence : {"auto", "c64", "c4"} — "auto": C64 emissions when the scores
        have a C64, else the C4 of each particle's previous state.
    transitions, p_stay, p_turn_minus, p_turn_plus, fps, cadence_hz : the
        graph prior A (:class:`~hmmgait.decode.base.TransitionFields`, shared
        with ``hmm-*``).  Leak (off-graph moves) is not supported: the
        filters stay on the graph.
    transition_log_probs : (S, 4) array or None — A as a log table instead.
    conditional_prior : bool — C4 evidence only: multiply A into the C4
        probabilities (DESIGN.md warns this can swamp weak evidence).
    path : {"graph", "marginal"}
        "graph": a path that never leaves the graph (filter:
        :func:`online_graph_path`, which steers towards the particle mass;
        smoother: :func:`graph_map_path` on the smoothed marginals);
        "marginal": per-frame arg-max (may leave the graph).

    ``decode`` returns a Decoding with ``marginals`` (filtered or smoothed),
    ``confidence`` = the particle weight mass of the chosen state,
    ``log_prob`` = the particle estimate of the log-likelihood.
    """

    seed: int = 0
    n_particles: int = 1000
    proposal: str = "optimal"
    resampler: str = "systematic"
    ess_threshold: float = 0.5
    smooth: bool = False
    n_trajectories: int | None = None
    evidence: str = "auto"
    transition_log_probs: object = None
    conditional_prior: bool = False
    path: str = "graph"

    name = "pf"
    #: the scores it may ask for, by its ``evidence`` choice
    needs = property(evidence_needs)

    def __post_init__(self):
        super().__post_init__()
        self._set("seed", non_negative_int(self.seed, "seed"))
        self._set("n_particles", positive_int(self.n_particles, "n_particles"))
        choice(self.proposal, "proposal", ("optimal", "bootstrap"))
        check_resampler(self.resampler)
        self._set("ess_threshold", fraction(self.ess_threshold, "ess_threshold"))
        self._set("smooth", flag(self.smooth, "smooth"))
        self._set("n_trajectories", optional(positive_int, self.n_trajectories,
                                             "n_trajectories"))
        choice(self.evidence, "evidence", ("auto", "c64", "c4"))
        self._set("conditional_prior", flag(self.conditional_prior, "conditional_prior"))
        choice(self.path, "path", ("graph", "marginal"))
        if self.transition_log_probs is not None and self.transitions is not None:
            raise HmmgaitError("give transitions or transition_log_probs, not both")
        if self.transition_log_probs is None and self.prior().leak:
            raise HmmgaitError("the particle filters stay on the graph: leak must be 0")

    def decode(self, scores, *, init_state=None) -> Decoding:
        state_space = check_scores(scores)
        init_state = check_init_state(init_state, state_space)
        scores = CostMeter(scores)
        table = (None if self.transition_log_probs is None else
                 check_transition_log_probs(self.transition_log_probs, state_space))
        W, log_init, log_A, log_pi, used = self.model(state_space=state_space).particle_targets(
            scores, init_state, self.evidence, self.conditional_prior, log_table=table)
        t0 = time.perf_counter()
        res = particle_filter(state_space.successors, W, log_init,
                              n_particles=self.n_particles, seed=self.seed,
                              proposal=self.proposal, log_proposal=log_A,
                              log_proposal_init=log_pi, resampler=self.resampler,
                              ess_threshold=self.ess_threshold)
        marg = res.marginals
        if self.smooth:
            M = self.n_particles if self.n_trajectories is None else self.n_trajectories
            traj = backward_sample(state_space.successors, W, res.marginals, n_trajectories=M,
                                   seed=self.seed + 1)
            T, S = marg.shape
            flat = (np.arange(T)[None, :] * S + traj).ravel()
            marg = np.bincount(flat, minlength=T * S).reshape(T, S) / traj.shape[0]
        if self.path == "marginal":
            states = np.argmax(marg, axis=1)
        elif self.smooth:
            with np.errstate(divide="ignore"):
                states = graph_map_path(np.log(marg), state_space.successors)
        else:
            states = online_graph_path(marg, state_space)
        seconds = time.perf_counter() - t0
        return Decoding(
            decoder="pf", states=states, missing=np.asarray(scores.missing, bool).copy(),
            confidence=marg[np.arange(marg.shape[0]), states], marginals=marg,
            log_prob=res.log_likelihood, binary_evaluations=scores.binary_evaluations,
            kernel_seconds=seconds, state_space=state_space,
            info={"log_prob": "particle estimate of the log-likelihood of the observations",
                  "evidence": used, "n_particles": self.n_particles,
                  "proposal": self.proposal, "resampler": self.resampler,
                  "ess_threshold": self.ess_threshold,
                  "resample_count": int(res.resampled.sum()),
                  "mean_ess": float(res.ess.mean()), "smooth": self.smooth, "path": self.path,
                  "seed": self.seed})
