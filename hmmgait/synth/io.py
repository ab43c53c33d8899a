"""The synth folder format: write it and read it back (ground truth losslessly).

    DIR/
      frames.avi                 RGB frames, Motion-JPEG video (absent for masks-only folders;
                                 folders written before 2026-12-18 hold frames/frame000001.png …)
      silhouettes.npz            (T, H, W) bool masks as person boxes + packed crops
      labels.csv                 frame,pose,view,state,label,x,y,heading_deg,phase
      camera.json                K, image_size, position+rotation or positions+rotations
      meta.json                  fps and the scenario's info (subjects, violation rate, …)
      preview.png                frame strip and ground-truth path

Floats in labels.csv are written with Python's shortest round-trip repr, so
reading gives the identical arrays; masks round-trip bit for bit.  No
pickle anywhere.

Why a video and not PNGs: a rendered 1280×720 frame carries sensor noise
(σ = 2 grey levels) on a grass texture, which no lossless coder compresses —
a PNG is ≈ 1.4 MB at any zlib level (1.2 GB for scenario 2's 787 frames).
Motion-JPEG in an AVI (OpenCV's FFmpeg back end) stores each frame as its
own JPEG, ≈ 80 KB (≈ 60 MB for scenario 2), with exact seeking, an rms error
of ≈ 3 grey levels and HOG features that correlate 0.97 with those of the
exact frames (MPEG-4 ``mp4v`` is 6× smaller but 0.94; OpenCV's own MJPEG
encoder 0.99 but 217 KB a frame; no H.264 encoder ships with
opencv-python-headless).  The masks and labels — the ground truth — stay
lossless.
"""
from __future__ import annotations

import csv
import json
import zipfile
from pathlib import Path

import cv2
import numpy as np

from hmmgait.errors import FrameError, HmmgaitError, reading
from hmmgait.synth.result import INT_COLUMNS, LABEL_COLUMNS, FrameStack, SynthResult, _LazyFrames
from hmmgait.util.folders import is_synth_folder  # noqa: F401 (the predicate lives below vision/)

FRAME_PATTERN = "frame{:06d}.png"
VIDEO_NAME = "frames.avi"
VIDEO_FOURCC = "MJPG"
# PNG (write_frame, earlier folders): fast zlib level and a single cheap filter
# (a noisy 1280×720 frame is ≈ 1.4 MB at any level)
PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_SUB]


def frame_path(directory, index: int) -> Path:
    """Path of 0-based frame ``index`` inside a synth folder."""
    return Path(directory) / "frames" / FRAME_PATTERN.format(index + 1)


def write_frame(directory, index: int, rgb: np.ndarray) -> Path:
    p = frame_path(directory, index)
    p.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(p), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), PNG_PARAMS):
        raise HmmgaitError(f"{p}: could not write frame {index + 1}")
    return p


def video_path(directory) -> Path:
    """Path of a synth folder's frame video."""
    return Path(directory) / VIDEO_NAME


class VideoFrameStack(_LazyFrames):
    """Read-only sequence of the RGB frames of a synth folder's ``frames.avi``.

    Same interface as :class:`~hmmgait.synth.result.FrameStack` (``len``,
    ``shape``, integer / slice / index-array access, iteration,
    ``np.asarray``).  Frames read in order decode sequentially; a jump seeks.
    """

    dtype = np.dtype(np.uint8)

    def __init__(self, path, n_frames: int, image_size=None):
        self.path = Path(path)
        self._n = int(n_frames)
        self._size = tuple(image_size) if image_size is not None else None
        self._cap = None
        self._next = 0

    def __len__(self) -> int:
        return self._n

    @property
    def shape(self) -> tuple:
        if self._size is None:
            h, w = self[0].shape[:2]
            self._size = (w, h)
        return (len(self), self._size[1], self._size[0], 3)

    def _read(self, i: int) -> np.ndarray:
        if self._cap is None or i != self._next:
            if self._cap is None:
                self._cap = cv2.VideoCapture(str(self.path))
            if i != self._next:
                self._cap.set(cv2.CAP_PROP_POS_FRAMES, i)
        ok, bgr = self._cap.read() if self._cap.isOpened() else (False, None)
        if not ok or bgr is None or bgr.ndim != 3:
            self.close()
            raise FrameError(f"{self.path}: cannot decode frame {i + 1} of {self._n} "
                             "(missing or damaged video)", frame=i + 1, path=str(self.path))
        self._next = i + 1
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
        self._cap, self._next = None, 0

    def __getstate__(self):             # picklable for worker processes (no open capture)
        d = dict(self.__dict__)
        d["_cap"], d["_next"] = None, 0
        return d


class FrameWriter:
    """Appends frames to a synth folder's ``frames.avi`` on a background thread
    (OpenCV's encoder releases the GIL, so rendering and encoding overlap).

    Use as a context manager; frames must be submitted in order (0, 1, 2, …);
    :meth:`submit` returns the index, errors surface on exit.  At most
    ``2 × workers`` frames wait in memory.  After exit, :meth:`stack` reads
    the frames back.
    """

    def __init__(self, directory, workers: int = 2, fps: float = 30.0):
        from concurrent.futures import ThreadPoolExecutor
        self.directory = Path(directory)
        self.path = video_path(self.directory)
        self.fps = float(fps)
        # one thread: a video is written in order
        self._pool = ThreadPoolExecutor(max_workers=1)
        self._pending = []
        self._limit = 2 * max(int(workers), 1)
        self._writer = None
        self._size = None
        self._n = 0

    def _write(self, rgb: np.ndarray) -> None:
        h, w = rgb.shape[:2]
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._size = (w, h)
            # FFmpeg's MJPEG encoder explicitly: OpenCV's own one writes 2.7× larger files
            self._writer = cv2.VideoWriter(str(self.path), cv2.CAP_FFMPEG,
                                           cv2.VideoWriter_fourcc(*VIDEO_FOURCC), self.fps, (w, h))
            if not self._writer.isOpened():
                raise HmmgaitError(f"{self.path}: OpenCV cannot write an {VIDEO_FOURCC} video")
        elif (w, h) != self._size:
            raise HmmgaitError(f"{self.path}: frame is {w}×{h} px, the video's first {self._size[0]}"
                               f"×{self._size[1]} px")
        self._writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))

    def submit(self, index: int, rgb: np.ndarray) -> int:
        if int(index) != self._n:
            raise HmmgaitError(f"{self.path}: frames must be written in order: got frame "
                               f"{index + 1}, expected {self._n + 1}")
        while len(self._pending) >= self._limit:
            self._pending.pop(0).result()
        self._pending.append(self._pool.submit(self._write, np.ascontiguousarray(rgb)))
        self._n += 1
        return int(index)

    def stack(self) -> VideoFrameStack:
        """The written frames, read lazily from the video."""
        return VideoFrameStack(self.path, self._n, self._size)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        try:
            for f in self._pending:
                f.result()
        finally:
            self._pool.shutdown(wait=True)
            if self._writer is not None:
                self._writer.release()
        return False


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_masks(path, masks) -> None:
    """Save (T, H, W) bool masks as an .npz: each frame's person box and the
    mask inside it (arrays ``shape`` (3,), ``boxes`` (T, 4) row0, col0, rows,
    cols, ``bits``: the crops' pixels, row-major, concatenated and packed).

    A 720p frame's full mask is 115 KB packed; its crop is a few hundred
    bytes.  Written through :mod:`zipfile` with a fixed timestamp so the same
    masks give the same bytes (``np.savez_compressed`` stamps the current time).
    """
    import io as _io
    import zipfile

    from hmmgait.util.atomic import atomic_open
    from hmmgait.synth.result import CroppedMasks

    if not isinstance(masks, CroppedMasks):
        m = np.asarray(masks)
        if m.dtype != bool or m.ndim != 3:
            raise HmmgaitError(f"masks must be a (T, H, W) bool array, got {m.dtype} {m.shape}")
        masks = CroppedMasks.from_array(m)
    flat = [c.ravel() for c in masks.crops]
    bits = np.packbits(np.concatenate(flat)) if flat else np.zeros(0, np.uint8)
    arrays = {"shape": np.asarray(masks.shape, np.int64), "boxes": masks.boxes, "bits": bits}
    # written to a temporary file and renamed: an interrupted write leaves the old file
    with atomic_open(path, "wb") as fh, \
            zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=6) as zf:
        for name, arr in arrays.items():
            buf = _io.BytesIO()
            np.lib.format.write_array(buf, arr, allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())


def read_masks(path):
    """The masks of a silhouettes file as a :class:`~hmmgait.synth.result.CroppedMasks`
    (also reads the earlier full-frame format: ``packed`` bits along W)."""
    from hmmgait.synth.result import CroppedMasks

    path = Path(path)
    if path.is_file() and not zipfile.is_zipfile(path):
        raise HmmgaitError(f"{path}: not an .npz archive (expected the silhouettes file "
                           f"`hmmgait synth` writes, with arrays 'boxes', 'bits' and 'shape')")
    # any other damage (bad zip member, wrong dtype, absurd sizes) becomes an
    # error naming the file (hmmgait.errors.reading)
    with reading(path, "silhouettes file (arrays 'boxes', 'bits' and 'shape')"):
        return _read_masks(path, CroppedMasks)


def _read_masks(path, CroppedMasks):
    try:
        with np.load(path, allow_pickle=False) as d:
            shape = tuple(int(v) for v in d["shape"])
            if "boxes" in d.files:
                boxes, bits, packed = d["boxes"], d["bits"], None
            else:
                boxes = bits = None
                packed = d["packed"]
    except (OSError, KeyError, ValueError) as exc:
        raise HmmgaitError(f"{path}: not a silhouettes file (expected arrays 'boxes', 'bits' "
                           f"and 'shape'; {exc})") from None
    if len(shape) != 3 or min(shape) < 0:
        raise HmmgaitError(f"{path}: masks shape {shape} is not (T, H, W)")
    if packed is not None:                # the earlier format: full frames
        # the shape must be the packed bits' (else a damaged file could ask for terabytes)
        if packed.dtype != np.uint8 or packed.shape != (shape[0], shape[1], -(-shape[2] // 8)):
            raise HmmgaitError(f"{path}: packed masks {packed.dtype} {packed.shape} do not "
                               f"match shape {shape}")
        out = CroppedMasks(shape[0], shape[1:])
        for t in range(shape[0]):
            out[t] = np.unpackbits(packed[t], axis=-1, count=shape[2]).view(bool)
        return out
    boxes = np.asarray(boxes)
    if boxes.shape != (shape[0], 4) or not np.issubdtype(boxes.dtype, np.integer) \
            or bits.dtype != np.uint8 or bits.ndim != 1:
        raise HmmgaitError(f"{path}: boxes {boxes.dtype} {boxes.shape} / bits {bits.dtype} "
                           f"{bits.shape} do not match {shape[0]} masks")
    sizes = boxes[:, 2] * boxes[:, 3]
    H, W = shape[1:]
    bad = (boxes < 0).any(axis=1) | (boxes[:, 0] + boxes[:, 2] > H) | (boxes[:, 1] + boxes[:, 3] > W)
    if bad.any() or int(sizes.sum()) > bits.size * 8:
        raise HmmgaitError(f"{path}: person boxes do not fit the {H}×{W} frames or the stored "
                           "pixels (damaged file)")
    out = CroppedMasks(shape[0], shape[1:])
    flat = np.unpackbits(bits, count=int(sizes.sum())).view(bool)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    for t in range(shape[0]):
        r0, c0, h, w = (int(v) for v in boxes[t])
        out.set_crop(t, (r0, c0, h, w), flat[offsets[t]:offsets[t + 1]].reshape(h, w))
    return out


def write_labels(path, labels: dict) -> None:
    missing = [c for c in LABEL_COLUMNS if c not in labels]
    if missing:
        raise HmmgaitError(f"labels lack columns {missing}")
    cols = [np.asarray(labels[c]) for c in LABEL_COLUMNS]
    from hmmgait.util.atomic import atomic_open
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LABEL_COLUMNS)
        for row in zip(*cols):
            w.writerow([int(v) if c in INT_COLUMNS else repr(float(v))
                        for c, v in zip(LABEL_COLUMNS, row)])


def read_labels(path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise HmmgaitError(f"{path}: labels.csv not found")
    with reading(path, "labels.csv (UTF-8 text)"):
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    if not rows or tuple(c.strip() for c in rows[0]) != LABEL_COLUMNS:
        raise HmmgaitError(f"{path}: header must be {','.join(LABEL_COLUMNS)}, "
                           f"got {','.join(rows[0]) if rows else '(empty file)'}")
    body = rows[1:]
    out = {}
    for j, c in enumerate(LABEL_COLUMNS):
        try:
            vals = [r[j] for r in body]
            out[c] = (np.array([int(v) for v in vals], np.int64) if c in INT_COLUMNS
                      else np.array([float(v) for v in vals], np.float64))
        except (ValueError, IndexError, OverflowError):
            bad = next(i for i, r in enumerate(body) if len(r) <= j or not _parses(r[j], c))
            raise HmmgaitError(f"{path}: line {bad + 2}: column '{c}' is missing or not a "
                               f"{'integer' if c in INT_COLUMNS else 'number'}") from None
    return out


def _parses(v, c):
    try:
        return np.asarray((int if c in INT_COLUMNS else float)(v), np.int64 if c in INT_COLUMNS
                          else np.float64) is not None
    except (ValueError, OverflowError):
        return False


def write_synth(directory, result: SynthResult, *, preview: bool = True) -> Path:
    """Write ``result`` as a synth folder; frames already on disk there are kept."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    T = len(result)
    write_masks(d / "silhouettes.npz", result.masks)
    write_labels(d / "labels.csv", result.labels)
    from hmmgait.util.atomic import write_text
    write_text(d / "camera.json", json.dumps(_jsonable(result.camera), indent=1))
    meta = {"fps": float(result.fps), "n_frames": T, **_jsonable(result.info)}
    frames = result.frames
    if frames is not None:
        target = video_path(d)
        if isinstance(frames, VideoFrameStack) and len(frames) == T:
            # already encoded: keep (or copy) the bytes rather than re-encode (lossy)
            if frames.path.resolve() != target.resolve():
                import shutil
                shutil.copyfile(frames.path, target)
        else:
            with FrameWriter(d, fps=float(result.fps)) as writer:
                for i in range(T):
                    writer.submit(i, np.ascontiguousarray(frames[i]))
    meta["rgb"] = frames is not None
    write_text(d / "meta.json", json.dumps(meta, indent=1))
    if preview:
        from hmmgait.synth.preview import write_preview
        write_preview(d / "preview.png", result)
    return d


def read_synth(directory) -> SynthResult:
    """Read a synth folder written by :func:`write_synth` (frames lazily from
    ``frames.avi``, or from ``frames/`` PNGs in earlier folders)."""
    d = Path(directory)
    if not d.is_dir():
        raise HmmgaitError(f"{d}: synth folder not found")
    for name in ("silhouettes.npz", "labels.csv", "camera.json"):
        if not (d / name).is_file():
            raise HmmgaitError(f"{d}: not a synth folder ({name} is missing)")
    masks = read_masks(d / "silhouettes.npz")
    labels = read_labels(d / "labels.csv")
    T = masks.shape[0]
    if len(labels["frame"]) != T:
        raise HmmgaitError(f"{d}: labels.csv has {len(labels['frame'])} rows but "
                           f"silhouettes.npz holds {T} masks")
    with reading(d / "camera.json", "camera.json (K, image_size, position/rotation)"):
        camera = json.loads((d / "camera.json").read_text())
        for k in ("K", "position", "rotation", "positions", "rotations",
                  "elevation_deg_per_frame"):
            if k in camera:
                camera[k] = np.asarray(camera[k], float)
        camera["image_size"] = tuple(int(v) for v in camera["image_size"])
        if len(camera["image_size"]) != 2 or min(camera["image_size"]) < 1:
            raise ValueError(f"image_size {camera['image_size']} is not (width, height)")
    with reading(d / "meta.json", "meta.json (fps, scenario info)"):
        meta = json.loads((d / "meta.json").read_text()) if (d / "meta.json").is_file() else {}
        fps = float(meta.pop("fps", 30.0))
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps {fps} is not a positive number")
        meta.pop("n_frames", None)
        has_rgb = meta.pop("rgb", None)
    frames = None
    fdir = d / "frames"
    if video_path(d).is_file() and has_rgb is not False:
        frames = VideoFrameStack(video_path(d), T, camera["image_size"])
    elif fdir.is_dir() and has_rgb is not False:
        paths = [frame_path(d, i) for i in range(T)]
        missing = [p for p in paths if not p.is_file()]
        if missing:
            raise HmmgaitError(f"{d}: frames/ lacks {len(missing)} of {T} frames "
                               f"(first: {missing[0].name})")
        frames = FrameStack(paths, camera["image_size"])
    return SynthResult(masks=masks, frames=frames, labels=labels, camera=camera, fps=fps,
                       info=meta)


def labelled_synth_folders(dirs):
    """``(folder, SynthResult)`` for each synth folder in ``dirs``; a folder
    whose labels.csv has no 'state' column is refused by name."""
    for d in dirs:
        data = read_synth(d)
        if "state" not in data.labels:
            raise HmmgaitError(f"{d}: labels.csv has no 'state' column")
        yield d, data


def kept_states(folder, data, keep):
    """(states (n_kept,) int64, the folder's counts) of the frames ``keep`` (bool, (T,)) marks usable."""
    keep = np.asarray(keep, bool)
    states = np.asarray(data.labels["state"])[keep].astype(np.int64)
    return states, {"folder": str(folder), "frames": int(len(keep)), "used": int(keep.sum()),
                    "missing": int((~keep).sum())}
