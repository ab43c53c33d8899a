"""View evidence from how the person moves in the image (the end-on cue).

Silhouettes hardly tell a walker coming towards the camera (V3, front view)
from one going away (V7, back view), the paper's own stated weakness.  The
person's track does: walking towards a camera that looks down at the
ground, the feet move *down* the image; away, *up*; sideways, across.  This
module turns the person's boxes into a per-frame log-evidence over the
views that decoders can add to the classifiers' (:mod:`hmmgait.decode.evidence`).

Model, per frame t:

* the feet point b_t = (x + w/2, y + h) and the box height h_t (pixels);
* its velocity over a centred window of about one gait cycle (least
  squares over the observed frames in it, so the bob of walking cancels),
  divided by h_t and multiplied by the stature (1.7 m) — image motion in
  metres per second at the person;
* the vertical image motion of a ground displacement along the line of
  sight is foreshortened by sin ε (ε: the camera's elevation above the
  person's horizon, default the built-in benchmark's 18.4°), so the ground
  velocity in camera-aligned axes (x right, y away) is
  (u, −v / sin ε), heading ψ̂ = atan2(−v / sin ε, u);
* log e_t(V) = κ_t cos(ψ̂ − ψ_V) with ψ_V = (V − 5)·45°, and a
  concentration κ_t = κ_max · min(s_t / s_full, 1)² that vanishes when the
  person hardly moves in the image (a treadmill, a camera that follows the
  walker, standing still) — then the cue says nothing.

The camera is assumed to hover (a moving camera's own motion would be read
as the walker's); a following or panning camera should switch the cue off.
"""
from __future__ import annotations

import numpy as np

from hmmgait.errors import HmmgaitError
from hmmgait.graph.heading import view_heading_deg

#: Assumed stature (m) to turn pixels at the person into metres.
STATURE_M = 1.7


def view_log_evidence(bboxes, missing, fps: float, *, n_views: int = 8,
                      elevation_deg: float = 18.43, kappa_max: float = 1.0,
                      full_speed_m_s: float = 0.8, window_s: float = 1.0) -> np.ndarray:
    """(T, n_views) log-evidence for each view from the person's boxes.

    Parameters
    ----------
    bboxes : sequence of T (x, y, w, h) boxes in frame pixels, None where missing.
    missing : (T,) bool.
    fps : frames per second (> 0).
    elevation_deg : camera elevation (degrees, 0 < ε < 90).
    kappa_max : concentration at full speed (log-evidence ratio of the
        favoured view to the opposite one is 2 κ).
    full_speed_m_s : image speed (m/s at the person) at which κ saturates.
    window_s : velocity window (s).

    Rows are 0 (no evidence) where fewer than 3 observed frames fall in
    the window or the frame is missing.
    """
    missing = np.asarray(missing, bool)
    T = missing.shape[0]
    if len(bboxes) != T:
        raise HmmgaitError(f"bboxes must have one entry per frame ({T}), got {len(bboxes)}")
    if not (fps > 0 and np.isfinite(fps)):
        raise HmmgaitError(f"fps must be > 0, got {fps}")
    if not 0 < elevation_deg < 90:
        raise HmmgaitError(f"elevation_deg must be in (0, 90), got {elevation_deg}")
    feet = np.full((T, 2), np.nan)
    height = np.full(T, np.nan)
    for t, b in enumerate(bboxes):
        if b is None or missing[t]:
            continue
        x, y, w, h = (float(v) for v in b)
        if h > 0:
            feet[t] = (x + w / 2, y + h)
            height[t] = h
    half = max(int(round(window_s * fps / 2)), 1)
    sin_e = np.sin(np.deg2rad(elevation_deg))
    psi_v = np.deg2rad(view_heading_deg(np.arange(1, n_views + 1), n_views))
    out = np.zeros((T, n_views))
    tt = np.arange(T, dtype=float)
    for t in range(T):
        if missing[t] or not np.isfinite(height[t]):
            continue
        lo, hi = max(t - half, 0), min(t + half + 1, T)
        sel = np.isfinite(height[lo:hi])
        if sel.sum() < 3:
            continue
        ts = tt[lo:hi][sel]
        if np.ptp(ts) < half / 2:        # too short a stretch to fit a velocity
            continue
        vx, vy = (np.polyfit(ts, feet[lo:hi][sel, k], 1)[0] * fps for k in (0, 1))
        m_per_px = STATURE_M / np.median(height[lo:hi][sel])
        u, a = vx * m_per_px, -vy * m_per_px / sin_e       # right, away (m/s)
        speed = float(np.hypot(u, a))
        if speed == 0:
            continue
        kappa = kappa_max * min(speed / full_speed_m_s, 1.0) ** 2
        out[t] = kappa * np.cos(np.arctan2(a, u) - psi_v)
    return out
