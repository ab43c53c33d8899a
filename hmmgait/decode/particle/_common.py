"""What both particle filters share: resampling on a seeded
:class:`numpy.random.Generator`, the effective sample size, weighted
log-normalisation and the checks of their inputs (private to
:mod:`hmmgait.decode.particle`).
"""
from __future__ import annotations

import numpy as np

from hmmgait.decode.base import (check_init_state, check_scores,  # noqa: F401 (shared checks)
                                 fraction as check_fraction,
                                 positive_int as check_positive_int)
from hmmgait.errors import HmmgaitError
from hmmgait.graph.transitions import check_log_table


# Resampling.  filterpy's resamplers draw from numpy's *global* generator
# and take no ``rng``, so using them means seeding global state (not
# thread-safe once sweeps run decoders in threads).  The four schemes are a
# few lines each on a Generator; they follow Douc, Cappé & Moulines (2005).
def _inverse_cdf(weights: np.ndarray, u: np.ndarray) -> np.ndarray:
    c = np.cumsum(weights)
    # searching u·total, not u, keeps a cumulative sum that ends a hair below
    # 1 by round-off from indexing past the end
    return np.minimum(np.searchsorted(c, u * c[-1], side="right"), weights.shape[0] - 1)


def systematic_resample(weights, rng: np.random.Generator) -> np.ndarray:
    """One uniform offset, N evenly spaced positions (lowest variance of the four)."""
    N = weights.shape[0]
    return _inverse_cdf(weights, (rng.random() + np.arange(N)) / N)


def stratified_resample(weights, rng: np.random.Generator) -> np.ndarray:
    """One uniform draw in each of N equal strata."""
    N = weights.shape[0]
    return _inverse_cdf(weights, (rng.random(N) + np.arange(N)) / N)


def multinomial_resample(weights, rng: np.random.Generator) -> np.ndarray:
    """N independent draws (sorted, as the others are)."""
    return _inverse_cdf(weights, np.sort(rng.random(weights.shape[0])))


def residual_resample(weights, rng: np.random.Generator) -> np.ndarray:
    """⌊N·w⌋ copies, the rest multinomial on N·w − ⌊N·w⌋.

    (filterpy 2.0's ``residual_resample`` draws the remainder from
    ``w − ⌊N·w⌋`` instead, rlabbe/filterpy#290, which over-samples heavy
    particles.)
    """
    w = np.asarray(weights, dtype=float)
    N = w.shape[0]
    copies = np.floor(N * w).astype(np.int64)
    idx = np.repeat(np.arange(N), copies)
    rest = N - idx.shape[0]
    if rest > 0:
        residual = np.maximum(N * w - copies, 0.0)
        idx = np.concatenate([idx, _inverse_cdf(residual, rng.random(rest))])
    return idx[:N]


#: Resamplers by name (``resampler=`` of both decoders).
RESAMPLERS = {
    "systematic": systematic_resample,
    "stratified": stratified_resample,
    "residual": residual_resample,
    "multinomial": multinomial_resample,
}


def check_resampler(name: str):
    """The resampling function called ``name`` (see :data:`RESAMPLERS`)."""
    if name not in RESAMPLERS:
        raise HmmgaitError(f"resampler must be one of {', '.join(RESAMPLERS)}, got {name!r}")
    return RESAMPLERS[name]


def resample_indices(resample_fn, weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices (N,) int64 of the resampled particles (``weights`` normalised)."""
    return np.asarray(resample_fn(weights, rng), dtype=np.int64)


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


def check_transition_log_probs(table, state_space) -> np.ndarray:
    """Validate a (S, 4) on-graph transition table (log-probabilities, rows
    sum to 1), or a :class:`~hmmgait.graph.transitions.Transitions`."""
    return check_log_table(table, state_space)
