"""The generative HMM on the paper's graph and its four decoders.

Model (DESIGN.md, "One kernel for two models"):

* transitions restricted to the 64-state graph with three tied parameters
  (:class:`GraphTransitions`): ``p_stay`` — keep the pose for one frame;
  given that the pose advances, ``p_turn_minus`` / ``p_turn_plus`` — the
  view moves to V⊟1 / V⊞1 (advancing straight gets the rest).  An optional
  ``leak`` spreads that much probability uniformly over the off-graph
  states (a soft mask); the kernels then run on a dense successor table;
* emissions ``scores.emission_log_probs()`` — calibrated C64 posterior
  divided by the class prior (a scaled likelihood);
* initial distribution uniform, or — with ``init_state``, the state *before*
  frame 1 as in ``dcs`` — one transition step from it.

Parameters come from labelled sequences (:func:`fit_transitions_supervised`)
or from unlabelled videos by Baum–Welch on the tied parameters
(:func:`fit_transitions_em`: cadence adapts to the subject and frame rate).

Decoders (registry names): ``hmm-viterbi`` (MAP path), ``hmm-smooth``
(per-frame arg-max of the smoothed marginals), ``hmm-filter`` (online,
filtered marginals), ``hmm-lag`` (online with ``lag`` frames of look-ahead).
Options shared by all four: ``transitions`` (a :class:`GraphTransitions`),
or ``p_stay`` / ``p_turn_minus`` / ``p_turn_plus`` / ``leak``;
``em_iters`` (default 0: Baum–Welch iterations on this video before
decoding); ``backend`` ``"numpy"`` (default) or ``"jax"``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from hmmgait.graph import kernels as K
from hmmgait.decode.registry import register
from hmmgait.decode.result import Decoding
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import (ADVANCE, DEFAULT_STATE_SPACE, STAY, TURN_MINUS, TURN_PLUS,
                            StateSpace)

__all__ = ["GraphTransitions", "fit_transitions_supervised", "fit_transitions_em",
           "hmm_inputs", "run_kernels", "kernel_module", "after_state"]

#: A 1 Hz gait cycle of 8 poses at 30 fps advances 8/30 of a pose per frame.
DEFAULT_P_STAY = 1.0 - 8.0 / 30.0
DEFAULT_P_TURN = 0.05


def _fraction(value, name, lo=0.0, hi=1.0):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise HmmgaitError(f"{name} must be a number in [{lo}, {hi}], got {value!r}") from None
    if not lo <= v <= hi or not np.isfinite(v):
        raise HmmgaitError(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


@dataclass(frozen=True)
class GraphTransitions:
    """Tied transition probabilities on the graph.

    Parameters
    ----------
    p_stay : float
        P(same pose and view next frame).
    p_turn_minus, p_turn_plus : float
        P(view ⊟1), P(view ⊞1) given that the pose advances; advancing
        straight gets ``1 − p_turn_minus − p_turn_plus``.
    leak : float
        Probability of leaving the graph, spread uniformly over the states
        that are not successors (0: a hard mask).
    """

    p_stay: float = DEFAULT_P_STAY
    p_turn_minus: float = DEFAULT_P_TURN
    p_turn_plus: float = DEFAULT_P_TURN
    leak: float = 0.0

    def __post_init__(self):
        for name in ("p_stay", "p_turn_minus", "p_turn_plus"):
            object.__setattr__(self, name, _fraction(getattr(self, name), name))
        object.__setattr__(self, "leak", _fraction(self.leak, "leak", 0.0, 0.999))
        if self.p_turn_minus + self.p_turn_plus > 1 + 1e-12:
            raise HmmgaitError(f"p_turn_minus + p_turn_plus must be ≤ 1, got "
                               f"{self.p_turn_minus} + {self.p_turn_plus}")

    def row(self) -> np.ndarray:
        """(4,) probabilities of the successor kinds (stay, advance, turn−, turn+),
        on-graph part (sums to 1 − leak)."""
        r = np.empty(4)
        adv = 1.0 - self.p_stay
        r[STAY] = self.p_stay
        r[ADVANCE] = adv * max(0.0, 1.0 - self.p_turn_minus - self.p_turn_plus)
        r[TURN_MINUS] = adv * self.p_turn_minus
        r[TURN_PLUS] = adv * self.p_turn_plus
        return r * (1.0 - self.leak)

    def log_probs(self, state_space: StateSpace = DEFAULT_STATE_SPACE) -> np.ndarray:
        """(S, 4) log P(successor k | state), the paper's successor order.

        With ``leak > 0`` the rows sum to ``1 − leak`` (the rest is off the
        graph: use :meth:`table`)."""
        with np.errstate(divide="ignore"):
            return np.tile(np.log(self.row()), (state_space.n_states, 1))

    def table(self, state_space: StateSpace = DEFAULT_STATE_SPACE):
        """``(successors, log_trans)`` for the kernels.

        The sparse (S, 4) graph when ``leak == 0``; otherwise the dense
        fallback: an (S, S) table (column k = state k) with the leak spread
        over the S − 4 off-graph states.
        """
        if self.leak == 0.0:
            return state_space.successors, self.log_probs(state_space)
        return K.dense_successors(state_space.n_states), np.log(self.matrix(state_space))

    def matrix(self, state_space: StateSpace = DEFAULT_STATE_SPACE) -> np.ndarray:
        """(S, S) dense transition matrix (for tests and plots)."""
        S = state_space.n_states
        succ = state_space.successors
        n_on = np.array([len(set(r)) for r in succ])
        A = (np.repeat((self.leak / (S - n_on))[:, None], S, axis=1) if self.leak
             else np.zeros((S, S)))
        A[np.arange(S)[:, None], succ] = 0.0
        np.add.at(A, (np.repeat(np.arange(S), succ.shape[1]), succ.ravel()),
                  np.tile(self.row(), S))
        return A


# ---------------------------------------------------------------- fitting
def _kind_counts(pair_sum: np.ndarray) -> np.ndarray:
    """(4,) expected counts of stay / advance / turn− / turn+."""
    return np.asarray(pair_sum, float).reshape(-1, 4).sum(0)


def _from_counts(n, pseudo_count, leak=0.0) -> GraphTransitions:
    n = np.asarray(n, float) + pseudo_count
    adv = n[ADVANCE] + n[TURN_MINUS] + n[TURN_PLUS]
    return GraphTransitions(p_stay=n[STAY] / (n[STAY] + adv),
                            p_turn_minus=n[TURN_MINUS] / adv, p_turn_plus=n[TURN_PLUS] / adv,
                            leak=leak)


def fit_transitions_supervised(state_sequences, state_space: StateSpace = DEFAULT_STATE_SPACE,
                               pseudo_count: float = 1.0, fit_leak: bool = False
                               ) -> GraphTransitions:
    """Maximum-likelihood tied parameters from labelled state sequences.

    Parameters
    ----------
    state_sequences : iterable of (T_i,) int arrays of 0-based states.
    pseudo_count : float
        Added to each of the four move counts (keeps estimates inside (0, 1)).
    fit_leak : bool
        Estimate ``leak`` as the fraction of off-graph moves; otherwise
        off-graph moves (label noise) are ignored.
    """
    n = np.zeros(4)
    off = total = 0
    for i, seq in enumerate(state_sequences):
        seq = np.asarray(seq)
        if seq.ndim != 1:
            raise HmmgaitError(f"state sequence {i} must be 1-D, got shape {seq.shape}")
        if seq.size < 2:
            continue
        kinds = state_space.successor_kind(seq[:-1], seq[1:])
        n += np.bincount(kinds[kinds >= 0], minlength=4)
        off += int(np.sum(kinds < 0))
        total += kinds.size
    if total == 0:
        raise HmmgaitError("fit_transitions_supervised needs at least one sequence of ≥ 2 frames")
    leak = off / total if fit_leak else 0.0
    return _from_counts(n, pseudo_count, min(leak, 0.999))


def kernel_module(backend: str):
    """The kernels for ``backend`` (``"numpy"`` or ``"jax"``)."""
    if backend == "numpy":
        return K
    if backend == "jax":
        from hmmgait.graph import kernels_jax
        return kernels_jax
    raise HmmgaitError(f"backend must be 'numpy' or 'jax', got {backend!r}")


def fit_transitions_em(log_emits, observed=None, init: GraphTransitions | None = None,
                       state_space: StateSpace = DEFAULT_STATE_SPACE, log_init=None,
                       n_iter: int = 50, tol: float = 1e-6, pseudo_count: float = 0.0):
    """Baum–Welch on the tied parameters; emissions stay fixed.

    Parameters
    ----------
    log_emits : (T, S) array, a list of them (one per video), or a score
        source (its ``emission_log_probs()`` and ``missing``); NaN rows of
        missing frames are fine when ``observed`` marks them (or are taken
        as missing when ``observed`` is None).
    observed : (T,) bool, a list of them, or None.
    init : starting parameters (default :class:`GraphTransitions`()); its
        ``leak`` must be 0 (EM fits the on-graph parameters).
    log_init : (S,) initial log-distribution (uniform by default).
    n_iter, tol : stop after ``n_iter`` iterations or when the total
        log-likelihood improves by less than ``tol``.

    Returns
    -------
    transitions : GraphTransitions
    log_likelihoods : list of float, one per iteration (non-decreasing).
    """
    if hasattr(log_emits, "emission_log_probs"):          # a score source
        observed = ~np.asarray(log_emits.missing, bool) if observed is None else observed
        log_emits = log_emits.emission_log_probs()
    if isinstance(log_emits, np.ndarray) and log_emits.ndim == 2:
        log_emits = [log_emits]
        observed = None if observed is None else [observed]
    log_emits = [np.asarray(e, float) for e in log_emits]
    if observed is None:
        observed = [~np.isnan(e).any(1) for e in log_emits]
    if len(observed) != len(log_emits):
        raise HmmgaitError(f"observed has {len(observed)} entries for {len(log_emits)} videos")
    params = GraphTransitions() if init is None else init
    if params.leak:
        raise HmmgaitError("fit_transitions_em fits the graph's parameters: give init with leak=0")
    history: list[float] = []
    for _ in range(int(n_iter)):
        counts = np.zeros(4)
        ll = 0.0
        lt = params.log_probs(state_space)
        for e, o in zip(log_emits, observed):
            _, pair, l = K.smooth(state_space.successors, lt, e, o, log_init)
            counts += _kind_counts(pair.sum(0))
            ll += l
        history.append(ll)
        params = _from_counts(counts, pseudo_count)     # the M-step never lowers the likelihood
        if len(history) > 1 and history[-1] - history[-2] < tol:
            break
    return params, history


# ---------------------------------------------------------------- decoders
def _transitions_from(options) -> GraphTransitions:
    tr = options.pop("transitions", None)
    fields = {k: options.pop(k) for k in ("p_stay", "p_turn_minus", "p_turn_plus", "leak")
              if k in options}
    if tr is None:
        return GraphTransitions(**fields)
    if not isinstance(tr, GraphTransitions):
        raise HmmgaitError(f"transitions must be a GraphTransitions, got {type(tr).__name__}")
    return replace(tr, **fields) if fields else tr


def _check_common(scores, state_space, init_state):
    if getattr(scores, "state_space", state_space) != state_space:
        raise HmmgaitError(f"scores use {scores.state_space}, the decoder was given {state_space}")
    if init_state is not None:
        try:
            init_state = state_space.check_state(init_state, "init_state")
        except ValueError as exc:
            raise HmmgaitError(str(exc)) from None
    return init_state


def _reject_unknown(name, options):
    if options:
        raise HmmgaitError(f"decoder {name!r} got unknown option(s): {', '.join(sorted(options))}")


def after_state(state, row, successors):
    """(S,) log-distribution of the next frame given ``state`` and its (K,) row."""
    out = np.full(successors.shape[0], -np.inf)
    np.logaddexp.at(out, successors[state], row)
    return out


def hmm_inputs(scores, state_space, init_state, options, name):
    """(successors, log_trans, log_emit, observed, log_init, info) for the kernels."""
    init_state = _check_common(scores, state_space, init_state)
    if not scores.has_c64:
        raise HmmgaitError(f"{name} needs C64 scores for its emissions, and these scores have "
                           "no C64 (e.g. the authors' release): use cond-viterbi / cond-smooth")
    tr = _transitions_from(options)
    try:
        em_iters = int(options.pop("em_iters", 0))
    except (TypeError, ValueError):
        raise HmmgaitError("em_iters must be an integer ≥ 0 (Baum–Welch iterations)") from None
    emit = scores.emission_log_probs()
    observed = ~np.asarray(scores.missing, bool)
    info = {}
    if em_iters > 0:
        li = (None if init_state is None else
              after_state(init_state, tr.log_probs(state_space)[init_state],
                          state_space.successors))
        fitted, hist = fit_transitions_em(emit, observed, init=replace(tr, leak=0.0),
                                          state_space=state_space, log_init=li, n_iter=em_iters)
        tr = replace(fitted, leak=tr.leak)         # EM fits the graph part; the leak is kept
        info["em_log_likelihoods"] = [float(h) for h in hist]
    succ, lt = tr.table(state_space)
    # init_state is the state *before* frame 1 (as dcs and the authors' start.m)
    log_init = None if init_state is None else after_state(init_state, lt[init_state], succ)
    info["transitions"] = {"p_stay": tr.p_stay, "p_turn_minus": tr.p_turn_minus,
                           "p_turn_plus": tr.p_turn_plus, "leak": tr.leak}
    return succ, lt, emit, observed, log_init, info


def run_kernels(kind, backend, succ, lt, emit, observed, log_init, lag=None):
    """Run one kernel family; returns numpy (states, marginals, log_prob, seconds)."""
    lib = kernel_module(backend)
    t0 = time.perf_counter()
    if kind == "viterbi":
        path, lp = lib.viterbi(succ, lt, emit, observed, log_init)
        marg = lib.marginals(succ, lt, emit, observed, log_init)[0]
    elif kind == "smooth":
        marg, lp = lib.marginals(succ, lt, emit, observed, log_init)
    elif kind == "filter":
        la, lp = lib.forward_filter(succ, lt, emit, observed, log_init)
        marg = np.exp(np.asarray(la))
    elif kind == "lag":
        marg = lib.fixed_lag_smooth(succ, lt, emit, observed, log_init, lag=lag)
        lp = None
    else:
        raise ValueError(kind)
    marg = np.asarray(marg, dtype=float)
    seconds = time.perf_counter() - t0
    states = np.asarray(path, np.int64) if kind == "viterbi" else np.argmax(marg, axis=1)
    return states, marg, (None if lp is None else float(lp)), seconds


def _decode(name, kind, scores, state_space, init_state, options, lag=None):
    options = dict(options)
    backend = options.pop("backend", "numpy")
    succ, lt, emit, observed, log_init, info = hmm_inputs(scores, state_space, init_state,
                                                          options, name)
    if kind == "lag":
        try:
            lag = int(options.pop("lag", 8))
        except (TypeError, ValueError):
            raise HmmgaitError("lag must be an integer ≥ 0 (frames of look-ahead)") from None
        if lag < 0:
            raise HmmgaitError(f"lag must be ≥ 0 frames, got {lag}")
        info["lag"] = lag
    _reject_unknown(name, options)
    states, marg, lp, seconds = run_kernels(kind, backend, succ, lt, emit, observed, log_init,
                                            lag)
    if backend == "jax":
        info["kernel_seconds_note"] = "includes JIT compilation on the first call per shape"
    info.update(backend=backend, log_prob=("log P(path, scores)" if kind == "viterbi" else
                                           "log-likelihood of the scores" if lp is not None
                                           else None))
    return Decoding(decoder=name, states=states, missing=~observed,
                    confidence=marg[np.arange(len(states)), states], marginals=marg,
                    log_prob=lp, binary_evaluations=np.array(scores.binary_evaluations),
                    kernel_seconds=seconds, info=info, state_space=state_space)


@register("hmm-viterbi")
def hmm_viterbi(scores, *, state_space: StateSpace = DEFAULT_STATE_SPACE, init_state=None,
                seed: int = 0, **options) -> Decoding:
    """MAP state path of the HMM; confidence = smoothed posterior of the chosen state."""
    return _decode("hmm-viterbi", "viterbi", scores, state_space, init_state, options)


@register("hmm-smooth")
def hmm_smooth(scores, *, state_space: StateSpace = DEFAULT_STATE_SPACE, init_state=None,
               seed: int = 0, **options) -> Decoding:
    """Per-frame arg-max of the smoothed marginals (may step off the graph)."""
    return _decode("hmm-smooth", "smooth", scores, state_space, init_state, options)


@register("hmm-filter")
def hmm_filter(scores, *, state_space: StateSpace = DEFAULT_STATE_SPACE, init_state=None,
               seed: int = 0, **options) -> Decoding:
    """Online: per-frame arg-max of the filtered marginals P(s_t | y_0…y_t)."""
    return _decode("hmm-filter", "filter", scores, state_space, init_state, options)


@register("hmm-lag")
def hmm_lag(scores, *, state_space: StateSpace = DEFAULT_STATE_SPACE, init_state=None,
            seed: int = 0, **options) -> Decoding:
    """Online with ``lag`` (default 8) frames of look-ahead."""
    return _decode("hmm-lag", "lag", scores, state_space, init_state, options)
