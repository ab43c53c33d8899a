"""Scoring decodes of real clips, which come without ground truth.

A real clip has no labels, but a walker's *direction of motion* is in the
track itself: the foot point moves over the ground.  With DESIGN.md's
convention (the view is the walker's heading ψ relative to the line of
sight ℓ, the ground direction from the camera to the walker) the reference
heading of a track at frame t is its ground direction of motion measured in
axes y = ℓ, x = ℓ turned 90° clockwise seen from above.

Without a calibrated camera both directions come from the image under one
explicit assumption (:func:`ground_points`): a pinhole camera with square
pixels, the principal point at the image centre, no roll, tilted down by
``elevation_deg`` below the horizon, with a horizontal field of view
``hfov_deg`` (60° when unknown, as DESIGN.md says), over a flat ground.
Each foot pixel is back-projected onto that ground (camera height 1: the
directions do not depend on the scale); ℓ is the direction from the point
under the camera to the walker (on a tilted camera: from the image bottom
towards the vanishing direction, roughly image-up, turned by the pixel's
horizontal bearing), and the motion is the smoothed ground velocity.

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

__all__ = ["DEFAULT_ELEVATION_DEG", "DEFAULT_HFOV_DEG", "ground_points", "los_heading",
           "motion_heading", "score_track", "score_person_run", "cadence_steps_per_s"]

#: elevation assumed when a clip's camera is not known: a camera "above at an angle"
DEFAULT_ELEVATION_DEG = 45.0
#: DESIGN.md's horizontal field of view when no intrinsics are known
DEFAULT_HFOV_DEG = 60.0


def _focal(width: float, hfov_deg: float) -> float:
    return 0.5 * float(width) / np.tan(np.radians(hfov_deg) / 2.0)


def ground_points(uv, image_size, elevation_deg: float = DEFAULT_ELEVATION_DEG,
                  hfov_deg: float = DEFAULT_HFOV_DEG) -> np.ndarray:
    """Back-project pixels onto the ground plane of a tilted pinhole camera.

    Parameters
    ----------
    uv : (N, 2) float — pixel (column, row), top-left origin.
    image_size : (width, height) pixels.
    elevation_deg : the optical axis's angle below the horizon (degrees, > 0).
    hfov_deg : horizontal field of view (degrees).

    Returns
    -------
    (N, 2) float — ground (X, Y) in camera heights, X to the image's right,
    Y forward (horizontal), origin under the camera; NaN for pixels on or
    above the horizon.

    Notes
    -----
    Camera axes in the world (X right, Y forward, Z up): image x → (1, 0, 0),
    image y (down) → (0, −sin φ, −cos φ), optical axis → (0, cos φ, −sin φ).
    The ray through (u, v) with a = (u − cx)/f, b = (v − cy)/f is
    (a, cos φ − b sin φ, −(sin φ + b cos φ)); from height 1 it meets the
    ground at t = 1 / (sin φ + b cos φ).
    """
    p = np.asarray(uv, float).reshape(-1, 2)
    W, H = float(image_size[0]), float(image_size[1])
    if not 0.0 < float(elevation_deg) <= 90.0:
        raise ValueError(f"elevation_deg must be in (0, 90], got {elevation_deg}")
    if not 0.0 < float(hfov_deg) < 180.0:
        raise ValueError(f"hfov_deg must be in (0, 180), got {hfov_deg}")
    f = _focal(W, hfov_deg)
    cx, cy = (W - 1) / 2.0, (H - 1) / 2.0
    phi = np.radians(float(elevation_deg))
    a = (p[:, 0] - cx) / f
    b = (p[:, 1] - cy) / f
    down = np.sin(phi) + b * np.cos(phi)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(down > 1e-9, 1.0 / down, np.nan)
    return np.c_[a * t, (np.cos(phi) - b * np.sin(phi)) * t]


def los_heading(ground_xy, velocity_xy) -> np.ndarray:
    """Heading ψ (degrees, (−180, 180]) of ground velocities relative to the
    line of sight at ground positions (DESIGN.md: y = ℓ, x = ℓ turned 90°
    clockwise seen from above, ψ counter-clockwise from +x).

    ``ground_xy``, ``velocity_xy``: (N, 2) in the camera's ground frame
    (origin under the camera).  NaN where either is zero or not finite.
    """
    P = np.asarray(ground_xy, float).reshape(-1, 2)
    m = np.asarray(velocity_xy, float).reshape(-1, 2)
    r = np.hypot(P[:, 0], P[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        lx, ly = P[:, 0] / r, P[:, 1] / r
    along = m[:, 0] * lx + m[:, 1] * ly            # m · ℓ
    across = m[:, 0] * ly - m[:, 1] * lx           # m · (ℓ turned 90° clockwise)
    psi = np.degrees(np.arctan2(along, across))
    bad = ~(np.isfinite(psi) & (r > 0) & (np.hypot(m[:, 0], m[:, 1]) > 0))
    psi[bad] = np.nan
    return psi


def _smooth(times, values, observed, half_s):
    """Centred moving mean of (T, k) values over observed rows within ±half_s."""
    t = np.asarray(times, float)
    v = np.asarray(values, float)
    ok = np.asarray(observed, bool) & np.all(np.isfinite(v), axis=1)
    lo = np.searchsorted(t, t - half_s, side="left")
    hi = np.searchsorted(t, t + half_s, side="right")
    c = np.concatenate([[0.0], np.cumsum(ok)])
    cs = np.vstack([np.zeros(v.shape[1]), np.cumsum(np.where(ok[:, None], v, 0.0), axis=0)])
    n = c[hi] - c[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (cs[hi] - cs[lo]) / n[:, None]
    out[n < 1] = np.nan
    return out, n / np.maximum(hi - lo, 1)


def motion_heading(times_s, foot_xy, image_size, observed=None, *,
                   elevation_deg: float = DEFAULT_ELEVATION_DEG,
                   hfov_deg: float = DEFAULT_HFOV_DEG, smooth_s: float = 1.0,
                   min_speed: float = 0.02) -> np.ndarray:
    """Reference heading ψ per frame of a track (degrees; NaN where undefined).

    The foot points are back-projected (:func:`ground_points`), smoothed over
    ``smooth_s`` seconds (about one gait cycle: the foot point swings from
    foot to foot within a step), differentiated in time, and the velocity's
    heading taken relative to the line of sight at the smoothed position.

    Parameters
    ----------
    times_s : (T,) increasing seconds.
    foot_xy : (T, 2) pixels.
    image_size : (width, height).
    observed : (T,) bool — rows whose foot point was measured (default all).
    elevation_deg, hfov_deg : the camera assumption (:func:`ground_points`).
    smooth_s : smoothing window (s).
    min_speed : ground speed (camera heights per second) under which the
        heading is undefined (NaN): a person standing has no direction.
    """
    t = np.asarray(times_s, float)
    T = t.size
    obs = np.ones(T, bool) if observed is None else np.asarray(observed, bool)
    if T < 3:
        return np.full(T, np.nan)
    g = ground_points(foot_xy, image_size, elevation_deg, hfov_deg)
    sm, frac = _smooth(t, g, obs, smooth_s / 2.0)
    with np.errstate(invalid="ignore"):
        vel = np.c_[np.gradient(sm[:, 0], t), np.gradient(sm[:, 1], t)]
    psi = los_heading(sm, vel)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    # a one-sided window at the track's ends, or one mostly unobserved, is not a direction
    half = smooth_s / 2.0
    edge = (t - t[0] < half / 2) | (t[-1] - t < half / 2)
    psi[~(speed >= min_speed) | (frac < 0.5) | edge] = np.nan
    return psi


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
                smooth_s: float = 1.0) -> dict:
    """Figures of one decoded track (all arrays (T,), rows in decode order).

    Parameters
    ----------
    times_s : seconds; foot_xy : (T, 2) pixels; heights_px : box heights.
    activity : "walking" / "standing" / "unknown".
    observed : bool — the person was seen (not the tracker's prediction).
    inferred : bool — inside a gap too long to bridge.
    heading_deg, views, poses : the decoder's heading ψ, 1-based view and pose.
    image_size, elevation_deg, hfov_deg, smooth_s : see :func:`motion_heading`.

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
    ref = motion_heading(t, foot_xy, image_size, observed, elevation_deg=elevation_deg,
                         hfov_deg=hfov_deg, smooth_s=smooth_s)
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
