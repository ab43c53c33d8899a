"""The decode figure, in the spirit of the authors' ``drawPoseTraj``.

Four panels: the input frame (with the person's box), its silhouette, the
estimated pose skeleton of that frame, and the path (Algorithm 2) in 3-D
with the estimated pose skeletons standing along it and foot-strike
markers at P1 (left heel strike, blue) and P5 (right, red), as the paper draws them.

Skeletons are the walker's canonical poses
(:func:`hmmgait.synth.walker.canonical_pose_skeletons`, kept as data in
:mod:`hmmgait.report._skeletons` so that reports do not import the synthetic
benchmark), not the authors' ``skel3D.mat``, which names the feet the other way
round (DESIGN.md).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

#: bones between the 13 joints of DESIGN.md's order
BONES = ((0, 2), (2, 4), (1, 3), (3, 5), (4, 5), (4, 10), (5, 11), (10, 11),
         (10, 8), (8, 6), (11, 9), (9, 7))
_LEFT = {(0, 2), (2, 4), (10, 8), (8, 6)}
_RIGHT = {(1, 3), (3, 5), (11, 9), (9, 7)}


def pose_skeletons(n_poses: int = 8) -> np.ndarray:
    """(n_poses, 13, 3) skeletons walking along +x (z up); the paper's 8 poses
    (another count: pass ``skeletons=`` to :func:`plot_decode`, e.g.
    ``canonical_pose_skeletons(n)``)."""
    from hmmgait.report._skeletons import POSE_SKELETONS_8

    if int(n_poses) != 8:
        raise ValueError(f"the built-in skeletons are the paper's 8 poses, got n_poses = "
                         f"{n_poses}: pass skeletons=(n_poses, 13, 3)")
    return np.asarray(POSE_SKELETONS_8, dtype=float)


def _draw_skeleton(ax, sk, color="k", lw=1.5, three_d=False, proj=None):
    for bone in BONES:
        c = "tab:red" if bone in _RIGHT else ("tab:blue" if bone in _LEFT else color)
        a, b = sk[bone[0]], sk[bone[1]]
        if three_d:
            ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color=c, lw=lw)
        else:
            pa, pb = proj(a), proj(b)
            ax.plot([pa[0], pb[0]], [pa[1], pb[1]], color=c, lw=lw)
    head, neck = sk[12], sk[10:12].mean(axis=0)
    if three_d:
        ax.plot([neck[0], head[0]], [neck[1], head[1]], [neck[2], head[2]], color=color, lw=lw)
        ax.scatter([head[0]], [head[1]], [head[2]], color=color, s=12)
    else:
        ph, pn = proj(head), proj(neck)
        ax.plot([pn[0], ph[0]], [pn[1], ph[1]], color=color, lw=lw)
        ax.scatter([ph[0]], [ph[1]], color=color, s=25, zorder=3)


def plot_decode(path, decoding, trajectory, frame=None, silhouette=None, bbox=None,
                frame_index: int | None = None, skeletons=None, title: str | None = None,
                max_skeletons: int = 24, window: int = 150) -> Path:
    """Write the decode figure to ``path`` (PNG).

    Parameters
    ----------
    decoding : Decoding
    trajectory : Trajectory
    frame : (H, W, 3) uint8 or None — the input frame shown (``frame_index``)
    silhouette : (160, 96) bool/uint8 or None — its silhouette
    bbox : (x, y, w, h) or None — the person's box in ``frame``
    frame_index : 0-based frame the first three panels show (default: last)
    skeletons : (8, 13, 3) or None — default :func:`pose_skeletons`
    max_skeletons : at most this many skeletons along the path
    window : frames of the pose panel (those up to ``frame_index``)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    T = decoding.n_frames
    t = T - 1 if frame_index is None else int(frame_index)
    sks = pose_skeletons(decoding.state_space.n_poses) if skeletons is None else \
        np.asarray(skeletons, float)
    poses, views = decoding.poses, decoding.views
    fig = plt.figure(figsize=(15, 8))
    gs = fig.add_gridspec(2, 4, height_ratios=[1, 1.15], width_ratios=[1.2, 1.2, 0.8, 1.0])

    ax = fig.add_subplot(gs[0, 0:2])
    if frame is not None:
        ax.imshow(frame)
        if bbox is not None:
            x, y, w, h = bbox
            ax.add_patch(plt.Rectangle((x - 0.5, y - 0.5), w, h, fill=False, ec="yellow", lw=1.5))
    else:
        ax.text(0.5, 0.5, "no frame", ha="center", va="center", transform=ax.transAxes)
    ax.set_title(f"input frame {t + 1}")
    ax.axis("off")

    ax = fig.add_subplot(gs[0, 2])
    if silhouette is not None:
        ax.imshow(np.asarray(silhouette), cmap="gray")
    else:
        ax.text(0.5, 0.5, "missing", ha="center", va="center", transform=ax.transAxes)
    ax.set_title("silhouette (160×96)")
    ax.axis("off")

    ax = fig.add_subplot(gs[0, 3])
    if sks is not None:
        # seen from the camera: the view's heading turns the walker about z
        from hmmgait.path.trajectory import place_skeleton, view_heading_deg

        sk = place_skeleton(sks[poses[t] - 1], (0.0, 0.0), view_heading_deg(views[t]))
        _draw_skeleton(ax, sk, proj=lambda p: (p[0], p[2]))
        ax.set_aspect("equal")
        ax.set_xlim(-1.2, 1.2)
        ax.set_ylim(-0.05, 2.0)
    ax.set_title(f"estimate: P{poses[t]} V{views[t]} (label {decoding.labels[t]})"
                 + (" — missing" if decoding.missing[t] else ""))
    ax.set_xticks([])
    ax.set_yticks([])

    ax3 = fig.add_subplot(gs[1, 0:3], projection="3d")
    xy = np.vstack([[0.0, 0.0], np.asarray(trajectory.xy, float)])
    ax3.plot(xy[:, 0], xy[:, 1], np.zeros(len(xy)), color="0.3", lw=1.5, label="path")
    strikes = trajectory.foot_strikes(decoding.state_space.n_poses)
    sp = np.asarray(trajectory.step_poses)
    sxy = np.asarray(trajectory.step_xy).reshape(-1, 2)
    # DESIGN.md: P1 = left heel strike, P(n/2+1) = right; the paper draws
    # red where the right foot is in front, blue where the left
    left = strikes[sp[strikes] == 1]
    right = strikes[sp[strikes] != 1]
    ax3.scatter(sxy[right, 0], sxy[right, 1], 0, color="tab:red", marker="o", s=30,
                label=f"right foot strike (P{decoding.state_space.n_poses // 2 + 1})")
    ax3.scatter(sxy[left, 0], sxy[left, 1], 0, color="tab:blue", marker="s", s=30,
                label="left foot strike (P1)")
    span = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 1.0)
    if sks is not None and len(sxy):
        from hmmgait.path.trajectory import place_skeleton

        scale = 0.12 * span / 1.75
        idx = np.unique(np.linspace(0, len(sxy) - 1, min(max_skeletons, len(sxy))).astype(int))
        for k in idx:
            f = int(trajectory.step_frames[k])
            sk = place_skeleton(sks[sp[k] - 1], sxy[k], float(trajectory.heading_deg[f]),
                                scale=scale)
            _draw_skeleton(ax3, sk, lw=1.0, three_d=True)
    lo = np.vstack([xy, sxy]).min(axis=0) - 1.0
    hi = np.vstack([xy, sxy]).max(axis=0) + 1.0
    height = 0.12 * span * 1.15
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(0, height)
    # true proportions: a path of 20 steps along x and 5 across looks like one
    ax3.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], height), zoom=1.35)
    # Algorithm 2 advances one fixed step per pose change: its unit is a step, not a metre
    if getattr(trajectory, "unit", "step") == "m":     # a known camera: ground positions
        ax3.set_xlabel("x (m, ground)")
        ax3.set_ylabel("y (m, ground)")
    else:
        ax3.set_xlabel("x (steps; +x = image right)")
        ax3.set_ylabel("y (steps; +y = away from camera)")
    ax3.set_zticks([])
    ax3.view_init(elev=28, azim=-80)
    ax3.legend(loc="upper left", fontsize=8)
    ax3.set_title("trajectory (Algorithm 2) with estimated poses")

    # view over the whole video (it changes slowly: readable at any length) and
    # pose in a window of at most `window` frames ending at the frame shown (a
    # 1 650-frame pose sawtooth is a black band); pose and view on their own axes
    frames = np.arange(1, T + 1)
    sub = gs[1, 3].subgridspec(2, 1, height_ratios=[1, 1.3], hspace=0.55)
    axv = fig.add_subplot(sub[0])
    axv.step(frames, views, where="mid", color="tab:green", lw=1)
    if decoding.missing.any():
        axv.plot(frames[decoding.missing], np.full(int(decoding.missing.sum()), 0.6), "|",
                 color="tab:orange", ms=5, label="missing")
        axv.legend(fontsize=7, loc="upper right", frameon=False)
    nv, npo = decoding.state_space.n_views, decoding.state_space.n_poses
    axv.set_ylim(0.4, nv + 0.6)
    axv.set_yticks(range(1, nv + 1))
    axv.set_yticklabels([f"V{v}" for v in range(1, nv + 1)], fontsize=7)
    axv.set_xlabel("frame", fontsize=8)
    axv.tick_params(axis="x", labelsize=7)
    axv.set_title(f"{decoding.decoder}: view, all {T} frames", fontsize=10)
    lo = max(0, t + 1 - window)
    zs = slice(lo, t + 1)
    if lo > 0:
        axv.axvspan(lo + 0.5, t + 1.5, color="0.85", zorder=0)
    axp = fig.add_subplot(sub[1])
    axp.step(frames[zs], poses[zs], where="mid", color="k", lw=1)
    miss = np.flatnonzero(decoding.missing[zs])
    if miss.size:
        axp.scatter(frames[zs][miss], poses[zs][miss], marker="x", color="tab:orange",
                    label="missing", zorder=3, s=14)
        axp.legend(fontsize=7, loc="lower right", frameon=False)
    axp.set_ylim(0.4, npo + 0.6)
    axp.set_yticks(range(1, npo + 1))
    axp.set_yticklabels([f"P{p}" for p in range(1, npo + 1)], fontsize=7)
    axp.set_xlabel("frame", fontsize=8)
    axp.tick_params(axis="x", labelsize=7)
    axp.set_title(f"pose, frames {lo + 1}–{t + 1} ({decoding.pose_changes} changes in all)",
                  fontsize=9)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    from hmmgait.util.atomic import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path
