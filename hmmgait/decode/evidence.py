"""A score source with extra per-frame view evidence multiplied in.

Wraps any score source (:mod:`hmmgait.decode.scores`) and adds a (T, V)
log-evidence over the views (e.g. :func:`hmmgait.vision.motion_cue.view_log_evidence`)
to what the probabilistic decoders read:

* C64 log-posteriors: + evidence of each state's view, renormalised over the
  states (so the HMM's emissions and the particle filters see it);
* C4 log-probabilities: + evidence of each successor's view, renormalised
  over the four successors (the conditional model's rows).

Losses (what DCS and C64 arg-min read) are left as they are: DCS stays the
paper's algorithm.
"""
from __future__ import annotations

import numpy as np
from scipy.special import log_softmax

from hmmgait.errors import HmmgaitError


class WithViewEvidence:
    """``source`` with ``view_log_evidence`` (T, n_views) added (see module doc)."""

    def __init__(self, source, view_log_evidence):
        ev = np.asarray(view_log_evidence, float)
        ss = source.state_space
        if ev.shape != (source.n_frames, ss.n_views) or not np.all(np.isfinite(ev)):
            raise HmmgaitError(f"view_log_evidence must be finite with shape "
                               f"({source.n_frames}, {ss.n_views}), got {ev.shape}")
        self._src = source
        self._state_ev = ev[:, ss.view(np.arange(ss.n_states)) - 1]          # (T, S)
        self._succ_ev = self._state_ev[:, ss.successors]                     # (T, S, 4)

    def __getattr__(self, name):
        return getattr(self._src, name)

    def c64_log_proba(self):
        return log_softmax(self._src.c64_log_proba() + self._state_ev, axis=1)

    def c64_log_proba_one(self, t):
        return log_softmax(self._src.c64_log_proba_one(t) + self._state_ev[t])

    def emission_log_probs(self):
        return self._src.emission_log_probs() + self._state_ev

    def conditional_log_probs(self):
        return log_softmax(self._src.conditional_log_probs() + self._succ_ev, axis=2)

    def conditional_log_probs_one(self, t, state):
        return log_softmax(self._src.conditional_log_probs_one(t, state)
                           + self._succ_ev[t, int(state)])
