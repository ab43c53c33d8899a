"""Per-frame ground truth (DESIGN.md, "Conventions").

* pose P = (round(8φ) mod 8) + 1 from the gait phase φ;
* heading ψ: the walking direction in camera-aligned ground axes
  (y = ground direction from the camera to the walker, x = y turned 90°
  clockwise seen from above = the image's right), counter-clockwise from +x;
* view V = (round(ψ / 45°) + 4) mod 8 + 1;
* state s = 8 (V − 1) + (P − 1), label = s + 1.
"""
from __future__ import annotations

import numpy as np

from hmmgait.graph.heading import heading_to_view as view_from_heading  # noqa: F401 (one conversion)
from hmmgait.graph.heading import pose_bin
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace


def pose_from_phase(phase, n_poses: int = 8) -> np.ndarray:
    """1-based pose of gait phase(s) (cycles; only the fractional part matters)."""
    phi = np.mod(np.asarray(phase, float), 1.0)
    return pose_bin(phi, n_poses) + 1


def relative_heading_deg(heading_world, walker_xy, camera_xy) -> np.ndarray:
    """ψ (degrees in (−180, 180]) of world headings (radians) seen from the camera."""
    ell = np.asarray(walker_xy, float) - np.asarray(camera_xy, float)
    los = np.arctan2(ell[..., 1], ell[..., 0])
    # camera-aligned axes: y along ℓ, x = ℓ turned −90°, so ψ = θ − (los − 90°)
    psi = np.rad2deg(np.asarray(heading_world, float) - los) + 90.0
    psi = np.mod(psi + 180.0, 360.0) - 180.0
    return np.where(psi == -180.0, 180.0, psi)


def labels_table(phase, heading_world, walker_xy, camera_xy,
                 state_space: StateSpace = DEFAULT_STATE_SPACE) -> dict:
    """The labels.csv columns (each (T,)) from phase, world heading and positions.

    ``walker_xy`` and ``camera_xy`` are (T, 2) ground positions (m);
    ``heading_world`` radians CCW from world +x.
    """
    phase = np.asarray(phase, float)
    T = phase.shape[0]
    psi = relative_heading_deg(heading_world, walker_xy, camera_xy)
    pose = pose_from_phase(phase, state_space.n_poses)
    view = view_from_heading(psi, state_space.n_views)
    state = state_space.index(pose, view)
    xy = np.asarray(walker_xy, float)
    return {"frame": np.arange(1, T + 1), "pose": pose, "view": view,
            "state": np.asarray(state), "label": np.asarray(state) + 1,
            "x": xy[:, 0], "y": xy[:, 1], "heading_deg": psi,
            "phase": np.mod(phase, 1.0)}


def graph_violation_rate(states, state_space: StateSpace = DEFAULT_STATE_SPACE) -> float:
    """Fraction of frame-to-frame transitions that are not edges of the paper's graph."""
    s = np.asarray(states)
    if s.size < 2:
        return 0.0
    return float(len(state_space.path_violations(s)) / (s.size - 1))


def transition_summary(states, state_space: StateSpace = DEFAULT_STATE_SPACE) -> dict:
    """Counts behind :func:`graph_violation_rate`: transitions, pose/view changes, violations.

    ``view_without_pose`` counts view changes on frames where the pose stays
    (the commonest violation: the graph lets views change only with a pose
    step); ``pose_jumps`` counts pose changes other than +1.
    """
    s = np.asarray(states)
    if s.size < 2:
        return {"transitions": 0, "pose_changes": 0, "view_changes": 0, "violations": 0,
                "view_without_pose": 0, "pose_jumps": 0, "graph_violation_rate": 0.0}
    p, v = state_space.pose(s), state_space.view(s)
    dp = (p[1:] - p[:-1]) % state_space.n_poses
    dv = v[1:] != v[:-1]
    return {"transitions": int(s.size - 1), "pose_changes": int(np.count_nonzero(dp)),
            "view_changes": int(np.count_nonzero(dv)),
            "violations": int(len(state_space.path_violations(s))),
            "view_without_pose": int(np.count_nonzero(dv & (dp == 0))),
            "pose_jumps": int(np.count_nonzero(dp > 1)),
            "graph_violation_rate": graph_violation_rate(s, state_space)}
