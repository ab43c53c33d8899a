"""``pf-heading``: a continuous particle filter over (gait phase, heading, cadence).

State of each particle (DESIGN.md conventions):

* phase φ ∈ [0, 1) — gait cycles since the last left heel strike (DESIGN.md); pose
  P = (round(n_p·φ) mod n_p) + 1;
* heading ψ in degrees, counter-clockwise from the image's +x, not
  quantised; view V = (round(ψ / w) + n_v/2) mod n_v + 1 with w = 360°/n_v
  (45° for the paper's 8 views);
* cadence c in gait cycles per second (Hz);
* optionally (``turn_sd > 0``) a turn rate ω in degrees per gait cycle — a
  slowly drifting rate makes a steady turn cost nothing where a pure heading
  random walk lags behind it, but it overshoots where a turn reverses, so it
  is off by default (measurements under :func:`heading_filter`).

Dynamics per frame (fps frames per second, r = √(n_p·Δφ) the square root of
the pose steps taken)::

    c ← clip(c + σ_c·ε₁, c_min, c_max)                 cadence random walk
    Δφ = max(0, c / fps + σ_φ·ε₂),   φ ← (φ + Δφ) mod 1   phase only moves forward
    ω ← clip(ω + σ_ω·r·ε₄, ±w·n_p)                     (ω ≡ 0 when σ_ω = 0)
    Δψ = clip(ω·Δφ + σ_ψ·r·ε₃, ±w·n_p·Δφ),  ψ ← ψ + Δψ   ≤ one view per pose step

so heading noise accrues per pose step (not per frame) and the heading
cannot turn while the phase stands still — the continuous form of the
graph's rule that views change only when the pose advances.

Evidence of frame t for a particle: the calibrated score of its nearest
pose, interpolated between the two nearest views.  ``view_interpolation=
"cubic"`` (default) runs a Catmull-Rom cubic through the log scores of the
views v−1 … v+2: smooth, equal to the scores at the bin centres, and exact
for log scores quadratic in the view, so a calibrated score profile peaks
between bins where the classifier puts it.  ``"linear"`` (linear in
probability, a mixture of one-bin triangular kernels) is smooth too but its
maximum is always a bin centre, so over many frames it pulls the heading
onto the bins (measured on the synthetic circle s2, h = 10 m: heading RMS
10.1° linear against 7.3° cubic, where even the true views' bin centres are
13.0° off).  The likelihood is tempered (``evidence_weight``, 0.5).  Scores are C64 emissions when the source has a C64;
otherwise each state j gets the mean probability the C4s of its
predecessors give it (the C4 "vote" for j, :func:`c4_vote_log_evidence`).
Missing frames only predict.

With ``lag`` L > 0 each frame is reported L frames late, from the cloud of
frame t + L traced back along the resampling ancestry to frame t (a
fixed-lag smoother on the particles' genealogy, memory L + 1 frames).

Outputs per frame: the weighted circular mean of heading (``heading_deg``,
continuous), and the weighted circular mean of phase turned into a report
that never goes backwards: it advances by the cloud's forward movement,
never less than 0 and never more than one pose step per frame, so the pose
path only stays or advances.  The reported view follows the heading but, as
on the graph, changes by at most one bin and only when the pose advances,
so the discrete path never leaves the graph.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import numpy as np

from hmmgait.decode.particle._common import (check_init_state, check_resampler,
                                             check_scores, effective_sample_size,
                                             log_normalise, resample_indices)
from hmmgait.decode.base import (DecoderConfig, choice, evidence_needs, fraction, lag_frames,
                                 non_negative, non_negative_int, positive_int)
from hmmgait.decode.result import Decoding
from hmmgait.decode.scores import CostMeter
from hmmgait.graph.heading import heading_bin, pose_bin
from hmmgait.graph.transitions import DEFAULT_FPS
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace

__all__ = ["HeadingFilterResult", "heading_filter", "c4_vote_log_evidence", "HeadingFilter",
           "HeadingSmoother", "DEFAULT_LAG_S", "resolved_lag"]


class HeadingFilterResult(NamedTuple):
    """Per-frame output of :func:`heading_filter` (T frames, S states).

    phase : (T,) reported phase in [0, 1) (forward-only, see module doc).
    cycles : (T,) reported phase unwrapped (non-decreasing, in cycles).
    heading_deg : (T,) weighted circular mean heading, degrees in [−180, 180).
    cadence_hz : (T,) weighted mean cadence.
    marginals : (T, S) particle weight of each nearest discrete state.
    states : (T,) discrete path (pose from reported phase, view from heading).
    ess : (T,) effective sample size before resampling.
    resampled : (T,) bool.
    log_likelihood : float, particle estimate.
    """

    phase: np.ndarray
    cycles: np.ndarray
    heading_deg: np.ndarray
    cadence_hz: np.ndarray
    marginals: np.ndarray
    states: np.ndarray
    ess: np.ndarray
    resampled: np.ndarray
    log_likelihood: float



#: pf-heading-lag's default look-ahead (s): ⅔ s, 20 frames at 30 fps
DEFAULT_LAG_S = 2.0 / 3.0


def resolved_lag(lag, fps) -> int:
    """Frames of look-ahead: ``lag`` when given, else :data:`DEFAULT_LAG_S`
    seconds at ``fps`` frames per second (rounded, at least 1)."""
    return lag_frames(lag, fps, DEFAULT_LAG_S)

def c4_vote_log_evidence(cond_log_probs, state_space: StateSpace) -> np.ndarray:
    """(T, S) log of the mean probability the C4s of j's predecessors give j.

    ``cond_log_probs`` is (T, S, 4) ``log P(successor k | i, x_t)``; state j
    is successor k of ``predecessors[j, k]``, so its evidence is
    ``log mean_k P(k | predecessors[j, k], x_t)``.  NaN rows stay NaN.
    """
    c = np.asarray(cond_log_probs, dtype=float)
    pred = state_space.predecessors
    K = pred.shape[1]
    votes = c[:, pred, np.arange(K)[None, :]]                              # (T, S, K)
    m = np.max(votes, axis=2, keepdims=True)
    # a state every predecessor's C4 rules out has evidence −inf, not NaN (−inf − −inf)
    m = np.where(np.isneginf(m), 0.0, m)
    with np.errstate(divide="ignore"):
        return (m[..., 0] + np.log(np.mean(np.exp(votes - m), axis=2)))


_LOG_FLOOR = 30.0


def _catmull_rom(e, pidx, v0, f, n_p, n_v):
    """Log score at fractional view v0 + f (per particle) of pose ``pidx``.

    A Catmull-Rom cubic through the nodes v0−1 … v0+2 (circular): C1-smooth,
    equal to the scores at the bin centres, and exact for scores quadratic
    in the view (a Gaussian profile in log space), so the peak of a
    well-calibrated profile sits where the classifier puts it, between bins.
    """
    p0, p1, p2, p3 = (e[n_p * ((v0 + d) % n_v) + pidx] for d in (-1, 0, 1, 2))
    return p1 + 0.5 * f * ((p2 - p0) + f * ((2 * p0 - 5 * p1 + 4 * p2 - p3)
                                            + f * (3 * (p1 - p2) + p3 - p0)))


def _circ_mean(w, angle_rad):
    return np.arctan2(np.dot(w, np.sin(angle_rad)), np.dot(w, np.cos(angle_rad)))


def _report(t, w, phase, heading, cadence, cyc, out_phase, out_cycles, out_heading,
            out_cadence, n_p, n_v, S):
    """Write frame ``t``'s reported phase/heading/cadence from weighted particles;
    returns (the frame's state marginals (S,), the unwrapped reported cycles)."""
    two_pi = 2 * np.pi
    pidx = pose_bin(phase, n_p)
    state = n_p * heading_bin(heading, n_v) + pidx
    marg = np.bincount(state, weights=w, minlength=S)
    mean_phase = (_circ_mean(w, two_pi * phase) / two_pi) % 1.0
    if t == 0:
        cyc = mean_phase
    else:
        # forward-only report: the cloud's move, within [0, one pose step]
        d = (mean_phase - cyc + 0.5) % 1.0 - 0.5
        cyc += min(max(d, 0.0), 1.0 / n_p)
    out_cycles[t] = cyc
    out_phase[t] = cyc % 1.0
    mean_heading = np.degrees(_circ_mean(w, np.radians(heading)))
    out_heading[t] = (mean_heading + 180.0) % 360.0 - 180.0
    out_cadence[t] = float(np.dot(w, cadence))
    return marg, cyc


def heading_filter(log_evidence, observed=None, config: "HeadingFilter | None" = None, *,
                   state_space: StateSpace = DEFAULT_STATE_SPACE, init_state=None,
                   **fields) -> HeadingFilterResult:
    """Continuous (phase, heading, cadence) particle filter (pure function).

    Parameters
    ----------
    log_evidence : (T, S) float
        Per-state log evidence (C64 emission or C4 vote); rows of missing
        frames are ignored (may be NaN).
    observed : (T,) bool or None — False marks a missing frame.
    config : HeadingFilter or None — the filter's parameters (documented on
        :class:`HeadingFilter`, checked there); ``**fields`` build one, or
        override fields of ``config``.
    state_space : StateSpace
    init_state : int or None — 0-based state *before* frame 1 (as ``dcs``):
        phase and heading drawn uniformly inside its bins (all but
        ``init_spread`` of the particles), then one frame of dynamics; None:
        uniform over phase and heading at frame 1.
    """
    E = np.asarray(log_evidence, dtype=float)
    S, n_p, n_v = state_space.n_states, state_space.n_poses, state_space.n_views
    if E.ndim != 2 or E.shape[1] != S:
        raise HmmgaitError(f"log_evidence must have shape (n_frames, {S}), got {E.shape}")
    T = E.shape[0]
    obs = np.ones(T, bool) if observed is None else np.asarray(observed, dtype=bool)
    if obs.shape != (T,):
        raise HmmgaitError(f"observed must have shape ({T},), got {obs.shape}")
    if np.isnan(E[obs]).any():
        raise HmmgaitError(f"log_evidence has NaN on observed frame "
                           f"{int(np.flatnonzero(obs & np.isnan(E).any(1))[0]) + 1}")
    unknown = sorted(set(fields) - set(HeadingFilter.field_names()))
    if unknown:
        raise HmmgaitError(f"heading_filter got unknown option(s) {unknown}; its options are "
                           f"{HeadingFilter.field_names()}")
    cfg = (HeadingFilter(**fields) if config is None
           else replace(config, **fields) if fields else config)
    seed, N = cfg.seed, cfg.n_particles
    fps = DEFAULT_FPS if cfg.fps is None else cfg.fps
    (lo, hi), (ilo, ihi) = cfg.cadence_range, cfg.cadence_init
    cadence_sd, phase_sd, heading_sd, turn_sd = (cfg.cadence_sd, cfg.phase_sd, cfg.heading_sd,
                                                 cfg.turn_sd)
    reset_prob, init_spread, evidence_weight = cfg.reset_prob, cfg.init_spread, cfg.evidence_weight
    ess_threshold = cfg.ess_threshold
    resample_fn = check_resampler(cfg.resampler)
    init_state = check_init_state(init_state, state_space)
    cubic = cfg.view_interpolation == "cubic"

    vw = 360.0 / n_v                  # degrees per view bin
    half = n_v // 2
    rng = np.random.default_rng(seed)
    if init_state is None:
        phase = rng.random(N)
        heading = rng.random(N) * 360.0 - 180.0
    else:
        p0, v0 = state_space.pose(init_state) - 1, state_space.view(init_state) - 1
        phase = ((p0 + rng.random(N) - 0.5) / n_p) % 1.0
        heading = (v0 - half + rng.random(N) - 0.5) * vw
        # a share of the cloud ignores the given state, so that a wrong one
        # is outvoted by the evidence instead of trapping the filter (the
        # heading turns ≤ 45° per pose step: from the opposite view the cloud
        # could never walk back against the evidence)
        anywhere = np.flatnonzero(rng.random(N) < init_spread)
        phase[anywhere] = rng.random(anywhere.size)
        heading[anywhere] = rng.random(anywhere.size) * 360.0 - 180.0
    cadence = ilo + (ihi - ilo) * rng.random(N)
    turn = np.zeros(N)
    log_w = np.full(N, -np.log(N))
    out_phase = np.zeros(T)
    out_cycles = np.zeros(T)
    out_heading = np.zeros(T)
    out_cadence = np.zeros(T)
    marginals = np.zeros((T, S))
    ess = np.zeros(T)
    resampled = np.zeros(T, dtype=bool)
    log_lik = 0.0
    cyc = 0.0
    lag = min(resolved_lag(cfg.lag, fps), max(T - 1, 0))
    B = lag + 1
    if lag > 0:
        # ring buffers over the last lag + 1 frames (memory flat in T): the
        # particles after each frame's update, and for each buffered frame r
        # the ancestor map of the current cloud (particle j now descends from
        # particle anc[r % B][j] of frame r), composed once per resampling
        # instead of traced back through every frame for every report
        h_phase, h_heading, h_cadence = np.zeros((B, N)), np.zeros((B, N)), np.zeros((B, N))
        anc = np.tile(np.arange(N), (B, 1))

    def report_lagged(r, w):
        # frame r from the current particles, weighted as now and traced back
        # to their ancestors at r
        a = anc[r % B]
        return _report(r, w, h_phase[r % B][a], h_heading[r % B][a], h_cadence[r % B][a],
                       cyc, out_phase, out_cycles, out_heading, out_cadence, n_p, n_v, S)
    # resampling draws from its own stream, derived from the seed
    resample_rng = np.random.default_rng(int(rng.integers(2 ** 32)))
    for t in range(T):
        if t > 0 or init_state is not None:      # init_state is before frame 1
            z = rng.standard_normal((4, N))
            # np.minimum/maximum, not np.clip: clip's dispatch costs more than
            # the arithmetic on 1000 particles
            cadence = np.minimum(np.maximum(cadence + cadence_sd * z[0], lo), hi)
            dphi = np.maximum(cadence / fps + phase_sd * z[1], 0.0)
            phase = (phase + dphi) % 1.0
            lim = vw * n_p * dphi
            root = np.sqrt(n_p * dphi)
            if turn_sd > 0:
                turn = np.minimum(np.maximum(turn + turn_sd * root * z[3], -vw * n_p), vw * n_p)
            heading = heading + np.minimum(np.maximum(turn * dphi + heading_sd * root * z[2],
                                                      -lim), lim)
            heading = (heading + 180.0) % 360.0 - 180.0
            if reset_prob > 0:
                lost = np.flatnonzero(rng.random(N) < reset_prob)
                phase[lost] = rng.random(lost.size)
                heading[lost] = rng.random(lost.size) * 360.0 - 180.0
                turn[lost] = 0.0
        pidx = pose_bin(phase, n_p)
        u = heading / vw + half
        if obs[t]:
            v0 = np.floor(u)
            f = u - v0
            v0 = v0.astype(np.int64)
            e_max = E[t].max()
            # floor far-off scores so one hopeless view cannot fling the
            # cubic's slope (and the likelihood between two good views)
            e = np.maximum(E[t] - e_max, -_LOG_FLOOR)
            if cubic:
                ll = _catmull_rom(e, pidx, v0, f, n_p, n_v)
            else:
                lik = (1.0 - f) * np.exp(e[n_p * (v0 % n_v) + pidx]) + \
                    f * np.exp(e[n_p * ((v0 + 1) % n_v) + pidx])
                ll = np.log(lik)
            ll = evidence_weight * ll
            log_w, lse = log_normalise(log_w + ll)
            if not np.isfinite(lse):
                raise HmmgaitError(f"frame {t + 1}: every particle has zero weight")
            log_lik += lse + evidence_weight * e_max
        w = np.exp(log_w)
        w /= w.sum()
        if lag > 0:
            h_phase[t % B], h_heading[t % B], h_cadence[t % B] = phase, heading, cadence
            anc[t % B] = np.arange(N)
            if t >= lag:
                marginals[t - lag], cyc = report_lagged(t - lag, w)
        else:
            marginals[t], cyc = _report(t, w, phase, heading, cadence, cyc, out_phase,
                                        out_cycles, out_heading, out_cadence, n_p, n_v, S)
        ess[t] = effective_sample_size(w)
        if ess[t] < ess_threshold * N and t < T - 1:
            idx = resample_indices(resample_fn, w, resample_rng)
            phase, heading, cadence, turn = phase[idx], heading[idx], cadence[idx], turn[idx]
            log_w = np.full(N, -np.log(N))
            resampled[t] = True
            if lag > 0:
                anc = anc[:, idx]
    if lag > 0:
        # fixed-lag smoothing: each frame was reported from the particles
        # `lag` frames later (what the filter believes about it once it has
        # seen them: no lag behind a turn or a cadence change); the last
        # frames from the final particles
        for r in range(T - lag, T):
            marginals[r], cyc = report_lagged(r, w)

    poses0 = pose_bin(out_cycles, n_p)
    target_views = heading_bin(out_heading, n_v)
    views0 = np.empty(T, dtype=np.int64)
    views0[0] = target_views[0]
    for t in range(1, T):
        v = views0[t - 1]
        if poses0[t] != poses0[t - 1]:
            step = (target_views[t] - v + half) % n_v - half       # signed, shortest way
            v = (v + int(np.clip(step, -1, 1))) % n_v
        views0[t] = v
    states = n_p * views0 + poses0
    return HeadingFilterResult(out_phase, out_cycles, out_heading, out_cadence, marginals, states,
                               ess, resampled, float(log_lik))


@dataclass(frozen=True)
class HeadingFilter(DecoderConfig):
    """Continuous-heading particle filter (registry name ``pf-heading``) and the
    parameters of :func:`heading_filter`.

    Parameters
    ----------
    seed : int
    n_particles : int
    evidence : {"auto", "c64", "c4"} — "auto": C64 emissions if the scores
        have a C64, else the C4 vote (:func:`c4_vote_log_evidence`).
    fps : float or None — frames per second; None: the source's frame rate,
        else :data:`~hmmgait.graph.transitions.DEFAULT_FPS`.
    init_spread : float — share of the particles drawn uniformly even when
        ``init_state`` is given (default 0.1), so that a wrong initial label
        is outvoted by the evidence.  Measured on s2 (h = 10 m) from label 1
        (opposite view, two poses off): with 0 the filter never recovers
        (98.5 % pose error), with 0.1 it recovers (see the report).
    cadence_range : (lo, hi) Hz — hard bounds of the cadence random walk
        (adult walking: roughly 0.75–1.25 gait cycles per second).
    cadence_init : (lo, hi) Hz — uniform initial cadence.
    cadence_sd : float — Hz per frame, random-walk step of the cadence.
    phase_sd : float — cycles per frame, noise on the phase increment.
    heading_sd : float — degrees per √(pose step) of heading diffusion.
    turn_sd : float — degrees per cycle per √(pose step): drift of the turn
        rate; 0 (default) drops the turn-rate state (a pure heading random
        walk).  A turn rate removes the lag on a steady circle (scripted
        turn: 2° against 5.6° RMS) but overshoots where a figure-8 reverses
        (s3: heading RMS 56° against 14.5°), so it is off unless asked for.
    evidence_weight : float — exponent on the likelihood.  0.5 by default:
        consecutive frames are nearly the same image, so their classifier
        errors are correlated and a product of per-frame calibrated
        likelihoods is overconfident.  Measured on the synthetic figure-8
        (s3, seeds 0–2, heading RMS): with 1.0 the default works (13–15°)
        but heading_sd 5, 14 or 20 lets the cloud follow a front/back-
        mirrored branch for ~12 % of the frames on most runs (55–60°), and
        more particles do not help; with 0.5 all of those track (13–18°).
    reset_prob : float — per-frame probability that a particle forgets its
        phase and heading (redrawn uniformly), a "kidnapped walker" escape.
        0 by default: on s3 it made the mirrored branch *more* likely.
    view_interpolation : {"cubic", "linear"} — see the module docstring.
    resampler, ess_threshold : as for the discrete filter.
    lag : int or None — frames of look-ahead (None: :data:`DEFAULT_LAG_S`
        seconds at ``fps``, :func:`resolved_lag`): 0 (default) reports each frame as it is
        filtered; L > 0 reports frame t from the particles of frame t + L
        traced back to their ancestors (fixed-lag smoothing; ``pf-heading-lag``,
        :class:`HeadingSmoother`).  The filter's draws do not depend on it.

    ``decode`` returns a Decoding with ``heading_deg`` (T,) continuous,
    ``states`` the discrete path (pose from phase, view from heading),
    ``confidence`` the particle weight of the chosen state,
    ``info["phase"]`` and ``info["cadence_hz"]``.
    """

    seed: int = 0
    n_particles: int = 1000
    evidence: str = "auto"
    fps: float | None = None
    cadence_range: tuple = (0.75, 1.25)
    cadence_init: tuple = (0.9, 1.1)
    cadence_sd: float = 0.01
    phase_sd: float = 0.01
    heading_sd: float = 10.0
    turn_sd: float = 0.0
    reset_prob: float = 0.0
    init_spread: float = 0.1
    evidence_weight: float = 0.5
    view_interpolation: str = "cubic"
    resampler: str = "systematic"
    ess_threshold: float = 0.5
    lag: int | None = 0

    name = "pf-heading"
    #: the scores it may ask for, by its ``evidence`` choice
    needs = property(evidence_needs)

    def __post_init__(self):
        self._set("seed", non_negative_int(self.seed, "seed"))
        self._set("n_particles", positive_int(self.n_particles, "n_particles"))
        choice(self.evidence, "evidence", ("auto", "c64", "c4"))
        if self.fps is not None:
            fps = non_negative(self.fps, "fps")
            if fps <= 0:
                raise HmmgaitError(f"fps must be a positive number, got {self.fps!r}")
            self._set("fps", fps)
        for name in ("cadence_range", "cadence_init"):
            v = getattr(self, name)
            try:
                lo, hi = (float(x) for x in v)
            except (TypeError, ValueError):
                raise HmmgaitError(f"{name} must be two numbers (lo, hi) in Hz, "
                                   f"got {v!r}") from None
            self._set(name, (lo, hi))
        (lo, hi), (ilo, ihi) = self.cadence_range, self.cadence_init
        if not 0 < lo <= hi or not lo <= ilo <= ihi <= hi:
            raise HmmgaitError(f"need 0 < cadence_range[0] ≤ cadence_init ≤ cadence_range[1], "
                               f"got cadence_range={self.cadence_range}, "
                               f"cadence_init={self.cadence_init}")
        for name in ("cadence_sd", "phase_sd", "heading_sd", "turn_sd", "evidence_weight"):
            self._set(name, non_negative(getattr(self, name), name))
        for name in ("reset_prob", "init_spread", "ess_threshold"):
            self._set(name, fraction(getattr(self, name), name))
        choice(self.view_interpolation, "view_interpolation", ("cubic", "linear"))
        check_resampler(self.resampler)
        if self.lag is not None:              # None: DEFAULT_LAG_S at the source's rate
            self._set("lag", non_negative_int(self.lag, "lag"))

    def filter_options(self) -> dict:
        """The keyword arguments of :func:`heading_filter` this configuration sets."""
        skip = {"evidence"}
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}
        out["fps"] = DEFAULT_FPS if self.fps is None else self.fps
        out["lag"] = resolved_lag(self.lag, out["fps"])
        return out

    def decode(self, scores, *, init_state=None) -> Decoding:
        state_space = check_scores(scores)
        init_state = check_init_state(init_state, state_space)
        scores = CostMeter(scores)
        evidence = self.evidence
        if evidence == "auto":
            evidence = "c64" if scores.has_c64 else "c4"
        if evidence == "c64":
            if not scores.has_c64:
                raise HmmgaitError("evidence='c64' but these scores have no C64: use "
                                   "evidence='c4'")
            E = scores.emission_log_probs()
        else:
            E = c4_vote_log_evidence(scores.conditional_log_probs(), state_space)
        observed = ~np.asarray(scores.missing, dtype=bool)
        opts = self.filter_options()
        t0 = time.perf_counter()
        res = heading_filter(E, observed, self, state_space=state_space, init_state=init_state)
        seconds = time.perf_counter() - t0
        T = res.states.shape[0]
        extra = {k: (list(v) if isinstance(v, tuple) else v) for k, v in opts.items()
                 if k not in ("seed", "n_particles", "fps")}
        return Decoding(
            decoder=self.name, states=res.states, missing=~observed,
            confidence=res.marginals[np.arange(T), res.states], marginals=res.marginals,
            log_prob=res.log_likelihood, binary_evaluations=scores.binary_evaluations,
            kernel_seconds=seconds, heading_deg=res.heading_deg, state_space=state_space,
            info={"log_prob": "particle estimate of the log-likelihood of the observations",
                  "evidence": evidence, "n_particles": self.n_particles, "fps": opts["fps"],
                  "phase": res.phase.tolist(), "cadence_hz": res.cadence_hz.tolist(),
                  "resample_count": int(res.resampled.sum()),
                  "mean_ess": float(res.ess.mean()), "seed": self.seed, **extra})


@dataclass(frozen=True)
class HeadingSmoother(HeadingFilter):
    """``pf-heading-lag``: :class:`HeadingFilter` reported ``lag`` frames late.

    The same filter, run forward with the same draws; frame t is reported
    from the particles of frame t + ``lag``, weighted as there and traced
    back to their ancestors at t (fixed-lag smoothing along the particles'
    genealogy).  On a turn the filter's heading trails the walker and its
    phase trails a change of cadence; what the cloud believes about frame t
    once it has seen ``lag`` more frames does not.  By default (``lag`` None)
    the look-ahead is :data:`DEFAULT_LAG_S` = ⅔ s, under one gait cycle, at
    the source's measured frame rate: 20 frames at 30 fps, 17 at 25 fps (a
    lag counted in frames would look further ahead in a slower video); an
    integer sets it in frames.  The memory is ``lag + 1`` frames of
    particles, flat in the video's length; the latency is ``lag`` frames.
    """

    lag: int | None = None

    name = "pf-heading-lag"
