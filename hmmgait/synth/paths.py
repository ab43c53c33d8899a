"""Ground paths for the walker, parametrised by arc length (metres).

A :class:`Path` is a dense polyline (≈ 1 cm spacing) with its heading
unwrapped along it; ``point``, ``heading`` and ``curvature`` interpolate by
arc length and extrapolate straight beyond both ends (so feet a step ahead of
the pelvis at the end of a path still land somewhere sensible).

Constructors: :func:`straight`, :func:`circle`, :func:`figure8`,
:func:`left_turn`, :func:`random_smooth`.  Walking in place (treadmill) is a
straight path walked with ``in_place=True`` (:func:`hmmgait.synth.walker.walk_path`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_STEP = 0.01  # m between polyline vertices


@dataclass(frozen=True)
class Path:
    """A ground path: vertices (N, 2) and unwrapped headings (N,) at arc lengths s (N,)."""

    s: np.ndarray
    xy: np.ndarray
    theta: np.ndarray
    name: str = "path"

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def centre(self) -> np.ndarray:
        """Centre of the path's bounding box (m)."""
        return (self.xy.min(0) + self.xy.max(0)) / 2.0

    def heading(self, s) -> np.ndarray:
        """Heading (radians CCW from +x, unwrapped) at arc lengths ``s``."""
        return np.interp(np.asarray(s, float), self.s, self.theta)

    def point(self, s) -> np.ndarray:
        """(…, 2) ground points at arc lengths ``s`` (straight beyond the ends)."""
        s = np.asarray(s, float)
        x = np.interp(s, self.s, self.xy[:, 0])
        y = np.interp(s, self.s, self.xy[:, 1])
        for end, s_end in ((0, 0.0), (-1, self.length)):
            out = s < s_end if end == 0 else s > s_end
            if np.any(out):
                th = self.theta[end]
                x = np.where(out, self.xy[end, 0] + (s - s_end) * np.cos(th), x)
                y = np.where(out, self.xy[end, 1] + (s - s_end) * np.sin(th), y)
        return np.stack([x, y], -1)

    def curvature(self, s) -> np.ndarray:
        """Signed curvature (1/m, positive turning left) at ``s``."""
        k = np.gradient(self.theta, self.s)
        return np.interp(np.asarray(s, float), self.s, k, left=0.0, right=0.0)

    def total_turn_deg(self, s0: float = 0.0, s1: float | None = None) -> float:
        """Heading change (degrees, CCW positive) from ``s0`` to ``s1``."""
        s1 = self.length if s1 is None else s1
        return float(np.rad2deg(self.heading(s1) - self.heading(s0)))


def from_curvature(kappa_fn, length: float, start=(0.0, 0.0), heading: float = 0.0,
                   name: str = "path") -> Path:
    """Integrate a curvature profile κ(s) (1/m) into a path."""
    if not length > 0:
        raise ValueError(f"path length must be > 0 m, got {length}")
    n = max(int(np.ceil(length / _STEP)), 2)
    s = np.linspace(0.0, length, n + 1)
    ds = np.diff(s)
    # mean curvature over each segment (8 sub-samples): exact enough at the
    # jumps of piecewise-constant profiles (arcs joining straights)
    sub = s[:-1, None] + ds[:, None] * (np.arange(8) + 0.5) / 8
    k_seg = np.broadcast_to(np.asarray(kappa_fn(sub.ravel()), float), sub.size).reshape(sub.shape).mean(1)
    theta = heading + np.concatenate([[0.0], np.cumsum(k_seg * ds)])
    mid = (theta[1:] + theta[:-1]) / 2
    xy = np.zeros((n + 1, 2))
    xy[1:, 0] = np.cumsum(np.cos(mid) * ds)
    xy[1:, 1] = np.cumsum(np.sin(mid) * ds)
    return Path(s=s, xy=xy + np.asarray(start, float), theta=theta, name=name)


def straight(length: float, start=(0.0, 0.0), heading_deg: float = 0.0) -> Path:
    """A straight line of ``length`` m from ``start`` towards ``heading_deg``."""
    return from_curvature(lambda s: 0.0, length, start, np.deg2rad(heading_deg), "straight")


def circle(radius: float = 5.0, centre=(0.0, 0.0), clockwise: bool = False,
           start_angle_deg: float = -90.0, turns: float = 1.0) -> Path:
    """A circle walked ``turns`` times, starting at ``start_angle_deg`` on it.

    ``start_angle_deg`` is the polar angle of the start point about the
    centre (−90° = the point nearest a camera south of the centre).
    """
    if not radius > 0:
        raise ValueError(f"circle radius must be > 0 m, got {radius}")
    a = np.deg2rad(start_angle_deg)
    start = np.asarray(centre, float) + radius * np.array([np.cos(a), np.sin(a)])
    sign = -1.0 if clockwise else 1.0
    heading = a + sign * np.pi / 2
    p = from_curvature(lambda s: sign / radius, 2 * np.pi * radius * turns, start, heading,
                       "circle-cw" if clockwise else "circle-ccw")
    return p


def figure8(radius: float = 5.0, centre=(0.0, 0.0), repeats: float = 1.0,
            heading_deg: float = 0.0) -> Path:
    """Two circles of ``radius`` meeting at ``centre``: right loop clockwise, then left anticlockwise.

    Starts at the centre heading ``heading_deg`` (default +x: the loops lie
    south and north of the centre, one behind the other for a camera to the
    south, as in the authors' field); the first loop turns −360°, the second
    +360°; the path crosses itself once, at the centre.
    """
    circ = 2 * np.pi * radius

    def kappa(s):
        k = np.where(np.mod(s, 2 * circ) < circ, -1.0 / radius, 1.0 / radius)
        return k
    return from_curvature(kappa, 2 * circ * repeats, centre, np.deg2rad(heading_deg), "figure8")


def left_turn(radius: float = 2.5, angle_deg: float = 90.0, lead_in: float = 1.5,
              lead_out: float = 2.0, start=(0.0, 0.0), heading_deg: float = 0.0) -> Path:
    """Straight ``lead_in`` m, an arc turning left by ``angle_deg``, straight ``lead_out`` m."""
    arc = np.deg2rad(angle_deg) * radius

    def kappa(s):
        return np.where((s >= lead_in) & (s < lead_in + arc), 1.0 / radius, 0.0)
    return from_curvature(kappa, lead_in + arc + lead_out, start, np.deg2rad(heading_deg),
                          "left-turn")


def random_smooth(length: float, max_curvature: float = 0.25, seed: int = 0,
                  correlation_m: float = 3.0, start=(0.0, 0.0), heading_deg: float = 0.0) -> Path:
    """A smooth random path with |κ| ≤ ``max_curvature`` (1/m).

    Curvature is low-pass filtered white noise (Gaussian kernel of width
    ``correlation_m``) scaled into the bound; deterministic for ``seed``.
    """
    rng = np.random.default_rng(seed)
    n = max(int(np.ceil(length / _STEP)), 2) + 1
    sigma = correlation_m / _STEP
    half = int(3 * sigma)
    kern = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    noise = np.convolve(rng.standard_normal(n + 2 * half), kern, mode="valid")[:n]
    noise /= max(np.abs(noise).max(), 1e-12)
    k = max_curvature * noise
    s_grid = np.linspace(0.0, length, n)
    return from_curvature(lambda s: np.interp(s, s_grid, k), length, start,
                          np.deg2rad(heading_deg), "random")


def from_points(xy, name: str = "recorded") -> Path:
    """A path through recorded ground points (N, 2), e.g. a capture's smoothed pelvis track.

    The points are joined by straight segments and resampled every 1 cm;
    the heading is the segments' direction, smoothed over ±10 cm so that
    the curvature (and the walker's lean into turns) stays finite.
    Repeated points (standing still) are dropped.
    """
    p = np.asarray(xy, float)
    if p.ndim != 2 or p.shape[1] != 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"points must be a finite (N, 2) array, got shape {p.shape}")
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    p = np.vstack([p[:1], p[1:][seg > 1e-6]])
    s_pts = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if p.shape[0] < 2 or s_pts[-1] <= _STEP:
        raise ValueError("points must span more than 1 cm of ground to make a path")
    s = np.linspace(0.0, s_pts[-1], max(int(np.ceil(s_pts[-1] / _STEP)), 2) + 1)
    dense = np.stack([np.interp(s, s_pts, p[:, 0]), np.interp(s, s_pts, p[:, 1])], -1)
    d = np.gradient(dense, axis=0)
    half = 10
    k = np.ones(2 * half + 1) / (2 * half + 1)
    d = np.stack([np.convolve(np.pad(d[:, i], half, mode="edge"), k, mode="valid")
                  for i in range(2)], -1)
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    return Path(s=s, xy=dense, theta=theta, name=name)


def self_crossings(xy: np.ndarray) -> int:
    """Number of proper crossings between non-adjacent segments of a polyline (N, 2).

    O(N²) in blocks; meant for checks on decimated paths (a few hundred
    vertices).
    """
    p = np.asarray(xy, float)
    a, b = p[:-1], p[1:]
    d = b - a

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    n = len(a)
    count = 0
    for i in range(n):
        j = np.arange(i + 2, n)
        if j.size == 0:
            continue
        d1 = cross(d[i], a[j] - a[i])
        d2 = cross(d[i], b[j] - a[i])
        d3 = cross(d[j], a[i] - a[j])
        d4 = cross(d[j], b[i] - a[j])
        count += int(np.sum((d1 * d2 < 0) & (d3 * d4 < 0)))
    return count
