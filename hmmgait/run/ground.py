"""A scored sequence's walker on the ground: the camera model of a run and
the bearings (and metres) its foot points give the integrator.

    camera (synth camera.json | --camera-height/--camera-elevation/--hfov | 60° HFOV)
    sequence.foot_xy (people front end) or its boxes' bottom centres ─► GroundTrack
                                                   ─► path.trajectory.integrate_on_ground

The front end hands the foot points over in :attr:`ScoredSequence.foot_xy`
(original image pixels); a single-person run has only boxes, found after
the perspective correction the sequence's ``info["homography"]`` records,
and their bottom centres are mapped back through it.  No camera: the
line-of-sight path of old (bearing 0).
"""
from __future__ import annotations

import numpy as np

from hmmgait.path.camera import GroundCamera, GroundTrack, foot_points, ground_track

__all__ = ["cycle_frames", "first_frame_size", "run_camera", "sequence_foot_points", "sequence_ground",
           "source_geometry"]


def cycle_frames(fps) -> int:
    """Frames in about one gait cycle (1 s): the foot point's smoothing window."""
    return int(round(fps)) if fps is not None and np.isfinite(fps) and fps > 1 else 30


def sequence_foot_points(sequence) -> np.ndarray:
    """(T, 2) foot points (original image pixels, NaN where unseen) of a
    :class:`~hmmgait.run.sequence.ScoredSequence`: its ``foot_xy`` when the
    front end gave them, else its boxes' bottom centres (missing rows NaN)."""
    T = sequence.n_frames
    feet = getattr(sequence, "foot_xy", None)
    if feet is not None:
        f = np.asarray(feet, float).reshape(-1, 2)
        if f.shape == (T, 2) and np.isfinite(f).any():
            return f
    boxes = list(sequence.bboxes or [None] * T)
    missing = np.asarray(sequence.missing, bool)
    boxes = [None if missing[t] else b for t, b in enumerate(boxes)]
    H = (getattr(sequence, "info", None) or {}).get("homography")
    return foot_points(boxes, None if H is None else np.asarray(H, float))


def sequence_ground(sequence, camera: GroundCamera | None) -> GroundTrack:
    """The :class:`~hmmgait.path.camera.GroundTrack` of a sequence's foot
    points seen by ``camera`` (frame numbers pick a moving camera's pose)."""
    feet = sequence_foot_points(sequence)
    frames = np.asarray(sequence.frame_numbers, np.int64) - 1
    return ground_track(camera, feet, frames)


def first_frame_size(source):
    """[width, height] of the source's first readable frame, or None."""
    try:
        for _, rgb, _ in source:
            if rgb is not None:
                return [int(rgb.shape[1]), int(rgb.shape[0])]
    except Exception:                  # an unreadable source is reported by the decode
        return None
    return None


def source_geometry(source) -> dict:
    """What a score file keeps of its source's camera (JSON): ``frame_size``
    [width, height] of the first readable frame and a synth folder's
    ``camera`` (its camera.json), so that decoding the scores draws the same
    path as decoding the frames."""
    out = {}
    cam = getattr(source, "camera", None)
    if callable(cam):
        try:
            out["camera"] = cam()
        except (FileNotFoundError, ValueError):
            pass
    size = first_frame_size(source)
    if size is not None:
        out["frame_size"] = size
    return out


def run_camera(source=None, *, info=None, frame_size=None, hfov_deg=None, elevation_deg=None,
               height_m=None) -> GroundCamera | None:
    """The camera model of a decode.

    A synth folder's ``camera.json`` (from the source, or the scores'
    ``info["camera"]``) when the user gave no camera option; else a camera of
    ``frame_size`` (width, height) pixels — or the scores' ``info["frame_size"]``,
    or the source's first readable frame's — with the given horizontal field
    of view (60° when unknown), elevation (degrees below the horizon; level
    when unknown) and height (m: ground positions in metres).  None when no
    frame size can be found (the path stays in the line-of-sight frame).
    """
    info = info or {}
    if hfov_deg is None and elevation_deg is None and height_m is None:
        cam = info.get("camera")
        if cam is None and source is not None:
            cam = source_geometry(source).get("camera") if callable(
                getattr(source, "camera", None)) else None
        if cam is not None:
            try:
                return GroundCamera.from_camera_json(cam)
            except ValueError:
                pass
    if frame_size is None:
        frame_size = info.get("frame_size")
    if frame_size is None and source is not None:
        frame_size = first_frame_size(source)
    if frame_size is None:
        return None
    return GroundCamera.from_view(int(frame_size[0]), int(frame_size[1]), hfov_deg=hfov_deg,
                                  elevation_deg=elevation_deg, height_m=height_m)
