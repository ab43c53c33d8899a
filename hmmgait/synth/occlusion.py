"""Dropout and partial occlusion of rendered frames (robustness studies).

Real UAV video loses the person: they leave the frame, the segmenter
fails, a tree or a fence hides their legs.  This module degrades frames
rendered by :mod:`hmmgait.synth` in those ways, with the ground-truth
silhouettes saying where the person is, so every decoder can be run on
the same walk with and without the damage:

* :func:`dropout_frames` — which frames lose the person: a given fraction,
  scattered at random or in bursts of 1–3 s;
* :func:`remove_person` — the frame with the person painted out
  (inpainted from the surrounding ground): a frame with no silhouette,
  which the pipeline must turn into a missing observation;
* :func:`occluder_mask` — a light bar (a fence rail) across the shins and
  knees, or a light tree trunk in front of the legs, placed relative to
  the person's box;
* :func:`occlude` — the frame with an occluder painted over it.

The occluders are light (luminance well above the segmentation
threshold), so the segmenter classes them as background and the person's
silhouette loses the hidden part — the partial-silhouette case.  Every
function is deterministic for its ``seed``.
"""
from __future__ import annotations

import cv2
import numpy as np

#: occluder kinds of :func:`occluder_mask`
OCCLUDERS = ("bar", "tree")
#: colour of an occluder (RGB): a weathered light-grey rail / birch bark
OCCLUDER_RGB = (206, 204, 196)


def dropout_frames(n_frames: int, rate: float, mode: str = "random", fps: float = 30.0,
                   burst_seconds=(1.0, 3.0), seed: int = 0) -> np.ndarray:
    """(T,) bool: the frames that lose the person.

    Parameters
    ----------
    n_frames : T
    rate : fraction of frames dropped, in [0, 1); exactly ``round(rate·T)``
        frames are.
    mode : ``"random"`` (independent frames) or ``"burst"`` (runs whose
        lengths are uniform in ``burst_seconds``, the last one shortened to
        hit the count; runs are separated by at least one visible frame and
        never touch frame 1).
    fps : frames per second (burst lengths are in seconds).
    seed : int
    """
    T = int(n_frames)
    if T < 1:
        raise ValueError(f"n_frames must be ≥ 1, got {n_frames}")
    if not 0.0 <= float(rate) < 1.0:
        raise ValueError(f"rate must be in [0, 1), got {rate!r}")
    if mode not in ("random", "burst"):
        raise ValueError(f"mode must be 'random' or 'burst', got {mode!r}")
    rng = np.random.default_rng([int(seed), 71])
    k = int(round(float(rate) * T))
    out = np.zeros(T, bool)
    if k == 0:
        return out
    if mode == "random":
        out[rng.choice(T, size=k, replace=False)] = True
        return out
    lo, hi = (max(1, int(round(s * float(fps)))) for s in burst_seconds)
    lengths = []
    while sum(lengths) < k:
        lengths.append(int(rng.integers(lo, hi + 1)))
    lengths[-1] -= sum(lengths) - k
    lengths = [n for n in lengths if n > 0]
    visible = T - k
    n_runs = len(lengths)
    if visible < n_runs:                   # cannot separate the runs: one long run
        lengths, n_runs = [k], 1
    # visible frames before each run (≥ 1) and after the last (≥ 0): a random composition
    spare = visible - n_runs
    cuts = np.sort(rng.integers(0, spare + 1, size=n_runs))
    gaps = np.diff(np.concatenate([[0], cuts])) + 1
    order = rng.permutation(n_runs)
    t = 0
    for g, i in zip(gaps, order):
        t += int(g)
        out[t:t + lengths[i]] = True
        t += lengths[i]
    return out


def bursts(dropped: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` 0-based half-open runs of True in ``dropped``."""
    d = np.concatenate([[False], np.asarray(dropped, bool), [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(d))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def _box(mask: np.ndarray):
    rows = np.flatnonzero(mask.any(1))
    cols = np.flatnonzero(mask.any(0))
    if rows.size == 0:
        return None
    return rows[0], rows[-1] + 1, cols[0], cols[-1] + 1


def remove_person(rgb: np.ndarray, mask: np.ndarray, margin: int = 3) -> np.ndarray:
    """(H, W, 3) uint8: ``rgb`` with the person (``mask``, grown by ``margin``
    px to take the anti-aliased edge) inpainted from the ground around it."""
    rgb = np.asarray(rgb)
    mask = np.asarray(mask, bool)
    if rgb.shape[:2] != mask.shape:
        raise ValueError(f"frame {rgb.shape[:2]} and mask {mask.shape} differ in size")
    box = _box(mask)
    if box is None:
        return rgb.copy()
    pad = 4 * margin + 8
    r0, r1 = max(box[0] - pad, 0), min(box[1] + pad, mask.shape[0])
    c0, c1 = max(box[2] - pad, 0), min(box[3] + pad, mask.shape[1])
    m = cv2.dilate(mask[r0:r1, c0:c1].astype(np.uint8),
                   np.ones((2 * margin + 1, 2 * margin + 1), np.uint8))
    out = rgb.copy()
    # inpainting only the crop: a person is ~1 % of a frame
    out[r0:r1, c0:c1] = cv2.inpaint(np.ascontiguousarray(rgb[r0:r1, c0:c1]), m, 3,
                                    cv2.INPAINT_TELEA)
    return out


def occluder_mask(mask: np.ndarray, kind: str = "bar", offset: float = 0.0) -> np.ndarray:
    """(H, W) bool: where an occluder in front of the person's legs is.

    Parameters
    ----------
    mask : (H, W) bool person silhouette (its box places the occluder).
    kind : ``"bar"`` — a horizontal rail across the whole frame covering
        55–80 % of the person's height from the top (knees and shins);
        ``"tree"`` — a vertical trunk 40 % of the person's width wide,
        from 45 % of their height down past the feet.
    offset : trunk centre, in person widths from the box centre (tree only).
    """
    if kind not in OCCLUDERS:
        raise ValueError(f"kind must be one of {OCCLUDERS}, got {kind!r}")
    mask = np.asarray(mask, bool)
    out = np.zeros(mask.shape, bool)
    box = _box(mask)
    if box is None:
        return out
    top, bottom, left, right = box
    h, w = bottom - top, right - left
    if kind == "bar":
        out[top + int(round(0.55 * h)):top + int(round(0.80 * h)), :] = True
    else:
        cx = 0.5 * (left + right) + float(offset) * w
        half = max(1.0, 0.2 * w)
        c0, c1 = int(round(cx - half)), int(round(cx + half))
        r0 = top + int(round(0.45 * h))
        out[r0:, max(c0, 0):max(c1, 0)] = True
    return out


def occlude(rgb: np.ndarray, mask: np.ndarray, kind: str = "bar", offset: float = 0.0,
            colour=OCCLUDER_RGB) -> np.ndarray:
    """(H, W, 3) uint8: ``rgb`` with a light occluder painted over the legs."""
    rgb = np.asarray(rgb)
    if rgb.shape[:2] != np.shape(mask):
        raise ValueError(f"frame {rgb.shape[:2]} and mask {np.shape(mask)} differ in size")
    region = occluder_mask(mask, kind, offset)
    out = rgb.copy()
    out[region] = np.asarray(colour, np.uint8)
    return out


def hidden_fraction(mask: np.ndarray, kind: str = "bar", offset: float = 0.0) -> float:
    """Fraction of the silhouette's pixels the occluder hides."""
    mask = np.asarray(mask, bool)
    n = int(mask.sum())
    return 0.0 if n == 0 else float((mask & occluder_mask(mask, kind, offset)).sum()) / n
