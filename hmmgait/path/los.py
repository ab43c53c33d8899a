"""The line of sight and a walker's direction of motion, from the image.

DESIGN.md's view is the walker's heading ψ relative to the line of sight ℓ
(the ground direction from the camera to the walker).  Both directions come
from a :class:`hmmgait.path.camera.GroundCamera` — the one back-projection
of the code base: the foot points are cast onto its ground, ℓ is the
direction from the point under the camera to the walker, and the motion is
the smoothed ground velocity.

Without a calibrated camera the camera is one explicit assumption
(:func:`assumed_camera`): a pinhole camera with square pixels, the principal
point at the image centre, no roll, tilted down by ``elevation_deg`` below
the horizon, ``hfov_deg`` wide (60° when unknown, as DESIGN.md says), over a
flat ground, at height 1 (the directions do not depend on the scale).
"""
from __future__ import annotations

import numpy as np

from hmmgait.graph.heading import view_heading_deg
from hmmgait.path.camera import DEFAULT_HFOV_DEG, GroundCamera
from hmmgait.vision.activity import robust_track

__all__ = ["DEFAULT_ELEVATION_DEG", "DEFAULT_HFOV_DEG", "assumed_camera", "los_heading",
           "motion_heading"]

#: elevation assumed when a clip's camera is not known: a camera "above at an angle"
DEFAULT_ELEVATION_DEG = 45.0


def assumed_camera(image_size, elevation_deg: float = DEFAULT_ELEVATION_DEG,
                   hfov_deg: float = DEFAULT_HFOV_DEG) -> GroundCamera:
    """The tilted pinhole camera of an uncalibrated clip, ``image_size`` =
    (width, height) pixels, one camera height above the ground (so that its
    ground positions exist: in camera heights, X to the image's right, Y
    forward, origin under the camera)."""
    if not (np.isfinite(float(elevation_deg)) and float(elevation_deg) > 0):
        raise ValueError(f"elevation_deg must be > 0 (the optical axis below the horizon), "
                         f"got {elevation_deg}")
    return GroundCamera.from_view(int(image_size[0]), int(image_size[1]), hfov_deg=hfov_deg,
                                  elevation_deg=elevation_deg, height_m=1.0)


def los_heading(ground_xy, velocity_xy, origin_xy=(0.0, 0.0)) -> np.ndarray:
    """Heading ψ (degrees, (−180, 180]) of ground velocities relative to the
    line of sight at ground positions (DESIGN.md: y = ℓ, x = ℓ turned 90°
    clockwise seen from above, ψ counter-clockwise from +x).

    ``ground_xy``, ``velocity_xy``: (N, 2) in a ground frame; ``origin_xy``
    (2,) or (N, 2): the point under the camera (ℓ runs from it to the
    walker).  NaN where ℓ or the velocity is zero or not finite.
    """
    P = np.asarray(ground_xy, float).reshape(-1, 2) - np.asarray(origin_xy, float)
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


def motion_heading(times_s, foot_xy, camera: GroundCamera, observed=None, *, frames=None,
                   smooth_s: float = 1.0, min_speed: float = 0.02) -> np.ndarray:
    """Reference heading ψ per frame of a track (degrees; NaN where undefined).

    The foot points are cast on ``camera``'s ground
    (:meth:`GroundCamera.ground_xy`), smoothed by a running median over
    ``smooth_s`` seconds (about one gait cycle: the foot point swings from
    foot to foot within a step; a median does not follow the box's jumps),
    differenced ±``smooth_s``/4 apart
    (:func:`hmmgait.vision.activity.robust_track`), and the velocity's
    heading taken relative to the line of sight at the smoothed position.

    Parameters
    ----------
    times_s : (T,) increasing seconds.
    foot_xy : (T, 2) pixels.
    camera : a metric :class:`GroundCamera` (e.g. :func:`assumed_camera`).
    observed : (T,) bool — rows whose foot point was measured (default all).
    frames : (T,) 0-based frame of each row (a moving camera's pose).
    smooth_s : smoothing window (s).
    min_speed : ground speed (per second, in the camera's unit: camera
        heights for :func:`assumed_camera`) under which the heading is
        undefined (NaN): a person standing has no direction.
    """
    if not camera.metric:
        raise ValueError("motion_heading needs a camera with a height (ground positions); "
                         "see path.los.assumed_camera")
    t = np.asarray(times_s, float)
    T = t.size
    obs = np.ones(T, bool) if observed is None else np.asarray(observed, bool)
    if T < 3:
        return np.full(T, np.nan)
    idx = camera._index(T, frames)
    g = camera.ground_xy(foot_xy, frames)
    sm, vel, frac = robust_track(t, g, obs, smooth_s / 2.0, smooth_s / 4.0)
    psi = los_heading(sm, vel, camera.positions[idx, :2])
    speed = np.hypot(vel[:, 0], vel[:, 1])
    # a one-sided window at the track's ends, or one mostly unobserved, is not a direction
    half = smooth_s / 2.0
    edge = (t - t[0] < half / 2) | (t[-1] - t < half / 2)
    psi[~(speed >= min_speed) | (frac < 0.5) | edge] = np.nan
    return psi


def los_view_log_evidence(times_s, foot_xy, heights_px, observed, image_size, *,
                          n_views: int = 8, elevation_deg: float = 45.0,
                          hfov_deg: float = 60.0, kappa_max: float = 2.0,
                          full_speed: float = 0.5, smooth_s: float = 1.0, camera=None,
                          frames=None) -> np.ndarray:
    """(T, n_views) log-evidence for each view from a tracked person's foot
    points, in DESIGN.md's line-of-sight convention.

    The direction of motion ψ̂ is the track's ground velocity relative to the
    line of sight (:func:`hmmgait.path.los.motion_heading`: the foot points
    cast on the ground of ``camera``, a metric
    :class:`hmmgait.path.camera.GroundCamera`, else of the tilted pinhole
    camera :func:`hmmgait.path.los.assumed_camera`, ``elevation_deg``
    below the horizon, ``hfov_deg`` wide); people walk forwards, so
    log e_t(V) = κ_t cos(ψ̂_t − ψ_V) with ψ_V the view's bin centre and
    κ_t = κ_max · min(s_t / full_speed, 1)², s_t the image speed of the foot
    point in body heights per second (0.75 for a brisk walk across the
    image): a person hardly moving says nothing about where they face.
    Rows not observed, or where ψ̂ is undefined, are 0.

    Parameters
    ----------
    times_s : (T,) s; foot_xy : (T, 2) px; heights_px : (T,) box heights;
    observed : (T,) bool; image_size : (width, height).
    camera : a metric GroundCamera to use instead of the assumed one;
    frames : (T,) 0-based frame numbers (a moving camera's pose).
    """
    from hmmgait.vision.activity import ground_speed

    t = np.asarray(times_s, float)
    T = t.size
    obs = np.asarray(observed, bool)
    out = np.zeros((T, n_views))
    if T < 3:
        return out
    foot = np.asarray(foot_xy, float)
    if camera is None or not camera.metric:
        camera = assumed_camera(image_size, elevation_deg, hfov_deg)
    psi = motion_heading(t, foot, camera, obs, frames=frames, smooth_s=smooth_s)
    speed, _ = ground_speed(t, foot, np.asarray(heights_px, float), obs, smooth_s)
    kappa = kappa_max * np.minimum(np.nan_to_num(speed) / full_speed, 1.0) ** 2
    ok = obs & np.isfinite(psi)
    psi_v = np.deg2rad(view_heading_deg(np.arange(1, n_views + 1), n_views))
    out[ok] = kappa[ok, None] * np.cos(np.deg2rad(psi[ok])[:, None] - psi_v[None, :])
    return out
