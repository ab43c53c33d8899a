"""Preview image of a synth result: a strip of frames around the walker and the ground-truth path."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hmmgait.synth.result import SynthResult


def _crop(img: np.ndarray, mask: np.ndarray, size: int = 160) -> np.ndarray:
    """Square crop (size × size) centred on the silhouette, scaled to fit it."""
    import cv2
    ys, xs = np.nonzero(mask)
    h, w = mask.shape
    if ys.size == 0:
        cy, cx, half = h // 2, w // 2, size // 2
    else:
        cy, cx = (ys.min() + ys.max()) // 2, (xs.min() + xs.max()) // 2
        half = int(max(np.ptp(ys), np.ptp(xs)) * 0.65) + 8
    pad = np.pad(img, ((half, half), (half, half)) + ((0, 0),) * (img.ndim - 2), mode="edge")
    c = pad[cy:cy + 2 * half, cx:cx + 2 * half]
    return cv2.resize(c, (size, size), interpolation=cv2.INTER_AREA)


def write_preview(path, result: SynthResult, n_strip: int = 8) -> Path:
    """Write a PNG (≈ 1000 px wide, < 300 KB): frame strip on top, path below."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    T = len(result)
    idx = np.unique(np.linspace(0, T - 1, min(n_strip, T)).round().astype(int))
    lab = result.labels
    fig = plt.figure(figsize=(10, 5.2), dpi=80)
    for k, t in enumerate(idx):
        ax = fig.add_axes([k / len(idx), 0.58, 1 / len(idx) - 0.004, 0.38])
        if result.frames is not None:
            ax.imshow(_crop(np.asarray(result.frames[int(t)]), result.masks[t]))
        else:
            ax.imshow(_crop(result.masks[t].astype(np.uint8) * 255, result.masks[t]), cmap="gray")
        ax.set_title(f"#{t + 1} P{lab['pose'][t]}V{lab['view'][t]}", fontsize=8)
        ax.axis("off")
    ax = fig.add_axes([0.06, 0.07, 0.5, 0.44])
    sc = ax.scatter(lab["x"], lab["y"], c=lab["view"], cmap="hsv", vmin=0.5, vmax=8.5, s=4)
    cam = result.camera
    pos = np.asarray(cam.get("position", np.asarray(cam.get("positions", [[np.nan] * 3]))[0]))
    ax.plot([pos[0]], [pos[1]], "k^", ms=6, label="camera")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=7, loc="best")
    fig.colorbar(sc, ax=ax, ticks=range(1, 9), label="view").ax.tick_params(labelsize=7)
    ax2 = fig.add_axes([0.66, 0.07, 0.32, 0.44])
    n = min(T, 150)
    ax2.step(np.arange(1, n + 1), lab["pose"][:n], where="mid", lw=0.8, label="pose")
    ax2.step(np.arange(1, n + 1), lab["view"][:n] + 0.1, where="mid", lw=0.8, label="view")
    ax2.set_xlabel("frame", fontsize=8)
    ax2.set_yticks(range(1, 9))
    ax2.tick_params(labelsize=7)
    ax2.legend(fontsize=7, loc="upper right")
    info = result.info
    ttl = f"{info.get('scenario', '?')}  h={info.get('height', '?')} m  seed={info.get('seed', '?')}  " \
          f"{T} frames  graph violations {100 * info.get('graph_violation_rate', np.nan):.1f} %"
    fig.suptitle(ttl, fontsize=9, y=0.995)
    path = Path(path)
    from hmmgait.util.atomic import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80)
    plt.close(fig)
    return path
