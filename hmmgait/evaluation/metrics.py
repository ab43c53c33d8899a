"""The paper's error figures, confusion matrices and trajectory error.

* e_pose, e_viewpoint — percentage of frames whose pose (view) is wrong;
* "no TE" variants — a *transitional error* (a prediction exactly one pose,
  or one view, away from the truth, circularly: P8 vs P1 is one apart)
  counts as correct;
* confusions with rows = truth, columns = prediction (counts);
* trajectory error — the estimated path aligned to the true one by the best
  similarity transform (the paper's paths are unitless), RMS distance over
  the true path length, plus the mean absolute heading error.

Frames with no observation (``missing``) are never silently dropped: the
headline figures are over the observed frames and the same figures over the
missing frames are reported beside them (``missing_*``), with both counts.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.path.trajectory import align_similarity, wrap_deg


def _pair(true, pred, names=("true_states", "pred_states"), state_space=DEFAULT_STATE_SPACE):
    t = np.asarray(state_space.check_state(true, names[0]))
    p = np.asarray(state_space.check_state(pred, names[1]))
    if t.ndim != 1 or p.ndim != 1:
        raise ValueError(f"{names[0]} and {names[1]} must be 1-D, got shapes {t.shape} and {p.shape}")
    if t.shape != p.shape:
        raise ValueError(f"{names[0]} and {names[1]} must have the same length, got "
                         f"{t.shape[0]} and {p.shape[0]}")
    return t, p


def _missing(missing, n: int) -> np.ndarray:
    if missing is None:
        return np.zeros(n, dtype=bool)
    m = np.asarray(missing, dtype=bool)
    if m.shape != (n,):
        raise ValueError(f"missing must have one entry per frame ({n}), got shape {m.shape}")
    return m


def _percent(wrong: np.ndarray) -> float | None:
    return float(100.0 * wrong.mean()) if wrong.size else None


def _four(tp, pp, tv, pv, ss: StateSpace) -> dict:
    dp = ss.pose_distance(tp, pp) if tp.size else np.zeros(0, int)
    dv = ss.view_distance(tv, pv) if tv.size else np.zeros(0, int)
    return {"e_pose_te": _percent(dp > 0), "e_pose_no_te": _percent(dp > 1),
            "e_view_te": _percent(dv > 0), "e_view_no_te": _percent(dv > 1)}


def error_rates(true_states, pred_states, missing=None,
                state_space: StateSpace = DEFAULT_STATE_SPACE) -> dict:
    """The paper's four error percentages.

    Parameters
    ----------
    true_states, pred_states : (T,) 0-based states.
    missing : (T,) bool or None — frames without an observation.

    Returns
    -------
    dict with ``frames``, ``missing`` (counts), ``e_pose_te``,
    ``e_pose_no_te``, ``e_view_te``, ``e_view_no_te`` over the observed
    frames, and ``missing_e_*`` the same over the missing frames (None where
    there are no such frames).  "te" = transitional errors counted as
    errors (the strict figure); "no_te" = forgiven.
    """
    t, p = _pair(true_states, pred_states, state_space=state_space)
    m = _missing(missing, t.shape[0])
    ss = state_space
    obs, mis = ~m, m
    out = {"frames": int(t.shape[0]), "missing": int(m.sum())}
    tp, pp, tv, pv = ss.pose(t), ss.pose(p), ss.view(t), ss.view(p)
    out.update(_four(tp[obs], pp[obs], tv[obs], pv[obs], ss))
    out.update({f"missing_{k}": v for k, v in _four(tp[mis], pp[mis], tv[mis], pv[mis], ss).items()})
    return out


def confusion(true, pred, n: int, offset: int = 0) -> np.ndarray:
    """(n, n) int counts, rows = truth, columns = prediction.

    ``offset`` is subtracted from the labels (1 for 1-based poses/views).
    """
    t = np.asarray(true, dtype=np.int64) - offset
    p = np.asarray(pred, dtype=np.int64) - offset
    if t.shape != p.shape:
        raise ValueError(f"true and pred must have the same length, got {t.shape} and {p.shape}")
    for name, a in (("true", t), ("pred", p)):
        if a.size and (a.min() < 0 or a.max() >= n):
            raise ValueError(f"{name} labels must be in {offset}…{n - 1 + offset}")
    out = np.zeros((n, n), dtype=np.int64)
    np.add.at(out, (t, p), 1)
    return out


def pose_confusion(true_states, pred_states, state_space=DEFAULT_STATE_SPACE, missing=None):
    """(n_poses, n_poses) confusion over observed frames (rows = true pose)."""
    t, p = _pair(true_states, pred_states, state_space=state_space)
    keep = ~_missing(missing, t.shape[0])
    return confusion(state_space.pose(t[keep]), state_space.pose(p[keep]), state_space.n_poses, 1)


def view_confusion(true_states, pred_states, state_space=DEFAULT_STATE_SPACE, missing=None):
    """(n_views, n_views) confusion over observed frames (rows = true view)."""
    t, p = _pair(true_states, pred_states, state_space=state_space)
    keep = ~_missing(missing, t.shape[0])
    return confusion(state_space.view(t[keep]), state_space.view(p[keep]), state_space.n_views, 1)


def state_confusion(true_states, pred_states, state_space=DEFAULT_STATE_SPACE, missing=None):
    """(n_states, n_states) confusion over observed frames (rows = true state)."""
    t, p = _pair(true_states, pred_states, state_space=state_space)
    keep = ~_missing(missing, t.shape[0])
    return confusion(t[keep], p[keep], state_space.n_states)


def per_class_error(conf: np.ndarray) -> np.ndarray:
    """Error percentage per true class from a confusion matrix (NaN where a
    class never occurs)."""
    conf = np.asarray(conf, dtype=float)
    total = conf.sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, 100.0 * (1.0 - np.diag(conf) / total), np.nan)


def per_pose_error(true_states, pred_states, state_space=DEFAULT_STATE_SPACE, missing=None):
    """(n_poses,) error % per true pose (index 0 = P1)."""
    return per_class_error(pose_confusion(true_states, pred_states, state_space, missing))


def per_view_error(true_states, pred_states, state_space=DEFAULT_STATE_SPACE, missing=None):
    """(n_views,) error % per true view (index 0 = V1)."""
    return per_class_error(view_confusion(true_states, pred_states, state_space, missing))


def errors_by_true_view(true_states, pred_states, missing=None,
                        state_space: StateSpace = DEFAULT_STATE_SPACE) -> dict:
    """The four error figures over the observed frames of each true view.

    Returns ``{"V1": {"frames": n, "e_pose_te": …, "e_pose_no_te": …,
    "e_view_te": …, "e_view_no_te": …}, …}`` for the views that occur
    (figures are None for a view whose frames are all missing).
    """
    t, p = _pair(true_states, pred_states, state_space=state_space)
    m = _missing(missing, t.shape[0])
    tv = state_space.view(t)
    out = {}
    for v in range(1, state_space.n_views + 1):
        sel = (tv == v) & ~m
        if not np.any(tv == v):
            continue
        ts, ps = t[sel], p[sel]
        out[f"V{v}"] = {"frames": int(sel.sum()),
                        **_four(state_space.pose(ts), state_space.pose(ps),
                                state_space.view(ts), state_space.view(ps), state_space)}
    return out


def path_length(xy) -> float:
    """Total polyline length of an (N, 2) path."""
    xy = np.asarray(xy, dtype=float)
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if len(xy) > 1 else 0.0


def trajectory_error(est_xy, true_xy, est_heading_deg=None, true_heading_deg=None) -> dict:
    """Estimated vs true path after the best similarity alignment.

    Parameters
    ----------
    est_xy, true_xy : (T, 2) per-frame positions (any units: the estimate is
        scaled onto the truth).
    est_heading_deg, true_heading_deg : (T,) optional headings (degrees) in
        the two paths' own frames; the alignment's rotation is applied to
        the estimate before comparing.

    Returns
    -------
    dict: ``trajectory_error`` (RMS distance / true path length, a fraction;
    None when the true path has no length, e.g. walking in place),
    ``rms`` (true path's units), ``true_length``, ``scale``,
    ``rotation_deg``, ``heading_error_deg`` (mean absolute, or None).
    """
    E = np.asarray(est_xy, dtype=float)
    G = np.asarray(true_xy, dtype=float)
    if E.ndim != 2 or E.shape[1] != 2:
        raise ValueError(f"est_xy must be (T, 2), got shape {E.shape}")
    if G.ndim != 2 or G.shape[1] != 2:
        raise ValueError(f"true_xy must be (T, 2), got shape {G.shape}")
    if E.shape[0] != G.shape[0]:
        raise ValueError(f"est_xy and true_xy must have the same length, got {E.shape[0]} "
                         f"and {G.shape[0]}")
    sim = align_similarity(E, G)
    rms = float(np.sqrt(((sim.apply(E) - G) ** 2).sum(1).mean()))
    length = path_length(G)
    out = {"trajectory_error": rms / length if length > 0 else None, "rms": rms,
           "true_length": length, "scale": sim.scale, "rotation_deg": sim.rotation_deg,
           "heading_error_deg": None}
    if est_heading_deg is not None and true_heading_deg is not None:
        eh = np.asarray(est_heading_deg, dtype=float)
        th = np.asarray(true_heading_deg, dtype=float)
        if eh.shape != (E.shape[0],) or th.shape != (E.shape[0],):
            raise ValueError(f"headings must be (T,) with T = {E.shape[0]}, got {eh.shape} "
                             f"and {th.shape}")
        if not (np.all(np.isfinite(eh)) and np.all(np.isfinite(th))):
            raise ValueError("headings must be finite")
        out["heading_error_deg"] = float(np.abs(wrap_deg(eh + sim.rotation_deg - th)).mean())
    return out


def recovery_frames(true_states, pred_states, run: int = 15,
                    state_space: StateSpace = DEFAULT_STATE_SPACE) -> int | None:
    """Frames until a decoder is back on track: the first frame from which
    ``run`` consecutive predictions are right up to a transitional error
    (pose and view each within one of the truth).  None if it never is."""
    t = np.asarray(true_states)
    p = np.asarray(pred_states)
    ok = ((state_space.pose_distance(state_space.pose(t), state_space.pose(p)) <= 1)
          & (state_space.view_distance(state_space.view(t), state_space.view(p)) <= 1))
    if ok.size < run:
        return None
    window = np.convolve(ok.astype(int), np.ones(run, int), mode="valid")
    hits = np.flatnonzero(window == run)
    return int(hits[0]) if hits.size else None


# ------------------------------------------------ one run against ground truth
@dataclass(frozen=True)
class GroundTruth:
    """What a run is scored against (T frames).

    states : (T,) int — true 0-based states.
    xy : (T, 2) float — true positions (the trajectory's units).
    heading_deg : (T,) float — true heading relative to the line of sight.
    """

    states: np.ndarray
    xy: np.ndarray
    heading_deg: np.ndarray


def score_run(decoding, trajectory, truth: GroundTruth) -> dict:
    """Report figures of one run against ground truth (DESIGN.md report fields)."""
    ss = decoding.state_space
    true = np.asarray(truth.states, np.int64)
    rec = dict(error_rates(true, decoding.states, decoding.missing, ss))
    rec["by_view"] = errors_by_true_view(true, decoding.states, decoding.missing, ss)
    terr = trajectory_error(trajectory.xy, np.asarray(truth.xy, float))
    # both headings are relative to the line of sight: compare directly
    heading_err = float(np.abs(wrap_deg(trajectory.heading_deg
                                        - np.asarray(truth.heading_deg, float))).mean())
    rec.update({"trajectory_error": terr["trajectory_error"],
                "heading_error_deg": heading_err,
                "pose_changes": decoding.pose_changes,
                "true_pose_changes": int(np.count_nonzero(np.diff(ss.pose(true)))),
                "binary_evaluations_per_frame": float(np.mean(decoding.binary_evaluations)),
                "kernel_seconds": float(decoding.kernel_seconds),
                "recovery_frames": recovery_frames(true, decoding.states, state_space=ss)})
    return rec
