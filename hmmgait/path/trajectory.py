"""Trajectory integration (the paper's Algorithm 2), shared by every decoder.

On every pose advance the walker takes one fixed step of length ``step``
along the current heading; a view change turns the heading first (to the
new view's bin centre, i.e. ±45° per view); the same pose → no motion.  A
jump of k poses forward is k steps.  The path is a polygonal approximation
in the camera-aligned ground axes of DESIGN.md (x = image right, y = away
from the camera), in units of ``step``.

Decoders that estimate a continuous heading (``pf-heading``) pass it to
:func:`integrate` instead of the view, giving a smooth path.

Why pose moves *backwards* are integrated as backward steps: an off-graph
decoder (per-frame C64) jitters P3 → P2 → P3; counting the backward move
as 7 forward steps (modular arithmetic) would fling the path away, and
ignoring it would add a spurious step on the way back.  The signed circular
advance in (−n/2, n/2] keeps the net displacement equal to the net pose
advance.  Graph-following decoders never move backwards.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hmmgait.graph.heading import heading_to_view, view_heading_deg, wrap_deg  # noqa: F401
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace


def _check_heading(heading_deg, name):
    h = np.asarray(heading_deg, dtype=float)
    if not np.all(np.isfinite(h)):
        bad = np.flatnonzero(~np.isfinite(np.atleast_1d(h)))[0]
        raise ValueError(f"{name} must be finite, got {np.atleast_1d(h)[bad]!r} at index {bad}")
    return h


@dataclass(frozen=True)
class Trajectory:
    """An integrated path.

    Attributes
    ----------
    xy : (T, 2) float
        Position after each frame, in step units.
    heading_deg : (T,) float
        Heading used at each frame.
    step_frames : (K,) int
        0-based frame of each unit step (a k-pose jump gives k entries).
    step_xy : (K, 2) float
        Position after each step.
    step_poses : (K,) int
        Pose (1-based) reached by each step; P1 and P5 are foot strikes.
    step_direction : (K,) int
        +1 for a forward step, −1 for a backward one (off-graph jitter).
    """

    xy: np.ndarray
    heading_deg: np.ndarray
    step_frames: np.ndarray
    step_xy: np.ndarray
    step_poses: np.ndarray
    step_direction: np.ndarray

    @property
    def n_steps(self) -> int:
        return int(self.step_frames.shape[0])

    def foot_strikes(self, n_poses: int = 8) -> np.ndarray:
        """Indices into the steps where a foot strikes (P1 left, P(n/2+1) right; DESIGN.md)."""
        return np.flatnonzero(np.isin(self.step_poses, (1, n_poses // 2 + 1))
                              & (self.step_direction > 0))


def integrate(poses, heading_deg, step: float = 1.0, start=(0.0, 0.0),
              n_poses: int = 8, hold=None) -> Trajectory:
    """Algorithm 2 on per-frame poses and headings.

    Parameters
    ----------
    poses : (T,) int, 1-based poses.
    heading_deg : (T,) float, heading at each frame (degrees, counter-clockwise
        from +x).  Frame t's steps are taken along ``heading_deg[t]``.
    step : float, step length (> 0).
    start : (2,) position before the first frame.
    n_poses : int, poses per gait cycle.
    hold : (T,) bool or None — frames where no step is taken whatever the
        pose does (a person standing, a long gap with nothing seen): the
        position holds; the first frame after a held stretch steps as the
        pose changes from the last held frame.

    Returns
    -------
    Trajectory
    """
    p = np.asarray(poses)
    if p.ndim != 1:
        raise ValueError(f"poses must be 1-D (T,), got shape {p.shape}")
    if p.size and (not np.issubdtype(p.dtype, np.integer)):
        if not np.all(np.isfinite(p)) or np.any(p != np.round(p)):
            raise ValueError(f"poses must be integers 1…{n_poses}")
        p = p.astype(np.int64)
    if p.size and (p.min() < 1 or p.max() > n_poses):
        bad = p[(p < 1) | (p > n_poses)][0]
        raise ValueError(f"poses must be in 1…{n_poses}, got {int(bad)}")
    h = _check_heading(heading_deg, "heading_deg")
    if h.shape != p.shape:
        raise ValueError(f"poses and heading_deg must have the same length, got "
                         f"{p.shape[0]} and {h.shape[0] if h.ndim else 'a scalar'}")
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step must be a positive number, got {step!r}")
    T = p.shape[0]
    # signed circular advance in (−n/2, n/2]
    adv = np.zeros(T, dtype=np.int64)
    if T > 1:
        d = (p[1:] - p[:-1]) % n_poses
        adv[1:] = np.where(d > n_poses // 2, d - n_poses, d)
    if hold is not None:
        hold = np.asarray(hold, bool)
        if hold.shape != p.shape:
            raise ValueError(f"hold must have {T} entries, got shape {hold.shape}")
        adv[hold] = 0
    rad = np.deg2rad(h)
    direction = np.stack([np.cos(rad), np.sin(rad)], axis=1)
    xy = np.asarray(start, float) + np.cumsum(step * adv[:, None] * direction, axis=0)
    # step events: one per unit step, intermediate positions for jumps
    n = np.abs(adv)
    frames = np.repeat(np.arange(T), n)
    if frames.size:
        sign = np.repeat(np.sign(adv), n)
        k_within = np.arange(frames.size) - np.repeat(np.cumsum(n) - n, n) + 1  # 1…|adv|
        before = np.vstack([np.asarray(start, float)[None], xy[:-1]])[frames]
        step_xy = before + (step * sign * k_within)[:, None] * direction[frames]
        step_poses = (p[frames] - 1 - (n[frames] - k_within) * sign) % n_poses + 1
    else:
        sign = np.zeros(0, np.int64)
        step_xy = np.zeros((0, 2))
        step_poses = np.zeros(0, np.int64)
    return Trajectory(xy=xy, heading_deg=h.copy(), step_frames=frames,
                      step_xy=step_xy, step_poses=step_poses.astype(np.int64),
                      step_direction=sign.astype(np.int64))


def integrate_states(states, step: float = 1.0, state_space: StateSpace = DEFAULT_STATE_SPACE,
                     start=(0.0, 0.0), heading_deg=None, hold=None) -> Trajectory:
    """Algorithm 2 on a state path (T,): heading from each frame's view,
    or from ``heading_deg`` (T,) when a decoder supplies a continuous one;
    no step on ``hold`` frames (see :func:`integrate`)."""
    s = np.asarray(state_space.check_state(states, "states"))
    if s.ndim != 1:
        raise ValueError(f"states must be 1-D (T,), got shape {s.shape}")
    if heading_deg is None:
        heading_deg = view_heading_deg(state_space.view(s), state_space.n_views)
    return integrate(state_space.pose(s), heading_deg, step=step, start=start,
                     n_poses=state_space.n_poses, hold=hold)


# ----------------------------------------------------------- skeletons
def place_skeleton(skeleton, xy, heading_deg, scale: float = 1.0) -> np.ndarray:
    """Put a skeleton that walks along +x at ground position ``xy`` facing
    ``heading_deg``.

    ``skeleton`` (J, 3) (x forward, y left, z up; its ground centre at the
    origin) → (J, 3) in the path's frame, scaled by ``scale``.
    """
    sk = np.asarray(skeleton, dtype=float)
    if sk.ndim != 2 or sk.shape[1] != 3:
        raise ValueError(f"skeleton must be (n_joints, 3), got shape {sk.shape}")
    a = np.deg2rad(float(heading_deg))
    R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    out = scale * sk @ R.T
    out[:, :2] += np.asarray(xy, float)
    return out


# ----------------------------------------------------------- alignment
@dataclass(frozen=True)
class Similarity:
    """x ↦ scale · R x + t in the plane (R a proper rotation)."""

    scale: float
    rotation_deg: float
    translation: np.ndarray

    @property
    def R(self) -> np.ndarray:
        a = np.deg2rad(self.rotation_deg)
        return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])

    def apply(self, xy) -> np.ndarray:
        return self.scale * np.asarray(xy, float) @ self.R.T + self.translation


def align_similarity(source, target) -> Similarity:
    """Least-squares similarity (rotation, uniform scale, translation) that
    maps ``source`` (N, 2) onto ``target`` (N, 2) (Umeyama 1991, no reflection).

    A degenerate source (all points equal) gets scale 0 (maps to the
    target's centroid).
    """
    X = np.asarray(source, dtype=float)
    Y = np.asarray(target, dtype=float)
    if X.ndim != 2 or X.shape[1] != 2 or Y.shape != X.shape:
        raise ValueError(f"source and target must both be (N, 2) with the same N, got "
                         f"{X.shape} and {Y.shape}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise ValueError("source and target must be finite")
    mx, my = X.mean(0), Y.mean(0)
    Xc, Yc = X - mx, Y - my
    var_x = (Xc ** 2).sum() / len(X)
    if var_x <= 1e-15:
        return Similarity(0.0, 0.0, my)
    cov = Yc.T @ Xc / len(X)
    U, D, Vt = np.linalg.svd(cov)
    sign = np.sign(np.linalg.det(U) * np.linalg.det(Vt)) or 1.0
    Sfix = np.diag([1.0, sign])
    R = U @ Sfix @ Vt
    scale = float(np.trace(np.diag(D) @ Sfix) / var_x)
    t = my - scale * R @ mx
    return Similarity(scale, float(np.rad2deg(np.arctan2(R[1, 0], R[0, 0]))), t)
