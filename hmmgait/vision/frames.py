"""Frame sources: a video file, a folder of images, a synth folder, an array.

Every source iterates lazily over ``(frame_number, rgb, error)``:

* ``frame_number`` — 1-based position in the input;
* ``rgb`` — (H, W, 3) uint8, or None when the frame could not be read;
* ``error`` — None, or why the frame could not be read.

An unreadable frame raises :class:`~hmmgait.errors.FrameError` naming the
file and the frame number, unless the source was made with
``skip_bad_frames=True``: then it is yielded as ``(n, None, reason)`` and
the pipeline turns it into a missing observation (its CSV row is kept).

Folders are read in *natural* order (``frame2`` before ``frame10``).
"""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Iterator

import numpy as np

from hmmgait.errors import FrameError, reading

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")
VIDEO_EXTENSIONS = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".mpg", ".mpeg", ".wmv")


def natural_key(name: str):
    """Sort key that orders embedded numbers numerically (frame2 < frame10)."""
    return [int(tok) if tok.isdigit() else tok.lower() for tok in re.split(r"(\d+)", str(name))]


def _complete(data: bytes, suffix: str) -> bool:
    """True when a JPEG / PNG file's bytes end as a whole file does (JPEG: an
    end-of-image marker near the end; PNG: the IEND chunk)."""
    if suffix in (".jpg", ".jpeg"):
        return data[:2] == b"\xff\xd8" and b"\xff\xd9" in data[-64:]
    if suffix == ".png":
        return data[:8] == b"\x89PNG\r\n\x1a\n" and b"IEND" in data[-16:]
    return False


def read_image(path) -> np.ndarray:
    """(H, W, 3) uint8 RGB of an image file; FrameError if it is unreadable.

    Whole JPEG and PNG files are decoded by OpenCV (3–4× faster than PIL's
    decode and copy into numpy on a 1280×720 frame).  Anything else — other
    formats, and files that do not end as a whole JPEG/PNG does — goes
    through PIL, which reports truncated or corrupt files (OpenCV silently
    returns a partly grey image for a truncated JPEG).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".jpg", ".jpeg", ".png"):
        import cv2

        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise FrameError(f"{path}: file not found", path=str(path)) from None
        except OSError:
            data = b""
        if _complete(data, suffix):
            try:
                bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
            except cv2.error:
                # e.g. a header declaring more pixels than OpenCV's limit: PIL
                # below refuses it with a FrameError naming the file
                bgr = None
            if bgr is not None and bgr.ndim == 3:
                return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    return _read_image_pil(path)


def _read_image_pil(path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im.load()
            rgb = np.asarray(im.convert("RGB"))
    except FileNotFoundError:
        raise FrameError(f"{path}: file not found", path=str(path)) from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError,
            Image.DecompressionBombError) as exc:   # the bomb: a header claiming ~10⁹ pixels
        raise FrameError(f"{path}: cannot decode image ({exc})", path=str(path)) from None
    return np.ascontiguousarray(rgb)


def _size_check(first, number: int, rgb: np.ndarray):
    """``(error or None, first)``: every frame of a video must have the first frame's size
    (a size change mid-stream breaks the ROI, the homography and the models' geometry)."""
    h, w = rgb.shape[:2]
    if first is None:
        return None, (number, h, w)
    if (h, w) != first[1:]:
        return (f"frame {number} is {w}×{h} px but frame {first[0]} is {first[2]}×{first[1]} px "
                "(the frame size changed mid-stream)"), first
    return None, first


class _Source:
    skip_bad_frames: bool = False

    def _bad(self, number: int, message: str, path=None):
        if self.skip_bad_frames:
            return (number, None, message)
        raise FrameError(f"frame {number}: {message}", frame=number, path=path)

    def __iter__(self) -> Iterator[tuple[int, np.ndarray | None, str | None]]:
        raise NotImplementedError

    def iter_timed(self) -> Iterator[tuple[int, np.ndarray | None, str | None, float]]:
        """``(frame_number, rgb, error, time_s)``: as iteration, plus each frame's
        time in seconds.  The seam for the people front end (vision/people.py).
        Here: ``(number - 1) / fps`` when the source knows a rate, else NaN;
        sources with real timestamps (video PTS) override it."""
        fps = getattr(self, "fps", None)
        for number, rgb, err in self:
            t = (number - 1) / fps if fps else float("nan")
            yield number, rgb, err, float(t)


class FolderSource(_Source):
    """Images in a folder, natural sort order.

    Parameters
    ----------
    path : folder
    skip_bad_frames : bool
        Yield unreadable images as missing frames instead of raising.
    """

    def __init__(self, path, skip_bad_frames: bool = False):
        self.path = Path(path)
        if not self.path.is_dir():
            raise NotADirectoryError(f"frame folder not found: {self.path}")
        self.files = sorted((p for p in self.path.iterdir()
                             if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file()),
                            key=lambda p: natural_key(p.name))
        if not self.files:
            raise FrameError(f"{self.path}: no image files ({', '.join(IMAGE_EXTENSIONS)})",
                             path=str(self.path))
        self.skip_bad_frames = bool(skip_bad_frames)

    def __len__(self) -> int:
        return len(self.files)

    def __iter__(self):
        first = None
        for i, f in enumerate(self.files, start=1):
            try:
                rgb = read_image(f)
            except FrameError as exc:
                yield self._bad(i, f"{f.name} is unreadable: {exc}", path=str(f))
                continue
            err, first = _size_check(first, i, rgb)
            yield (self._bad(i, f"{f} ({self.path}): {err}", path=str(f)) if err
                   else (i, rgb, None))


class SynthFolderSource(FolderSource):
    """A ``hmmgait synth`` folder: ``frames/`` PNGs plus ``labels.csv``,
    ``silhouettes.npz`` and ``camera.json`` (read on demand)."""

    def __init__(self, path, skip_bad_frames: bool = False):
        root = Path(path)
        if not (root / "frames").is_dir():
            raise NotADirectoryError(f"{root} is not a synth folder (no frames/ subfolder)")
        super().__init__(root / "frames", skip_bad_frames=skip_bad_frames)
        self.root = root
        meta = root / "meta.json"
        try:
            self.fps = float(json.loads(meta.read_text())["fps"]) if meta.is_file() else None
        except (ValueError, KeyError, TypeError):
            self.fps = None     # an unreadable meta.json only costs the frame rate

    def labels(self) -> dict[str, np.ndarray]:
        """Columns of ``labels.csv`` as arrays (ints where integral)."""
        from hmmgait.synth.io import read_labels
        return read_labels(self.root / "labels.csv")

    def silhouettes(self) -> np.ndarray:
        """(T, H, W) bool ground-truth masks from ``silhouettes.npz``."""
        p = self.root / "silhouettes.npz"
        if not p.is_file():
            raise FileNotFoundError(f"{p} not found")
        from hmmgait.synth.io import read_masks
        return read_masks(p)

    def camera(self) -> dict:
        p = self.root / "camera.json"
        if not p.is_file():
            raise FileNotFoundError(f"{p} not found")
        with reading(p, "camera.json"):
            cam = json.loads(p.read_text())
            if not isinstance(cam, dict):
                raise TypeError(f"expected a JSON object, got {type(cam).__name__}")
        return cam


class VideoSource(_Source):
    """A video file read with OpenCV (frames converted to RGB)."""

    def __init__(self, path, skip_bad_frames: bool = False):
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"video file not found: {self.path}")
        self.skip_bad_frames = bool(skip_bad_frames)
        import cv2

        cap = cv2.VideoCapture(str(self.path))
        ok = cap.isOpened()
        self._count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if ok else 0
        self.fps = float(cap.get(cv2.CAP_PROP_FPS)) if ok else 0.0
        cap.release()
        if not ok:
            hint = (" (a synth folder's files are not frames: pass the folder itself)"
                    if self.path.name in ("silhouettes.npz", "labels.csv", "camera.json") else "")
            raise FrameError(f"{self.path}: OpenCV cannot open this as a video (FRAMES must be a "
                             f"video file, a folder of images or a hmmgait synth folder){hint}",
                             path=str(self.path))

    def __len__(self) -> int:
        return max(self._count, 0)

    def __iter__(self):
        import cv2

        cap = cv2.VideoCapture(str(self.path))
        try:
            n, first = 0, None
            while True:
                ok, bgr = cap.read()
                if not ok:
                    break
                n += 1
                err, first = _size_check(first, n, bgr)
                yield (self._bad(n, f"{self.path}: {err}", path=str(self.path)) if err
                       else (n, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), None))
            # OpenCV cannot resume after a frame it fails to decode; report the
            # gap (the container announced more frames) rather than end silently
            if n < self._count - 1:
                yield self._bad(n + 1, f"{self.path.name}: cannot decode frame {n + 1} of "
                                       f"{self._count} announced (decoding stopped)",
                                path=str(self.path))
                # skipping: every announced frame still gets its (missing) row,
                # as DESIGN.md's CSV contract says
                for k in range(n + 2, self._count + 1):
                    yield (k, None, f"{self.path.name}: frame {k} not decoded (decoding "
                                    f"stopped at frame {n + 1})")
        finally:
            cap.release()


class ArraySource(_Source):
    """Frames already in memory: (T, H, W, 3) uint8 (or a list of such frames)."""

    def __init__(self, frames, skip_bad_frames: bool = False):
        if isinstance(frames, np.ndarray):
            if frames.ndim != 4 or frames.shape[-1] != 3:
                raise ValueError(f"frames must be (T, H, W, 3), got shape {frames.shape}")
        self.frames = frames
        self.skip_bad_frames = bool(skip_bad_frames)

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self):
        first = None
        for i, f in enumerate(self.frames, start=1):
            if f is None:
                yield self._bad(i, "no image in the array", path=None)
                continue
            f = np.asarray(f)
            if f.ndim != 3 or f.shape[-1] != 3:
                yield self._bad(i, f"frame has shape {f.shape}, expected (H, W, 3)")
                continue
            if f.dtype != np.uint8:
                if np.issubdtype(f.dtype, np.floating) and f.size and f.max() <= 1.0:
                    f = f * 255.0
                f = np.clip(np.round(f), 0, 255).astype(np.uint8)
            err, first = _size_check(first, i, f)
            yield self._bad(i, err) if err else (i, f, None)


def open_frames(source, skip_bad_frames: bool = False) -> _Source:
    """A frame source for a path (video, image folder, synth folder) or an array."""
    if isinstance(source, _Source):
        if skip_bad_frames:
            source.skip_bad_frames = True
        return source
    if isinstance(source, (np.ndarray, list, tuple)):
        return ArraySource(source, skip_bad_frames=skip_bad_frames)
    path = Path(source)
    if path.is_dir():
        if (path / "frames").is_dir():
            return SynthFolderSource(path, skip_bad_frames=skip_bad_frames)
        from hmmgait.util.folders import is_synth_folder
        if is_synth_folder(path):
            # without this check the folder's preview.png would be read as a 1-frame video
            raise ValueError(f"{path} is a synth folder without RGB frames (rendered with "
                             "--no-rgb): render it again without --no-rgb to decode it")
        return FolderSource(path, skip_bad_frames=skip_bad_frames)
    if path.is_file():
        if path.suffix.lower() in IMAGE_EXTENSIONS:
            raise ValueError(f"{path} is a single image: give the folder that holds the frames")
        return VideoSource(path, skip_bad_frames=skip_bad_frames)
    raise FileNotFoundError(f"frames not found: {path} (expected a video file, an image "
                            "folder or a synth folder)")
