"""Standing and long gaps, applied once after any decoder (issue 19).

A decoder is asked for a pose on every frame, and a soft one will keep the
gait cycle turning through frames it never saw.  Two kinds of rows must not
become steps of the path:

* **standing** rows (the front end's activity, from the track's ground
  speed): the row is reported standing; its pose is held at the pose the
  person stopped in (a standing person has no gait phase: a soft decoder
  keeps the cycle turning at its cadence prior through a stop, which would
  read as steps nobody took), its view stays the decoder's (the body still
  faces somewhere), and the path holds its position;
* **inferred** rows: inside a stretch of missing observations longer than
  ``gap_s`` seconds (about a second: a gait cycle), measured on the
  sequence's timestamps or its measured rate.  The pose there is the
  decoder's guess, the path holds, and a soft decoder's confidence is NaN
  (nothing was seen that supports it).

Short gaps (an occluded frame or two) stay as they were: every decoder
bridges those from the frames on both sides.  This is the one place where
these rules live; decoders know nothing about them.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hmmgait.path.trajectory import Trajectory, integrate_on_ground

__all__ = ["DEFAULT_GAP_S", "Held", "gap_rows", "hold_standing_pose", "apply_holds"]

#: A gap longer than this (seconds) is not bridged by decoding: rows inferred.
DEFAULT_GAP_S = 1.0


@dataclass(frozen=True)
class Held:
    """A decode with the standing / gap rules applied.

    decoding : Decoding — as decoded, except a soft decoder's confidence is
        NaN on inferred rows.
    trajectory : Trajectory — integrated with no step on standing or inferred rows.
    standing : (T,) bool
    inferred : (T,) bool
    """

    decoding: object
    trajectory: Trajectory
    standing: np.ndarray
    inferred: np.ndarray

    @property
    def walking_pose_changes(self) -> int:
        """Pose changes on rows that are neither standing nor inferred
        (the steps the path takes, counted as the decode summary does)."""
        s = self.decoding.state_space
        poses = s.pose(np.asarray(self.decoding.states))
        moved = np.r_[False, poses[1:] != poses[:-1]]
        return int(np.count_nonzero(moved & ~(self.standing | self.inferred)))


def _runs(mask: np.ndarray):
    """(start, stop) of each run of True in a 1-D bool array (stop exclusive)."""
    m = np.r_[False, np.asarray(mask, bool), False].astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def gap_rows(missing, *, times_s=None, fps=None, gap_s: float = DEFAULT_GAP_S) -> np.ndarray:
    """Rows inside a stretch of missing observations lasting more than ``gap_s``.

    A stretch's duration is the time between the observations around it
    (timestamps where known, so a video with dropped frames is measured in
    seconds, not rows), or its number of rows / ``fps``; a stretch at either
    end counts its own rows plus one interval.  With neither timestamps nor a
    rate nothing is inferred (a gap cannot be measured).

    Parameters
    ----------
    missing : (T,) bool
    times_s : (T,) float or None — each row's time (s).
    fps : float or None — the measured rate.
    gap_s : float — the longest gap decoders may bridge (s).

    Returns
    -------
    (T,) bool
    """
    missing = np.asarray(missing, bool)
    T = missing.size
    out = np.zeros(T, bool)
    t = None if times_s is None else np.asarray(times_s, float)
    if t is not None and (t.shape != (T,) or not np.all(np.isfinite(t))):
        t = None
    if t is None and not (fps and np.isfinite(fps) and fps > 0):
        return out
    dt = 1.0 / fps if fps else (float(np.median(np.diff(t))) if T > 1 else 0.0)
    for a, b in _runs(missing):
        if t is not None:
            lo = t[a - 1] if a > 0 else t[a] - dt
            hi = t[b] if b < T else t[b - 1] + dt
            duration = hi - lo
        else:
            duration = (b - a + 1) * dt
        if duration > gap_s:
            out[a:b] = True
    return out


def hold_standing_pose(decoding, standing):
    """``decoding`` with the pose held through each run of standing rows.

    A run keeps the pose of the row before it (the pose the person stopped
    in), or its own first row's pose when the track starts standing; views
    are the decoder's.  Unchanged (the same object) when nothing stands.
    """
    standing = np.asarray(standing, bool)
    if not standing.any():
        return decoding
    ss = decoding.state_space
    states = np.asarray(decoding.states, np.int64).copy()
    poses, views = ss.pose(states), ss.view(states)
    for a, b in _runs(standing):
        held = poses[a - 1] if a > 0 else poses[a]
        states[a:b] = ss.index(np.full(b - a, held), views[a:b])
    return replace(decoding, states=states)


def apply_holds(decoding, sequence, *, step: float = 1.0, gap_s: float = DEFAULT_GAP_S,
                camera=None) -> Held:
    """Apply the standing and gap rules to one decoded sequence.

    Parameters
    ----------
    decoding : Decoding of ``sequence``.
    sequence : ScoredSequence — its ``activity`` (standing rows), ``inferred``
        (the front end's own), ``missing``, ``times_s`` and ``fps``.
    step : trajectory step length.
    gap_s : longest gap bridged by decoding (seconds).
    camera : :class:`hmmgait.path.camera.GroundCamera` or None — with it the
        path is drawn in the camera's ground frame from the sequence's foot
        points (:func:`hmmgait.run.ground.sequence_ground`); None: the
        line-of-sight path (bearing 0).

    Returns
    -------
    Held
    """
    T = decoding.n_frames
    if sequence.n_frames != T:
        raise ValueError(f"the decoding has {T} frames, the sequence {sequence.n_frames}")
    standing = (np.zeros(T, bool) if sequence.activity is None
                else np.asarray(sequence.activity) == "standing")
    inferred = gap_rows(decoding.missing, times_s=sequence.times_s, fps=sequence.fps,
                        gap_s=gap_s)
    if sequence.inferred is not None:
        inferred |= np.asarray(sequence.inferred, bool)
    dec = hold_standing_pose(decoding, standing)
    if dec.confidence is not None and inferred.any():
        conf = np.asarray(dec.confidence, float).copy()
        conf[inferred] = np.nan
        dec = replace(dec, confidence=conf)
    from hmmgait.run.ground import cycle_frames, sequence_ground

    ground = None if camera is None else sequence_ground(sequence, camera)
    traj = integrate_on_ground(dec.states, ground, state_space=dec.state_space,
                               heading_deg=dec.heading_deg, hold=standing | inferred,
                               step=step, window=cycle_frames(sequence.fps))
    return Held(decoding=dec, trajectory=traj, standing=standing, inferred=inferred)
