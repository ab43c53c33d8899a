"""The paper's silhouette extraction (RGB frame → 160×96 silhouette).

Steps, with MATLAB's semantics wherever they change the result (the
authors' classifiers were trained on MATLAB's output):

1. optional ROI crop (``imcrop`` rectangle: x, y, w, h, 1-based; it keeps
   columns round(x)…round(x+w) and rows round(y)…round(y+h), i.e. w+1 × h+1
   pixels for integer rectangles);
2. luminance as ``rgb2gray`` (0.2989 R + 0.5870 G + 0.1140 B, rounded to
   uint8) and ``im2bw``: pixels with luminance > level·255 are white; the
   person is dark, so the foreground is the complement;
3. the largest 8-connected blob's ``regionprops`` box, grown by ``margin``
   pixels, cropped with ``imcrop`` semantics;
4. a 3×3 σ=2 Gaussian (``imfilter`` of a logical image with replicated
   borders: the result is rounded back to logical, i.e. ≥ 0.5);
5. ``bwareaopen``: drop blobs under ``min_blob_pixels``;
6. keep the one or two largest blobs (the authors' rule: with one blob its
   ``imcrop``-ped box, with more the pixels inside the two largest boxes);
7. ``imresize`` to ``body_rows`` rows (MATLAB bicubic with antialiasing),
   to the output width if too wide, zero padding to 160×96, ``im2uint8``,
   a final ``imresize`` to exactly 160×96 and ``imclearborder``.

The result is the uint8 image MATLAB would feed to ``extractHOGFeatures``
(:attr:`Segmentation.image`, grey levels from the bicubic resizes) and its
binary version (:attr:`Segmentation.silhouette`).  A frame without a
person-sized blob is a *missing observation*: ``silhouette is None`` and
``reason`` says why — never an exception.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import ndimage

#: MATLAB rgb2gray weights: first row of inv of the NTSC YIQ matrix
_RGB2GRAY = np.linalg.inv(np.array([[1.0, 0.956, 0.621],
                                    [1.0, -0.272, -0.647],
                                    [1.0, -1.106, 1.703]]))[0]
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class SegmentParams:
    """Every parameter of the segmentation (defaults: the authors' values).

    Parameters
    ----------
    threshold : float
        ``im2bw`` level in [0, 1]; luminance > threshold·255 is background
        (the authors: 95/255).
    margin : int
        Pixels added around the largest blob's box before smoothing (20).
    min_blob_pixels : int
        ``bwareaopen`` size: blobs with fewer pixels are dropped (10).
    n_blobs : int
        1 or 2: keep the largest blob only, or the two largest (the
        authors: 2 — legs or arms often separate from the body).
    roi : (x, y, w, h) or None
        ``imcrop`` rectangle applied first (MATLAB 1-based; the authors'
        crop of the h = 10 m video is (100, 50, 950, 660)).
    body_rows : int
        Height the silhouette is scaled to (114).
    out_shape : (rows, cols)
        Output size (160, 96).
    gaussian_size, gaussian_sigma : int, float
        The smoothing filter (3, 2.0).
    min_person_pixels : int
        Largest dark blob must have at least this many pixels, else the
        frame is a missing observation (not in the authors' code, which
        would crash on an empty frame; 1 px specks are not people).
    clear_border : bool
        Apply ``imclearborder`` at the end (the authors do).
    """

    threshold: float = 95.0 / 255.0
    margin: int = 20
    min_blob_pixels: int = 10
    n_blobs: int = 2
    roi: tuple | None = None
    body_rows: int = 114
    out_shape: tuple = (160, 96)
    gaussian_size: int = 3
    gaussian_sigma: float = 2.0
    min_person_pixels: int = 30
    clear_border: bool = True

    def __post_init__(self):
        if not 0.0 <= float(self.threshold) <= 1.0:
            raise ValueError(f"threshold must be in [0, 1] (im2bw level), got {self.threshold!r}")
        if int(self.n_blobs) not in (1, 2):
            raise ValueError(f"n_blobs must be 1 or 2, got {self.n_blobs!r}")
        for name in ("margin", "min_blob_pixels", "min_person_pixels"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be ≥ 0, got {getattr(self, name)!r}")
        shape = tuple(int(v) for v in self.out_shape)
        if len(shape) != 2 or min(shape) < 8:
            raise ValueError(f"out_shape must be (rows, cols) ≥ 8, got {self.out_shape!r}")
        object.__setattr__(self, "out_shape", shape)
        if not 0 < int(self.body_rows) <= shape[0]:
            raise ValueError(f"body_rows must be in 1…{shape[0]}, got {self.body_rows!r}")
        if self.roi is not None:
            roi = tuple(float(v) for v in self.roi)
            if len(roi) != 4 or roi[2] < 0 or roi[3] < 0:
                raise ValueError(f"roi must be (x, y, w, h) with w, h ≥ 0, got {self.roi!r}")
            object.__setattr__(self, "roi", tuple(int(v) if v == int(v) else v for v in roi))
        if int(self.gaussian_size) < 1 or float(self.gaussian_sigma) <= 0:
            raise ValueError("gaussian_size must be ≥ 1 and gaussian_sigma > 0")


@dataclass(frozen=True)
class Segmentation:
    """One frame's segmentation.

    Attributes
    ----------
    silhouette : (160, 96) bool or None
        The person (True); None when the frame is a missing observation.
    image : (160, 96) uint8 or None
        The exact image MATLAB passes to HOG (grey levels at the edges).
    bbox : (x, y, w, h) or None
        The largest dark blob's box in frame pixels (0-based x, y of the
        top-left pixel, after the ROI offset is undone).
    reason : str or None
        Why the frame is missing (None when it is not).
    """

    silhouette: np.ndarray | None
    image: np.ndarray | None = None
    bbox: tuple | None = None
    reason: str | None = None

    @property
    def missing(self) -> bool:
        return self.silhouette is None


# ------------------------------------------------------------- MATLAB bits
def _round_half_away(x):
    return np.sign(x) * np.floor(np.abs(x) + 0.5)


def rgb2gray(rgb: np.ndarray) -> np.ndarray:
    """MATLAB ``rgb2gray`` of a uint8 RGB image: uint8 luminance, rounded."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"frame must be an RGB image (H, W, 3), got shape {rgb.shape}")
    if rgb.dtype != np.uint8:
        if np.issubdtype(rgb.dtype, np.floating) and rgb.size and rgb.max() <= 1.0:
            rgb = rgb * 255.0
        rgb = np.clip(rgb, 0, 255)
    y = rgb[..., 0] * _RGB2GRAY[0] + rgb[..., 1] * _RGB2GRAY[1] + rgb[..., 2] * _RGB2GRAY[2]
    return np.clip(_round_half_away(y), 0, 255).astype(np.uint8)


def imcrop(img: np.ndarray, rect) -> tuple[np.ndarray, int, int]:
    """MATLAB ``imcrop(img, [x y w h])``; returns (crop, row0, col0) 0-based offsets."""
    x, y, w, h = (float(v) for v in rect)
    m, n = img.shape[:2]
    c1, c2 = int(_round_half_away(x)), int(_round_half_away(x + w))
    r1, r2 = int(_round_half_away(y)), int(_round_half_away(y + h))
    if r1 > m or r2 < 1 or c1 > n or c2 < 1:
        return img[:0, :0], 0, 0
    r1, c1 = max(r1, 1), max(c1, 1)
    r2, c2 = min(r2, m), min(c2, n)
    return img[r1 - 1:r2, c1 - 1:c2], r1 - 1, c1 - 1


def label_blobs(mask: np.ndarray):
    """8-connected components numbered as MATLAB's ``bwconncomp`` (column-major
    scan order).  Returns ``(labels, areas, boxes)``; ``boxes[i]`` is
    (row0, col0, rows, cols) 0-based of blob i+1."""
    lab_t, n = ndimage.label(np.asarray(mask, bool).T, structure=_EIGHT)
    labels = lab_t.T
    areas = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    boxes = []
    for sl in ndimage.find_objects(lab_t):
        cs, rs = sl                     # transposed: first axis is columns
        boxes.append((rs.start, cs.start, rs.stop - rs.start, cs.stop - cs.start))
    return labels, areas, boxes


def _regionprops_box(box):
    """MATLAB ``regionprops`` BoundingBox [x y w h] (1-based, pixel edges)."""
    r0, c0, h, w = box
    return (c0 + 0.5, r0 + 0.5, float(w), float(h))


def fspecial_gaussian(size: int, sigma: float) -> np.ndarray:
    half = (size - 1) / 2.0
    y, x = np.mgrid[-half:half + 1, -half:half + 1]
    h = np.exp(-(x * x + y * y) / (2.0 * sigma * sigma))
    h[h < np.finfo(float).eps * h.max()] = 0
    return h / h.sum()


def bwareaopen(mask: np.ndarray, min_pixels: int) -> np.ndarray:
    """Remove 8-connected blobs with fewer than ``min_pixels`` pixels."""
    labels, n = ndimage.label(mask, structure=_EIGHT)
    if n == 0:
        return np.zeros_like(mask, dtype=bool)
    areas = np.bincount(labels.ravel())
    keep = areas >= min_pixels
    keep[0] = False
    return keep[labels]


def _cubic(x):
    ax = np.abs(x)
    ax2, ax3 = ax * ax, ax * ax * ax
    return ((1.5 * ax3 - 2.5 * ax2 + 1) * (ax <= 1)
            + (-0.5 * ax3 + 2.5 * ax2 - 4 * ax + 2) * ((1 < ax) & (ax <= 2)))


@lru_cache(maxsize=256)
def _contributions(in_len: int, out_len: int, scale: float):
    """MATLAB imresize weights/indices along one dimension (bicubic, antialiased)."""
    if scale < 1:
        kernel = lambda x: scale * _cubic(scale * x)      # noqa: E731
        width = 4.0 / scale
    else:
        kernel, width = _cubic, 4.0
    x = np.arange(1, out_len + 1, dtype=float)
    u = x / scale + 0.5 * (1 - 1 / scale)
    left = np.floor(u - width / 2)
    p = int(np.ceil(width)) + 2
    idx = left[:, None] + np.arange(p)[None, :]
    w = kernel(u[:, None] - idx)
    w = w / w.sum(axis=1, keepdims=True)
    # out-of-range taps mirror (symmetric padding) as in current MATLAB
    # releases; old ones clamped (replicate).  On the authors' frames both give
    # the same decoded sequence.
    aux = np.r_[np.arange(in_len), np.arange(in_len)[::-1]]
    idx = aux[(idx.astype(np.int64) - 1) % aux.size]
    keep = np.any(w != 0, axis=0)
    w, idx = w[:, keep], idx[:, keep]
    w.flags.writeable = idx.flags.writeable = False      # cached: shared between calls
    return w, idx


def _resize_dim(a: np.ndarray, axis: int, out_len: int, scale: float, as_uint8: bool):
    w, idx = _contributions(a.shape[axis], out_len, scale)
    if w.shape[1] == 1 and np.all(w == 1):
        return np.take(a, idx[:, 0], axis=axis)
    src = np.moveaxis(a.astype(float), axis, 0)
    out = np.einsum("ok,ok...->o...", w, src[idx])
    out = np.moveaxis(out, 0, axis)
    if as_uint8:
        out = np.clip(_round_half_away(out), 0, 255).astype(np.uint8)
    return out


def imresize(img: np.ndarray, size) -> np.ndarray:
    """MATLAB ``imresize(img, [rows cols])`` (bicubic, antialiasing on shrink).

    One of ``rows``/``cols`` may be None (MATLAB's NaN: keep the aspect
    ratio).  Class semantics as MATLAB: logical → computed on 0/255 uint8
    and thresholded > 128; uint8 → rounded and saturated after each
    dimension; float → float.
    """
    a = np.asarray(img)
    rows, cols = size
    m, n = a.shape[:2]
    if rows is None and cols is None:
        raise ValueError("imresize: at most one of rows/cols may be None")
    if rows is None:
        out = (int(np.ceil(cols * m / n)), int(cols))
        scale = (cols / n, cols / n)
    elif cols is None:
        out = (int(rows), int(np.ceil(rows * n / m)))
        scale = (rows / m, rows / m)
    else:
        out = (int(rows), int(cols))
        scale = (rows / m, cols / n)
    logical = a.dtype == bool
    if logical:
        a = a.astype(np.uint8) * 255
    as_uint8 = a.dtype == np.uint8
    order = np.argsort(scale, kind="stable")          # smallest scale first, as MATLAB
    b = a if as_uint8 else a.astype(float)
    for dim in order:
        b = _resize_dim(b, int(dim), out[dim], scale[dim], as_uint8)
    return b > 128 if logical else b


def im2uint8(img: np.ndarray) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype == bool:
        return a.astype(np.uint8) * 255
    if a.dtype == np.uint8:
        return a
    return np.clip(_round_half_away(a.astype(float) * 255.0), 0, 255).astype(np.uint8)


def imclearborder(img: np.ndarray) -> np.ndarray:
    """MATLAB ``imclearborder`` (8-connected) of a grey-level or binary image:
    subtract the morphological reconstruction (by dilation) seeded from the
    image border."""
    import cv2

    a = np.asarray(img)
    f = a.astype(np.uint8) if a.dtype == bool else a
    work = f if f.dtype in (np.uint8, np.float32) else f.astype(np.float32)
    seed = np.zeros_like(work)
    seed[0, :], seed[-1, :], seed[:, 0], seed[:, -1] = (work[0, :], work[-1, :], work[:, 0],
                                                        work[:, -1])
    if not seed.any():                 # nothing touches the border: reconstruction is 0
        return a.copy()
    kernel = np.ones((3, 3), np.uint8)
    rec = seed
    while True:                        # geodesic dilation until stable (exact)
        nxt = np.minimum(cv2.dilate(rec, kernel), work)
        if np.array_equal(nxt, rec):
            break
        rec = nxt
    out = work - rec
    if a.dtype == bool:
        return out > 0
    return out.astype(a.dtype)


def luminance_white(rgb: np.ndarray, level: float) -> np.ndarray:
    """``im2bw(rgb, level)`` without materialising the grey image: True where
    the rounded luminance exceeds level·255 (round(y) > L ⟺ y ≥ ⌊L⌋ + 0.5).
    The luminance is summed from per-channel lookup tables in float64,
    exactly as :func:`rgb2gray` computes it."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"frame must be an RGB image (H, W, 3), got shape {rgb.shape}")
    if rgb.dtype != np.uint8:
        return rgb2gray(rgb) > float(level) * 255.0
    import cv2

    cut = np.floor(float(level) * 255.0) + 0.5
    # fast float32 luminance, then the exact float64 sum where float32 could
    # fall on the wrong side of the cut (|error| < 1e-3 for 0…255 inputs)
    y32 = cv2.transform(rgb, _RGB2GRAY[None, :].astype(np.float32)).reshape(rgb.shape[:2])
    white = y32 >= cut
    near = np.abs(y32 - cut) < 1e-3
    if near.any():
        px = rgb[near].astype(float)
        white[near] = (px @ _RGB2GRAY) >= cut
    return white


def largest_blob(mask: np.ndarray):
    """(area, (row0, col0, rows, cols)) of the largest 8-connected blob, ties
    broken as MATLAB's ``max`` over ``regionprops`` (first in column-major
    order); None for an empty mask."""
    import cv2

    m = np.ascontiguousarray(mask, dtype=np.uint8)
    # OpenCV's labelling is several times faster than ndimage's; areas and boxes
    # do not depend on how blobs are numbered, so only a tie needs the slow path
    n, _, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1:
        return None
    areas = stats[1:, cv2.CC_STAT_AREA]
    best = np.flatnonzero(areas == areas.max())
    if best.size == 1:
        left, top, w, h = (int(v) for v in stats[1 + best[0], :4])
        return int(areas[best[0]]), (top, left, h, w)
    return _largest_blob_ndimage(mask)


def _largest_blob_ndimage(mask: np.ndarray):
    """:func:`largest_blob` with MATLAB's column-major tie-break (slow path)."""
    labels, n = ndimage.label(mask, structure=_EIGHT)
    if n == 0:
        return None
    areas = np.bincount(labels.ravel(), minlength=n + 1)
    areas[0] = 0
    best = np.flatnonzero(areas == areas.max())
    if best.size > 1:
        h = mask.shape[0]
        first = [int(np.min(np.nonzero(labels == b)[1] * h + np.nonzero(labels == b)[0]))
                 for b in best]
        pick = int(best[int(np.argmin(first))])
    else:
        pick = int(best[0])
    rs, cs = ndimage.find_objects(labels)[pick - 1]
    return int(areas[pick]), (rs.start, cs.start, rs.stop - rs.start, cs.stop - cs.start)


# -------------------------------------------------------- the segmentation
def foreground(rgb: np.ndarray, params: SegmentParams) -> tuple[np.ndarray, int, int]:
    """Dark-person mask of a frame (after the ROI crop) and the crop offset."""
    rgb = np.asarray(rgb)
    r0 = c0 = 0
    if params.roi is not None:
        rgb, r0, c0 = imcrop(rgb, params.roi)
        if rgb.size == 0:
            raise ValueError(f"roi {params.roi} lies outside the frame")
    return ~luminance_white(rgb, params.threshold), r0, c0


def segment_frame(rgb, params: SegmentParams = SegmentParams()) -> Segmentation:
    """Silhouette of the (dark) person in an RGB frame.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
    params : SegmentParams

    Returns
    -------
    Segmentation — ``silhouette`` None (with ``reason``) when there is no
    person-sized blob.
    """
    mask, r0, c0 = foreground(rgb, params)
    return _segment_mask(mask, params, r0, c0)


#: Frames between two whole-frame searches of :func:`segment_video` (a fixed
#: cadence, so that the result does not depend on how frames are batched or
#: how many worker processes share them).
KEYFRAME_INTERVAL = 32


def search_window(bbox, frame_shape, params: SegmentParams):
    """(row0, row1, col0, col1) of the region searched around the previous box.

    ``bbox`` is the previous (x, y, w, h) in the coordinates of the frame
    after the ROI crop; the window grows it on every side by half its larger
    side (a walker moves a few pixels per frame, and a leg swings out by
    less than that) plus the smoothing margin.
    """
    x, y, w, h = bbox
    pad_r = pad_c = max(int(w), int(h)) // 2 + int(params.margin) + 8
    H, W = frame_shape[:2]
    return (max(0, y - pad_r), min(H, y + h + pad_r), max(0, x - pad_c), min(W, x + w + pad_c))


def _inside(box, window, frame_shape, margin: int) -> bool:
    """True when ``box`` (row0, col0, rows, cols; window coordinates) grown by
    ``margin`` + 1 pixels lies inside ``window`` — or reaches the frame's own
    edge — so that everything the segmentation looks at was searched."""
    r0, r1, c0, c1 = window
    H, W = frame_shape[:2]
    br, bc, bh, bw = box
    a = int(margin) + 1
    return ((br - a >= 0 or r0 == 0) and (bc - a >= 0 or c0 == 0)
            and (br + bh + a <= r1 - r0 or r1 == H) and (bc + bw + a <= c1 - c0 or c1 == W))


def segment_frame_near(rgb, params: SegmentParams = SegmentParams(), previous=None):
    """:func:`segment_frame` searching only a window around ``previous``.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
    params : SegmentParams
    previous : (x, y, w, h) or None
        The person's box in the previous frame (frame pixels, as
        :attr:`Segmentation.bbox`); None searches the whole frame.

    Returns
    -------
    Segmentation — the same as :func:`segment_frame` whenever the person is
    the largest dark blob of the frame.  The window is used only when the
    largest blob in it, with its smoothing margin, lies wholly inside it;
    otherwise (person lost, cut by the window, tiny) the whole frame is
    searched.
    """
    if previous is None:
        return segment_frame(rgb, params)
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"frame must be an RGB image (H, W, 3), got shape {rgb.shape}")
    r_off = c_off = 0
    frame = rgb
    if params.roi is not None:
        frame, r_off, c_off = imcrop(rgb, params.roi)
        if frame.size == 0:
            raise ValueError(f"roi {params.roi} lies outside the frame")
    x, y, w, h = previous
    win = search_window((x - c_off, y - r_off, w, h), frame.shape, params)
    r0, r1, c0, c1 = win
    if r1 - r0 < 2 or c1 - c0 < 2:
        return segment_frame(rgb, params)
    person = ~luminance_white(frame[r0:r1, c0:c1], params.threshold)
    found = largest_blob(person) if person.any() else None
    if (found is None or found[0] < params.min_person_pixels
            or not _inside(found[1], win, frame.shape, params.margin)):
        return segment_frame(rgb, params)
    return _segment_mask(person, params, r_off + r0, c_off + c0, found=found)


def segment_video(frames, params: SegmentParams = SegmentParams(),
                  keyframe_interval: int = KEYFRAME_INTERVAL, start: int = 0):
    """Segment a sequence of frames, each searched near the previous box.

    Parameters
    ----------
    frames : iterable of (H, W, 3) uint8 or None (None: an unreadable frame,
        yielded as None)
    keyframe_interval : int
        Every frame whose position ``start + i`` is a multiple of this is
        searched in full (so that a lost person is found again, and so that
        any split of a video into batches gives the same result).
    start : int — position of the first frame in the video (0-based).

    Yields
    ------
    Segmentation or None, one per frame.
    """
    previous = None
    for i, rgb in enumerate(frames):
        if rgb is None:
            previous = None
            yield None
            continue
        if (start + i) % max(1, int(keyframe_interval)) == 0:
            previous = None
        seg = segment_frame_near(rgb, params, previous)
        previous = seg.bbox if seg.silhouette is not None else None
        yield seg


def normalise_silhouette(mask, params: SegmentParams = SegmentParams()):
    """(160, 96) bool silhouette from a full-frame binary person mask, by the
    same steps as :func:`segment_frame` after thresholding (the synthetic
    benchmark's ground-truth masks go through this for training).  None when
    the mask holds no person-sized blob."""
    return segment_mask(mask, params).silhouette


def segment_mask(mask, params: SegmentParams = SegmentParams()) -> Segmentation:
    """Like :func:`segment_frame` for a binary person mask (ROI applied if set)."""
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise ValueError(f"mask must be 2-D (H, W), got shape {mask.shape}")
    mask = mask.astype(bool)
    r0 = c0 = 0
    if params.roi is not None:
        mask, r0, c0 = imcrop(mask, params.roi)
    return _segment_mask(mask, params, r0, c0)


def _segment_mask(person: np.ndarray, p: SegmentParams, r0: int, c0: int,
                  found=False) -> Segmentation:
    if found is False:
        found = largest_blob(person) if person.any() else None
    if found is None:
        return Segmentation(None, reason="no foreground pixel (nothing darker than the "
                                         "threshold)")
    area, box = found
    if area < p.min_person_pixels:
        return Segmentation(None, reason=f"largest dark blob has {area} pixels "
                                         f"(< min_person_pixels={p.min_person_pixels})")
    br, bc, bh, bw = box
    bbox = (bc + c0, br + r0, bw, bh)
    x, y, w, h = _regionprops_box(box)
    a = p.margin
    crop, _, _ = imcrop(person, (x - a, y - a, w + 2 * a, h + 2 * a))

    # imfilter of a logical image rounds the filtered value back to logical
    k = fspecial_gaussian(int(p.gaussian_size), float(p.gaussian_sigma))
    smooth = ndimage.correlate(crop.astype(float), k, mode="nearest") >= 0.5
    smooth = bwareaopen(smooth, int(p.min_blob_pixels))
    _, areas2, boxes2 = label_blobs(smooth)
    if areas2.size == 0:
        return Segmentation(None, bbox=bbox, reason="no blob left after smoothing and "
                                                    f"bwareaopen({p.min_blob_pixels})")
    if areas2.size == 1 or p.n_blobs == 1:
        # the authors crop the (only) blob's box with imcrop: one extra row/column
        i = 0 if areas2.size == 1 else int(np.argmax(areas2))
        body, _, _ = imcrop(smooth, _regionprops_box(boxes2[i]))
    else:
        body = _two_largest(smooth, areas2, boxes2)
    im4 = imresize(body, (p.body_rows, None))
    rows_out, cols_out = p.out_shape
    pad_rows = (rows_out - p.body_rows) // 2
    c = im4.shape[1]
    if c > cols_out:
        im4 = imresize(im4, (None, cols_out))
        im4 = np.pad(im4, ((pad_rows, pad_rows), (0, 0)))
    else:
        pc = (cols_out - c) // 2
        im4 = np.pad(im4, ((pad_rows, pad_rows), (pc, pc)))
    im4 = imresize(im2uint8(im4), p.out_shape)
    if p.clear_border:
        im4 = imclearborder(im4)
    if not im4.any():
        return Segmentation(None, bbox=bbox, reason="the silhouette touches the border of the "
                                                    f"{rows_out}×{cols_out} frame and "
                                                    "imclearborder removed it")
    return Segmentation(im4 >= 128, image=im4, bbox=bbox)


def _two_largest(im: np.ndarray, areas: np.ndarray, boxes) -> np.ndarray:
    """The authors' two-blob rule: keep the pixels of ``im`` inside the two
    largest blobs' boxes (their floor-ed regionprops boxes, i.e. one row and
    column more on the top/left), cropped tightly.  Returns float 0/1 (the
    authors' ``im - im1`` is double, which changes imresize's rounding)."""
    order = np.argsort(-areas, kind="stable")
    keep = np.zeros_like(im, dtype=bool)
    for i in order[:2]:
        x, y, w, h = _regionprops_box(boxes[i])
        c1, r1 = max(int(np.floor(x)), 1), max(int(np.floor(y)), 1)
        r2, c2 = r1 + int(np.floor(h)), c1 + int(np.floor(w))       # inclusive, 1-based
        keep[r1 - 1:r2, c1 - 1:c2] = True
    sel = im & keep
    rr = np.flatnonzero(sel.any(axis=1))
    cc = np.flatnonzero(sel.any(axis=0))
    return sel[rr[0]:rr[-1] + 1, cc[0]:cc[-1] + 1].astype(float)
