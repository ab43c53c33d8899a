"""Particle filters on the paper's graph: shared pieces and the two decoders.

Two decoders (DESIGN.md, "Particle filters"):

* ``pf`` (:mod:`hmmgait.decode.particle_discrete`) — a discrete particle
  filter over the 64 states with the graph's transitions; it converges to the
  exact forward filter as the particle count grows; ``smooth=True`` adds a
  forward-filtering backward-sampling smoother.
* ``pf-heading`` (:mod:`hmmgait.decode.particle_heading`) — a continuous
  filter over (gait phase, heading, cadence) whose heading is not quantised.

This module holds what both share: resampling through filterpy with a
seeded, isolated random stream, the effective sample size, weighted
log-normalisation, and the default tied graph transitions.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np
from filterpy.monte_carlo import multinomial_resample, stratified_resample, systematic_resample

from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import ADVANCE, STAY, TURN_MINUS, TURN_PLUS, StateSpace


def residual_resample(weights):
    """Residual resampling: ⌊N·w⌋ copies, the rest multinomial on N·w − ⌊N·w⌋.

    filterpy's ``residual_resample`` (2.0.0 as installed) draws the remainder from
    ``w − ⌊N·w⌋`` instead (rlabbe/filterpy#290, open), which over-samples
    heavy particles: a particle of weight 0.02 in 100 gets 2.7 copies on
    average instead of 2.  This corrected version draws from numpy's global
    generator like filterpy's, so :func:`seeded_global_numpy` covers it.
    """
    w = np.asarray(weights, dtype=float)
    N = w.shape[0]
    copies = np.floor(N * w).astype(np.int64)
    idx = np.repeat(np.arange(N), copies)
    rest = N - idx.shape[0]
    if rest > 0:
        residual = np.maximum(N * w - copies, 0.0)
        c = np.cumsum(residual)
        extra = np.searchsorted(c, np.random.random(rest) * c[-1], side="right")
        idx = np.concatenate([idx, np.minimum(extra, N - 1)])
    return idx[:N]


#: Resamplers by name (``resampler=`` of both decoders): filterpy's, except
#: ``"residual"`` (see :func:`residual_resample`).
RESAMPLERS = {
    "systematic": systematic_resample,
    "stratified": stratified_resample,
    "residual": residual_resample,
    "multinomial": multinomial_resample,
}

#: Default probability of staying on a pose for one frame: a 1 Hz gait cycle
#: of 8 poses seen at 30 fps advances 8/30 of a pose per frame.
DEFAULT_P_STAY = 1.0 - 8.0 / 30.0
#: Default probability of each turn (− and +) given that the pose advances.
DEFAULT_P_TURN = 0.1


def check_resampler(name: str):
    """The filterpy function called ``name`` (see :data:`RESAMPLERS`)."""
    if name not in RESAMPLERS:
        raise HmmgaitError(f"resampler must be one of {', '.join(RESAMPLERS)}, got {name!r}")
    return RESAMPLERS[name]


def check_positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise HmmgaitError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_fraction(value, name: str, lo: float = 0.0, hi: float = 1.0) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise HmmgaitError(f"{name} must be a number in [{lo}, {hi}], got {value!r}") from None
    if not lo <= v <= hi:
        raise HmmgaitError(f"{name} must be in [{lo}, {hi}], got {value!r}")
    return v


@contextmanager
def seeded_global_numpy(seed: int):
    """Run filterpy's resamplers on a seeded stream, then restore numpy's.

    filterpy draws from numpy's *global* generator and takes no ``rng``
    argument.  Seeding it once per decode (not per call: saving and
    restoring that state costs ~70 µs) makes every resample reproducible
    from the decoder's ``seed``; the caller's global stream is put back
    afterwards, so a decode leaves no trace on other code.  Not thread-safe
    against other threads drawing from ``np.random`` meanwhile.
    """
    saved = np.random.get_state()
    np.random.seed(int(seed) % (2 ** 32))
    try:
        yield
    finally:
        np.random.set_state(saved)


def resample_indices(resample_fn, weights: np.ndarray) -> np.ndarray:
    """Indices (N,) int64 of the resampled particles.

    ``weights`` are normalised.  filterpy's systematic and stratified loops
    walk a cumulative sum that, by round-off, can end a hair below 1 and
    then index past the end; scaling by 1 + 1e-12 keeps its last entry
    above every draw (a bias of 1e-12 in the last particle's weight).
    """
    idx = resample_fn(weights * (1.0 + 1e-12))
    return np.minimum(np.asarray(idx, dtype=np.int64), weights.shape[0] - 1)


def effective_sample_size(weights: np.ndarray) -> float:
    """1 / Σ w² of normalised weights (N for equal weights, 1 for one particle)."""
    return float(1.0 / np.dot(weights, weights))


def log_normalise(log_w: np.ndarray) -> tuple[np.ndarray, float]:
    """``(log_w − lse, lse)`` with ``lse = log Σ exp(log_w)``; lse may be −inf."""
    m = np.max(log_w)
    if not np.isfinite(m):
        return log_w, float(m)
    lse = float(m + np.log(np.sum(np.exp(log_w - m))))
    return log_w - lse, lse


def graph_transition_log_probs(state_space: StateSpace, p_stay: float = DEFAULT_P_STAY,
                               p_turn: float = DEFAULT_P_TURN) -> np.ndarray:
    """(S, 4) log-probabilities of the four successors, tied over states.

    Parameters
    ----------
    p_stay : float
        Probability of keeping the pose for one frame.
    p_turn : float
        Probability of each turn (to the lower, or to the higher view) given
        that the pose advances; advancing straight gets 1 − 2·p_turn.

    Used when no ``transition_log_probs`` are given (a local default, so
    the particle filters do not depend on :mod:`hmmgait.decode.hmm`).
    """
    p_stay = check_fraction(p_stay, "p_stay")
    p_turn = check_fraction(p_turn, "p_turn", 0.0, 0.5)
    row = np.empty(4)
    row[STAY] = p_stay
    row[ADVANCE] = (1 - p_stay) * (1 - 2 * p_turn)
    row[TURN_MINUS] = row[TURN_PLUS] = (1 - p_stay) * p_turn
    with np.errstate(divide="ignore"):
        return np.tile(np.log(row), (state_space.n_states, 1))


def check_transition_log_probs(table, state_space: StateSpace) -> np.ndarray:
    """Validate a (S, 4) transition table (log-probabilities, rows sum to 1).

    Also accepts an object with a ``log_probs(state_space)`` method (the
    HMM's ``GraphTransitions``, fitted or not).
    """
    if callable(getattr(table, "log_probs", None)):
        table = table.log_probs(state_space)
    arr = np.asarray(table, dtype=float)
    S = state_space.n_states
    if arr.shape != (S, 4):
        raise HmmgaitError(f"transition_log_probs must have shape ({S}, 4) (log P of each "
                           f"state's 4 successors, paper order), got {arr.shape}")
    if np.any(np.isnan(arr)) or np.any(arr > 1e-9):
        raise HmmgaitError("transition_log_probs must be log-probabilities (≤ 0, no NaN)")
    sums = np.exp(arr).sum(axis=1)
    bad = np.flatnonzero(np.abs(sums - 1) > 1e-6)
    if bad.size:
        raise HmmgaitError(f"transition_log_probs row {int(bad[0])} sums to "
                           f"{sums[bad[0]]:.6g} in probability, expected 1 (the particle "
                           f"filters stay on the graph: no leak)")
    return arr


def check_scores(scores, state_space: StateSpace) -> None:
    if getattr(scores, "state_space", state_space) != state_space:
        raise HmmgaitError(f"scores use {scores.state_space}, the decoder was given "
                           f"{state_space}")
    if scores.n_frames < 1:
        raise HmmgaitError("scores have no frames")


def check_init_state(init_state, state_space: StateSpace):
    if init_state is None:
        return None
    try:
        return state_space.check_state(init_state, "init_state")
    except ValueError as exc:
        raise HmmgaitError(str(exc)) from None


# Importing the decoder modules registers ``pf`` and ``pf-heading`` (the
# registry imports only this module).  They import the helpers above, which
# are defined by now; their public functions are reachable from here too.
from hmmgait.decode import particle_discrete, particle_heading  # noqa: E402

_REEXPORTS = {"particle_filter": particle_discrete, "backward_sample": particle_discrete,
              "pf": particle_discrete, "heading_filter": particle_heading,
              "pf_heading": particle_heading, "c4_vote_log_evidence": particle_heading}


def __getattr__(name):
    # lazy, so that importing a decoder module first does not hit a half-built one
    if name in _REEXPORTS:
        return getattr(_REEXPORTS[name], name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
