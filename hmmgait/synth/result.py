"""What a synthetic scenario produces: :class:`SynthResult` and a lazy PNG frame stack."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from hmmgait.errors import FrameError

LABEL_COLUMNS = ("frame", "pose", "view", "state", "label", "x", "y", "heading_deg", "phase")
INT_COLUMNS = ("frame", "pose", "view", "state", "label")


@dataclass
class SynthResult:
    """A rendered scenario with its ground truth.

    Attributes
    ----------
    masks : :class:`CroppedMasks` (or a (T, H, W) bool array, converted)
        Ground-truth silhouettes, stored as each frame's person box and the
        mask inside it; indexing a frame gives the full-frame mask.
    frames : (T, H, W, 3) uint8 RGB array, a :class:`FrameStack` (lazy, from
        PNGs) or None (masks only).
    labels : dict of (T,) arrays
        ``frame`` (1-based), ``pose``, ``view``, ``state``, ``label``, ``x``,
        ``y`` (world ground position, m), ``heading_deg`` (ψ, camera-aligned,
        CCW from the image's right), ``phase`` (φ ∈ [0, 1)).
    camera : dict
        ``K`` (3×3), ``image_size`` (w, h), ``position`` (3,) and
        ``rotation`` (3, 3, world → camera) when fixed, else ``positions``
        (T, 3) and ``rotations`` (T, 3, 3); ``elevation_deg``.
    fps : float
    info : dict
        ``scenario``, ``height``, ``seed``, ``subjects``,
        ``graph_violation_rate`` and scenario details.
    joints : (T, 13, 3) float, optional
        The rendered motion (world, m) — not saved in the folder format.
    """

    masks: np.ndarray
    frames: object
    labels: dict
    camera: dict
    fps: float
    info: dict = field(default_factory=dict)
    joints: np.ndarray | None = None

    def __post_init__(self):
        # a full-frame (T, H, W) stack is ≈ 0.9 MB a 720p frame; the person's box
        # is a few KB: keep only that (the renderer may hand over either)
        if not isinstance(self.masks, CroppedMasks):
            self.masks = CroppedMasks.from_array(self.masks)

    def __len__(self) -> int:
        return int(self.masks.shape[0])

    @property
    def states(self) -> np.ndarray:
        return np.asarray(self.labels["state"])


class _LazyFrames:
    """Indexing, iteration and ``np.asarray`` for lazy frame sequences that
    define ``__len__`` and ``_read(i)`` (one (H, W, 3) uint8 frame)."""

    def __getitem__(self, index):
        if isinstance(index, slice):
            return np.stack([self._read(i) for i in range(*index.indices(len(self)))])
        if isinstance(index, (int, np.integer)):
            i = int(index)
            if i < 0:
                i += len(self)
            if not 0 <= i < len(self):
                raise IndexError(f"frame index {index} out of range for {len(self)} frames")
            return self._read(i)
        idx = np.asarray(index)
        if idx.dtype == bool:
            idx = np.flatnonzero(idx)
        return np.stack([self[int(i)] for i in idx])

    def __iter__(self):
        for i in range(len(self)):
            yield self._read(i)

    def __array__(self, dtype=None, copy=None):
        arr = self[:]
        return arr if dtype is None else arr.astype(dtype)


class FrameStack(_LazyFrames):
    """Read-only sequence of RGB frames stored as PNG files, loaded on access.

    Supports ``len``, integer and slice indexing (a slice returns a
    (k, H, W, 3) array), iteration and ``np.asarray`` (loads everything).
    """

    def __init__(self, paths, image_size=None):
        self.paths = [Path(p) for p in paths]
        self._size = tuple(image_size) if image_size is not None else None

    def __len__(self) -> int:
        return len(self.paths)

    @property
    def shape(self) -> tuple:
        if self._size is None:
            h, w = self[0].shape[:2]
            self._size = (w, h)
        return (len(self), self._size[1], self._size[0], 3)

    dtype = np.dtype(np.uint8)

    def _read(self, i: int) -> np.ndarray:
        p = self.paths[i]
        try:
            img = cv2.imread(str(p), cv2.IMREAD_COLOR)
        except cv2.error:       # e.g. a header claiming more pixels than OpenCV allows
            img = None
        if img is None:
            raise FrameError(f"{p}: cannot read frame {i + 1} (missing or not an image)",
                             frame=i + 1, path=str(p))
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)



class CroppedMasks:
    """(T, H, W) bool person masks stored as boxes and the masks inside them.

    Behaves as a read-only-ish (T, H, W) bool array where it matters:
    ``len``, ``shape``, ``dtype``, ``masks[t]`` (the full-frame (H, W) mask),
    ``masks[a:b]`` / ``masks[index_array]`` (a :class:`CroppedMasks`),
    ``masks[t] = full_mask`` (cropped on the way in), iteration,
    ``any(axis=(1, 2))``, ``sum(axis=(1, 2))`` and ``np.asarray`` (the full
    stack — large; use it only for small clips).

    Attributes
    ----------
    boxes : (T, 4) int64 — (row0, col0, rows, cols) of each frame's True
        pixels (rows = cols = 0 for an empty mask).
    crops : list of T (rows, cols) bool arrays.
    """

    dtype = np.dtype(bool)
    ndim = 3

    def __init__(self, n_frames: int, frame_shape):
        h, w = (int(v) for v in frame_shape)
        self.shape = (int(n_frames), h, w)
        self.boxes = np.zeros((int(n_frames), 4), np.int64)
        self.crops = [np.zeros((0, 0), bool) for _ in range(int(n_frames))]

    @classmethod
    def from_array(cls, masks) -> "CroppedMasks":
        m = np.asarray(masks)
        if m.ndim != 3:
            raise ValueError(f"masks must be (T, H, W), got shape {m.shape}")
        out = cls(m.shape[0], m.shape[1:])
        for t in range(m.shape[0]):
            out[t] = m[t]
        return out

    def __len__(self) -> int:
        return self.shape[0]

    def _index(self, t) -> int:
        t = int(t)
        if t < 0:
            t += len(self)
        if not 0 <= t < len(self):
            raise IndexError(f"frame index {t} out of range for {len(self)} masks")
        return t

    def __setitem__(self, t, mask):
        t = self._index(t)
        m = np.asarray(mask, dtype=bool)
        if m.shape != self.shape[1:]:
            raise ValueError(f"mask {t} has shape {m.shape}, expected {self.shape[1:]}")
        rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
        if rows.size == 0:
            self.boxes[t] = 0
            self.crops[t] = np.zeros((0, 0), bool)
            return
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        self.boxes[t] = (r0, c0, r1 - r0, c1 - c0)
        self.crops[t] = m[r0:r1, c0:c1].copy()

    def set_crop(self, t, box, crop):
        """Store frame ``t`` directly as its box (row0, col0, rows, cols) and crop."""
        t = self._index(t)
        crop = np.asarray(crop, dtype=bool)
        if tuple(crop.shape) != (int(box[2]), int(box[3])):
            raise ValueError(f"crop {t} has shape {crop.shape}, box says {tuple(box[2:])}")
        self.boxes[t] = box
        self.crops[t] = crop

    def region(self, t, pad: int):
        """(mask, row0, col0): frame ``t``'s mask in its box grown by ``pad``
        pixels (clipped to the frame) — everything outside it is False."""
        t = self._index(t)
        r0, c0, h, w = (int(v) for v in self.boxes[t])
        H, W = self.shape[1:]
        if h == 0:
            return np.zeros((0, 0), bool), 0, 0
        a0, b0 = max(0, r0 - pad), max(0, c0 - pad)
        a1, b1 = min(H, r0 + h + pad), min(W, c0 + w + pad)
        out = np.zeros((a1 - a0, b1 - b0), bool)
        out[r0 - a0:r0 - a0 + h, c0 - b0:c0 - b0 + w] = self.crops[t]
        return out, a0, b0

    def frame(self, t) -> np.ndarray:
        t = self._index(t)
        out = np.zeros(self.shape[1:], bool)
        r0, c0, h, w = (int(v) for v in self.boxes[t])
        out[r0:r0 + h, c0:c0 + w] = self.crops[t]
        return out

    def __getitem__(self, index):
        if isinstance(index, (int, np.integer)):
            return self.frame(index)
        if isinstance(index, slice):
            idx = range(*index.indices(len(self)))
        else:
            idx = np.asarray(index)
            if idx.dtype == bool:
                idx = np.flatnonzero(idx)
            if idx.ndim != 1:
                raise IndexError(f"unsupported mask index {index!r}")
        idx = [self._index(i) for i in idx]
        out = CroppedMasks(len(idx), self.shape[1:])
        for k, i in enumerate(idx):
            out.boxes[k] = self.boxes[i]
            out.crops[k] = self.crops[i]
        return out

    def __iter__(self):
        for t in range(len(self)):
            yield self.frame(t)

    def areas(self) -> np.ndarray:
        """(T,) person pixels per frame."""
        return np.array([int(c.sum()) for c in self.crops], np.int64)

    def any(self, axis=None):
        if axis is None:
            return bool(self.boxes[:, 2].any())
        if tuple(np.atleast_1d(axis)) in ((1, 2), (-2, -1), (2, 1)):
            return self.boxes[:, 2] > 0
        raise ValueError("CroppedMasks.any supports axis=None or axis=(1, 2)")

    def sum(self, axis=None):
        if axis is None:
            return int(self.areas().sum())
        if tuple(np.atleast_1d(axis)) in ((1, 2), (-2, -1), (2, 1)):
            return self.areas()
        raise ValueError("CroppedMasks.sum supports axis=None or axis=(1, 2)")

    @property
    def nbytes(self) -> int:
        return int(self.boxes.nbytes + sum(c.nbytes for c in self.crops))

    def __array__(self, dtype=None, copy=None):
        out = np.zeros(self.shape, bool)
        for t in range(len(self)):
            r0, c0, h, w = (int(v) for v in self.boxes[t])
            out[t, r0:r0 + h, c0:c0 + w] = self.crops[t]
        return out if dtype is None else out.astype(dtype)

    def __repr__(self) -> str:
        return f"CroppedMasks(shape={self.shape}, {self.nbytes / 1e6:.1f} MB)"
