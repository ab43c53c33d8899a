"""Trajectory integration (the paper's Algorithm 2), shared by every decoder.

On every pose advance the walker takes one fixed step of length ``step``
along the current heading; a view change turns the heading first (to the
new view's bin centre, i.e. ±45° per view); the same pose → no motion.  A
jump of k poses forward is k steps.  The path is a polygonal approximation,
in units of ``step`` (metres when a camera model gives the walker's ground
positions, :func:`integrate_on_ground`).

A view is a line-of-sight heading ψ (DESIGN.md, Conventions); the path is
drawn in the camera's ground frame, so every frame's step goes along
ψ + β, β the walker's bearing from its image position
(:mod:`hmmgait.path.camera`).  Without bearings (β = 0) the path is the
line-of-sight one of old, right only for a walker on the optical axis.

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

from dataclasses import dataclass, replace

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
    bearing_deg : (T,) float or None
        Bearing β added to ``heading_deg`` to draw each frame's step (None: 0).
    unit : "step" or "m" — the unit of ``xy`` and ``step_xy``.
    """

    xy: np.ndarray
    heading_deg: np.ndarray
    step_frames: np.ndarray
    step_xy: np.ndarray
    step_poses: np.ndarray
    step_direction: np.ndarray
    bearing_deg: np.ndarray | None = None
    unit: str = "step"

    @property
    def ground_heading_deg(self) -> np.ndarray:
        """(T,) heading in the path's ground frame, ψ + β (degrees)."""
        return self.heading_deg if self.bearing_deg is None else self.heading_deg + self.bearing_deg

    @property
    def n_steps(self) -> int:
        return int(self.step_frames.shape[0])

    def foot_strikes(self, n_poses: int = 8) -> np.ndarray:
        """Indices into the steps where a foot strikes (P1 left, P(n/2+1) right; DESIGN.md)."""
        return np.flatnonzero(np.isin(self.step_poses, (1, n_poses // 2 + 1))
                              & (self.step_direction > 0))


def integrate(poses, heading_deg, step: float = 1.0, start=(0.0, 0.0),
              n_poses: int = 8, hold=None, bearing_deg=None) -> Trajectory:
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
    bearing_deg : (T,) float or None — the walker's bearing β at each frame
        (degrees, :mod:`hmmgait.path.camera`): frame t steps along
        ``heading_deg[t] + bearing_deg[t]`` (the camera's ground frame).
        None: 0 (the line-of-sight frame).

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
    b = None
    if bearing_deg is not None:
        b = _check_heading(bearing_deg, "bearing_deg")
        if b.shape != p.shape:
            raise ValueError(f"bearing_deg must have {T} entries, got shape {b.shape}")
    rad = np.deg2rad(h if b is None else h + b)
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
                      step_direction=sign.astype(np.int64),
                      bearing_deg=None if b is None else b.copy())


def integrate_states(states, step: float = 1.0, state_space: StateSpace = DEFAULT_STATE_SPACE,
                     start=(0.0, 0.0), heading_deg=None, hold=None,
                     bearing_deg=None) -> Trajectory:
    """Algorithm 2 on a state path (T,): heading from each frame's view,
    or from ``heading_deg`` (T,) when a decoder supplies a continuous one;
    no step on ``hold`` frames, steps turned by ``bearing_deg`` (see
    :func:`integrate`)."""
    s = np.asarray(state_space.check_state(states, "states"))
    if s.ndim != 1:
        raise ValueError(f"states must be 1-D (T,), got shape {s.shape}")
    if heading_deg is None:
        heading_deg = view_heading_deg(state_space.view(s), state_space.n_views)
    return integrate(state_space.pose(s), heading_deg, step=step, start=start,
                     n_poses=state_space.n_poses, hold=hold, bearing_deg=bearing_deg)


def smoothed_path_length(xy, window: int) -> float:
    """Length (xy's units) of an (N, 2) path of noisy positions after a moving
    average over ``window`` points (NaN rows dropped): a foot point jitters
    with the legs by about half a stride, which an unsmoothed length counts
    as distance walked."""
    p = np.asarray(xy, float)
    p = p[np.all(np.isfinite(p), axis=1)]
    w = max(1, min(int(window), p.shape[0]))
    if p.shape[0] < 2:
        return 0.0
    k = np.ones(w) / w
    sm = np.stack([np.convolve(p[:, i], k, mode="valid") for i in range(2)], axis=1)
    return float(np.linalg.norm(np.diff(sm, axis=0), axis=1).sum())


def integrate_on_ground(states, ground, state_space: StateSpace = DEFAULT_STATE_SPACE,
                        heading_deg=None, hold=None, step: float = 1.0,
                        window: int = 30) -> Trajectory:
    """Algorithm 2 in the camera's ground frame (``ground`` a
    :class:`hmmgait.path.camera.GroundTrack`): steps along ψ + β; where the
    camera is metric the path is in metres — it starts at the first ground
    position and its step length is the ground distance the foot point
    covered (moving average over ``window`` frames, about a gait cycle)
    divided by the net number of steps (``step`` when there are none).
    ``ground`` None: :func:`integrate_states` with ``step``."""
    if ground is None:
        return integrate_states(states, step=step, state_space=state_space,
                                heading_deg=heading_deg, hold=hold)
    traj = integrate_states(states, step=1.0, state_space=state_space, heading_deg=heading_deg,
                            hold=hold, bearing_deg=ground.bearing_deg)
    if ground.unit != "m":
        if step == 1.0:
            return traj
        return integrate_states(states, step=step, state_space=state_space,
                                heading_deg=heading_deg, hold=hold,
                                bearing_deg=ground.bearing_deg)
    g = np.asarray(ground.ground_xy, float)
    if g.shape != traj.xy.shape:
        raise ValueError(f"ground positions must be {traj.xy.shape}, got {g.shape}")
    walked = g if hold is None else g[~np.asarray(hold, bool)]
    net = int(traj.step_direction.sum())
    step_m = smoothed_path_length(walked, window) / net if net > 0 else 0.0
    step_m = step_m if step_m > 0 else float(step)
    first = g[np.flatnonzero(np.all(np.isfinite(g), axis=1))[0]]
    out = integrate_states(states, step=step_m, state_space=state_space,
                           heading_deg=heading_deg, hold=hold, start=first,
                           bearing_deg=ground.bearing_deg)
    return replace(out, unit="m")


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
