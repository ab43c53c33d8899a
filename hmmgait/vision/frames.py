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
    """A ``hmmgait synth`` folder: ``frames.avi`` (or, in folders written before
    2026-12-18, ``frames/`` PNGs) plus ``labels.csv``, ``silhouettes.npz`` and
    ``camera.json`` (read on demand)."""

    def __init__(self, path, skip_bad_frames: bool = False):
        root = Path(path)
        video = root / "frames.avi"
        self._video = None
        if video.is_file():
            # the frames are a video: read them as one (errors name frames.avi)
            self._video = VideoSource(video, skip_bad_frames=skip_bad_frames)
            self.path, self.files = root, []
            self.skip_bad_frames = bool(skip_bad_frames)
        elif (root / "frames").is_dir():
            super().__init__(root / "frames", skip_bad_frames=skip_bad_frames)
        else:
            raise NotADirectoryError(f"{root} is not a synth folder with RGB frames "
                                     "(no frames.avi or frames/)")
        self.root = root
        meta = root / "meta.json"
        try:
            self.fps = float(json.loads(meta.read_text())["fps"]) if meta.is_file() else None
        except (ValueError, KeyError, TypeError):
            self.fps = None     # an unreadable meta.json only costs the frame rate

    def __len__(self) -> int:
        return len(self._video) if self._video is not None else super().__len__()

    def __iter__(self):
        if self._video is not None:
            self._video.skip_bad_frames = self.skip_bad_frames
            return iter(self._video)
        return super().__iter__()

    def camera(self) -> dict:
        p = self.root / "camera.json"
        if not p.is_file():
            raise FileNotFoundError(f"{p} not found")
        with reading(p, "camera.json"):
            cam = json.loads(p.read_text())
            if not isinstance(cam, dict):
                raise TypeError(f"expected a JSON object, got {type(cam).__name__}")
        return cam


#: Frames whose timestamps are read when a video is opened, to measure its rate
#: before the decode (the whole pass then measures it on every frame).
PROBE_FRAMES = 48


def measured_rate(times_s) -> float | None:
    """Frames per second from frame timestamps: 1 / the median interval
    (robust to a few dropped or duplicated frames, and the typical rate of a
    variable-rate video); None when fewer than two increasing timestamps."""
    t = np.asarray(times_s, float)
    t = t[np.isfinite(t)]
    if t.size < 2:
        return None
    d = np.diff(t)
    d = d[d > 0]
    if d.size == 0:
        return None
    return float(1.0 / np.median(d))


class VideoSource(_Source):
    """A video file read with OpenCV (frames converted to RGB), timed by the
    container's timestamps.

    A container's header often lies: the issue's clip announced 50 fps and
    682 frames and held 341 frames 40 ms apart (an AVI whose every second
    index entry is an empty "dropped" chunk).  So each frame's time is its
    presentation timestamp (PTS, OpenCV's ``CAP_PROP_POS_MSEC`` after the
    read), the rate is measured from those timestamps (:func:`measured_rate`:
    the median interval, so variable-rate video gets its typical rate), and
    the frame count is the number of frames actually decoded.  Fewer frames
    than announced are *missing* only when the timestamps stop before the
    container's announced duration (decoding failed part-way); when the last
    timestamp reaches the end, the header's count was wrong and nothing is
    missing.

    Attributes
    ----------
    nominal_fps, nominal_count : the header's rate and frame count.
    fps : float — the measured rate: from the first ``PROBE_FRAMES`` frames'
        timestamps when opened, from every frame's after a complete pass
        (the header's rate when the container has no usable timestamps).
    frame_count : int or None — frames decoded in the last complete pass.
    times_s : (n,) float or None — every frame's timestamp (s) from that pass.
    """

    def __init__(self, path, skip_bad_frames: bool = False):
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"video file not found: {self.path}")
        self.skip_bad_frames = bool(skip_bad_frames)
        import cv2

        cap = cv2.VideoCapture(str(self.path))
        ok = cap.isOpened()
        probe = []
        try:
            self._count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if ok else 0
            self.nominal_fps = float(cap.get(cv2.CAP_PROP_FPS)) if ok else 0.0
            while ok and len(probe) < PROBE_FRAMES and cap.grab():
                probe.append(cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0)
        finally:
            cap.release()
        if not ok:
            hint = (" (a synth folder's files are not frames: pass the folder itself)"
                    if self.path.name in ("silhouettes.npz", "labels.csv", "camera.json") else "")
            raise FrameError(f"{self.path}: OpenCV cannot open this as a video (FRAMES must be a "
                             f"video file, a folder of images or a hmmgait synth folder){hint}",
                             path=str(self.path))
        self.nominal_count = self._count
        self.frame_count = None
        self.times_s = None
        rate = measured_rate(probe) if self._timestamps_usable(probe) else None
        self.fps = rate or self.nominal_fps

    @staticmethod
    def _timestamps_usable(times) -> bool:
        t = np.asarray(times, float)
        return t.size >= 2 and bool(np.all(np.isfinite(t))) and bool(np.all(np.diff(t) > 0))

    @property
    def nominal_duration_s(self) -> float | None:
        """The container's announced duration (count / rate), None if unknown."""
        if self._count > 0 and self.nominal_fps > 0:
            return self._count / self.nominal_fps
        return None

    def __len__(self) -> int:
        if self.frame_count is not None:
            return self.frame_count
        # a hint (progress bars, preallocation): the announced duration at the
        # measured rate (the clip: 682 / 50 fps × 25 fps = 341)
        dur = self.nominal_duration_s
        if dur is not None and self.fps and self.fps != self.nominal_fps:
            return max(int(round(dur * self.fps)), 0)
        return max(self._count, 0)

    def __iter__(self):
        for number, rgb, err, _ in self.iter_timed():
            yield number, rgb, err

    def iter_timed(self):
        """``(frame_number, rgb, error, time_s)`` with ``time_s`` the frame's PTS
        (seconds); after a complete pass ``fps``, ``frame_count`` and
        ``times_s`` are the measured ones."""
        import cv2

        cap = cv2.VideoCapture(str(self.path))
        get = getattr(cap, "get", None)
        times = []
        try:
            n, first = 0, None
            while True:
                ok, bgr = cap.read()
                if not ok:
                    break
                n += 1
                t = get(cv2.CAP_PROP_POS_MSEC) / 1000.0 if get is not None else float("nan")
                times.append(float(t))
                err, first = _size_check(first, n, bgr)
                item = (self._bad(n, f"{self.path}: {err}", path=str(self.path)) if err
                        else (n, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), None))
                yield item + (self._time(times, n),)
            usable = self._timestamps_usable(times)
            rate = (measured_rate(times) if usable else None) or self.nominal_fps or None
            short = self._frames_short(n, times if usable else None, rate)
            if short > 0:
                # OpenCV cannot resume after a frame it fails to decode; report
                # the gap rather than end silently
                dt = 1.0 / rate if rate else float("nan")
                t_end = times[-1] if (usable and times) else (n - 1) * dt
                expected = n + short
                yield self._bad(n + 1, f"{self.path.name}: cannot decode frame {n + 1} of "
                                       f"{expected} expected ({self._count} announced; "
                                       "decoding stopped)", path=str(self.path)) + (t_end + dt,)
                # skipping: every expected frame still gets its (missing) row,
                # as DESIGN.md's CSV contract says
                for k in range(n + 2, expected + 1):
                    yield (k, None, f"{self.path.name}: frame {k} not decoded (decoding "
                                    f"stopped at frame {n + 1})", t_end + (k - n) * dt)
            else:
                self.frame_count = n
                self.times_s = np.asarray(times, float) if usable else None
                if rate:
                    self.fps = float(rate)
        finally:
            cap.release()

    def _time(self, times, n) -> float:
        t = times[-1]
        if np.isfinite(t) and (n == 1 or t > times[-2]):
            return t
        # no usable timestamp (a backend without PTS): the header's rate
        return (n - 1) / self.nominal_fps if self.nominal_fps > 0 else float("nan")

    def _frames_short(self, n: int, times, rate) -> int:
        """Frames the container should still have held after ``n`` decoded ones.

        With timestamps: how far the last one falls short of the announced
        duration, in measured frame intervals (0 when it reaches the end: the
        header's count was wrong, not the decoding).  Without: the header's
        count.  A shortfall of one frame is container rounding, not a loss.
        """
        dur = self.nominal_duration_s
        if times is not None and rate and dur is not None:
            short = int(round((dur - times[-1]) * rate)) - 1
        else:
            short = self._count - n
        return short if short >= 2 else 0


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
    if isinstance(source, _Source) or (hasattr(source, "iter_timed")
                                       and not isinstance(source, (str, Path))):
        # a frame source, or one duck-typed like it (synth/crowd's rendered scenes)
        if skip_bad_frames:
            source.skip_bad_frames = True
        return source
    if isinstance(source, (np.ndarray, list, tuple)):
        return ArraySource(source, skip_bad_frames=skip_bad_frames)
    path = Path(source)
    if path.is_dir():
        if (path / "frames").is_dir() or (path / "frames.avi").is_file():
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
