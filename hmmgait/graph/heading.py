"""Heading ↔ viewpoint: the one conversion between a continuous walking
direction and the paper's 45° view bins (DESIGN.md, "Conventions").

Heading ψ is in degrees, counter-clockwise from the image's +x in the
camera-aligned ground axes; V = (round(ψ / w) + n_views/2) mod n_views + 1
with w = 360° / n_views, rounding half up (a heading exactly on a bin edge
always falls the same way).
"""
from __future__ import annotations

import numpy as np

__all__ = ["view_heading_deg", "heading_to_view", "heading_bin", "wrap_deg", "pose_bin"]


def wrap_deg(angle):
    """Wrap degrees to [−180, 180)."""
    return (np.asarray(angle, dtype=float) + 180.0) % 360.0 - 180.0


def view_heading_deg(view, n_views: int = 8):
    """Bin-centre heading (degrees, counter-clockwise from +x) of a 1-based view.

    Inverse of DESIGN.md's V = (round(ψ/45°) + 4) mod 8 + 1: V5 → 0°,
    V7 → 90° (away from the camera), V1 → 180°, V3 → −90° (towards it).
    """
    v = np.asarray(view)
    bin_deg = 360.0 / n_views
    h = ((v - 1 - n_views // 2) * bin_deg + 180.0) % 360.0 - 180.0
    return float(h) if h.ndim == 0 else h


def heading_bin(heading_deg, n_views: int = 8) -> np.ndarray:
    """0-based view index (V − 1) of headings in degrees, no input checks
    (the particle filter's inner loop calls it on every particle)."""
    bin_deg = 360.0 / n_views
    # floor(x + 0.5) rather than np.round: numpy rounds half to even, and a
    # heading exactly on a bin edge must always fall the same way
    k = np.floor(np.asarray(heading_deg, float) / bin_deg + 0.5).astype(np.int64)
    return (k + n_views // 2) % n_views


def heading_to_view(heading_deg, n_views: int = 8):
    """1-based view of a heading in degrees (DESIGN.md convention).

    Raises ``ValueError`` on a non-finite heading."""
    h = np.asarray(heading_deg, dtype=float)
    if not np.all(np.isfinite(h)):
        bad = np.flatnonzero(~np.isfinite(np.atleast_1d(h)))[0]
        raise ValueError(f"heading_deg must be finite, got {np.atleast_1d(h)[bad]!r} "
                         f"at index {bad}")
    v = heading_bin(h, n_views) + 1
    return int(v) if v.ndim == 0 else v


def pose_bin(phase, n_poses: int = 8) -> np.ndarray:
    """0-based pose index (P − 1) of gait phases in cycles (DESIGN.md: P =
    (round(8φ) mod 8) + 1), no input checks: the one phase → pose conversion of
    the ground truth and the particle filters (numpy rounding, half to even)."""
    return np.rint(np.asarray(phase, float) * n_poses).astype(np.int64) % n_poses
