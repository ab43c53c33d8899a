"""Figure: 3-D skeletons along the estimated path, the authors' drawing style.

For s1, s2 and s3 (first seed): the best soft decoder's path (Algorithm 2,
similarity-aligned onto the truth in metres, the truth in grey), with a
small stick figure of the estimated pose standing at every few steps,
facing the estimated heading (:func:`hmmgait.path.trajectory.place_skeleton`
on :func:`hmmgait.report.decode_figure.pose_skeletons`, drawn at true size:
left limbs blue, right red), and the foot strikes (blue P1, red P5) on
the ground.

``python -m paper_repro.fig_skeletons [--from results/repro.json] [--out PNG]``
"""
from __future__ import annotations

import sys

import numpy as np

from paper_repro.figures import TITLES, aligned, decoded_from_args, figure_args, plt, save

ORDER = ("s1", "s2", "s3")
N_FIGURES = 18          # stick figures per path


def draw(decoded, path):
    from hmmgait.path.trajectory import place_skeleton
    from hmmgait.report.decode_figure import _draw_skeleton, pose_skeletons

    p = plt()
    cols = [s for s in ORDER if s in decoded]
    fig = p.figure(figsize=(6 * len(cols), 5.5))
    sks = pose_skeletons(8)
    for j, s in enumerate(cols):
        d = decoded[s]["decoded"][0]
        name = decoded[s]["names"][-1]
        traj = d.trajectories[name]
        xy, sxy, rot, _ = aligned(traj, d.true_xy)
        ax = fig.add_subplot(1, len(cols), j + 1, projection="3d")
        ax.plot(d.true_xy[:, 0], d.true_xy[:, 1], 0, color="0.75", lw=2.5, label="truth")
        ax.plot(xy[:, 0], xy[:, 1], 0, color="k", lw=1.0, label=f"{name} path")
        poses = np.asarray(traj.step_poses)
        k = traj.foot_strikes()
        left, right = k[poses[k] == 1], k[poses[k] != 1]
        ax.scatter(sxy[right, 0], sxy[right, 1], 0, color="tab:red", s=8, label="right strike (P5)")
        ax.scatter(sxy[left, 0], sxy[left, 1], 0, color="tab:blue", s=8, marker="s",
                   label="left strike (P1)")
        if len(sxy):
            idx = np.unique(np.linspace(0, len(sxy) - 1, min(N_FIGURES, len(sxy))).astype(int))
            for i in idx:
                f = int(traj.step_frames[i])
                sk = place_skeleton(sks[poses[i] - 1], sxy[i],
                                    float(traj.heading_deg[f]) + rot, scale=1.0)
                _draw_skeleton(ax, sk, lw=0.8, three_d=True)
        pts = np.vstack([d.true_xy, xy])
        lo, hi = pts.min(0) - 1, pts.max(0) + 1
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(0, 2.0)
        ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], 2.0))
        ax.view_init(elev=35, azim=-70)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zticks([0, 2])
        ax.locator_params(axis="x", nbins=6)
        ax.locator_params(axis="y", nbins=4)
        ax.set_title(f"{TITLES[s]} — {name}")
        if j == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("Estimated poses along the estimated path (true-size skeletons, seed "
                 f"{decoded[cols[0]]['decoded'][0].seed})")
    fig.tight_layout()
    return save(fig, path)


def main(argv=None) -> int:
    args = figure_args(__doc__, "skeletons.png").parse_args(argv)
    print(draw(decoded_from_args(args), args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
