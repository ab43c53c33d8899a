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
    masks : (T, H, W) bool
        Full-frame ground-truth silhouettes.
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

    def __len__(self) -> int:
        return int(self.masks.shape[0])

    @property
    def states(self) -> np.ndarray:
        return np.asarray(self.labels["state"])


class FrameStack:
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
