"""Walking, standing or unknown, per frame, from a track's ground speed.

The speed is the foot point's image speed divided by the person's box
height (body heights per second: independent of the distance to the
camera), the foot point smoothed first over ``smooth_s`` seconds (about one
step: the foot point swings from foot to foot within a step).  A person
walking at 1.3 m/s moves about 0.75 body heights per second across the
image and still about half that walking along the line of sight of a
camera 35° above the horizon; someone standing, talking or swaying moves
less than 0.1.  Hysteresis (``walk_on`` / ``walk_off``) keeps a slow
walker from flickering between the two.  Frames whose smoothing window
holds too few observed frames (a long occlusion, the track's first and
last instants) are ``unknown``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ActivityParams:
    """Attributes: smooth_s (s), walk_on / walk_off (body heights per second),
    min_observed (fraction of the window's frames that must be observed)."""

    smooth_s: float = 0.5
    walk_on: float = 0.25
    walk_off: float = 0.12
    min_observed: float = 0.4


def robust_track(times_s, values, observed=None, half_s: float = 0.25,
                 baseline_s: float | None = None):
    """A track's smoothed position and velocity, robust to the front end's jumps.

    Position: the running **median** of the observed rows of ``values``
    (T, k) within ±``half_s`` seconds — the window kept symmetric (shrunk at
    the track's ends), so a steady motion is reproduced exactly.  Velocity:
    the central difference of those medians ±``baseline_s`` seconds apart
    (default ``half_s``; near the ends, between the first or last full-width
    medians).  A mean would carry every
    jump of the box — a group's blob splitting into its members and merging
    again, a box switching between a person and their shadow — into the
    speed twice, as the jump enters and leaves its window; a median moves
    only when most of the window has moved.  Used for the direction of
    motion (:func:`hmmgait.path.los.motion_heading`).  Walking/standing
    below keeps the mean: on the real clips of issue 19 the front end's foot
    point often moves in steps (held for several frames, then jumping), which
    a median of half a second reads as standing: 15 of 60 walkers of
    example_02 fell under half walking (notes s4/real).

    Returns (position (T, k), velocity (T, k) per second, fraction (T,) of
    each window's rows observed); NaN where a window has no observed row.
    """
    t = np.asarray(times_s, float)
    v = np.asarray(values, float)
    v = v.reshape(t.size, -1)
    T, k = v.shape
    obs = np.ones(T, bool) if observed is None else np.asarray(observed, bool)
    ok = obs & np.all(np.isfinite(v), axis=1)
    pos = np.full((T, k), np.nan)
    vel = np.full((T, k), np.nan)
    frac = np.zeros(T)
    if T == 0:
        return pos, vel, frac
    lo = np.searchsorted(t, t - half_s, side="left")
    hi = np.searchsorted(t, t + half_s, side="right") - 1
    idx = np.arange(T)
    r = np.minimum(idx - lo, hi - idx)               # symmetric half-width in rows
    for i in range(T):
        a, b = i - r[i], i + r[i] + 1
        sel = ok[a:b]
        frac[i] = sel.mean()
        if sel.any():
            pos[i] = np.median(v[a:b][sel], axis=0)
    if T < 2:
        return pos, np.zeros((T, k)), frac
    base = half_s if baseline_s is None else float(baseline_s)
    i0 = np.clip(np.searchsorted(t, t - base, side="left"), 0, T - 1)
    i1 = np.clip(np.searchsorted(t, t + base, side="right") - 1, 0, T - 1)
    # near the ends the windows shrink to a row or two: difference the first
    # and last full-width medians there instead
    full = np.flatnonzero((t - t[0] >= half_s) & (t[-1] - t >= half_s))
    if full.size >= 2:
        a, b = full[0], full[-1]
        span = lambda t0, sgn: np.clip(np.searchsorted(t, t0 + sgn * 2 * base, side="left"),  # noqa: E731
                                       a, b)
        head, tail = i0 < a, i1 > b
        i0, i1 = np.clip(i0, a, b), np.clip(i1, a, b)
        i1 = np.where(head & ~tail, np.maximum(i1, span(t[a], +1)), i1)
        i0 = np.where(tail & ~head, np.minimum(i0, span(t[b], -1)), i0)
    dt = t[i1] - t[i0]
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = (pos[i1] - pos[i0]) / np.where(dt > 0, dt, np.nan)[:, None]
    return pos, vel, frac


def ground_speed(times_s, foot_xy, heights_px, observed=None, smooth_s: float = 0.5):
    """(T,) speed in body heights per second, and (T,) fraction of each window observed.

    Parameters
    ----------
    times_s : (T,) float — increasing timestamps (s).
    foot_xy : (T, 2) float — foot point (pixels).
    heights_px : (T,) float — box height (pixels).
    observed : (T,) bool, optional — frames seen (not predicted); default all.
    smooth_s : float — the smoothing window (s), centred.
    """
    t = np.asarray(times_s, float)
    xy = np.asarray(foot_xy, float)
    h = np.asarray(heights_px, float)
    T = t.size
    obs = np.ones(T, bool) if observed is None else np.asarray(observed, bool)
    if T == 0:
        return np.zeros(0), np.zeros(0)
    if xy.shape != (T, 2) or h.shape != (T,):
        raise ValueError(f"foot_xy must be ({T}, 2) and heights_px ({T},), got {xy.shape}, {h.shape}")
    if T > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("times_s must increase")
    half = smooth_s / 2.0
    lo = np.searchsorted(t, t - half, side="left")
    hi = np.searchsorted(t, t + half, side="right")
    w = obs.astype(float)
    c = np.concatenate([[0.0], np.cumsum(w)])
    cx = np.concatenate([[0.0], np.cumsum(np.where(obs, xy[:, 0], 0.0))])
    cy = np.concatenate([[0.0], np.cumsum(np.where(obs, xy[:, 1], 0.0))])
    ch = np.concatenate([[0.0], np.cumsum(np.where(obs, h, 0.0))])
    n = c[hi] - c[lo]
    frac = n / np.maximum(hi - lo, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        sx, sy, sh = (cx[hi] - cx[lo]) / n, (cy[hi] - cy[lo]) / n, (ch[hi] - ch[lo]) / n
    if T < 2:
        return np.zeros(T), frac
    vx, vy = np.gradient(sx, t), np.gradient(sy, t)
    speed = np.hypot(vx, vy) / np.maximum(sh, 1.0)
    return speed, frac


def classify_activity(times_s, foot_xy, heights_px, observed=None,
                      params: ActivityParams = ActivityParams()) -> np.ndarray:
    """(T,) object array of "walking" / "standing" / "unknown" (see the module docstring)."""
    speed, frac = ground_speed(times_s, foot_xy, heights_px, observed, params.smooth_s)
    T = speed.size
    out = np.empty(T, dtype=object)
    known = np.isfinite(speed) & (frac >= params.min_observed)
    # the windows at a track's ends are one-sided: too short to tell
    t = np.asarray(times_s, float)
    if T:
        known &= (t - t[0] >= params.smooth_s / 4) | (T == 1)
        known &= (t[-1] - t >= params.smooth_s / 4) | (T == 1)
    walking = False
    for i in range(T):
        if not known[i]:
            out[i] = "unknown"
            continue
        if walking and speed[i] < params.walk_off:
            walking = False
        elif not walking and speed[i] > params.walk_on:
            walking = True
        out[i] = "walking" if walking else "standing"
    return out
