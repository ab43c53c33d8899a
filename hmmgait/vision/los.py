"""The line of sight and a walker's direction of motion, from the image alone.

DESIGN.md's view is the walker's heading ψ relative to the line of sight ℓ
(the ground direction from the camera to the walker).  Without a
calibrated camera both directions come from the image under one explicit
assumption (:func:`ground_points`): a pinhole camera with square pixels,
the principal point at the image centre, no roll, tilted down by
``elevation_deg`` below the horizon, with a horizontal field of view
``hfov_deg`` (60° when unknown, as DESIGN.md says), over a flat ground.
Each foot pixel is back-projected onto that ground (camera height 1: the
directions do not depend on the scale); ℓ is the direction from the point
under the camera to the walker — on a tilted camera, from the image bottom
towards the vanishing direction, roughly image-up, turned by the pixel's
horizontal bearing — and the motion is the smoothed ground velocity.
"""
from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT_ELEVATION_DEG", "DEFAULT_HFOV_DEG", "ground_points", "los_heading",
           "motion_heading"]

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
