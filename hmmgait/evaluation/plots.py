"""Figures for decoder comparisons (matplotlib, Agg backend, PNG out)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hmmgait.util.atomic import atomic_path
from hmmgait.graph.states import DEFAULT_STATE_SPACE


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_comparison(path, true_states, true_xy, decodings: dict, trajectories: dict,
                    title: str = "", state_space=DEFAULT_STATE_SPACE):
    """Pose and view over time for each decoder against the truth, and the
    paths aligned (similarity) onto the true path."""
    from hmmgait.path.trajectory import align_similarity
    plt = _plt()
    names = list(decodings)
    fig = plt.figure(figsize=(14, 2.2 + 1.3 * len(names)))
    gs = fig.add_gridspec(len(names) + 1, 2, width_ratios=[2.2, 1])
    t = np.arange(len(true_states)) + 1
    tp, tv = state_space.pose(true_states), state_space.view(true_states)
    ax0 = fig.add_subplot(gs[0, 0])
    ax0.step(t, tp, where="post", color="k", lw=0.8, label="pose")
    ax0.step(t, tv + 9, where="post", color="tab:blue", lw=0.8, label="view (+9)")
    ax0.set_ylabel("truth")
    ax0.set_yticks([1, 8, 10, 17])
    ax0.set_yticklabels(["P1", "P8", "V1", "V8"])
    ax0.set_title(title)
    for i, name in enumerate(names, start=1):
        d = decodings[name]
        ax = fig.add_subplot(gs[i, 0], sharex=ax0)
        ax.step(t, tp, where="post", color="0.75", lw=2)
        ax.step(t, tv + 9, where="post", color="0.75", lw=2)
        ax.step(t, d.poses, where="post", color="k", lw=0.8)
        ax.step(t, d.views + 9, where="post", color="tab:blue", lw=0.8)
        miss = np.flatnonzero(d.missing)
        if miss.size:
            ax.plot(t[miss], np.full(miss.size, 0.5), "|", color="tab:red", ms=4)
        ax.set_ylabel(name, rotation=0, ha="right", va="center")
        ax.set_yticks([1, 8, 10, 17])
        ax.set_yticklabels(["P1", "P8", "V1", "V8"])
    ax.set_xlabel("frame")
    axp = fig.add_subplot(gs[:, 1])
    true_xy = np.asarray(true_xy, float)
    axp.plot(true_xy[:, 0], true_xy[:, 1], color="0.6", lw=4, label="truth")
    for name in names:
        xy = trajectories[name].xy
        aligned = align_similarity(xy, true_xy).apply(xy)
        axp.plot(aligned[:, 0], aligned[:, 1], lw=1, label=name)
    axp.set_aspect("equal")
    axp.set_title("paths (similarity-aligned)")
    axp.legend(fontsize=7, loc="best")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
    return path


def plot_confusions(path, pose_conf, view_conf, title=""):
    """Pose and view confusion matrices (rows = truth), row-normalised."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, conf, what in ((axes[0], pose_conf, "P"), (axes[1], view_conf, "V")):
        conf = np.asarray(conf, float)
        norm = conf / np.maximum(conf.sum(1, keepdims=True), 1)
        ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
        n = conf.shape[0]
        ax.set_xticks(range(n))
        ax.set_yticks(range(n))
        ax.set_xticklabels([f"{what}{i + 1}" for i in range(n)], fontsize=7)
        ax.set_yticklabels([f"{what}{i + 1}" for i in range(n)], fontsize=7)
        for i in range(n):
            for j in range(n):
                if conf[i, j]:
                    ax.text(j, i, int(conf[i, j]), ha="center", va="center", fontsize=6,
                            color="white" if norm[i, j] > 0.5 else "black")
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
    fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
    return path
