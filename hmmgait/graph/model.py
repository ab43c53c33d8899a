"""The gait model as one object: the paper's 64-state graph and its transition
prior, with how scores enter it (in the spirit of dynamax: the model is data,
the decoders are inference functions over it).

A :class:`GaitModel` is built once (from a decoder configuration's prior,
:meth:`hmmgait.decode.base.TransitionFields.model`, or directly) and read by

* the generative HMM (``hmm-*``): fixed masked transitions (:meth:`table`) and
  emissions = the C64's scaled likelihoods (:meth:`hmm_emissions`);
* the conditional model and beam (``cond-*``, ``beam``) and the discrete
  particle filter (``pf``): the per-successor prior (:meth:`log_kinds`) that
  the C4 evidence is combined with, and the start one move after a known state
  (:meth:`after_state`);
* Baum–Welch (the M-step is :meth:`Transitions.from_counts`);
* the unsupervised calibration (:func:`hmmgait.classify.calibration.bank_sequence_loglik`):
  the same prior as the decoders (:data:`DEFAULT_MODEL` unless given one), so
  a temperature fitted on a video is fitted under the model that decodes it
  (:meth:`log_likelihood`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hmmgait.graph.kernels import forward_filter
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.graph.transitions import Transitions

__all__ = ["GaitModel", "DEFAULT_MODEL", "after_state"]


def after_state(state: int, row, successors) -> np.ndarray:
    """(S,) log-distribution of the next frame given ``state`` and its (K,) log
    row over its successors (repeated successors add up)."""
    out = np.full(successors.shape[0], -np.inf)
    np.logaddexp.at(out, successors[state], row)
    return out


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

    def with_transitions(self, transitions: Transitions) -> "GaitModel":
        return GaitModel(self.state_space, transitions)


#: the decoders' default model (30 fps, 1 Hz cadence: p_stay = 0.733; turns 0.05)
DEFAULT_MODEL = GaitModel()
