"""Figures for decoder comparisons (matplotlib, Agg backend, PNG out).

Made to be read at a glance:

* every decoder has its own colour *and* line style (:func:`decoder_style`,
  stable across figures; names the registry does not know yet get the next
  free ones), the truth is a thick grey line labelled "truth";
* a long video is shown twice: an error strip over every frame (one row per
  decoder: right, off by one pose/view only, wrong pose, wrong view, both,
  missing) and a zoomable window of ``window`` frames with pose and view on
  separate axes (no overlapping P/V tick labels);
* paths in metres, legend outside the plot;
* confusion matrices normalised per row (the share of each true class),
  with the counts written in and a colour bar.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hmmgait.util.atomic import atomic_path
from hmmgait.graph.states import DEFAULT_STATE_SPACE

#: 20 strong colours, none grey (grey is the truth): tab10 without its grey,
#: then darker and saturated ones
_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#17becf", "#bcbd22", "#000000", "#00008b", "#8b008b", "#b8860b", "#006400",
            "#ff1493", "#4b0082", "#8b0000", "#556b2f", "#00ced1", "#ff4500")
#: 20 distinct dash patterns (one per colour)
_DASHES = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1)), (0, (1, 1)), (0, (6, 3)),
           (0, (3, 3, 1, 3)), (0, (3, 1, 1, 1, 1, 1)), (0, (8, 2)), (0, (2, 2)),
           (0, (6, 2, 2, 2)), (0, (4, 1, 1, 1, 1, 1, 1, 1)), (0, (10, 3)), (0, (1, 3)),
           (0, (12, 2, 2, 2)), (0, (2, 4)), (0, (7, 1, 1, 1, 1, 1)), (0, (4, 4)))
TRUTH_STYLE = dict(color="0.55", lw=3.0, alpha=0.6, solid_capstyle="butt")


def decoder_style(name: str, names=None) -> dict:
    """``{"color", "linestyle"}`` of decoder ``name``: its position in the
    registry's list (so c64 looks the same in every figure), then in ``names``
    for decoders the registry does not list.  Distinct for the first 20."""
    from hmmgait.decode import registry

    known = registry.available()
    extra = [n for n in (names or []) if n not in known]
    i = known.index(name) if name in known else len(known) + (extra.index(name) if name in extra
                                                              else 0)
    return {"color": _COLOURS[i % len(_COLOURS)], "linestyle": _DASHES[i % len(_DASHES)]}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


#: error strip categories: (label, colour)
ERROR_CLASSES = (("right", "#f2f2f2"), ("off by one only (TE)", "#9ecae1"),
                 ("pose wrong", "#fdae6b"), ("view wrong", "#e6550d"),
                 ("both wrong", "#7f0000"), ("missing", "#000000"))


def error_codes(true_states, states, missing, state_space=DEFAULT_STATE_SPACE) -> np.ndarray:
    """(T,) int codes of :data:`ERROR_CLASSES` per frame: 0 right, 1 off by
    exactly one pose and/or one view (a transitional error), 2 pose wrong, 3
    view wrong, 4 both wrong (beyond one step), 5 missing observation."""
    tp, tv = state_space.pose(true_states), state_space.view(true_states)
    p, v = state_space.pose(states), state_space.view(states)
    dp = np.minimum((p - tp) % state_space.n_poses, (tp - p) % state_space.n_poses)
    dv = np.minimum((v - tv) % state_space.n_views, (tv - v) % state_space.n_views)
    code = np.where((dp == 0) & (dv == 0), 0, 1)
    code = np.where((dp > 1) & (dv <= 1), 2, code)
    code = np.where((dv > 1) & (dp <= 1), 3, code)
    code = np.where((dp > 1) & (dv > 1), 4, code)
    return np.where(np.asarray(missing, bool), 5, code)


def _zoom_start(true_states, decodings, window, state_space) -> int:
    """Start of the window shown in detail: where the decoders disagree with
    the truth most (the interesting part), in whole windows."""
    T = len(true_states)
    if T <= window:
        return 0
    wrong = np.zeros(T)
    for d in decodings.values():
        wrong += error_codes(true_states, d.states, d.missing, state_space) >= 2
    csum = np.concatenate([[0], np.cumsum(wrong)])
    starts = np.arange(0, T - window + 1, max(window // 4, 1))
    return int(starts[np.argmax(csum[starts + window] - csum[starts])])


def plot_comparison(path, true_states, true_xy, decodings: dict, trajectories: dict,
                    title: str = "", state_space=DEFAULT_STATE_SPACE, window: int = 150,
                    zoom_start: int | None = None):
    """Decoders against the truth: an error strip over all frames, pose and
    view in a ``window``-frame zoom, and the paths aligned (similarity) onto
    the true one (metres).

    Parameters
    ----------
    true_states : (T,) 0-based states
    true_xy : (T, 2) true positions (m)
    decodings, trajectories : {decoder name: Decoding / Trajectory}
    window : frames in the zoom (the whole video when shorter)
    zoom_start : 0-based first frame of the zoom (default: the window where
        the decoders are wrong most)
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch, Rectangle

    from hmmgait.path.trajectory import align_similarity
    plt = _plt()
    names = list(decodings)
    n = len(names)
    true_states = np.asarray(true_states)
    T = len(true_states)
    t = np.arange(1, T + 1)
    w = min(window, T)
    z0 = _zoom_start(true_states, decodings, w, state_space) if zoom_start is None \
        else int(np.clip(zoom_start, 0, T - w))
    z = slice(z0, z0 + w)
    styles = {nm: decoder_style(nm, names) for nm in names}

    fig = plt.figure(figsize=(17, 4.2 + 0.95 * n), constrained_layout=True)
    outer = fig.add_gridspec(2, 2, width_ratios=[2.3, 1], height_ratios=[0.9 + 0.18 * n, 0.9 * n])
    # --- overview: error strip, every frame
    ax_s = fig.add_subplot(outer[0, 0])
    codes = np.stack([error_codes(true_states, decodings[nm].states, decodings[nm].missing,
                                  state_space) for nm in names])
    cmap = ListedColormap([c for _, c in ERROR_CLASSES])
    ax_s.imshow(codes, aspect="auto", interpolation="nearest", cmap=cmap,
                norm=BoundaryNorm(np.arange(len(ERROR_CLASSES) + 1) - 0.5, cmap.N),
                extent=(0.5, T + 0.5, n - 0.5, -0.5))
    ax_s.set_yticks(range(n))
    ax_s.set_yticklabels(names, fontsize=8)
    for lab, nm in zip(ax_s.get_yticklabels(), names):
        lab.set_color(styles[nm]["color"])
    ax_s.set_xlabel("frame")
    ax_s.add_patch(Rectangle((z0 + 0.5, -0.5), w, n, fill=False, ec="k", lw=1.2, ls="--"))
    ax_s.set_title("every frame: error per decoder (dashed box = the zoom below)", fontsize=10)
    ax_s.legend(handles=[Patch(facecolor=c, edgecolor="0.6", label=lab)
                         for lab, c in ERROR_CLASSES],
                loc="lower left", bbox_to_anchor=(0, 1.06), ncol=len(ERROR_CLASSES),
                fontsize=8, frameon=False)
    # --- zoom: pose and view on their own axes, one row per decoder
    zoom = outer[1, 0].subgridspec(n, 2, wspace=0.04, hspace=0.15)
    tp, tv = state_space.pose(true_states), state_space.view(true_states)
    first = None
    for i, nm in enumerate(names):
        d = decodings[nm]
        for j, (truth, est, what, k) in enumerate(((tp, d.poses, "P", state_space.n_poses),
                                                   (tv, d.views, "V", state_space.n_views))):
            ax = fig.add_subplot(zoom[i, j], sharex=first)
            first = first or ax
            ax.step(t[z], truth[z], where="mid", label="truth", **TRUTH_STYLE)
            ax.step(t[z], est[z], where="mid", lw=1.1, label=nm, **styles[nm])
            miss = np.flatnonzero(d.missing[z])
            if miss.size:
                ax.plot(t[z][miss], np.full(miss.size, 0.6), "|", color="k", ms=5,
                        label="missing")
            ax.set_ylim(0.4, k + 0.6)
            ax.set_yticks([1, k // 2 + 1, k])
            ax.set_yticklabels([f"{what}1", f"{what}{k // 2 + 1}", f"{what}{k}"], fontsize=7)
            ax.tick_params(axis="x", labelsize=7, labelbottom=i == n - 1)
            if j == 0:
                ax.set_ylabel(nm, rotation=0, ha="right", va="center", fontsize=9,
                              color=styles[nm]["color"])
            else:
                ax.yaxis.tick_right()
            if i == 0:
                ax.set_title(("pose" if j == 0 else "view") + f", frames {z0 + 1}–{z0 + w}"
                             " (grey = truth)", fontsize=10)
            if i == n - 1:
                ax.set_xlabel("frame")
    # --- paths
    axp = fig.add_subplot(outer[:, 1])
    true_xy = np.asarray(true_xy, float)
    axp.plot(true_xy[:, 0], true_xy[:, 1], color="0.55", lw=5, alpha=0.5, label="truth",
             solid_capstyle="round")
    for nm in names:
        xy = trajectories[nm].xy
        aligned = align_similarity(xy, true_xy).apply(xy)
        axp.plot(aligned[:, 0], aligned[:, 1], lw=1.3, label=nm, **styles[nm])
    axp.set_aspect("equal", adjustable="box")
    axp.set_xlabel("x (m)")
    axp.set_ylabel("y (m)")
    axp.set_title("paths, similarity-aligned onto the true one", fontsize=10)
    axp.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=3,
               frameon=False, handlelength=3.5)
    if title:
        fig.suptitle(title)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
    return path


def plot_confusions(path, pose_conf, view_conf, title=""):
    """Pose and view confusion matrices: rows = truth, each row normalised to
    100 % (the colour), with the frame counts written in; a colour bar."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.4), constrained_layout=True)
    im = None
    for ax, conf, what, name in ((axes[0], pose_conf, "P", "pose"),
                                 (axes[1], view_conf, "V", "view")):
        conf = np.asarray(conf, float)
        rows = conf.sum(1, keepdims=True)
        norm = 100.0 * conf / np.maximum(rows, 1)
        im = ax.imshow(norm, cmap="Blues", vmin=0, vmax=100)
        n = conf.shape[0]
        ax.set_xticks(range(n))
        ax.set_yticks(range(n))
        ax.set_xticklabels([f"{what}{i + 1}" for i in range(n)], fontsize=8)
        ax.set_yticklabels([f"{what}{i + 1}  (n={int(rows[i, 0])})" for i in range(n)],
                           fontsize=8)
        for i in range(n):
            for j in range(n):
                if conf[i, j]:
                    ax.text(j, i, f"{norm[i, j]:.0f}%\n{int(conf[i, j])}", ha="center",
                            va="center", fontsize=6.5,
                            color="white" if norm[i, j] > 55 else "black")
        acc = 100.0 * np.trace(conf) / max(conf.sum(), 1)
        ax.set_title(f"{name}: {acc:.1f} % of {int(conf.sum())} frames right", fontsize=10)
        ax.set_xlabel(f"predicted {name}")
        ax.set_ylabel(f"true {name}")
    cb = fig.colorbar(im, ax=axes, shrink=0.85, pad=0.02)
    cb.set_label("share of the true row's frames (%); numbers: % and frame count")
    fig.suptitle((title + " — " if title else "") + "rows = truth, normalised per row")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
    return path
