"""The gait model as one object: the paper's 64-state graph and its transition
prior, with how scores enter it (in the spirit of dynamax: the model is data,
the decoders are inference functions over it).

A :class:`GaitModel` is built once (from a decoder configuration's prior,
:meth:`hmmgait.decode.base.TransitionFields.model`, or directly) and read by

* the generative HMM (``hmm-*``): fixed masked transitions (:meth:`table`) and
  emissions = the C64's scaled likelihoods (:meth:`hmm_emissions`);
* the conditional model and beam (``cond-*``, ``beam``): the per-successor
  prior (:meth:`log_kinds`) and, combined with the C4 evidence, the
  time-varying transitions (:meth:`conditional_transitions`, :func:`combine_row`);
  the start one move after a known state (:meth:`after_state`);
* the discrete particle filter (``pf``): its target weights
  (:meth:`particle_targets`);
* Baum–Welch (the M-step is :meth:`Transitions.from_counts`);
* the unsupervised calibration (:func:`hmmgait.classify.calibration.bank_sequence_loglik`):
  the same prior as the decoders (:data:`DEFAULT_MODEL` unless given one), so
  a temperature fitted on a video is fitted under the model that decodes it
  (:meth:`log_likelihood`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.special import log_softmax

from hmmgait.errors import HmmgaitError
from hmmgait.graph.kernels import forward_filter
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.graph.transitions import Transitions, check_log_table

__all__ = ["GaitModel", "DEFAULT_MODEL", "after_state", "combine_row", "COMBINE_MODES"]

#: how C4 evidence and the graph prior combine (:mod:`hmmgait.decode.conditional`)
COMBINE_MODES = ("conditional", "hybrid")


def after_state(state: int, row, successors) -> np.ndarray:
    """(S,) log-distribution of the next frame given ``state`` and its (K,) log
    row over its successors (repeated successors add up)."""
    out = np.full(successors.shape[0], -np.inf)
    np.logaddexp.at(out, successors[state], row)
    return out


def combine_row(c4_log_probs, prior_log, combine="conditional", alpha=1.0, w=0.0):
    """Transition log-potentials from C4 log-probabilities (…, 4) and the prior (…, 4).

    ``alpha`` sharpens (> 1) or flattens (< 1) the C4 first — it multiplies
    the C4's inverse temperature: ``log_softmax(α · log P_C4)`` — then the
    result is combined with the prior as ``combine`` says
    (:mod:`hmmgait.decode.conditional`).
    """
    lp = c4_log_probs if alpha == 1.0 else log_softmax(alpha * c4_log_probs, axis=-1)
    if combine == "conditional":
        return lp if w == 0.0 else log_softmax(lp + w * prior_log, axis=-1)
    return prior_log + lp + np.log(4.0)


@dataclass(frozen=True)
class GaitModel:
    """State space + transition prior of the paper's graph.

    Attributes
    ----------
    state_space : StateSpace — states, the (S, 4) successor table.
    transitions : Transitions — stay / advance / turn± (and leak).
    """

    state_space: StateSpace = DEFAULT_STATE_SPACE
    transitions: Transitions = field(default_factory=Transitions)

    # ------------------------------------------------------------ the prior
    @property
    def successors(self) -> np.ndarray:
        return self.state_space.successors

    def table(self):
        """``(successors, log_trans)`` for the kernels (sparse (S, 4) without leak,
        the dense (S, S) fallback with one)."""
        return self.transitions.table(self.state_space)

    def log_kinds(self) -> np.ndarray:
        """(S, 4) log P(k-th successor | state), on-graph part."""
        return self.transitions.log_probs(self.state_space)

    def after_state(self, state: int, row=None, successors=None) -> np.ndarray:
        """(S,) log-distribution one move after ``state`` (the state *before*
        frame 1, as DCS and the authors' ``start.m``): under the prior's table
        (with its leak) by default, else under ``row`` (K,) over ``successors``
        (default the graph's)."""
        if row is None:
            successors, lt = self.table()
            row = lt[state]
        return after_state(state, row, self.successors if successors is None else successors)

    # -------------------------------------------------------- the evidence
    @staticmethod
    def hmm_emissions(c64_log_proba, class_log_prior) -> np.ndarray:
        """(T, S) HMM emissions from calibrated C64 posteriors: the scaled
        likelihood log P(s | x) − log P(s) (hybrid HMM/classifier systems)."""
        return np.asarray(c64_log_proba, float) - np.asarray(class_log_prior, float)

    def log_likelihood(self, log_emit, missing=None, log_transition=None,
                       log_init=None) -> float:
        """log p(x_1…T) of a video under this model (the decoders' forward kernel).

        ``log_emit`` (T, S); ``log_transition`` (S, 4) or (T, S, 4) replaces the
        prior's rows (the conditional model's C4 moves); ``missing`` (T,) rows
        carry no evidence.
        """
        succ, lt = self.table()
        if log_transition is not None:
            succ, lt = self.successors, log_transition
        observed = None if missing is None else ~np.asarray(missing, bool)
        return forward_filter(succ, lt, log_emit, observed, log_init).log_likelihood

    def conditional_transitions(self, c4_log_probs, missing, combine="conditional",
                                alpha=1.0, w=0.0) -> np.ndarray:
        """(T, S, 4) transition log-potentials of the conditional model: the C4
        evidence combined with this model's prior (:func:`combine_row`).

        Parameters
        ----------
        c4_log_probs : (T, S, 4) log P(successor k | s, x_t); rows of missing
            frames may be NaN.
        missing : (T,) bool — these frames' rows are the prior (no evidence).
        combine, alpha, w : as :func:`combine_row`.
        """
        prior_log = self.log_kinds()
        c4 = np.asarray(c4_log_probs, float)
        missing = np.asarray(missing, bool)
        out = combine_row(np.where(missing[:, None, None], 0.0, c4), prior_log[None], combine,
                          alpha, w)
        out = np.where(missing[:, None, None], prior_log[None], out)
        bad = np.isnan(out[1:]).any((1, 2))
        if bad.any():
            t = int(np.flatnonzero(bad)[0]) + 1
            raise HmmgaitError(f"C4 scores of frame {t + 1} are NaN but the frame is not marked "
                               "missing")
        return out

    def particle_targets(self, scores, init_state=None, evidence: str = "auto",
                         conditional_prior: bool = False, log_table=None):
        """Target weights of the ``pf`` model from a score source.

        ``init_state`` is the state *before* frame 1, as for ``dcs``, the HMM
        and the conditional decoders (the authors' ``start.m``): frame 1 is one
        move from it, scored by its C4 (C4 evidence) or by the graph prior and
        frame 1's C64.  Without it the start is uniform (then frame 1's C64, if
        any).  ``log_table`` (S, 4) replaces the prior's on-graph rows (``pf``'s
        ``transition_log_probs``); the particle filters stay on the graph, so a
        prior with leak is refused.

        Returns ``(log_trans (T, S, 4), log_init (S,), log_A (S, 4), log_pi (S,),
        evidence_used)``: ``log_pi`` is the start before frame 1's evidence
        (the bootstrap proposal of frame 1); missing frames get prior-only rows.
        """
        state_space = self.state_space
        S = state_space.n_states
        succ = state_space.successors
        if log_table is None and self.transitions.leak:
            raise HmmgaitError("the particle filters stay on the graph: leak must be 0")
        log_A = check_log_table(self.log_kinds() if log_table is None else log_table,
                                state_space)
        if init_state is not None and not 0 <= int(init_state) < S:
            raise HmmgaitError(f"init_state must be a state 0…{S - 1}, got {init_state}")
        if evidence not in ("auto", "c64", "c4"):
            raise HmmgaitError(f"evidence must be 'auto', 'c64' or 'c4', got {evidence!r}")
        if evidence == "auto":
            evidence = "c64" if scores.has_c64 else "c4"
        if evidence == "c64" and not scores.has_c64:
            raise HmmgaitError("evidence='c64' but these scores have no C64 (e.g. the authors' "
                               "release): use evidence='c4'")
        observed = ~np.asarray(scores.missing, dtype=bool)
        T = scores.n_frames
        W = np.broadcast_to(log_A, (T, S, 4)).copy()
        if evidence == "c64":
            e = scores.emission_log_probs()
            W[observed] += e[observed][:, succ]
        else:
            cond = scores.conditional_log_probs()
            W[observed] = cond[observed] + (log_A if conditional_prior else 0.0)
        log_pi = np.full(S, -np.log(S))
        if init_state is not None:
            init_state = int(init_state)
            log_pi = after_state(init_state, log_A[init_state], succ)
            log_init = after_state(init_state, W[0, init_state], succ)
        elif evidence == "c64" and observed[0]:
            log_init = log_pi + e[0]
        else:
            log_init = log_pi.copy()     # uniform: no C4 can score frame 1 without a state before it
        return W, log_init, log_A, log_pi, evidence

    def with_transitions(self, transitions: Transitions) -> "GaitModel":
        return GaitModel(self.state_space, transitions)


#: the decoders' default model (30 fps, 1 Hz cadence: p_stay = 0.733; turns 0.05)
DEFAULT_MODEL = GaitModel()
