"""Hard-gated dynamic classifier selection (the paper's Algorithm 1) and per-frame C64.

DCS: the first ``q`` frames are classified by C64 — or, when an initial
state is given (the authors' release has no C64 and starts from label 37),
that state is taken as the state *before* frame 1, exactly as the authors'
``start.m`` does (frame 1 is classified by C4 of the initial label).  From
then on frame t is classified by C4 of the previous prediction: the
arg-min of its four losses, in the paper's successor order (stay, advance,
turn−, turn+), so on an exact tie the first successor wins (``np.argmin``;
the soft ``beam`` decoder of width 1 reproduces this).  A missing frame
keeps the previous state and costs nothing.

Optional re-initialisation (the paper's proposed improvement): classify by
C64 instead every ``reinit_every`` frames, or whenever C4's winning margin
(second-best loss − best loss) is below ``reinit_margin``.

C64 re-entry (option ``reentry``, for end-on walks): from V3 (front) the
C4 chain reaches V7 (back) only through side views its C4s reject, so a
chain that settled on the mirrored view stays there.  ``"off"`` (the paper,
the default) never re-enters; an integer N asks C64 every N frames and
takes its state; ``"auto"`` watches the chosen C4's margin (second-best −
best loss, the mean over the last :data:`REENTRY_WINDOW` C4 frames) and,
when it falls below :data:`REENTRY_MARGIN`, asks C64 on the next
:data:`REENTRY_POOL` frames (one frame's C64 is itself fooled by the
mirrored view on some walks: measured, below), pools its calibrated view
posterior (log P(view | x) summed over the frames), and re-enters — at
C64's best state of the pooled view — only when that view is at least two
bins from the chain's (a view the chain cannot reach through one C4) and
beats the chain's own view by :data:`REENTRY_NATS`; the C4's own choice
stands otherwise.  At most one check per window.  Every C64 call is charged
(2016 binary learners for the one-versus-one C64).

Every classifier call goes through a cost meter private to the run, which
counts the binary-learner evaluations per frame (6 per one-versus-one C4
frame) for the ``Decoding``.

Configurations (registry names): :class:`DCS` (``dcs``), :class:`C64`
(``c64``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from hmmgait.decode.base import (DecoderConfig, check_init_state, check_scores, non_negative,
                                 optional, positive_int)
from hmmgait.decode.result import Decoding
from hmmgait.decode.scores import CostMeter
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace

__all__ = ["DCS", "C64", "decode_dcs", "decode_c64", "check_reentry", "REENTRY_MARGIN",
           "REENTRY_WINDOW", "REENTRY_POOL", "REENTRY_NATS"]

#: ``reentry="auto"``: C4 frames over which the margin is averaged, and the
#: mean margin (loss units) below which C64 is asked.  On the end-on walks
#: the C4 margin is below 1.0 almost always, so "auto" there amounts to a
#: pooled C64 check every REENTRY_WINDOW + REENTRY_POOL frames.
#:
#: Measured (toward / away seeds 0-7, the walker of issue 20, e_view with TE
#: > 20 % counted as wrong; the 32-a-class bank): the paper's dcs was wrong on
#: 3 of 16 (a4, a6, t6, each 100 %), mean 18.8 %.  The first "auto" (8 frames
#: of the C64 losses' per-view minimum) was wrong on 5 (t1 70, t6 80, t7 50,
#: a0 50, a7 75 %), mean 24.7 %: the losses' arg-min view is the mirrored one
#: on up to 65 % of a walk's frames (t1), where the calibrated posterior
#: pooled over 32 frames is right on every window.  Pooling that posterior
#: (24 frames, 5 nats) was wrong on 6 (t6 72, t7 31, a0 69, a4 31, a6 48, a7
#: 90 %), mean 21.3 %; 48 frames / 10 nats on 5, mean 21.0 %.
#:
#: With the bank whose walkers' feet land at a fixed label phase (2026-12-21,
#: docs/results/evaluate-end-on-seeds0-7-cadence.json) the paper's dcs is
#: wrong on 7 of 16 (t4, t6, t7, a3, a4, a6, a7, each 100 %); the figures
#: below are the previous (48-a-class) bank's.
#:
#: With the 48-a-class bank (2026-12-21; docs/results/evaluate-end-on-*): the
#: paper's dcs is wrong on 4 of 16 (t6, a4, a6, a7, each 100 %); "auto" on 5
#: (t6 21, a0 90, a4 100, a6 100, a7 100 %).  No C64 rule can do better on
#: these scores: on a0, a4, a6 and a7 the whole walk's C64 evidence favours
#: the mirrored view (−78, −153, −104, −497 nats) — every decoder that reads
#: the C64 (hmm-*, cond-*, cadence-*, beam with c64_weight) is on the mirror
#: on a4 and a7, and the C4s' vote for the truth there is a few nats.  With
#: the image-motion view cue (``evaluate --motion-cue 1``: the pooled C64
#: posterior then includes it) "auto" is wrong on 1 of 16 (a7, 38 %), and
#: beam (c64_weight auto, per_view 1), cond-*, cadence-* on none.
REENTRY_WINDOW = 8
REENTRY_MARGIN = 1.0
#: frames of C64 evidence pooled before a re-entry is decided
REENTRY_POOL = 24
#: nats by which the pooled view must beat the chain's own view to re-enter
REENTRY_NATS = 5.0

_NO_C64 = ("the scores have no C64 classifier (e.g. the authors' release): give an initial "
           "state (init_state=…, or --init-label L with the MATLAB label 1…64 of the state "
           "before the first frame)")


def _check_space(scores, state_space: StateSpace) -> None:
    if getattr(scores, "state_space", state_space) != state_space:
        raise HmmgaitError(f"scores use {scores.state_space}, the decoder was given {state_space}")


def _fill_leading(states: np.ndarray, known: np.ndarray) -> None:
    """Frames before the first decoded one take its state (nothing better to say)."""
    if known.any():
        first = int(np.flatnonzero(known)[0])
        states[:first] = states[first]


def check_reentry(value):
    """``"off"``, ``"auto"`` or a positive number of frames."""
    if value in ("off", "auto"):
        return value
    if isinstance(value, str):
        try:
            value = int(value)
        except ValueError:
            raise HmmgaitError(f"reentry must be 'off', 'auto' or a positive number of frames, "
                               f"got {value!r}") from None
    try:
        return positive_int(value, "reentry")
    except HmmgaitError:
        raise HmmgaitError(f"reentry must be 'off', 'auto' or a positive number of frames, "
                           f"got {value!r}") from None


@dataclass(frozen=True)
class DCS(DecoderConfig):
    """Algorithm 1 (hard-gated dynamic classifier selection), registry name ``dcs``.

    Parameters
    ----------
    q : int — frames classified by C64 at the start (when no ``init_state``).
    reinit_every : int or None — re-initialise by C64 every this many frames.
    reinit_margin : float or None — re-initialise by C64 when C4's
        (second-best − best) loss is below this.
    reentry : "off" (default, the paper), "auto" or int N — C64 re-entry
        (module docstring): when the C4 margin collapses, or every N frames.
    """

    q: int = 1
    reinit_every: int | None = None
    reinit_margin: float | None = None
    reentry: str | int = "off"

    name = "dcs"
    #: the scores this decoder may ask for (what a scoring pass must keep)
    needs = frozenset({"c64", "c4"})   # C64 for the first q frames, then C4s

    def __post_init__(self):
        self._set("q", positive_int(self.q, "q"))
        self._set("reinit_every", optional(positive_int, self.reinit_every, "reinit_every"))
        self._set("reinit_margin", optional(non_negative, self.reinit_margin, "reinit_margin"))
        self._set("reentry", check_reentry(self.reentry))

    def decode(self, scores, *, init_state=None) -> Decoding:
        ss = check_scores(scores)
        return decode_dcs(scores, state_space=ss, init_state=check_init_state(init_state, ss),
                          q=self.q, reinit_every=self.reinit_every,
                          reinit_margin=self.reinit_margin, reentry=self.reentry)


@dataclass(frozen=True)
class C64(DecoderConfig):
    """Per-frame arg-min of the C64 losses (no temporal model), registry name ``c64``."""

    name = "c64"
    #: the scores this decoder may ask for (what a scoring pass must keep)
    needs = frozenset({"c64"})

    def decode(self, scores, *, init_state=None) -> Decoding:
        ss = check_scores(scores)
        return decode_c64(scores, state_space=ss, init_state=check_init_state(init_state, ss))




def decode_dcs(scores, *, state_space: StateSpace = DEFAULT_STATE_SPACE, init_state=None,
               q: int = 1, reinit_every=None, reinit_margin=None, reentry="off",
               reentry_margin: float | None = None) -> Decoding:
    """Algorithm 1 on a score source.

    Parameters
    ----------
    scores : score source (``BankScores`` / ``ArrayScores``)
    init_state : int or None
        0-based state before frame 1 (MATLAB label − 1).  None: frames 1…q by
        C64 (the scores must have one).
    q : int
        Frames classified by C64 at the start (when ``init_state`` is None).
    reinit_every : int or None
        Re-initialise by C64 every this many frames.
    reinit_margin : float or None
        Re-initialise by C64 when C4's (second-best − best) loss < this.
    reentry : "off", "auto" or int
        C64 re-entry (module docstring); ``reentry_margin`` overrides
        :data:`REENTRY_MARGIN` for ``"auto"`` (for measuring it).

    Returns
    -------
    Decoding with ``confidence=None``; ``info`` lists the frames classified
    by C64 (1-based) and how DCS was started.
    """
    t0 = time.perf_counter()
    _check_space(scores, state_space)
    scores = CostMeter(scores)
    T = scores.n_frames
    missing = np.asarray(scores.missing, dtype=bool)
    q = int(q)
    if q < 1:
        raise HmmgaitError(f"q must be ≥ 1, got {q}")
    if reinit_every is not None and int(reinit_every) < 1:
        raise HmmgaitError(f"reinit_every must be ≥ 1 frame, got {reinit_every}")
    reentry = check_reentry(reentry)
    wants_c64 = init_state is None or reinit_every is not None or reinit_margin is not None
    if wants_c64 and not scores.has_c64:
        if init_state is None:
            raise HmmgaitError(_NO_C64)
        raise HmmgaitError("re-initialisation (reinit_every / reinit_margin) needs a C64, and "
                         "these scores have none")
    if reentry != "off" and not scores.has_c64:
        raise HmmgaitError(f"reentry={reentry!r} needs a C64, and these scores have none: use "
                           "reentry='off'")
    tau = REENTRY_MARGIN if reentry_margin is None else float(reentry_margin)
    st = {"margins": [], "since": 0, "pool": None}      # re-entry state (see _reenter)
    reentry_frames: list[int] = []        # 1-based frames where C64 was asked for re-entry
    reentered: list[int] = []             # … and where its state was taken
    states = np.zeros(T, dtype=np.int64)
    known = np.zeros(T, dtype=bool)         # a real estimate exists at or before t
    c64_frames: list[int] = []
    prev = None if init_state is None else state_space.check_state(init_state, "init_state")
    c64_left = q if prev is None else 0
    since_c64 = 0
    for t in range(T):
        if missing[t]:
            if prev is not None:
                states[t] = prev
                known[t] = True
            since_c64 += 1
            continue
        use_c64 = prev is None or c64_left > 0 or (
            reinit_every is not None and since_c64 >= int(reinit_every))
        if not use_c64:
            loss = scores.c4_loss_one(t, prev)
            k = int(np.argmin(loss))                      # first successor on ties
            if reinit_margin is not None:
                best2 = np.partition(loss, 1)[:2]
                if best2[1] - best2[0] < float(reinit_margin):
                    use_c64 = True
            if not use_c64:
                prev = int(state_space.successors[prev, k])
                since_c64 += 1
                if reentry != "off":
                    prev = _reenter(scores, t, prev, loss, reentry, tau, st, state_space,
                                    reentry_frames, reentered)
        if use_c64:
            prev = int(np.argmin(scores.c64_loss_one(t)))
            c64_frames.append(t + 1)
            c64_left = max(0, c64_left - 1)
            since_c64 = 1
        states[t] = prev
        known[t] = True
    _fill_leading(states, known)
    if not known.any():
        states[:] = 0 if init_state is None else int(init_state)
    info = {"init": ("c64" if init_state is None else
                     f"state {int(init_state)} (label {int(init_state) + 1}) before frame 1"),
            "q": q, "c64_frames": c64_frames, "reinit_every": reinit_every,
            "reinit_margin": reinit_margin}
    if reentry != "off":
        info.update({"reentry": reentry, "reentry_checks": reentry_frames,
                     "reentered": reentered})
        if reentry == "auto":
            info["reentry_margin"] = tau
            info["reentry_window"] = REENTRY_WINDOW
    return Decoding("dcs", states, missing, confidence=None,
                    binary_evaluations=scores.binary_evaluations.copy(),
                    kernel_seconds=time.perf_counter() - t0, info=info,
                    state_space=state_space)


def _reenter(scores, t, state, loss, reentry, tau, st, ss, checks, entered):
    """The state after frame ``t``'s C4 step, possibly replaced by a C64 re-entry.

    ``st`` is the run's re-entry state: ``margins`` (the last C4 margins),
    ``since`` (C4 frames since the last check) and ``pool`` (per-view C64
    evidence being gathered, or None).
    """
    st["since"] += 1
    if reentry != "auto":
        if st["since"] < int(reentry):              # every N C4 frames
            return state
        st["since"] = 0
        checks.append(t + 1)
        c64 = int(np.argmin(scores.c64_loss_one(t)))
        if c64 != state:
            entered.append(t + 1)
        return c64
    best2 = np.partition(np.asarray(loss, float), 1)[:2]
    st["margins"].append(float(best2[1] - best2[0]))
    del st["margins"][:-REENTRY_WINDOW]
    if st["pool"] is None:
        # a full window of collapsed margins, at most one check per window
        if len(st["margins"]) < REENTRY_WINDOW or st["since"] < REENTRY_WINDOW \
                or np.mean(st["margins"]) >= tau:
            return state
        st["pool"] = np.zeros(ss.n_views)
        st["pooled"] = 0
    # one frame's C64 is often fooled by the mirrored view too: pool the
    # calibrated per-view evidence log P(view | x_t) = logsumexp over poses
    # over REENTRY_POOL frames (the raw losses' arg-min is fooled far more
    # often than the calibrated posterior: module docstring)
    checks.append(t + 1)
    lp = np.asarray(scores.c64_log_proba_one(t), float).reshape(ss.n_views, ss.n_poses)
    st["pool"] += np.logaddexp.reduce(lp, axis=1)
    st["pooled"] += 1
    if st["pooled"] < REENTRY_POOL:
        return state
    pool, cur = st["pool"], ss.view(state)
    view = int(np.argmax(pool)) + 1
    st["pool"], st["since"] = None, 0
    if ss.view_distance(view, cur) < 2 or pool[view - 1] - pool[cur - 1] < REENTRY_NATS:
        return state                  # the chain can reach that view itself, or the C64
        #                               is not sure enough: keep the C4
    entered.append(t + 1)
    return int(ss.index(int(np.argmax(lp[view - 1])) + 1, view))


def decode_c64(scores, *, state_space: StateSpace = DEFAULT_STATE_SPACE,
               init_state=None) -> Decoding:
    """Per-frame arg-min of the C64 losses (no temporal model).

    Missing frames hold the previous estimate (frames before the first
    observation take ``init_state`` if given, else the first estimate).
    """
    t0 = time.perf_counter()
    _check_space(scores, state_space)
    scores = CostMeter(scores)
    if not scores.has_c64:
        raise HmmgaitError("the c64 decoder needs a C64 classifier, and these scores have none "
                         "(the authors released only the 64 C4s: use --decoder dcs "
                         "--init-label L)")
    T = scores.n_frames
    missing = np.asarray(scores.missing, dtype=bool)
    states = np.zeros(T, dtype=np.int64)
    known = np.zeros(T, dtype=bool)
    prev = None if init_state is None else state_space.check_state(init_state, "init_state")
    for t in range(T):
        if not missing[t]:
            prev = int(np.argmin(scores.c64_loss_one(t)))
        if prev is not None:
            states[t] = prev
            known[t] = True
    _fill_leading(states, known)
    return Decoding("c64", states, missing, confidence=None,
                    binary_evaluations=scores.binary_evaluations.copy(),
                    kernel_seconds=time.perf_counter() - t0, info={},
                    state_space=state_space)
