"""The scored-sequence type: the one boundary between the front end and the decoders.

Everything in front (frames, people, silhouettes, features, the bank) ends
in a :class:`ScoredSequence`; everything behind it (decoders, trajectory,
reports) starts from one.  A single-person run is one sequence; a video
with several people gives one sequence per track.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ScoreArrays:
    """Every classifier score of every frame (what a score source is built from).

    Attributes
    ----------
    c4_loss, c4_log_proba : (T, S, 4) float64 — successor order; 0 on missing frames;
        None when only the C64 was asked for (HMM decoders need nothing else).
    c64_loss, c64_log_proba : (T, S) float64 or None (a bank without C64).
    class_log_prior : (S,) float64
    missing : (T,) bool
    c4_learners : int — binary learners per C4 evaluation.
    c64_learners : int or None — binary learners of the C64.
    """

    c4_loss: np.ndarray | None
    c4_log_proba: np.ndarray | None
    c64_loss: np.ndarray | None
    c64_log_proba: np.ndarray | None
    class_log_prior: np.ndarray
    missing: np.ndarray
    c4_learners: int
    c64_learners: int | None = None

    @property
    def n_frames(self) -> int:
        return int(self.missing.shape[0])

    def to_scores(self, state_space=None):
        """A fresh :class:`~hmmgait.decode.scores.ArrayScores` (zeroed counters)."""
        from hmmgait.decode.scores import ArrayScores
        from hmmgait.graph.states import DEFAULT_STATE_SPACE

        kw = {}
        if self.c64_log_proba is not None:
            kw = dict(c64_loss=self.c64_loss, c64_log_proba=self.c64_log_proba,
                      c64_learners=self.c64_learners)
        return ArrayScores(c4_loss=self.c4_loss, c4_log_proba=self.c4_log_proba,
                           class_log_prior=self.class_log_prior, missing=self.missing,
                           state_space=state_space or DEFAULT_STATE_SPACE,
                           c4_learners=self.c4_learners, **kw)


@dataclass(frozen=True)
class ScoredSequence:
    """One person's scored sequence (a whole single-person video, or one track),
    without its features: the only thing the front end hands to decoders.

    Attributes
    ----------
    arrays : ScoreArrays
    frame_numbers : (T,) int — 1-based input frame numbers.
    reasons : list of T str or None — why a frame is missing.
    bboxes : list of T (x, y, w, h) or None — the person's box in the frame.
    fps : float or None — the *measured* rate (from timestamps where the
        container has them), which sets the transition prior.
    times_s : (T,) float or None — each row's time in seconds (PTS).
    track_id : int or None — the person's track (None: a single-person run).
    activity : (T,) str or None — walking / standing / unknown per row
        (vision/people.ACTIVITIES); decoders report standing rows as standing.
    inferred : (T,) bool or None — rows inside a long gap (no observation for
        more than about a second): the decoder's estimate there is inferred.
    foot_xy : (T, 2) float or None — the person's foot point, image pixels.
    images : dict {frame index: (160, 96) uint8} — the images HOG saw, only
        for the frames asked for (by default the last present one, which the
        decode figure shows).
    info : dict — how the scores were made (JSON-able).
    """

    arrays: ScoreArrays
    frame_numbers: np.ndarray
    reasons: list
    bboxes: list
    fps: float | None = None
    images: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    times_s: np.ndarray | None = None
    track_id: int | None = None
    activity: np.ndarray | None = None
    inferred: np.ndarray | None = None
    foot_xy: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return self.arrays.n_frames

    @property
    def missing(self) -> np.ndarray:
        return self.arrays.missing

    def image(self, t: int):
        """The (160, 96) uint8 image HOG saw at frame index ``t``, if it was kept."""
        return self.images.get(int(t))

    def scores(self, state_space=None):
        return self.arrays.to_scores(state_space)
