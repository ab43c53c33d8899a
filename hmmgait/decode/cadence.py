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

Sub-bin heading (option ``view_cells`` R): each 45° view bin is split
into R heading cells (the graph on 8R headings: a pose advance moves the
heading by at most one cell, so the view by at most one bin — the 64-state
path stays on the mask); a cell's emission is the C64 log score
interpolated between the view bins at the cell's centre by a Catmull-Rom
cubic (as ``pf-heading`` does for its continuous heading), so a walker
between two bins is seen as such, and a view change is timed by where the
heading crosses the bin edge rather than by which bin's score is larger on
one frame.  R = 1 is the plain 64-state mask.

Turn lead (option ``turn_lead`` L frames, default :data:`TURN_LEAD` = 0,
off): in a turn the synthetic walker's C64 view leads the path's heading —
its trunk twists into the turn (synth/walker.py: thorax yaw 0.4·κ rad,
4.6° on the r = 5 m circle).  Measured on s2 h = 10 m seeds 0–2 (earlier
bank): cadence-smooth and pf-heading-lag both change view 6–13 frames early
at V1→V2 and V2→V3 on every seed, and the C64's posterior mean heading is
3–5° ahead of the truth in six of the eight views; durations do not cause
it (the decoded view dwell times match the truth's), the evidence does.
With L > 0, frame t's heading cells read the C64 cubic at u + s_t with
s_t = clip(L · ω_t, ±½ bin), ω_t the heading rate (view bins per frame)
of a heading-only HMM over the cells, smoothed and differentiated by a
Gaussian of ``turn_sigma`` frames (:func:`heading_rate`, O(T · cells));
the chain and its exact inference are unchanged, the shift is a covariate
of the emissions.  On a straight walk ω ≈ 0 and nothing moves.  L is not
fitted by EM: the tempered log-likelihood falls slowly with L (s2 seed 0:
654.7 at L = 0, 653.5 at 5, 649.1 at 10).

Why it is off by default (48-a-class bank, cadence-smooth e_view with TE
%, 2026-12-21): the lead is the synthetic walker's, and the recorded
walker does not have it.  L = 0 / 1 / 2 / 3 / 5: s2 seeds 0–2 3.88 / 3.79
/ 3.54 / 3.00 / 3.00, s3 seeds 0–2 4.80 / 4.08 / 3.61 / 3.27 / 2.93, the
figure-8 capture (h 10 m, d 30 m) 15.8 / 16.2 / 18.4 / 24.1 / 27.1, its
same-path control (our walker on the capture's path) 12.4 / 12.8 / 12.8 /
12.8 / 13.5; e_pose within 0.2 of each other everywhere; end-on walks
unchanged (no turn).  No L helps every bed, so the default is the model
without it; ``turn_lead=5`` is the setting for our synthetic walker on
the r = 5 m circles.  Off in ``cadence-lag`` (the smoothed rate looks
ahead).

C4 vote (option ``c4_weight`` w, default 0): the emission of state j gains
w · log mean_k P_C4(k | pred_k(j), x_t) (``pf-heading``'s C4 vote, each
frame's best state at 0), before tempering.  With the earlier 32-a-class
bank the C4s told the mirrored end-on view apart where the C64 did not,
and w = 3 put cadence-smooth right on all 16 toward/away walks.  With the
48-a-class bank (2026-12-21) it no longer does: on away seeds 4 and 7 the
whole walk's C64 evidence favours the mirror by 153 and 497 nats and the
C4 vote favours the truth by only 3 and 0.5 nats, so w = 1 or 3 leaves
both on the mirror (as every decoder that reads these scores; the
image-motion cue, ``evaluate --motion-cue 1``, puts all 16 right), and it
costs on the circles and the capture (e_view w = 0 / 1 / 3, measured at
turn_lead 5: s2 3.00 / 3.46 / 3.67, s3 2.93 / 3.05 / 3.17, capture 27.1 /
27.1 / 29.0) and 384 more binary learners per frame; hence off by default.

Decision (``decision``, smoother and fixed lag): a frame's view is the arg-max
of its view marginal (the 64 marginals summed over poses), then its pose the
most probable in that view — the choice that minimises the expected number
of view errors (the e_view figure), where the arg-max of the 64 can pick a
view whose one pose is sharp while the other view holds more mass.  The
frame's pose is rarely changed by it.  Measured (cadence-smooth, e_pose /
e_view with TE %, 2026-12-24, 48-a-class bank; joint arg-max → view first):
s2 h 10 m seeds 0–2 5.79 / 3.79 → 5.79 / 3.58, s3 5.81 / 4.02 → 5.79 / 4.01,
the figure-8 capture (h 10 m, d 30 m) 17.29 / 16.17 → 17.29 / 16.17, its
same-path control 10.15 / 14.29 → 10.90 / 13.16.  In ``cadence-lag`` it
helped s2 (3.92 → 3.71) and s3 (2.93 → 2.76) but cost the capture (24.44
→ 25.19), so the fixed lag keeps the joint arg-max by default.  What it cannot fix: every
view error left on these beds is one bin, in a turn, within 10 frames of a
true view change, early on the synthetic circles (the walker's trunk leads
the path, "Turn lead") and late on the capture; and the truth's view
changes fall between pose advances (7 of 10 on s2 seed 0), where the mask
lets a view change only with a pose.  Tried on the same beds and not kept
(cadence-smooth e_view s2 / s3 / capture / control, view-first decision
3.58 / 4.02 / 16.17 / 13.16): a heading random walk in time (a view may
change on any tick, 27°/√s) 3.75 / 4.00 / 18.05 / 13.53 (joint arg-max);
cells' likelihoods mixed linearly between the two bins instead of the
cubic on log scores 3.67 / 3.89 / 16.54 / 12.41; the view part of the C64
score (log Σ_poses) weighted 0.75 or 0.5 of the pose part 3.54 / 3.95 /
16.92 / 13.53 and 3.21 / 4.16 / 16.17 / 12.78; p_turn 0.1 / 0.3, 5 cells,
evidence_weight 0.5, a one-sided p_turn (0.3 / 0.05, what EM of the turn
moves would drift to): each moves one bed 1–3 frames either way.

Low frame rates (:mod:`hmmgait.graph.cadence`, "Low frame rates"): below
20 fps a frame is several ticks of the chain (two at 10 fps), so a pose may
last less than a frame and a frame may advance two poses along the mask.
Every third frame of s2 (h 10 m, seeds 0–2) decoded at 10 fps
(``experiments/low_fps.py``, 2026-12-24, 48-a-class bank): cadence-smooth
e_pose / e_view with TE 8.4 / 3.4 % against 5.8 / 3.6 at 30 fps; the
Viterbi path degrades more (19.7 / 3.0 against 8.2 / 4.3); below 2.5 fps
(two frames a cycle at 1.25 Hz) it refuses.  The real 10 fps clip
example_01 decodes (41 frames of its longest walker, 1.97 steps/s).

Every decoder also returns the posterior over cadence: per frame the
posterior mean in steps per second (two steps per gait cycle) and its
5–95 % interval (``Decoding.cadence_steps_per_s``,
``cadence_interval_steps_per_s``), and for the whole video the same from
the frames' pooled posterior (``info["cadence_steps_per_s"]``).  The
log-likelihood of the scores under the model is ``info["log_likelihood"]``
(for comparing models; ``log_prob`` is the path's for Viterbi).

How the defaults were chosen (the 32-a-class HOG bank of 2026-12-18,
cadence-smooth, e_pose / e_view with TE %, s2 h = 10 m seeds 0–1 unless
said): evidence_weight 0.5 → 6.2/6.1, 1.0 → 6.4/5.8 (seed 0), 0.3 →
5.8/6.1; regularity 0.5 → 10.4 (seed 0: durations too loose), 0.8 → 5.8,
1.0 → 5.8; p_turn 0.02–0.1 no change on one view cell; view_cells 1 →
6.2/6.1, 2 → 5.5/5.9, 3 → 5.8/5.5 (p_turn 0.2: 5.8/5.6); with view_cells
3, p_turn 0.2, weight 0.3: 5.5/5.1. 7 bins over 0.7–1.3 Hz against 5 over
0.75–1.25 (pf-heading's range), s2 seeds 0–2 + s3 seed 0: 5.6/5.0 against
5.6/4.9, so 5 (3264 expanded states, 12480 edges). The view errors left
are almost all one bin ahead of the truth on the circle (the C64 leads the
hips' heading in a turn): a filter lags and so scores better on the view
(cadence-lag lag 0: 8.1/3.8, lag 4: 6.7/3.9, lag 10: 6.2/5.2; smoother
5.8/5.5) — ``lag`` is 4 frames at 30 fps (:data:`CADENCE_LAG_S`, a time).
EM (em_iters 3) changes little (5.4/5.0 against 5.6/5.0) at 3× the time.
``experiments/durations.py`` has the per-scenario comparison.

Measured on s2 h = 10 m seeds 0–2 (32-a-class bank): the video's cadence
(median [5 %, 95 %], steps/s) 1.75 [1.63, 1.87], 1.74 [1.50, 1.87], 1.73
[1.46, 1.86] against the walkers' true 1.82, 1.73, 1.71 (from the labels'
phase); untempered (evidence_weight 1, view_cells 1) the model's
log-likelihood of the C64 scores is 105–110 nats above the geometric HMM's
on each 787-frame video.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from hmmgait.decode.base import (DecoderConfig, check_init_state, check_scores, choice,
                                 fraction, lag_frames, non_negative, non_negative_int,
                                 positive_int)
from hmmgait.decode.result import Decoding
from hmmgait.decode.scores import CostMeter
from hmmgait.errors import HmmgaitError
from hmmgait.graph import cadence as C
from hmmgait.graph.states import StateSpace
from hmmgait.graph.transitions import DEFAULT_FPS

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


#: ``cadence-lag``'s default look-ahead (s): 2/15 s, the 4 frames it had at 30 fps
#: (module docstring: a filter lags the C64's early view changes in a turn)
CADENCE_LAG_S = 4.0 / 30.0

#: ``turn_lead`` default (frames): off, module docstring "Turn lead" (why)
TURN_LEAD = 0.0

#: far-off scores are floored this far (nats) below the frame's best before
#: interpolation, so one hopeless view cannot fling the cubic (as pf-heading)
LOG_FLOOR = 30.0


def c4_vote(meter, ss: StateSpace, name: str = "cadence"):
    """(T, S) log of the mean probability the C4s of j's predecessors give j
    (``pf-heading``'s C4 vote), shifted so each frame's best state is 0;
    NaN on missing frames.  Charges every C4 on the observed frames."""
    from hmmgait.decode.particle.heading import c4_vote_log_evidence

    try:
        cond = meter.conditional_log_probs()
    except HmmgaitError as err:
        raise HmmgaitError(f"{name}: c4_weight > 0 needs the C4 scores ({err}); use "
                           "c4_weight=0") from None
    v = c4_vote_log_evidence(cond, ss)
    with np.errstate(invalid="ignore"):
        return v - np.max(np.where(np.isfinite(v), v, -np.inf), axis=1, keepdims=True)


def view_first_states(marg, ss: StateSpace):
    """(T,) states from (T, S) marginals: the view of largest marginal (summed
    over poses), then the most probable pose in that view (module docstring,
    "Decision": the per-frame choice with the fewest expected view errors)."""
    m = np.asarray(marg, float).reshape(-1, ss.n_views, ss.n_poses)
    v = np.argmax(m.sum(axis=2), axis=1)
    p = np.argmax(m[np.arange(m.shape[0]), v], axis=1)
    return ss.n_poses * v + p


def cell_state_space(ss: StateSpace, cells: int) -> StateSpace:
    """The graph on ``n_views · cells`` headings (same poses)."""
    return ss if cells == 1 else StateSpace(ss.n_poses, ss.n_views * cells)


def cell_emissions(emit, ss: StateSpace, cells: int, shift=None):
    """(T, n_poses · n_views · R) log scores of the heading cells.

    Cell h = j·R + r of view j (0-based) is centred at view coordinate
    u = j − ½ + (r + ½)/R; its score is the Catmull-Rom cubic through the
    (floored) log scores of views ⌊u⌋−1 … ⌊u⌋+2 at u (exact at bin centres,
    so R = 1 returns ``emit``).  ``shift`` (T,) in view bins, optional: frame
    t reads the cubic at u + shift[t] instead (the turn lead, module
    docstring).  Layout as a :class:`StateSpace` with n_views·R views:
    index n_poses·h + (pose − 1).
    """
    if cells == 1 and shift is None:
        return emit
    T = emit.shape[0]
    n_p, n_v = ss.n_poses, ss.n_views
    e = emit.reshape(T, n_v, n_p)
    e = np.maximum(e, e.max(axis=(1, 2), keepdims=True) - LOG_FLOOR)
    h = np.arange(n_v * cells)
    u = h // cells - 0.5 + (h % cells + 0.5) / cells
    if shift is None or not np.any(shift):
        # the cubic is linear in its four nodes: one (8R × 8) interpolation matrix
        v0 = np.floor(u).astype(int)
        w = _catmull_rom(u - v0)                                    # (4, 8R)
        W = np.zeros((n_v * cells, n_v))
        for d in range(4):
            np.add.at(W, (h, (v0 + d - 1) % n_v), w[d])
        out = np.matmul(W, e)                                       # (T, 8R, n_p)
        return out.reshape(T, n_v * cells * n_p)
    uu = u[None, :] + np.asarray(shift, float)[:, None]             # (T, 8R)
    v0 = np.floor(uu).astype(int)
    w = _catmull_rom(uu - v0)                                       # (4, T, 8R)
    # per-frame (8R × 8) interpolation matrices, then one batched product
    W = np.zeros((T * n_v * cells, n_v))
    rows = np.arange(T * n_v * cells)
    for d in range(4):
        W[rows, ((v0 + d - 1) % n_v).ravel()] += w[d].ravel()
    out = np.matmul(W.reshape(T, n_v * cells, n_v), e)              # (T, 8R, n_p)
    return out.reshape(T, n_v * cells * n_p)


def _catmull_rom(f):
    """(4, …) weights of the nodes −1, 0, 1, 2 of the Catmull-Rom cubic at f ∈ [0, 1)."""
    return np.stack([0.5 * (-f + 2 * f ** 2 - f ** 3), 1 + 0.5 * (-5 * f ** 2 + 3 * f ** 3),
                     0.5 * (f + 4 * f ** 2 - 3 * f ** 3), 0.5 * (-f ** 2 + f ** 3)])


#: the heading track's cell-only HMM: P(heading cell ±1) per frame, each way
TRACK_P_MOVE = 0.05


def heading_rate(cell_emit, ss: StateSpace, cells: int, sigma: float = 10.0,
                 p_move: float = TRACK_P_MOVE):
    """(T,) the smoothed rate of heading change, view bins per frame.

    A heading-only HMM over the n_views·R cells (evidence: each cell's
    score summed over poses; the cell moves ±1 with ``p_move`` per frame),
    forward–backward in numpy, O(T · cells); its posterior circular mean
    heading, unwrapped, is differentiated by a Gaussian derivative filter
    of ``sigma`` frames.  Missing frames carry no evidence (zero rows).
    """
    from scipy.ndimage import gaussian_filter1d

    T = cell_emit.shape[0]
    H = ss.n_views * cells
    e = np.asarray(cell_emit, float).reshape(T, H, ss.n_poses)
    m = e.max(axis=2, keepdims=True)
    le = m[..., 0] + np.log(np.exp(e - m).sum(axis=2))
    L = np.exp(le - le.max(axis=1, keepdims=True))                  # (T, H), row max 1
    idx = np.arange(H)
    if not 0 <= p_move <= 0.5:
        raise HmmgaitError(f"p_move must be in [0, 0.5], got {p_move}")
    from hmmgait.graph import _cadence_loops as loops
    gamma = np.empty((T, H))
    loops.ring_smooth(np.ascontiguousarray(L), float(p_move), gamma)
    z = gamma @ np.exp(2j * np.pi * idx / H)
    track = np.unwrap(np.angle(z)) * ss.n_views / (2 * np.pi)      # view bins, unwrapped
    if T < 2:
        return np.zeros(T)
    return gaussian_filter1d(track, float(sigma), order=1, mode="nearest")


def turn_shift(cell_emit, ss: StateSpace, cells: int, lead: float, sigma: float):
    """(T,) view-bin shift lead · (heading rate), clipped to ±½ bin (module docstring)."""
    rate = heading_rate(cell_emit, ss, cells, sigma)
    return np.clip(float(lead) * rate, -0.5, 0.5)


def to_views(x, ss: StateSpace, cells: int):
    """(T, n_poses · n_views · R) cell marginals → (T, S) state marginals."""
    if cells == 1:
        return x
    T = x.shape[0]
    return x.reshape(T, ss.n_views, cells, ss.n_poses).sum(2).reshape(T, ss.n_states)


def cell_state_to_state(fine, ss: StateSpace, cells: int):
    """Heading-cell state indices → 64-state indices."""
    fine = np.asarray(fine, np.int64)
    return ss.n_poses * ((fine // ss.n_poses) // cells) + fine % ss.n_poses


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
    p_turn_minus, p_turn_plus : P(heading cell −1 / +1) given the pose advances.
    view_cells : int — heading cells R per view bin (module docstring).
    evidence_weight : the C64 emissions' exponent (tempering: consecutive
        frames' classifier errors are correlated, so each frame is worth
        less than an independent observation).
    em_iters : int — EM iterations of the cadence prior and ``p_change`` on
        this video before decoding (0: none).
    lag : int or None — frames of look-ahead (``cadence-lag`` only); None
        (default): :data:`CADENCE_LAG_S` = 2/15 s ≈ 0.13 s at the source's
        measured frame rate (``fps``, else 30): 4 frames at 30 fps, 3 at 25 fps,
        1 at 10 fps (:func:`~hmmgait.decode.base.lag_frames`).
    turn_lead : float — frames by which the C64's view leads the path's
        heading in a turn (module docstring, "Turn lead"); 0: off.  Not in
        ``cadence-lag`` (the heading rate is smoothed over future frames).
    turn_sigma : float — frames, the Gaussian derivative filter's width for
        the heading rate.
    c4_weight : float — weight of the C4 bank's vote (module docstring, "C4
        vote"); 0 (default): the C64 alone, 2016 binary learners per frame.
    decision : {"view", "joint"} or None — how ``cadence-smooth`` /
        ``cadence-lag`` pick a frame's state from its marginals: "view" the
        view with the largest view marginal, then that view's most probable
        pose (module docstring, "Decision"); "joint" the arg-max of the 64.
        None (default): "view" for the smoother, "joint" for the fixed lag
        (there "view" cost the capture 2 frames of view).
    backend : {"numba", "numpy"} — compiled loops or the numpy reference.
    """

    mode: str = "smooth"
    fps: float | None = None
    cadence_range: tuple = (0.75, 1.25)
    n_bins: int = 5
    regularity: float = 0.8
    p_change: float = 0.1
    p_turn_minus: float = 0.2
    p_turn_plus: float = 0.2
    view_cells: int = 3
    evidence_weight: float = 0.3
    em_iters: int = 0
    lag: int | None = None
    turn_lead: float = TURN_LEAD
    turn_sigma: float = 10.0
    c4_weight: float = 0.0
    decision: str | None = None
    backend: str = "numba"

    #: fields a mode does not use (not offered as options of that name)
    hidden_fields = {"viterbi": ("lag", "decision"), "smooth": ("lag",),
                     "lag": ("turn_lead", "turn_sigma")}
    # emissions from the C64 only (no C4 conditional term)
    @property
    def needs(self) -> frozenset:
        """The C64 for the emissions, and the C4s when their vote is added
        (``c4_weight > 0``)."""
        return frozenset({"c64", "c4"}) if self.c4_weight > 0 else frozenset({"c64"})

    def __post_init__(self):
        choice(self.mode, "mode", CADENCE_MODES)
        choice(self.backend, "backend", ("numba", "numpy"))
        if self.decision is not None:
            choice(self.decision, "decision", ("view", "joint"))
        if self.fps is not None:
            self._set("fps", non_negative(self.fps, "fps") or None)
        try:
            lo, hi = (float(x) for x in self.cadence_range)
        except (TypeError, ValueError):
            raise HmmgaitError(f"cadence_range must be two numbers (lo, hi) in Hz, got "
                               f"{self.cadence_range!r}") from None
        self._set("cadence_range", (lo, hi))
        self._set("n_bins", positive_int(self.n_bins, "n_bins"))
        self._set("view_cells", positive_int(self.view_cells, "view_cells"))
        self._set("regularity", fraction(self.regularity, "regularity"))
        if self.regularity <= 0:
            raise HmmgaitError("regularity must be > 0 (ρ → 0 is the geometric HMM: use hmm-*)")
        for name in ("p_change", "p_turn_minus", "p_turn_plus"):
            self._set(name, fraction(getattr(self, name), name))
        self._set("evidence_weight", non_negative(self.evidence_weight, "evidence_weight"))
        self._set("em_iters", non_negative_int(self.em_iters, "em_iters"))
        if self.lag is not None:              # None: CADENCE_LAG_S at the source's rate
            self._set("lag", non_negative_int(self.lag, "lag"))
        self._set("turn_lead", non_negative(self.turn_lead, "turn_lead"))
        self._set("turn_sigma", non_negative(self.turn_sigma, "turn_sigma"))
        self._set("c4_weight", non_negative(self.c4_weight, "c4_weight"))
        if self.turn_sigma <= 0:
            raise HmmgaitError(f"turn_sigma must be > 0 frames, got {self.turn_sigma}")
        self.model()                      # every value checked now, not at decode time

    @property
    def name(self) -> str:
        return f"cadence-{self.mode}"

    def decision_rule(self) -> str:
        """``decision``, or the mode's default (smooth: "view", lag: "joint")."""
        if self.decision is not None:
            return self.decision
        return "joint" if self.mode == "lag" else "view"

    def lag_frames(self) -> int:
        """The look-ahead in frames (``lag``, else :data:`CADENCE_LAG_S` at ``fps``)."""
        return lag_frames(self.lag, self.fps, CADENCE_LAG_S)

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
        if self.c4_weight > 0:
            emit = emit + self.c4_weight * c4_vote(meter, ss, self.name)
        emit = np.where(observed[:, None], self.evidence_weight * np.nan_to_num(emit, nan=0.0),
                        0.0)
        model = self.model()
        info = {}
        t0 = time.perf_counter()
        R = self.view_cells
        fss = cell_state_space(ss, R)
        lead = self.turn_lead if self.mode != "lag" else 0.0
        raw = emit
        emit = cell_emissions(raw, ss, R)
        if lead > 0:
            shift = turn_shift(emit, ss, R, lead, self.turn_sigma)
            emit = cell_emissions(raw, ss, R, shift)
            info["turn_shift_bins"] = {"mean_abs": float(np.mean(np.abs(shift))),
                                       "max_abs": float(np.max(np.abs(shift), initial=0.0))}
        if init_state is not None:      # every heading cell of the state's view
            p, v = ss.pose(init_state), ss.view(init_state)
            init_state = [fss.index(p, (v - 1) * R + r + 1) for r in range(R)]
        if self.em_iters > 0:
            model, hist = C.fit_em(model, fss, emit, observed, init_state=init_state,
                                   n_iter=self.em_iters, backend=self.backend)
            info["em_log_likelihoods"] = hist
        graph = C.build_graph(model, fss)
        li = C.expanded_init(model, graph, init_state=init_state)
        if self.mode == "lag":
            post = C.fixed_lag(graph, emit, observed, li, self.lag_frames(), self.backend)
            ll = None
        else:
            post = C.smooth(graph, emit, observed, li, self.backend, edge_counts=False)
            ll = post.log_likelihood
        marg = to_views(np.asarray(post.marginals, float), ss, R)
        if self.mode == "viterbi":
            vit = C.viterbi(graph, emit, observed, li, self.backend)
            states, lp = cell_state_to_state(vit.states, ss, R), vit.log_prob
            # the MAP path's own cadence bin per frame, in steps per second
            info["path_steps_per_s"] = [round(2.0 * float(model.cadences_hz[k]), 4)
                                        for k in vit.cadence_bins]
        elif self.decision_rule() == "view":
            states, lp = view_first_states(marg, ss), ll
        else:
            states, lp = np.argmax(marg, axis=1), ll
        seconds = time.perf_counter() - t0
        mean, interval, video = cadence_summary(post.cadence, model.cadences_hz)
        info.update({"model": model.as_dict(), "expanded_states": graph.n_states,
                     "ticks_per_frame": model.ticks_per_frame,
                     "edges": graph.n_edges, "evidence_weight": self.evidence_weight,
                     "view_cells": R, "turn_lead": lead, "c4_weight": self.c4_weight,
                     "backend": self.backend, "log_likelihood": ll,
                     "cadence_steps_per_s": video,
                     "log_prob": ("log P(path, scores)" if self.mode == "viterbi" else
                                  None if self.mode == "lag" else
                                  "log-likelihood of the (tempered) scores")})
        if self.mode == "lag":
            info["lag"] = self.lag_frames()
        return Decoding(decoder=self.name, states=states, missing=~observed,
                        confidence=marg[np.arange(len(states)), states], marginals=marg,
                        log_prob=lp, binary_evaluations=meter.binary_evaluations,
                        kernel_seconds=seconds, info=info, state_space=ss,
                        cadence_steps_per_s=mean, cadence_interval_steps_per_s=interval)

