"""The conditional model over the C4 bank: ``cond-viterbi``, ``cond-smooth``, ``beam``.

P(s_t | s_{t−1}, x_t) is the calibrated 4-way output of C4(s_{t−1}) on
frame t (``scores.conditional_log_probs()`` (T, S, 4), successor order):
an HMM with time-varying masked transitions and unit emissions, run
through the same sparse kernels as the generative HMM (DESIGN.md, "One
kernel for two models").  DCS decodes this model greedily; ``beam`` of
width B spans DCS (B = 1, frame for frame) to exact Viterbi (B ≥ S).

How C4 evidence and the graph prior combine (option ``combine``):

``"conditional"`` (default) — the model DCS decodes::

    log A_t(i, k) = log_softmax_k(log P'_C4(k | i, x_t) + w · log G(i, k))

``"hybrid"`` — C4 posteriors as scaled likelihoods of the move, in the
manner of hybrid HMM/classifier systems::

    log A_t(i, k) = log G(i, k) + log P'_C4(k | i, x_t) − log ¼

left unnormalised, so later frames do inform earlier ones (the smoother
then has real look-ahead).

Here ``P'_C4 = softmax(α · log P_C4)``: ``evidence_weight`` α (default 1)
multiplies the C4's inverse temperature (α > 1 sharpens, α < 1 flattens; it
keeps every arg-max, so ``beam`` with B = 1 stays DCS).  With
``combine="hybrid"``, ``evidence_weight="auto"`` picks α maximising log Z(α)
on the video itself (:func:`fit_evidence_weight`, an unsupervised
temperature fit).  ``prior_weight`` w (default 0: the bare C4
probabilities).  G is the tied graph prior (:class:`GraphTransitions`,
option ``transitions`` or ``p_stay``/``p_turn_minus``/``p_turn_plus``).

How the defaults were chosen (measured, DESIGN.md pitfall):

* synthetic ``s2`` (h = 10 m, 800 frames, the project's calibrated bank):
  e_pose (with TE) DCS 43.6 %, ``cond-viterbi`` default 30.8 %; with w = 1
  cond-viterbi *stalls* (66.6 %, 75 pose changes for 194 true) although the
  true path's held-out log-likelihood is best there (−0.38 vs −0.52 per
  frame at w = 0) — the prior swamps weak evidence on the MAP path;
  ``hybrid`` with α = 2…4 gives 22–24 % (auto: α = 1.86, 22.6 %);
* synthetic ``s3`` (figure 8, 1652 frames): DCS 44.7 %, cond-viterbi 32.3 %
  (w = 1: 71.5 %, stalled), cond-smooth 33.0 %, hybrid/auto (α = 2.77)
  cond-smooth 29.1 % but cond-viterbi 35.2 %;
* the authors' 100 real frames with their C4s (uncalibrated, max C4
  probability ≈ 0.3): cond-viterbi has 23 pose changes at w = 0.1, 9 at
  w = 0.25 (then sits on P7), 0–1 at w = 0.5 (P7 for the whole video);
  ``hybrid``/auto (α ≈ 15) sits on P7V5 for the last 25 frames and never
  reaches V6, where DCS and the default ``conditional`` model follow the
  authors' run (about three cycles, V5 then V6).

The C64 evidence (``c64_weight`` β, default 0.5 where the scores have a
C64; the default bank, h = 10 m, e_pose / e_view with TE, mean over seeds,
β = 0 / 0.25 / 0.5 / 1):

* ``s2`` seeds 0–2: cond-viterbi 20.6/7.5, 16.0/6.2, 15.1/5.9, 14.7/5.8;
* ``s3`` seeds 0–2: cond-viterbi 28.6/8.5, 18.1/6.8, 17.1/6.6, 16.6/6.3;
* end-on walks away from the camera (V7), seeds 0–3: cond-viterbi
  77.7/73.8 (two seeds on the front view V3 for the whole walk, 98–99 %),
  45.8/0, 44.2/0, 42.6/0.

β = 0.25–1 is a flat optimum; 0.5 tempers the C64 as ``pf-heading``
tempers its evidence (consecutive frames' errors are correlated).  It
costs the C64 on every frame (2016 binary SVMs) besides the C4s.

So ``conditional`` with w = 0, α = 1 is the default (it is also the model
DCS decodes greedily); ``hybrid`` is the better smoother on a calibrated
bank.  In ``"conditional"`` mode the rows are locally normalised, so
nothing after frame t can change the belief about frame t: ``cond-smooth``'s
marginals equal the filter's (a property of the model, not of the code —
see ``info["note"]``).

Missing frames (no observation) carry no C4 evidence: their transition row
is the prior G in both modes.  Start: ``init_state`` is the state *before*
frame 1, as in ``dcs`` and the authors' ``start.m`` (frame 1 is scored by
C4(init_state)); without it (option ``start="auto"``), where the scores
have a C64, the generative HMM's smoothed posterior of frame 1 given the
C64s of the first 45 frames (``"hmm"``: one frame's C64 often cannot tell
left from right, and a locally normalised chain never revises its start —
measured on the authors' frames with an earlier default bank, a C64 start
put cond-viterbi half a cycle off on every frame), else uniform; ``start``
may force ``"hmm"``, ``"c64"`` (frame 1's C64 alone, the earlier default)
or ``"uniform"``.  ``beam`` starts from frame 1's C64, as DCS does.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from hmmgait.decode.base import (TransitionFields, check_init_state, check_scores, choice,
                                 non_negative, non_negative_int, positive_int)
from hmmgait.decode.hmm import after_state, kernel_decoding, kernel_module
from hmmgait.decode.result import Decoding
from hmmgait.decode.scores import CostMeter
from hmmgait.errors import HmmgaitError
from hmmgait.graph.model import COMBINE_MODES, GaitModel, combine_row
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace

__all__ = ["Conditional", "Beam", "conditional_inputs", "beam_search", "combine_row",
           "fit_evidence_weight", "COMBINE_MODES"]



def check_weights(combine, alpha, w):
    """Validated ``(combine, evidence_weight, prior_weight)``."""
    choice(combine, "combine", COMBINE_MODES)
    if isinstance(alpha, str) and alpha == "auto":
        if combine != "hybrid":
            raise HmmgaitError("evidence_weight='auto' needs combine='hybrid' (a locally "
                               "normalised model gives every weight the same likelihood)")
    else:
        try:
            alpha = float(alpha)
        except (TypeError, ValueError):
            raise HmmgaitError(f"evidence_weight must be a number ≥ 0 or 'auto', "
                               f"got {alpha!r}") from None
        if not (alpha >= 0 and np.isfinite(alpha)):
            raise HmmgaitError(f"evidence_weight must be ≥ 0, got {alpha}")
    try:
        w = float(w)
    except (TypeError, ValueError):
        raise HmmgaitError("prior_weight must be a number ≥ 0") from None
    if not (w >= 0 and np.isfinite(w)):
        raise HmmgaitError(f"prior_weight must be ≥ 0, got {w}")
    return combine, alpha, w


#: Search range of ``evidence_weight='auto'`` (log2 α from −2 to 6).
AUTO_LOG2_RANGE = (-2.0, 6.0)


def fit_evidence_weight(c4, missing, model: GaitModel, log_init_fn, backend="numpy"):
    """α maximising the hybrid model's log-normaliser log Z(α) on this video.

    In the hybrid model Z(α) = Σ_paths Π G · P'_C4 / ¼ is the likelihood of the
    C4 outputs relative to uninformative ones (a scaled likelihood, as in
    hybrid HMM/classifier systems), so maximising it is an unsupervised
    temperature fit.  Grid over log2 α, then a bounded 1-D refinement.

    Returns ``(alpha, [(alpha, log Z), …])``.
    """
    from scipy.optimize import minimize_scalar

    lib = kernel_module(backend)
    successors = model.successors
    T, S = missing.shape[0], successors.shape[0]
    zero = np.zeros((T, S))
    seen = []

    def log_z(log2a):
        a = float(2.0 ** log2a)
        lt = model.conditional_transitions(c4, missing, "hybrid", a, 0.0)
        z = float(lib.forward_filter(successors, lt, zero, ~missing, log_init_fn(a))[1])
        seen.append((a, z))
        return z

    lo, hi = AUTO_LOG2_RANGE
    grid = np.arange(lo, hi + 1e-9, 1.0)
    vals = [log_z(g) for g in grid]
    k = int(np.argmax(vals))
    a_lo, a_hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    minimize_scalar(lambda g: -log_z(g), bounds=(a_lo, a_hi), method="bounded",
                    options={"xatol": 0.05})
    best = max(seen, key=lambda p: p[1])
    return best[0], [(round(a, 4), round(z, 4)) for a, z in sorted(seen)]


#: Frames of C64 evidence behind ``start="hmm"`` (one to two gait cycles at 30 fps).
HMM_START_FRAMES = 45


def hmm_start(scores, model: GaitModel, n_frames: int = HMM_START_FRAMES) -> np.ndarray:
    """(S,) log P(s_1 | C64 of frames 1…n): the generative HMM's smoothed start.

    One frame's C64 cannot tell a walker's left from right reliably (P1 and
    P5 silhouettes are near mirror images), and the locally normalised
    conditional model never revises its first frame: a start decided on one
    frame can hold the whole video half a cycle off.  Pooling the C64
    evidence of the first second or so through the graph settles it.
    """
    from hmmgait.graph import kernels
    state_space = model.state_space
    T = min(int(n_frames), scores.n_frames)
    observed = ~np.asarray(scores.missing[:T], bool)
    # frame by frame, so a counting source charges these T frames' C64 only;
    # the posteriors stand for likelihoods (the train preset's classes are
    # balanced: the prior is flat)
    emit = np.zeros((T, state_space.n_states))
    for t in np.flatnonzero(observed):
        emit[t] = scores.c64_log_proba_one(int(t))
    post = kernels.smooth(state_space.successors, model.log_kinds(), emit, observed).marginals[0]
    return np.log(np.maximum(post, 1e-300))


def _start(scores, init_state, start, S, model: GaitModel | None = None):
    """(log_init or None, description); None means "the state before frame 1 is
    ``init_state``" — the caller builds frame 1's distribution from its row."""
    if start not in ("auto", "c64", "uniform", "hmm"):
        raise HmmgaitError(f"start must be 'auto', 'hmm', 'c64' or 'uniform', got {start!r}")
    if init_state is not None:
        return None, f"state {init_state} (label {init_state + 1}) before frame 1"
    if start == "uniform":
        return np.full(S, -np.log(S)), "uniform"
    if start in ("auto", "hmm") and scores.has_c64 and not np.all(scores.missing) \
            and model is not None:
        return hmm_start(scores, model), \
            f"HMM-smoothed C64 of frames 1–{min(HMM_START_FRAMES, scores.n_frames)}"
    if start == "hmm":
        raise HmmgaitError("start='hmm' needs scores with a C64 (the authors' release has "
                           "none): give init_state or start='uniform'")
    if scores.has_c64 and not scores.missing[0]:
        one = getattr(scores, "c64_log_proba_one", None)
        row = one(0) if one is not None else scores.c64_log_proba()[0]
        return np.asarray(row, float), "C64 of frame 1"
    if start == "c64":
        raise HmmgaitError("start='c64' but the scores have no C64 for frame 1 (the authors' "
                           "release has none): give init_state or start='uniform'")
    return np.full(S, -np.log(S)), "uniform"


#: β of ``c64_weight="auto"`` where the scores have a C64 (module docstring)
C64_WEIGHT = 0.5


def conditional_inputs(scores, state_space, init_state, cfg, backend="numpy"):
    """(successors, log_trans (T,S,4), log_emit zeros, observed, log_init, info)
    for a :class:`Conditional` configuration ``cfg``."""
    combine, alpha, w = cfg.combine, cfg.evidence_weight, cfg.prior_weight
    model = cfg.model(state_space=state_space)          # the one model, built once
    prior = model.transitions
    S = state_space.n_states
    log_init, how = _start(scores, init_state, cfg.start, S, model)
    T = scores.n_frames
    missing = np.asarray(scores.missing, bool)
    # frame 1's C4 is read too when the state before it is given (start_for)
    used = missing[1:] if init_state is None else missing
    c4 = (scores.conditional_log_probs() if not used.all()
          else np.full((T, S, 4), np.nan))
    prior_log = model.log_kinds()

    def start_for(a):
        if log_init is not None:
            return log_init
        # frame 1 scored by C4(init_state), or the prior if it is missing
        row0 = (prior_log[init_state] if missing[0] else
                combine_row(c4[0, init_state], prior_log[init_state], combine, a, w))
        return after_state(init_state, row0, state_space.successors)

    info = {}
    if alpha == "auto":
        alpha, info["evidence_weight_search"] = fit_evidence_weight(
            c4, missing, model, start_for, backend)
    lt = model.conditional_transitions(c4, missing, combine, alpha, w)
    log_init = start_for(alpha)
    info.update({"combine": combine, "evidence_weight": alpha, "prior_weight": w, "start": how,
                 "prior": {"p_stay": prior.p_stay, "p_turn_minus": prior.p_turn_minus,
                           "p_turn_plus": prior.p_turn_plus}})
    emit = np.zeros((T, S))
    beta = getattr(cfg, "c64_weight", 0.0)
    if beta == "auto":
        beta = C64_WEIGHT if scores.has_c64 else 0.0
    if beta > 0:
        if not scores.has_c64:
            raise HmmgaitError(f"c64_weight={beta:g} needs scores with a C64 (the authors' "
                               "release has none): use c64_weight=0")
        if not missing.all():
            # the C64's scaled likelihood of each state, tempered: evidence about
            # where the walker *is*, which the C4s (asked only about moves) never
            # give — a path on the mirrored view can then be outvoted
            e = scores.emission_log_probs()
            emit = np.where(missing[:, None], 0.0, beta * np.nan_to_num(e, nan=0.0))
        info["c64_weight"] = beta
    return state_space.successors, lt, emit, ~missing, log_init, info


@dataclass(frozen=True)
class _ConditionalFields(TransitionFields):
    combine: str = "conditional"
    evidence_weight: float | str = 1.0
    prior_weight: float = 0.0
    start: str = "auto"

    #: the scores this decoder may ask for (what a scoring pass must keep)
    needs = frozenset({"c64", "c4"})   # C4s; C64 for the start

    def __post_init__(self):
        super().__post_init__()
        combine, alpha, w = check_weights(self.combine, self.evidence_weight, self.prior_weight)
        self._set("evidence_weight", alpha)
        self._set("prior_weight", w)
        choice(self.start, "start", ("auto", "hmm", "c64", "uniform"))
        if self.prior().leak:
            raise HmmgaitError(f"{self.name}: leak is not defined for the conditional model "
                               "(C4s only score the graph's successors)")


@dataclass(frozen=True)
class Conditional(_ConditionalFields):
    """The conditional model's exact decoders: ``cond-viterbi`` (MAP path, the
    path DCS approximates greedily) and ``cond-smooth`` (per-frame arg-max of
    the posterior marginals).

    Parameters
    ----------
    mode : {"viterbi", "smooth"}
    combine : {"conditional", "hybrid"} — see the module docstring.
    evidence_weight : float ≥ 0 or "auto" (hybrid only) — α.
    prior_weight : float ≥ 0 — w.
    start : {"auto", "hmm", "c64", "uniform"} — frame 1 without ``init_state``
        ("auto" = "hmm" where the scores have a C64, else uniform).
    transitions, p_stay, p_turn_minus, p_turn_plus, fps, cadence_hz : the
        graph prior G (no leak).
    backend : {"numpy", "jax"}
    c64_weight : float ≥ 0 or "auto" — β: each frame's state also scores
        β · (log P_C64(s | x_t) − log prior(s)), the C64's tempered scaled
        likelihood.  0: the bare conditional model DCS decodes (the C64 is
        read only for the start).  "auto" (default): :data:`C64_WEIGHT`
        (0.5) where the scores have a C64, else 0 (the authors' release).
        The C4s only ever compare a state's successors, so a path that has
        settled on the mirrored view (front for back, end-on walks) is never
        told it is wrong; the C64 tells it (measured in the module docstring).
    """

    mode: str = "viterbi"
    backend: str = "numpy"
    c64_weight: float | str = "auto"

    def __post_init__(self):
        super().__post_init__()
        choice(self.mode, "mode", ("viterbi", "smooth"))
        choice(self.backend, "backend", ("numpy", "jax"))
        if self.c64_weight != "auto":
            self._set("c64_weight", non_negative(self.c64_weight, "c64_weight"))

    @property
    def name(self) -> str:
        return f"cond-{self.mode}"

    def decode(self, scores, *, init_state=None) -> Decoding:
        ss = check_scores(scores)
        init_state = check_init_state(init_state, ss)
        meter = CostMeter(scores)
        succ, lt, emit, observed, log_init, info = conditional_inputs(meter, ss, init_state,
                                                                      self, self.backend)
        if info["combine"] == "conditional" and not info.get("c64_weight"):
            info["note"] = ("locally normalised transitions: the smoothed marginals equal the "
                            "filtered ones")
        info["log_prob"] = ("log P(path | scores)" if self.mode == "viterbi" else
                            "log normaliser of the potentials (0 for 'conditional')")
        return kernel_decoding(self.name, self.mode, self.backend, meter, ss,
                               (succ, lt, emit, observed, log_init), info)




# ------------------------------------------------------------------- beam
def beam_search(scores, width: int, state_space: StateSpace = DEFAULT_STATE_SPACE,
                log_init=None, prior_log=None, combine="conditional", alpha=1.0, w=0.0,
                init_state=None, log_emit=None, per_view: int = 0):
    """Beam search of width B over the conditional model, C4s evaluated lazily.

    Every hypothesis asks for its own C4 at each observed frame
    (``scores.conditional_log_probs_one(t, s)``), so the cost is at most B
    C4s per frame.  Hypotheses reaching the same state are merged (the best
    survives: beam-Viterbi).  Ranking: higher path log-probability, then the
    parent's rank, then the higher C4 probability, then the successor's
    column — so B = 1 picks the arg-max C4 class with the first successor
    on ties, which is DCS.  On a missing frame every hypothesis holds its
    state (as DCS does) at no cost.

    Parameters
    ----------
    log_init : (S,) frame-1 log-probabilities (−inf = excluded); the initial
        beam is its B best states (ties: lower index first) — all of them
        when they are all equal (a uniform start).
    init_state : the state before frame 1 (as ``dcs``); overrides ``log_init``.
    prior_log : (S, 4) graph prior, needed only when ``combine`` uses it.
    log_emit : (T, S) or None — a per-frame state score added to every
        hypothesis on that frame (the C64 term, ``c64_weight``; 0 on missing
        frames); None: the bare conditional model.
    per_view : int — besides the B best, keep the ``per_view`` best
        hypotheses of every view (so at most B + n_views · per_view): a beam
        whose B best all sit on the mirrored view (end-on walks, the C4s
        rejecting the side views between) keeps a hypothesis on the true
        view for the C64 term to bring back.  0: the plain beam.

    Returns
    -------
    path : (T,) int64, log_prob : float, n_hypotheses : (T,) int64
    """
    B = int(width)
    if B < 1:
        raise HmmgaitError(f"beam width must be ≥ 1, got {width}")
    S = state_space.n_states
    succ = state_space.successors
    T = scores.n_frames
    if init_state is not None:          # one hypothesis before frame 1; frame 1 is a step
        states, score = np.array([int(init_state)]), np.zeros(1)
        parents, history, sizes, first = [], [], [], 0
    else:
        log_init = np.full(S, -np.log(S)) if log_init is None else np.asarray(log_init, float)
        order = np.argsort(-log_init, kind="stable")
        order = order[np.isfinite(log_init[order])]
        if np.ptp(log_init[order]) > 0:
            order = _keep(order, np.arange(S), B, per_view, state_space)
        # else a uniform start: keeping the B lowest indices would be arbitrary,
        # so every state stays in the first beam and frame 2's scores prune it
        # (that frame costs S C4s, as for cond-viterbi)
        if log_emit is not None:
            # the C64 term re-ranks frame 1 too (ties: lower index first, as above)
            order = np.argsort(-(log_init + log_emit[0]), kind="stable")
            order = order[np.isfinite(log_init[order])]
            if np.ptp(log_init[order] + log_emit[0][order]) > 0:
                order = _keep(order, np.arange(S), B, per_view, state_space)
        states, score = order.astype(np.int64), log_init[order]
        if log_emit is not None:
            score = score + log_emit[0][order]
        parents, history, sizes, first = [np.full(states.size, -1)], [states], [states.size], 1
    missing = np.asarray(scores.missing, bool)
    if prior_log is None:
        prior_log = np.zeros((S, 4))
    for t in range(first, T):
        if missing[t]:
            parents.append(np.arange(states.size))
            history.append(states)
            sizes.append(states.size)
            continue
        lp = np.stack([combine_row(np.asarray(scores.conditional_log_probs_one(t, int(s)), float),
                                   prior_log[s], combine, alpha, w) for s in states])   # (n, 4)
        n = states.size
        child = succ[states].ravel()
        total = (score[:, None] + lp).ravel()
        if log_emit is not None:
            total = total + log_emit[t][child]
        parent = np.repeat(np.arange(n), 4)
        col = np.tile(np.arange(4), n)
        # lexsort: last key is primary
        rank = np.lexsort((col, -lp.ravel(), parent, -total))
        _, first = np.unique(child[rank], return_index=True)
        keep = _keep(rank[np.sort(first)], child, B, per_view, state_space)
        states, score = child[keep], total[keep]
        parents.append(parent[keep])
        history.append(states)
        sizes.append(states.size)
    path = np.empty(T, np.int64)
    i = 0                                   # the beam is sorted: index 0 is the best
    for t in range(T - 1, -1, -1):
        path[t] = history[t][i]
        i = parents[t][i]
    return path, float(score[0]), np.asarray(sizes, np.int64)


def _keep(ranked, child, B, per_view, ss):
    """The B first of ``ranked`` (candidate ids, best first) plus the
    ``per_view`` first of every view (``child[id]`` is a candidate's state),
    in rank order."""
    if per_view <= 0 or ranked.size <= B:
        return ranked[:B]
    views = ss.view(child[ranked])
    # rank of each candidate within its view (ranked is best first)
    order = np.argsort(views, kind="stable")
    within = np.empty(ranked.size, np.int64)
    starts = np.flatnonzero(np.r_[True, np.diff(views[order]) != 0])
    counts = np.diff(np.r_[starts, ranked.size])
    within[order] = np.arange(ranked.size) - np.repeat(starts, counts)
    ok = (np.arange(ranked.size) < B) | (within < per_view)
    return ranked[ok]


@dataclass(frozen=True)
class Beam(_ConditionalFields):
    """Beam search of width ``width`` over the conditional model (``beam``).

    B = 1 reproduces ``dcs`` frame for frame (same start: ``init_state`` is the
    state before frame 1, or the lowest C64 loss of frame 1, as DCS); B ≥ 64 gives
    ``cond-viterbi``'s path on videos without missing frames (beam holds the
    state on a missing frame, as DCS does; cond-viterbi uses the prior row).
    Other fields as :class:`Conditional` (``evidence_weight`` must be a number).

    ``c64_weight`` β (default 0: the bare conditional model, so B = 1 stays
    DCS): every hypothesis also scores β · (log P_C64(s | x_t) − log prior(s))
    on each frame, as ``cond-viterbi`` does — the C64 tells a chain settled on
    the mirrored view (end-on walks) that it is wrong, which the C4s never
    do.  It costs the C64 on every observed frame (2016 binary learners),
    counted.  ``"auto"``: :data:`C64_WEIGHT` where the scores have a C64.

    ``per_view`` k (default 0): also keep the k best hypotheses of every view
    (:func:`beam_search`), at most B + 8k C4s per frame.
    """

    width: int = 8
    c64_weight: float | str = 0.0
    per_view: int = 0

    name = "beam"

    def __post_init__(self):
        super().__post_init__()
        self._set("width", positive_int(self.width, "width"))
        self._set("per_view", non_negative_int(self.per_view, "per_view"))
        if self.c64_weight != "auto":
            self._set("c64_weight", non_negative(self.c64_weight, "c64_weight"))
        if self.evidence_weight == "auto":
            raise HmmgaitError("beam evaluates C4s lazily: give a number for evidence_weight "
                               "(e.g. the one cond-smooth chose, in its info)")

    def decode(self, scores, *, init_state=None) -> Decoding:
        ss = check_scores(scores)
        init_state = check_init_state(init_state, ss)
        meter = CostMeter(scores)
        if (init_state is None and self.start in ("auto", "c64") and meter.has_c64
                and not meter.missing[0]):
            # DCS's own start: the C64 *loss* ranking (MATLAB's predict), not
            # the calibrated posterior — a calibration that is not monotone in
            # the loss (the default bank's coupling) puts a different state on
            # top on some videos, and B = 1 must stay DCS
            loss = np.asarray(meter.c64_loss_one(0), float)
            log_init = -loss - np.logaddexp.reduce(-loss)
            how = "C64 losses of frame 1 (DCS's start)"
        else:
            log_init, how = _start(meter, init_state, self.start, ss.n_states)
        beta = self.c64_weight
        if beta == "auto":
            beta = C64_WEIGHT if meter.has_c64 else 0.0
        log_emit = None
        if beta > 0:
            if not meter.has_c64:
                raise HmmgaitError(f"beam: c64_weight={beta:g} needs scores with a C64 (the "
                                   "authors' release has none): use c64_weight=0")
            missing = np.asarray(meter.missing, bool)
            e = meter.emission_log_probs()            # charges the C64 on every observed frame
            log_emit = np.where(missing[:, None], 0.0, beta * np.nan_to_num(e, nan=0.0))
        t0 = time.perf_counter()
        path, lp, sizes = beam_search(meter, self.width, ss, log_init,
                                      self.model(state_space=ss).log_kinds(), self.combine,
                                      self.evidence_weight, self.prior_weight, init_state,
                                      log_emit, self.per_view)
        seconds = time.perf_counter() - t0
        return Decoding(decoder="beam", states=path, missing=np.asarray(scores.missing, bool),
                        log_prob=lp, binary_evaluations=meter.binary_evaluations,
                        kernel_seconds=seconds, state_space=ss,
                        info={"width": self.width, "combine": self.combine,
                              "evidence_weight": self.evidence_weight,
                              "prior_weight": self.prior_weight, "start": how,
                              "log_prob": "log P(path | scores) of the best hypothesis",
                              "max_hypotheses": int(sizes.max()), "c64_weight": beta,
                              "per_view": self.per_view})
