"""The people front end's types: what detection + tracking + silhouettes hand on.

This module is the *seam* between the real-footage front end (background
model, detector, tracker, per-track silhouettes: ``vision/background.py``,
``vision/tracking.py``) and everything after it (features, scores,
decoders: ``run/``).  Nothing downstream may look at anything but these
types; nothing upstream may know about banks or decoders.

Data flow, one pass over the video, memory flat in its length::

    source.iter_timed() ─► observe_people() ─► FrameObservations per frame
                                               └─ PersonObservation per visible/predicted person
    (per track id)  mask ─► segment_mask ─► HOG/CNN ─► bank scores ─► ScoredSequence (run/sequence.py)

Conventions: boxes are ``(x, y, w, h)`` in image pixels, top-left origin,
0-based; the foot point is the silhouette's bottom centre in the same
pixels; times are seconds from the container's timestamps (PTS) when it
has them; ``index`` is the 0-based position in decode order.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ACTIVITIES = ("walking", "standing", "unknown")


@dataclass(frozen=True)
class PeopleParams:
    """How people are found and followed.

    Attributes
    ----------
    background : {"auto", "median", "mog2", "stabilised"}
        ``auto``: a fixed-camera model unless the ground is seen to move
        (then ``stabilised``: frame-to-frame ground homography first).
    min_height_px : int
        Smallest person (box height, pixels) that is detected.
    max_missed_s : float
        How long (seconds) a track is carried without a detection before it ends.
    min_track_s : float
        Tracks shorter than this (seconds) are dropped as clutter.
    seed : int
        For any randomised step (e.g. RANSAC); same seed, same tracks.
    seeded_fit : bool
        Opt-in (off: it raised recall but also identity switches on the
        crowd/drift scenes): blobs too big for one person are fitted with the
        owning tracks' windows first (``tracking.detect``).
    height_low_quantile : float or None
        Opt-in: scale the expected-height line to this quantile of its inliers
        (e.g. 0.25; ``tracking.HeightModel``); None: the inliers' fit.
    appearance_weight : float
        Opt-in: weight of the clothes' colour difference (track vs detection,
        ``tracking.set_colours``) in the tracker's assignment cost (0: boxes and
        motion only; on crowd seeds 0–2 neither 0.5 nor 1 lowered the switches
        consistently).
    """

    background: str = "auto"
    min_height_px: int = 40
    max_missed_s: float = 1.0
    min_track_s: float = 0.5
    seed: int = 0
    seeded_fit: bool = False
    height_low_quantile: float | None = None
    appearance_weight: float = 0.0


@dataclass(frozen=True)
class PersonObservation:
    """One person in one frame.

    Attributes
    ----------
    track_id : int — stable over the video (1, 2, …).
    box : (x, y, w, h) int — image pixels, top-left origin.
    mask : (h, w) bool or None — the silhouette inside ``box``; None when the
        person was not seen this frame (``predicted``: carried by the tracker
        across an occlusion) — a *missing observation* for the decoders.
    foot_xy : (x, y) float — the silhouette's bottom centre, image pixels.
    predicted : bool — True when the box is the tracker's prediction only.
    """

    track_id: int
    box: tuple
    mask: np.ndarray | None
    foot_xy: tuple
    predicted: bool = False


@dataclass(frozen=True)
class FrameObservations:
    """Everyone seen (or carried) in one frame.

    Attributes
    ----------
    index : int — 0-based position in decode order.
    frame_number : int — 1-based input frame number.
    time_s : float — timestamp (seconds; PTS where the container has them).
    people : tuple of PersonObservation
    error : str or None — why the frame could not be read (then ``people`` is empty).
    """

    index: int
    frame_number: int
    time_s: float
    people: tuple = field(default_factory=tuple)
    error: str | None = None


@dataclass(frozen=True)
class TrackSummary:
    """A finished track (what ``--tracks`` and ``--people`` choose from).

    Attributes
    ----------
    track_id : int
    indices : (n,) int — 0-based frame indices where the track exists.
    boxes : (n, 4) float — (x, y, w, h) per index.
    foot_xy : (n, 2) float — image pixels.
    predicted : (n,) bool
    activity : (n,) str — one of ACTIVITIES, per frame (from ground speed).
    """

    track_id: int
    indices: np.ndarray
    boxes: np.ndarray
    foot_xy: np.ndarray
    predicted: np.ndarray
    activity: np.ndarray

    @property
    def walking_frames(self) -> int:
        return int(np.sum(self.activity == "walking"))
