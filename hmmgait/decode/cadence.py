"""Cadence-aware exact decoders: ``cadence-viterbi``, ``cadence-smooth``, ``cadence-lag``.

The model (:mod:`hmmgait.graph.cadence`): the HMM's 64-state mask and its
calibrated C64 emissions (``scores.emission_log_probs()``, as ``hmm-*``),
with each (pose, view) expanded into (cadence bin, sub-step) sub-states so
that a pose lasts an Erlang number of frames set by the walker's cadence
instead of a geometric one, and the cadence drifts by at most one bin per
pose.  Exact inference: ``cadence-viterbi`` (MAP path over the expanded
chain, reported as its 64-state path: it never leaves the mask),
``cadence-smooth`` (per-frame arg-max of the smoothed 64-state marginals)
and ``cadence-lag`` (fixed-lag smoother, ``lag`` frames late: online).

Every decoder also returns the posterior over cadence: per frame the
posterior mean in steps per second (two steps per gait cycle) and its
5–95 % interval (``Decoding.cadence_steps_per_s``,
``cadence_interval_steps_per_s``), and for the whole video the same from
the frames' pooled posterior (``info["cadence_steps_per_s"]``).  The
log-likelihood of the scores under the model is ``info["log_likelihood"]``
(for comparing models; ``log_prob`` is the path's for Viterbi).

How the defaults were chosen: see ``experiments/durations.py`` and the
class docstring of :class:`Cadence`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from hmmgait.decode.base import (DecoderConfig, check_init_state, check_scores, choice,
                                 fraction, non_negative, non_negative_int, positive_int)
from hmmgait.decode.registry import register
from hmmgait.decode.result import Decoding
from hmmgait.decode.scores import CostMeter
from hmmgait.errors import HmmgaitError
from hmmgait.graph import cadence as C
from hmmgait.graph.transitions import DEFAULT_FPS, DEFAULT_P_TURN

__all__ = ["Cadence", "CADENCE_MODES", "cadence_summary"]

CADENCE_MODES = ("viterbi", "smooth", "lag")
#: the interval reported with every cadence estimate
INTERVAL = (0.05, 0.95)


def cadence_summary(cadence_post, cadences_hz):
    """Per-frame posterior mean and 5–95 % interval (steps/s), and the video's
    pooled estimate ``{"mean", "median", "q05", "q95"}`` (steps/s)."""
    c = np.asarray(cadences_hz, float)
    mean = 2.0 * cadence_post @ c
    interval = 2.0 * C.cadence_quantiles(cadence_post, c, INTERVAL)
    pooled = cadence_post.mean(0)
    q = 2.0 * C.cadence_quantiles(pooled, c, (INTERVAL[0], 0.5, INTERVAL[1]))
    video = {"mean": float(2.0 * pooled @ c), "median": float(q[1]), "q05": float(q[0]),
             "q95": float(q[2])}
    return mean, interval, video


@dataclass(frozen=True)
class Cadence(DecoderConfig):
    """The cadence-aware HMM's decoders (``cadence-viterbi``, ``cadence-smooth``,
    ``cadence-lag``).

    Parameters
    ----------
    mode : {"viterbi", "smooth", "lag"}
    fps : frames per second (None: the source's, else 30).
    cadence_range : (lo, hi) gait cycles per second covered by the bins.
    n_bins : int — cadence bins K (evenly spaced over ``cadence_range``).
    regularity : float in (0, 1] — sub-steps per pose D_k ≈ ρ · mean frames
        per pose (0 → geometric durations as the HMM, 1 → nearly fixed).
    p_change : P(cadence bin ±1) at a pose advance.
    p_turn_minus, p_turn_plus : P(view ⊟1 / ⊞1) given the pose advances.
    evidence_weight : the C64 emissions' exponent (tempering: consecutive
        frames' classifier errors are correlated, so each frame is worth
        less than an independent observation).
    em_iters : int — EM iterations of the cadence prior and ``p_change`` on
        this video before decoding (0: none).
    lag : int — frames of look-ahead (``cadence-lag`` only).
    backend : {"numba", "numpy"} — compiled loops or the numpy reference.
    """

    mode: str = "smooth"
    fps: float | None = None
    cadence_range: tuple = (0.7, 1.3)
    n_bins: int = 7
    regularity: float = 0.8
    p_change: float = 0.1
    p_turn_minus: float = DEFAULT_P_TURN
    p_turn_plus: float = DEFAULT_P_TURN
    evidence_weight: float = 0.5
    em_iters: int = 0
    lag: int = 20
    backend: str = "numba"

    #: fields a mode does not use (not offered as options of that name)
    hidden_fields = {m: ("lag",) for m in ("viterbi", "smooth")}

    def __post_init__(self):
        choice(self.mode, "mode", CADENCE_MODES)
        choice(self.backend, "backend", ("numba", "numpy"))
        if self.fps is not None:
            self._set("fps", non_negative(self.fps, "fps") or None)
        try:
            lo, hi = (float(x) for x in self.cadence_range)
        except (TypeError, ValueError):
            raise HmmgaitError(f"cadence_range must be two numbers (lo, hi) in Hz, got "
                               f"{self.cadence_range!r}") from None
        self._set("cadence_range", (lo, hi))
        self._set("n_bins", positive_int(self.n_bins, "n_bins"))
        self._set("regularity", fraction(self.regularity, "regularity"))
        if self.regularity <= 0:
            raise HmmgaitError("regularity must be > 0 (ρ → 0 is the geometric HMM: use hmm-*)")
        for name in ("p_change", "p_turn_minus", "p_turn_plus"):
            self._set(name, fraction(getattr(self, name), name))
        self._set("evidence_weight", non_negative(self.evidence_weight, "evidence_weight"))
        self._set("em_iters", non_negative_int(self.em_iters, "em_iters"))
        self._set("lag", non_negative_int(self.lag, "lag"))
        self.model()                      # every value checked now, not at decode time

    @property
    def name(self) -> str:
        return f"cadence-{self.mode}"

    def model(self, fps: float | None = None) -> C.CadenceModel:
        """The cadence model at the configured (or the source's) frame rate."""
        rate = self.fps or fps or DEFAULT_FPS
        m = C.CadenceModel.from_gait(rate, self.cadence_range, self.n_bins, self.regularity,
                                     self.p_change, self.p_turn_minus)
        from dataclasses import replace
        return replace(m, p_turn_plus=self.p_turn_plus)

    def decode(self, scores, *, init_state=None) -> Decoding:
        ss = check_scores(scores)
        init_state = check_init_state(init_state, ss)
        meter = CostMeter(scores)
        if not meter.has_c64:
            raise HmmgaitError(f"{self.name} needs C64 scores for its emissions, and these "
                               "scores have no C64 (e.g. the authors' release): use "
                               "cond-viterbi / cond-smooth")
        observed = ~np.asarray(meter.missing, bool)
        emit = meter.emission_log_probs()
        emit = np.where(observed[:, None], self.evidence_weight * np.nan_to_num(emit, nan=0.0),
                        0.0)
        model = self.model()
        info = {}
        t0 = time.perf_counter()
        if self.em_iters > 0:
            model, hist = C.fit_em(model, ss, emit, observed, init_state=init_state,
                                   n_iter=self.em_iters, backend=self.backend)
            info["em_log_likelihoods"] = hist
        graph = C.build_graph(model, ss)
        li = C.expanded_init(model, graph, init_state=init_state)
        if self.mode == "lag":
            post = C.fixed_lag(graph, emit, observed, li, self.lag, self.backend)
            ll = None
        else:
            post = C.smooth(graph, emit, observed, li, self.backend, edge_counts=False)
            ll = post.log_likelihood
        marg = np.asarray(post.marginals, float)
        if self.mode == "viterbi":
            vit = C.viterbi(graph, emit, observed, li, self.backend)
            states, lp = vit.states, vit.log_prob
            # the MAP path's own cadence bin per frame, in steps per second
            info["path_steps_per_s"] = [round(2.0 * float(model.cadences_hz[k]), 4)
                                        for k in vit.cadence_bins]
        else:
            states, lp = np.argmax(marg, axis=1), ll
        seconds = time.perf_counter() - t0
        mean, interval, video = cadence_summary(post.cadence, model.cadences_hz)
        info.update({"model": model.as_dict(), "expanded_states": graph.n_states,
                     "edges": graph.n_edges, "evidence_weight": self.evidence_weight,
                     "backend": self.backend, "log_likelihood": ll,
                     "cadence_steps_per_s": video,
                     "log_prob": ("log P(path, scores)" if self.mode == "viterbi" else
                                  None if self.mode == "lag" else
                                  "log-likelihood of the (tempered) scores")})
        if self.mode == "lag":
            info["lag"] = self.lag
        return Decoding(decoder=self.name, states=states, missing=~observed,
                        confidence=marg[np.arange(len(states)), states], marginals=marg,
                        log_prob=lp, binary_evaluations=meter.binary_evaluations,
                        kernel_seconds=seconds, info=info, state_space=ss,
                        cadence_steps_per_s=mean, cadence_interval_steps_per_s=interval)


for _mode in CADENCE_MODES:
    register(f"cadence-{_mode}", Cadence, mode=_mode)
