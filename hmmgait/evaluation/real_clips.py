"""Scoring decodes of real clips, which come without ground truth.

A real clip has no labels, but a walker's *direction of motion* is in the
track itself: the foot point moves over the ground.  With DESIGN.md's
convention (the view is the walker's heading ψ relative to the line of
sight ℓ, the ground direction from the camera to the walker) the reference
heading of a track at frame t is its ground direction of motion measured in
axes y = ℓ, x = ℓ turned 90° clockwise seen from above.

Without a calibrated camera both directions come from the image under one
explicit assumption (:func:`hmmgait.path.los.assumed_camera`, a
:class:`hmmgait.path.camera.GroundCamera`): a pinhole camera with square
pixels, the principal point at the image centre, no roll, tilted down by
``elevation_deg`` below the horizon, with a horizontal field of view
``hfov_deg`` (60° when unknown, as DESIGN.md says), over a flat ground.
Each foot pixel is cast onto that ground (camera height 1: the directions
do not depend on the scale); ℓ is the direction from the point under the
camera to the walker (on a tilted camera: from the image bottom towards the
vanishing direction, roughly image-up, turned by the pixel's horizontal
bearing), and the motion is the smoothed ground velocity
(:func:`hmmgait.path.los.motion_heading`).

What is scored, per track (:func:`score_track`), on the rows that are
walking, observed, not inferred, and where the reference is defined:

* heading MAE — mean |ψ_decoded − ψ_motion|, circular, degrees;
* view agreement — the fraction of those rows whose decoded view is within
  one bin of the reference's view;
* cadence — steps per second from the decoded pose path on walking rows
  (8 poses per gait cycle, 2 steps per cycle: steps = pose advances / 4).
"""
from __future__ import annotations

import numpy as np

from hmmgait.graph.heading import heading_bin, view_heading_deg
from hmmgait.path.los import (DEFAULT_ELEVATION_DEG, DEFAULT_HFOV_DEG, assumed_camera,
                                los_heading, motion_heading)

__all__ = ["DEFAULT_ELEVATION_DEG", "DEFAULT_HFOV_DEG", "assumed_camera", "los_heading",
           "motion_heading", "score_track", "score_person_run", "cadence_steps_per_s"]


def _wrap(d):
    return (np.asarray(d, float) + 180.0) % 360.0 - 180.0


def cadence_steps_per_s(poses, times_s, rows=None, n_poses: int = 8) -> float:
    """Steps per second of a decoded pose path over ``rows`` (default all).

    Counts forward pose advances (mod ``n_poses``, 1–3 poses) between
    consecutive selected rows that are also consecutive frames, over the
    time those pairs span; a gait cycle (``n_poses`` poses) is two steps.
    NaN when no pair of consecutive rows is selected.
    """
    p = np.asarray(poses, int)
    t = np.asarray(times_s, float)
    sel = np.ones(p.size, bool) if rows is None else np.asarray(rows, bool)
    pair = sel[1:] & sel[:-1]
    if not pair.any():
        return float("nan")
    adv = (p[1:] - p[:-1]) % n_poses
    adv = np.where(adv < n_poses // 2, adv, 0)      # a backward jump is no step
    dur = float(np.sum((t[1:] - t[:-1])[pair]))
    return float(np.sum(adv[pair]) / (n_poses / 2.0) / dur) if dur > 0 else float("nan")


def score_track(times_s, foot_xy, heights_px, activity, observed, inferred, heading_deg,
                views, poses, image_size, *, elevation_deg: float = DEFAULT_ELEVATION_DEG,
                hfov_deg: float = DEFAULT_HFOV_DEG, n_views: int = 8,
                smooth_s: float = 1.0, camera=None) -> dict:
    """Figures of one decoded track (all arrays (T,), rows in decode order).

    Parameters
    ----------
    times_s : seconds; foot_xy : (T, 2) pixels; heights_px : box heights.
    activity : "walking" / "standing" / "unknown".
    observed : bool — the person was seen (not the tracker's prediction).
    inferred : bool — inside a gap too long to bridge.
    heading_deg, views, poses : the decoder's heading ψ, 1-based view and pose.
    image_size, elevation_deg, hfov_deg : the assumed camera
        (:func:`assumed_camera`), unless ``camera`` (a metric GroundCamera)
        is given; smooth_s : see :func:`motion_heading`.

    Returns
    -------
    dict: frames, height_px (median), walking_fraction, standing_fraction,
    scored (rows scored: walking, observed, not inferred, reference defined),
    heading_mae_deg, view_within_one (fraction), cadence_steps_per_s
    (walking rows), standing_steps (steps decoded on standing rows).
    """
    t = np.asarray(times_s, float)
    T = t.size
    act = np.asarray(activity).astype(str)
    observed = np.asarray(observed, bool)
    inferred = np.asarray(inferred, bool)
    if camera is None or not camera.metric:
        camera = assumed_camera(image_size, elevation_deg, hfov_deg)
    ref = motion_heading(t, foot_xy, camera, observed, smooth_s=smooth_s)
    walking = act == "walking"
    standing = act == "standing"
    rows = walking & observed & ~inferred & np.isfinite(ref)
    err = np.abs(_wrap(np.asarray(heading_deg, float) - ref))
    vref = heading_bin(np.where(np.isfinite(ref), ref, 0.0), n_views)
    dv = np.abs(np.asarray(views, int) - 1 - vref) % n_views
    dv = np.minimum(dv, n_views - dv)
    poses = np.asarray(poses, int)
    st = cadence_steps_per_s(poses, t, standing)
    st_dur = float(np.sum(np.diff(t)[standing[1:] & standing[:-1]])) if T > 1 else 0.0
    h = np.asarray(heights_px, float)
    return {"frames": int(T),
            "height_px": float(np.nanmedian(h)) if np.isfinite(h).any() else float("nan"),
            "walking_fraction": float(walking.mean()) if T else float("nan"),
            "standing_fraction": float(standing.mean()) if T else float("nan"),
            "scored": int(rows.sum()),
            "heading_mae_deg": float(err[rows].mean()) if rows.any() else float("nan"),
            "view_within_one": float(np.mean(dv[rows] <= 1)) if rows.any() else float("nan"),
            "cadence_steps_per_s": cadence_steps_per_s(poses, t, walking & ~inferred),
            "standing_steps": float(st * st_dur) if np.isfinite(st) else 0.0}


def score_person_run(run, image_size, **kw) -> dict:
    """:func:`score_track` of one :class:`hmmgait.run.decode_video.PersonRun`."""
    seq, dec = run.sequence, run.decoding
    T = dec.n_frames
    boxes = seq.bboxes or [None] * T
    heights = np.array([np.nan if b is None else float(b[3]) for b in boxes])
    foot = (np.asarray(seq.foot_xy, float) if seq.foot_xy is not None else
            np.array([[np.nan, np.nan] if b is None else [b[0] + b[2] / 2, b[1] + b[3]]
                      for b in boxes]))
    act = (np.asarray(seq.activity) if seq.activity is not None else np.full(T, "unknown"))
    act = np.where(run.standing, "standing", act)
    times = seq.times_s if seq.times_s is not None else np.arange(T) / float(seq.fps or 30.0)
    heading = (dec.heading_deg if dec.heading_deg is not None else
               view_heading_deg(dec.views, dec.state_space.n_views))
    return score_track(times, foot, heights, act, ~np.asarray(seq.missing, bool), run.inferred,
                       heading, dec.views, dec.poses, image_size, **kw)
