"""Losses → probabilities: temperature scaling and reliability figures.

A classifier's ECOC losses L (n, K) become probabilities with one
temperature τ per classifier::

    log P(k | x) = log_softmax(−L / τ)_k

A temperature is monotone, so it keeps every arg-max: hard decisions (DCS on
C4 losses, C64's predict) are unchanged by calibration, and beam search of
width 1 stays DCS.  (A per-class Platt transform would not keep the
arg-max; hmmgait does not use one for the C4s.)

τ is chosen by measurement (DESIGN.md pitfall): :func:`fit_temperature`
minimises the log loss on held-out labelled data.  For an imported model
with no training data there is :data:`~hmmgait.classify.ecoc.DEFAULT_TEMPERATURE`
and :func:`fit_temperature_unsupervised`, which maximises the likelihood of
an unlabelled video under the decoders' hidden Markov model on the
successor graph.

Reliability: :func:`reliability` gives the expected calibration error
(top-label, equal-width bins), the multi-class Brier score and the log loss.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import log_softmax

from hmmgait.classify.ecoc import is_one_vs_one
from hmmgait.graph.kernels import forward_filter
from hmmgait.graph.model import DEFAULT_MODEL, GaitModel

#: Search range of the temperature (the hinge losses live in [0, 1]).
TEMPERATURE_BOUNDS = (1e-3, 1e2)


def _check_losses_labels(losses, y):
    L = np.asarray(losses, dtype=float)
    y = np.asarray(y)
    if L.ndim != 2:
        raise ValueError(f"losses must be (n_samples, n_classes), got shape {L.shape}")
    if y.shape != (L.shape[0],):
        raise ValueError(f"y must be ({L.shape[0]},) class positions, got shape {y.shape}")
    if L.shape[0] == 0:
        raise ValueError("need at least one held-out sample to fit a temperature")
    if not np.issubdtype(y.dtype, np.integer) or y.min() < 0 or y.max() >= L.shape[1]:
        raise ValueError(f"y must be integer column positions 0…{L.shape[1] - 1}")
    if not np.all(np.isfinite(L)):
        raise ValueError("losses contain NaN or infinite values")
    return L, y.astype(np.int64)


def temperature_nll(temperature: float, losses, y) -> float:
    """Mean negative log-likelihood of labels ``y`` under softmax(−L/τ)."""
    L, y = _check_losses_labels(losses, y)
    lp = log_softmax(-L / float(temperature), axis=1)
    return float(-lp[np.arange(L.shape[0]), y].mean())


def fit_temperature(losses, y, bounds=TEMPERATURE_BOUNDS) -> float:
    """Temperature τ minimising the held-out log loss of softmax(−L/τ).

    Parameters
    ----------
    losses : (n, K) ECOC losses of held-out samples (smaller is better).
    y : (n,) int, the true class's column in ``losses``.
    bounds : (lo, hi) search range.  When every held-out sample is right
        by a wide margin the optimum is τ → 0; the lower bound then stops
        the fit (and the result says: trust it less).

    Returns
    -------
    float τ (searched on a log scale: bounded Brent after a coarse grid,
    so a non-convex curve cannot trap it in a far local minimum).
    """
    L, y = _check_losses_labels(losses, y)
    return _minimise_log_scale(lambda tau: temperature_nll(tau, L, y), bounds, 41, 1e-4)


def _minimise_log_scale(objective, bounds, n_grid: int, xatol: float) -> float:
    """Minimise ``objective(τ)`` over τ in ``bounds`` on a log scale: a coarse
    grid, then bounded Brent around its best point (a non-convex curve cannot
    trap the search in a far local minimum)."""
    lo, hi = np.log(bounds[0]), np.log(bounds[1])
    f = lambda u: float(objective(float(np.exp(u))))
    grid = np.linspace(lo, hi, int(n_grid))
    vals = [f(u) for u in grid]
    i = int(np.argmin(vals))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    res = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": xatol})
    best = res.x if res.fun <= vals[i] else grid[i]
    return float(np.exp(best))


def reliability(log_proba, y, n_bins: int = 15) -> dict:
    """Calibration figures of predicted probabilities against labels.

    Parameters
    ----------
    log_proba : (n, K) natural-log probabilities (rows normalised).
    y : (n,) int, the true class's column.
    n_bins : bins of equal width on [0, 1] for the ECE.

    Returns
    -------
    dict with ``ece`` (Σ_b n_b/n · |acc_b − conf_b| over top-label
    confidence bins), ``brier`` (mean Σ_k (p_k − 1[y=k])²), ``log_loss``
    (mean −log p_y, natural log), ``accuracy`` and ``n``.
    """
    lp, y = _check_losses_labels(log_proba, y)
    p = np.exp(lp)
    n = p.shape[0]
    conf = p.max(1)
    correct = (lp.argmax(1) == y).astype(float)
    bins = np.minimum((conf * n_bins).astype(int), n_bins - 1)
    ece = 0.0
    for b in range(n_bins):
        m = bins == b
        if m.any():
            ece += m.sum() / n * abs(correct[m].mean() - conf[m].mean())
    onehot = np.zeros_like(p)
    onehot[np.arange(n), y] = 1.0
    return {"ece": float(ece), "brier": float(((p - onehot) ** 2).sum(1).mean()),
            "log_loss": float(-lp[np.arange(n), y].mean()),
            "accuracy": float(correct.mean()), "n": int(n)}


def calibration_report(losses, y, temperature_before: float, temperature_after: float,
                       n_bins: int = 15) -> dict:
    """:func:`reliability` at two temperatures (before / after fitting)."""
    L, y = _check_losses_labels(losses, y)
    return {"temperature_before": float(temperature_before),
            "temperature_after": float(temperature_after),
            "before": reliability(log_softmax(-L / temperature_before, axis=1), y, n_bins),
            "after": reliability(log_softmax(-L / temperature_after, axis=1), y, n_bins)}


def calibrate_classifier(model, X, y, bounds=TEMPERATURE_BOUNDS):
    """Fit ``model.temperature_`` (an :class:`ECOCClassifier`) on held-out (X, y)."""
    classes = np.asarray(model.classes_)
    y = np.asarray(y)
    pos = np.searchsorted(classes, y)
    if np.any(pos >= classes.shape[0]) or np.any(classes[np.minimum(pos, len(classes) - 1)] != y):
        raise ValueError("y holds labels that are not among the model's classes_")
    model.temperature_ = fit_temperature(model.loss(X), pos, bounds)
    return model


# ------------------------------------------------------ without labels
def successor_forward_loglik(log_emission, log_transition, successors, log_init=None,
                             missing=None) -> float:
    """log p(x_1…T) of a masked HMM on the successor graph: the decoders' own
    forward kernel (:func:`hmmgait.graph.kernels.forward_filter`).

    Parameters
    ----------
    log_emission : (T, S) log emission scores (e.g. log P(s|x) − log P(s)).
        Rows of missing frames are ignored (no evidence).
    log_transition : (S, 4) or (T, S, 4) log weight of moving from s to its
        k-th successor (time-varying when 3-D; row t is the step t−1 → t).
    successors : (S, 4) int successor table.
    log_init : (S,) log initial distribution (uniform when None).
    missing : (T,) bool or None.

    Returns
    -------
    float, natural log.
    """
    observed = None if missing is None else ~np.asarray(missing, bool)
    return forward_filter(successors, log_transition, log_emission, observed,
                          log_init).log_likelihood


def bank_sequence_loglik(bank, X, *, which: str = "c64", missing=None,
                         model: GaitModel | None = None) -> Callable[[float], float]:
    """τ ↦ log-likelihood of an unlabelled video under the decoders' model.

    The losses are computed once; the returned function only rescales them.

    ``model``: the :class:`~hmmgait.graph.model.GaitModel` (default: the
    decoders' own, :data:`~hmmgait.graph.model.DEFAULT_MODEL` on the bank's
    state space — the prior every decoder uses unless told otherwise).

    ``which="c64"``: the generative HMM of :mod:`hmmgait.decode` — the model's
    masked transitions and scaled-likelihood emissions log_softmax(−L64/τ) − log P(s).

    ``which="c4"`` (banks without C64, e.g. the authors'): the C4 of the
    previous state supplies the emission of the move, as a scaled
    likelihood P_τ(k | s, x_t) / ¼ (¼: a C4's classes are trained balanced),
    times the graph prior.  With a uniform graph prior this likelihood is
    exactly 1 for every τ (each C4 is normalised), so the fit is only
    informative through a non-uniform prior and inherits its bias: prefer
    labelled held-out data when there is any.
    """
    S = bank.state_space.n_states
    model = GaitModel(bank.state_space, DEFAULT_MODEL.transitions) if model is None else model
    if model.state_space != bank.state_space:
        raise ValueError(f"the model's {model.state_space} is not the bank's {bank.state_space}")
    succ = bank.state_space.successors
    miss = np.zeros(len(X), bool) if missing is None else np.asarray(missing, bool)
    idx = np.flatnonzero(~miss)
    prior = model.log_kinds()
    if which == "c64":
        L = np.zeros((len(X), S))
        if idx.size:
            L[idx] = bank.c64_loss(np.asarray(X)[idx])

        def loglik(tau):
            E = model.hmm_emissions(log_softmax(-L / tau, axis=1), bank.class_log_prior_)
            return successor_forward_loglik(E, prior, succ, missing=miss)
        return loglik
    if which == "c4":
        L = np.zeros((len(X), S, 4))
        if idx.size:
            L[idx] = bank.c4_loss_all(np.asarray(X)[idx])

        def loglik(tau):
            lp = log_softmax(-L / tau, axis=2) + np.log(4.0)
            lp[miss] = 0.0                              # a missing frame: the prior alone
            return successor_forward_loglik(np.zeros((len(X), S)), prior + lp, succ)
        return loglik
    raise ValueError(f"which must be 'c64' or 'c4', got {which!r}")


def fit_temperature_unsupervised(loglik_of_temperature: Callable[[float], float],
                                 bounds=TEMPERATURE_BOUNDS, n_grid: int = 41) -> float:
    """Temperature maximising an unlabelled sequence's likelihood.

    ``loglik_of_temperature(τ)`` returns the log-likelihood of the video
    under the decoders' model with temperature τ (see
    :func:`bank_sequence_loglik`).  A coarse log-spaced grid then a bounded
    Brent refinement around the best grid point.
    """
    return _minimise_log_scale(lambda tau: -float(loglik_of_temperature(tau)), bounds, n_grid,
                               1e-3)


# ------------------------------------------- pairwise coupling (one-versus-one)
_COUPLING_CHUNK = 512
def _pair_index(coding):
    """(i, j) class positions of every one-versus-one column (+1 class i, −1 class j)."""
    M = np.asarray(coding)
    if not is_one_vs_one(M):
        raise ValueError("pairwise coupling needs a one-versus-one coding (one +1 and one −1 "
                         "class per learner)")
    return np.argmax(M == 1, axis=0), np.argmax(M == -1, axis=0)


def fit_pair_slope(scores, coding, y, bounds=(1e-3, 1e3)) -> float:
    """Slope a of r_ij = σ(a·s_ij), the pair probability of class i over j.

    Fitted (maximum likelihood, one slope shared by every pair) on the
    held-out samples whose class is one of the pair's two.
    ``scores`` (n, L) binary-learner scores, ``coding`` (K, L), ``y`` (n,)
    class positions.
    """
    S = np.asarray(scores, float)
    i, j = _pair_index(coding)
    y = np.asarray(y)
    rows, cols = np.nonzero((y[:, None] == i[None, :]) | (y[:, None] == j[None, :]))
    s = S[rows, cols]
    sign = np.where(y[rows] == i[cols], 1.0, -1.0)
    f = lambda u: float(np.logaddexp(0.0, -np.exp(u) * sign * s).mean())
    grid = np.linspace(np.log(bounds[0]), np.log(bounds[1]), 41)
    k = int(np.argmin([f(u) for u in grid]))
    res = minimize_scalar(f, bounds=(grid[max(k - 1, 0)], grid[min(k + 1, 40)]),
                          method="bounded")
    return float(np.exp(res.x))


def pairwise_coupling_log_proba(scores, coding, slope: float) -> np.ndarray:
    """(n, K) log-probabilities from one-versus-one pair probabilities.

    Wu, Lin & Weng (2004), method 2: p minimises
    Σ_i Σ_{j≠i} (r_ji p_i − r_ij p_j)² subject to Σ p = 1, solved as one
    (K+1)-square linear system per sample (clipped at a small floor and
    renormalised).  Unlike a temperature it can change the arg-max.
    """
    S = np.atleast_2d(np.asarray(scores, float))
    i, j = _pair_index(coding)
    K = np.asarray(coding).shape[0]
    if S.shape[0] > _COUPLING_CHUNK:          # (n, K+1, K+1) systems: bound the memory
        return np.concatenate([pairwise_coupling_log_proba(S[a:a + _COUPLING_CHUNK], coding,
                                                           slope)
                               for a in range(0, S.shape[0], _COUPLING_CHUNK)])
    n = S.shape[0]
    r = np.full((n, K, K), 0.0)
    rij = 1.0 / (1.0 + np.exp(-slope * S))
    r[:, i, j] = rij
    r[:, j, i] = 1.0 - rij
    Q = -r.transpose(0, 2, 1) * r                                  # Q_ij = −r_ji r_ij
    diag = (r.transpose(0, 2, 1) ** 2).sum(2)                     # Σ_j r_ji²
    Q[:, np.arange(K), np.arange(K)] = diag
    A = np.zeros((n, K + 1, K + 1))
    A[:, :K, :K] = Q
    A[:, :K, K] = 1.0
    A[:, K, :K] = 1.0
    rhs = np.zeros((n, K + 1))
    rhs[:, K] = 1.0
    p = np.linalg.solve(A, rhs[..., None])[:, :K, 0]
    p = np.clip(p, 1e-12, None)
    return np.log(p / p.sum(1, keepdims=True))


def fit_coupling_slope(scores, coding, y, bounds=(1e-2, 1e2)) -> float:
    """Pair-sigmoid slope a minimising the held-out multi-class log loss of
    :func:`pairwise_coupling_log_proba` (``y``: class positions)."""
    S = np.asarray(scores, float)
    y = np.asarray(y)
    idx = np.arange(len(y))
    f = lambda u: float(-pairwise_coupling_log_proba(S, coding, np.exp(u))[idx, y].mean())
    grid = np.linspace(np.log(bounds[0]), np.log(bounds[1]), 25)
    vals = [f(u) for u in grid]
    k = int(np.argmin(vals))
    res = minimize_scalar(f, bounds=(grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]),
                          method="bounded", options={"xatol": 1e-3})
    return float(np.exp(res.x if res.fun <= vals[k] else grid[k]))
