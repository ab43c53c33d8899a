"""Figure: ground-truth path vs DCS vs the best soft decoder, with foot strikes.

Columns: the circle (s2), the figure 8 (s3) and the straight walk (s1),
first seed.  Rows: the truth (foot strikes where the true pose enters P1 or
P5), DCS and the best soft decoder (Algorithm 2's path, similarity-aligned
onto the truth in metres; foot strikes at the P1 / P5 steps).  As in the
paper and :mod:`hmmgait.report.decode_figure`: blue squares = left foot
strike (P1), red circles = right (P5).

``python -m paper_repro.fig_trajectories [--from results/repro.json] [--out PNG]``
"""
from __future__ import annotations

import sys

import numpy as np

from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

from paper_repro.figures import TITLES, aligned, decoded_from_args, figure_args, plt, save

ORDER = ("s2", "s3", "s1")


def _strikes(ax, xy, poses, n_poses=8):
    left, right = poses == 1, poses == n_poses // 2 + 1
    ax.scatter(xy[right, 0], xy[right, 1], s=14, color="tab:red", marker="o", zorder=3,
               label=f"right foot strike (P{n_poses // 2 + 1})")
    ax.scatter(xy[left, 0], xy[left, 1], s=14, color="tab:blue", marker="s", zorder=3,
               label="left foot strike (P1)")


def draw(decoded, path):
    p = plt()
    cols = [s for s in ORDER if s in decoded]
    fig, axes = p.subplots(3, len(cols), figsize=(4.6 * len(cols), 12), squeeze=False)
    for j, s in enumerate(cols):
        d = decoded[s]["decoded"][0]
        best = decoded[s]["names"][-1]
        true_xy = d.true_xy
        tp = SS.pose(d.true_states)
        enter = np.r_[True, tp[1:] != tp[:-1]]             # frames where a pose begins
        ax = axes[0, j]
        ax.plot(true_xy[:, 0], true_xy[:, 1], color="0.3", lw=1.2, label="truth")
        _strikes(ax, true_xy[enter], tp[enter])
        ax.set_title(f"{TITLES[s]}\nground truth (seed {d.seed})")
        for i, name in enumerate(("dcs", best), start=1):
            ax = axes[i, j]
            traj = d.trajectories[name]
            xy, sxy, _, _ = aligned(traj, true_xy)
            ax.plot(true_xy[:, 0], true_xy[:, 1], color="0.8", lw=3, label="truth")
            ax.plot(xy[:, 0], xy[:, 1], color="k", lw=1.0, label=f"{name} (aligned)")
            k = traj.foot_strikes()
            if len(k):
                _strikes(ax, sxy[k], np.asarray(traj.step_poses)[k])
            rec = next(r for r in d.records if r["decoder"] == name)
            te = rec.get("trajectory_error")
            ax.set_title(f"{name}: e_pose_te {rec['e_pose_te']:.1f} %, e_view_te "
                         f"{rec['e_view_te']:.1f} %" + ("" if te is None else f"\npath RMS/length {te:.3f}"))
        for ax in axes[:, j]:
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[1, 0].legend(fontsize=7, loc="best")
    fig.suptitle("Paths: truth vs DCS vs best soft decoder (blue = left foot strike P1, red = right P5)")
    fig.tight_layout()
    return save(fig, path)


def main(argv=None) -> int:
    args = figure_args(__doc__, "trajectories.png").parse_args(argv)
    print(draw(decoded_from_args(args), args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
