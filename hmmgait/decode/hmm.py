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
Configuration: :class:`HMM` (``mode`` picks the decoder); the graph prior from
``transitions`` or ``p_stay`` / ``p_turn_minus`` / ``p_turn_plus`` / ``leak`` / ``fps``;
``em_iters`` (default 0: Baum–Welch iterations on this video before
decoding); ``backend`` ``"numpy"`` (default) or ``"jax"``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from hmmgait.decode.base import (TransitionFields, check_init_state, check_scores, choice,
                                 lag_frames, non_negative_int)
from hmmgait.decode.result import Decoding
from hmmgait.decode.scores import CostMeter
from hmmgait.graph import kernels as K
from hmmgait.graph.model import GaitModel, after_state  # noqa: F401 (after_state: re-export)
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.graph.transitions import (DEFAULT_P_TURN, Transitions, fit_supervised,
                                       kind_counts)

__all__ = ["GraphTransitions", "fit_transitions_supervised", "fit_transitions_em",
           "hmm_inputs", "run_kernels", "kernel_module", "after_state"]

#: The HMM's prior is the graph layer's one transition model.
GraphTransitions = Transitions
DEFAULT_P_STAY = Transitions().p_stay
DEFAULT_P_TURN = DEFAULT_P_TURN


def fit_transitions_supervised(state_sequences, state_space: StateSpace = DEFAULT_STATE_SPACE,
                               pseudo_count: float = 1.0, fit_leak: bool = False
                               ) -> Transitions:
    """See :func:`hmmgait.graph.transitions.fit_supervised`."""
    return fit_supervised(state_sequences, state_space, pseudo_count, fit_leak)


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
            counts += kind_counts(pair.sum(0))
            ll += l
        history.append(ll)
        params = Transitions.from_counts(counts, pseudo_count)     # the M-step never lowers the likelihood
        if len(history) > 1 and history[-1] - history[-2] < tol:
            break
    return params, history


# ---------------------------------------------------------------- decoders
def hmm_inputs(scores, model: GaitModel, init_state, em_iters: int, name):
    """(successors, log_trans, log_emit, observed, log_init, info) for the kernels,
    from the configuration's model (:meth:`TransitionFields.model`)."""
    if not scores.has_c64:
        raise HmmgaitError(f"{name} needs C64 scores for its emissions, and these scores have "
                           "no C64 (e.g. the authors' release): use cond-viterbi / cond-smooth")
    tr, state_space = model.transitions, model.state_space
    emit = scores.emission_log_probs()          # = model.hmm_emissions(C64 posteriors, prior)
    observed = ~np.asarray(scores.missing, bool)
    info = {}
    if em_iters > 0:
        li = (None if init_state is None else
              model.after_state(init_state, model.log_kinds()[init_state]))
        fitted, hist = fit_transitions_em(emit, observed, init=replace(tr, leak=0.0),
                                          state_space=state_space, log_init=li, n_iter=em_iters)
        # EM fits the graph part; the leak is kept
        model = model.with_transitions(replace(fitted, leak=tr.leak))
        info["em_log_likelihoods"] = [float(h) for h in hist]
    succ, lt = model.table()
    # init_state is the state *before* frame 1 (as dcs and the authors' start.m)
    log_init = None if init_state is None else model.after_state(init_state)
    info["transitions"] = model.transitions.as_dict()
    return succ, lt, emit, observed, log_init, info


def run_kernels(kind, backend, succ, lt, emit, observed, log_init, lag=None):
    """Run one kernel family; returns numpy (states, marginals, log_prob, seconds)."""
    lib = kernel_module(backend)
    t0 = time.perf_counter()
    if kind == "viterbi":
        path, lp = lib.viterbi(succ, lt, emit, observed, log_init)
        marg = lib.marginals(succ, lt, emit, observed, log_init).marginals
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


HMM_MODES = ("viterbi", "smooth", "filter", "lag")
#: ``hmm-lag``'s default look-ahead (s): 4/15 s, the 8 frames it had at 30 fps
HMM_LAG_S = 8.0 / 30.0
BACKENDS = ("numpy", "jax")


@dataclass(frozen=True)
class HMM(TransitionFields):
    """The generative HMM's decoders: ``hmm-viterbi`` (MAP path), ``hmm-smooth``
    (per-frame arg-max of the smoothed marginals, may step off the graph),
    ``hmm-filter`` (online, filtered marginals), ``hmm-lag`` (online with
    ``lag`` frames of look-ahead).

    Parameters
    ----------
    mode : {"viterbi", "smooth", "filter", "lag"}
    transitions, p_stay, p_turn_minus, p_turn_plus, leak, fps, cadence_hz :
        the graph prior (:class:`~hmmgait.decode.base.TransitionFields`).
    em_iters : int — Baum–Welch iterations on this video before decoding.
    backend : {"numpy", "jax"}
    lag : int or None — frames of look-ahead (``hmm-lag`` only); None
        (default): :data:`HMM_LAG_S` = 4/15 s ≈ 0.27 s at the source's measured
        frame rate (``fps``, else 30): 8 frames at 30 fps, 7 at 25 fps, 3 at
        10 fps (:func:`~hmmgait.decode.base.lag_frames`).
    """

    mode: str = "viterbi"
    em_iters: int = 0
    backend: str = "numpy"
    lag: int | None = None

    #: fields a mode does not use (not offered as options of that name)
    hidden_fields = {m: ("lag",) for m in ("viterbi", "smooth", "filter")}
    #: the scores this decoder may ask for (what a scoring pass must keep)
    needs = frozenset({"c64"})

    def __post_init__(self):
        super().__post_init__()
        choice(self.mode, "mode", HMM_MODES)
        self._set("em_iters", non_negative_int(self.em_iters, "em_iters"))
        choice(self.backend, "backend", BACKENDS)
        if isinstance(self.lag, (int, np.integer)) and not isinstance(self.lag, bool) \
                and self.lag < 0:
            raise HmmgaitError(f"lag must be ≥ 0 frames, got {self.lag}")
        if self.lag is not None:              # None: HMM_LAG_S at the source's rate
            self._set("lag", non_negative_int(self.lag, "lag"))

    def lag_frames(self) -> int:
        """The look-ahead in frames (``lag``, else :data:`HMM_LAG_S` at ``fps``)."""
        return lag_frames(self.lag, self.fps, HMM_LAG_S)

    @property
    def name(self) -> str:
        return f"hmm-{self.mode}"

    def decode(self, scores, *, init_state=None) -> Decoding:
        ss = check_scores(scores)
        init_state = check_init_state(init_state, ss)
        meter = CostMeter(scores)
        succ, lt, emit, observed, log_init, info = hmm_inputs(
            meter, self.model(state_space=ss), init_state, self.em_iters, self.name)
        lag = None
        if self.mode == "lag":
            lag = info["lag"] = self.lag_frames()
        info["log_prob"] = ("log P(path, scores)" if self.mode == "viterbi" else
                            None if self.mode == "lag" else "log-likelihood of the scores")
        return kernel_decoding(self.name, self.mode, self.backend, meter, ss,
                               (succ, lt, emit, observed, log_init), info, lag)


def kernel_decoding(name, mode, backend, meter, state_space, inputs, info, lag=None):
    """Run the kernels on ``inputs`` = (successors, log_trans, log_emit,
    observed, log_init) and wrap the result (the HMM's and the conditional
    model's decoders)."""
    observed = inputs[3]
    states, marg, lp, seconds = run_kernels(mode, backend, *inputs, lag)
    info["backend"] = backend
    if backend == "jax":
        info["kernel_seconds_note"] = "includes JIT compilation on the first call per shape"
    return Decoding(decoder=name, states=states, missing=~observed,
                    confidence=marg[np.arange(len(states)), states], marginals=marg,
                    log_prob=lp, binary_evaluations=meter.binary_evaluations,
                    kernel_seconds=seconds, info=info, state_space=state_space)
