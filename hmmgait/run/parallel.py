"""One long video scored by several processes that each run the whole chunk
pipeline (read → segment → featurise → score) on their own part of it.

    video ─┬─ part 0: frames [0, n₀)   ─► worker: seek, read, segment, HOG, bank ─► score rows ─┐
           ├─ part 1: frames [n₀, n₁)  ─► worker: …                                           ├─► in order
           └─ …                                                                                ┘

:func:`hmmgait.run.streaming.score_frames` with ``workers > 1`` reads the
video in the main process and ships every decoded frame (2.7 MB at 720p)
to the workers, then scores in the main process: the parent's reading,
pickling and scoring are serial, and on two cores two workers were slower
than one (README bench, 77 against 108 frames/s).  Here nothing but score
rows (about 1 KB a frame with the C64 only, 5 KB with the C4s) crosses a
process boundary: each worker opens the video itself, seeks to its part's
first frame and runs the per-chunk functions of :mod:`hmmgait.run.streaming`
(``_segment_batch``, ``_score_rows``) on it; the workers start once, load
the bank once (from its folder, or from a model folder the parent saved it
to: .npz + JSON, no pickle) and
take parts from a queue, so a slow worker does not hold the others up.

What the workers cost beyond the serial stream's work (issue 23), kept
small: each worker runs one thread — OpenCV (``cv2.setNumThreads(1)``, one
FFmpeg decoding thread), BLAS and OpenMP (environment set before the
worker imports numpy, then ``threadpoolctl``) — since two workers with two
threads each on two cores thrash; an in-memory bank (the C64 alone is
260 MB) is saved once as a model folder (.npz + JSON) into a temporary
folder that every worker loads (no 260 MB pipe transfer per worker, which
also held each worker's start-up until the previous one had read it; no
pickle: loading a bank must not run code); parts shrink towards the end of the video
(guided scheduling), so that no worker waits long for the other's last part.

Parts start on the segmentation's whole-frame keyframes
(:data:`~hmmgait.vision.segment.KEYFRAME_INTERVAL`), so the result is the
serial one exactly, whatever the number of workers or parts.  Where that
cannot be guaranteed — an image-folder source is fine, but a video whose
frame count the container does not give, or whose seek lands elsewhere
than asked — the video is scored by :func:`~hmmgait.run.streaming.score_frames`
instead.
"""
from __future__ import annotations

import time

import numpy as np

from hmmgait.run.sequence import ScoreArrays, ScoredSequence
from hmmgait.vision.segment import KEYFRAME_INTERVAL, SegmentParams

__all__ = ["score_frames_parallel", "plan_parts"]

_W: dict = {}           # per worker process: bank, params, homography, what to score


def plan_parts(n_frames: int, workers: int, parts_per_worker: int = 4,
               align: int = KEYFRAME_INTERVAL) -> list[tuple[int, int]]:
    """``[(start, stop)]`` covering ``0…n_frames`` with every start a multiple of
    ``align``: at most ``workers · parts_per_worker`` parts (each part costs one
    seek), shrinking linearly (sizes ∝ k, k−1, …, 1): a worker that finishes
    early takes a short part, so the workers end together (equal parts can
    leave one core idle for a whole part when the other runs slower)."""
    n_frames, align = int(n_frames), max(1, int(align))
    if n_frames <= 0:
        return []
    k = max(1, int(workers) * int(parts_per_worker))
    weights = np.arange(k, 0, -1, dtype=float)
    cuts = np.floor(n_frames * np.cumsum(weights)[:-1] / weights.sum() / align).astype(int) * align
    bounds = [0] + sorted({int(c) for c in cuts if 0 < c < n_frames}) + [n_frames]
    return list(zip(bounds[:-1], bounds[1:]))


#: thread-count variables a worker process reads when it imports numpy / OpenCV
_ONE_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                   "NUMEXPR_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENCV_FFMPEG_THREADS")


class _one_thread_env:
    """Set the thread counts to 1 in ``os.environ`` while worker processes are
    spawned (they inherit it; a variable the user set is kept)."""

    def __enter__(self):
        import os
        self.saved = {k: os.environ.get(k) for k in _ONE_THREAD_ENV}
        for k in _ONE_THREAD_ENV:
            os.environ.setdefault(k, "1")
        return self

    def __exit__(self, *exc):
        import os
        for k, v in self.saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        return False


def _share_bank(bank, folder) -> dict:
    """Save ``bank`` as a model folder (bank.json + bank.npz, no pickle:
    :func:`hmmgait.classify.store.save_bank`) under ``folder``; the spec
    (``{"models": folder}``) each worker loads it from, once."""
    from hmmgait.classify.store import save_bank

    info = getattr(bank, "feature_info_", None) or {"name": "unknown"}
    save_bank(bank, folder, feature_info=dict(info))
    return {"models": str(folder)}


def _init(bank_or_spec, params, homography, c4, blas_threads):
    if blas_threads is not None:
        import cv2
        from threadpoolctl import threadpool_limits

        # one thread per worker for everything: BLAS and OpenMP (numpy, numba)
        # and OpenCV's own pool — two workers on two cores must not run four
        _W["limits"] = threadpool_limits(limits=int(blas_threads))
        cv2.setNumThreads(int(blas_threads))
        _W["capture_threads"] = int(blas_threads)
    if isinstance(bank_or_spec, dict):
        from hmmgait.run.inputs import load_bank_spec
        bank = load_bank_spec(bank_or_spec)
    else:
        bank = bank_or_spec
    _W.update(bank=bank, params=params, homography=homography, c4=c4)


def _video_part(path: str, start: int, stop: int):
    """(number, rgb, None, None) items of a video's frames start…stop−1."""
    import cv2

    threads = _W.get("capture_threads")
    cap = (cv2.VideoCapture(path) if threads is None else
           cv2.VideoCapture(path, cv2.CAP_ANY, [cv2.CAP_PROP_N_THREADS, threads]))
    if not cap.isOpened():
        cap = cv2.VideoCapture(path)
    try:
        if start:
            cap.set(cv2.CAP_PROP_POS_FRAMES, start)
            got = int(round(cap.get(cv2.CAP_PROP_POS_FRAMES)))
            if got != start:
                raise _SeekError(f"seek to frame {start} landed on {got}")
        for i in range(start, stop):
            ok, bgr = cap.read()
            if not ok:
                raise _SeekError(f"frame {i + 1} could not be read")
            yield i + 1, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), None, None
    finally:
        cap.release()


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class _SeekError(RuntimeError):
    """A part of a video cannot be read as the serial reader would read it."""


class _BadFrame(_SeekError):
    """An unreadable frame: the one-process stream reports (or skips) it."""


def _work(kind, path, start, stop, files=None, chunk: int = 256):
    """One part: read, segment + HOG in keyframe-aligned batches, score every
    ``chunk`` frames (as the stream does: one large matrix product reads the
    bank's weights once for many frames).  Frames are dropped once featurised."""
    out = {"numbers": [], "reasons": [], "bboxes": [], "rows": [], "last": None,
           "feats": [], "present": []}
    if kind == "folder":
        for a in range(start, stop, KEYFRAME_INTERVAL):
            b = min(a + KEYFRAME_INTERVAL, stop)
            _segment(out, a, [(i + 1, None, files[i], None) for i in range(a, b)], chunk)
    else:
        items, a = [], start
        for item in _video_part(path, start, stop):
            items.append(item)
            if len(items) == KEYFRAME_INTERVAL:
                _segment(out, a, items, chunk)
                a, items = a + KEYFRAME_INTERVAL, []
        if items:
            _segment(out, a, items, chunk)
    _flush(out)
    rows = out.pop("rows")
    del out["feats"], out["present"]
    out["rows"] = {k: np.concatenate([r[k] for r in rows]) for k in rows[0]} if rows else {}
    return out


def _segment(out, start, items, chunk):
    from hmmgait.run.streaming import _segment_batch

    w = _W
    numbers, images, bboxes, reasons, errors, feats, _ = _segment_batch(
        start, items, w["params"], w["homography"], "hog")
    for number, img, err in zip(numbers, images, errors):
        if err is not None:         # the serial reader says what is wrong, and where
            raise _BadFrame(f"frame {number}: {err}")
        if img is not None:
            out["last"] = (number, img)
    out["numbers"].extend(numbers)
    out["reasons"].extend(reasons)
    out["bboxes"].extend(bboxes)
    out["present"].extend(im is not None for im in images)
    if feats is not None:
        out["feats"].append(feats)
    if len(out["present"]) >= chunk:
        _flush(out)


def _flush(out):
    from hmmgait.run.streaming import _score_rows

    if not out["present"]:
        return
    bank = _W["bank"]
    present = np.asarray(out["present"], bool)
    feats = np.concatenate(out["feats"]) if out["feats"] else np.zeros((0, bank.n_features))
    rows = _score_rows(bank, feats, present, c4=_W["c4"])
    rows["missing"] = ~present
    out["rows"].append(rows)
    out["feats"], out["present"] = [], []


def score_frames_parallel(source, bank, params: SegmentParams = SegmentParams(),
                          homography=None, workers: int = 2, c4: bool = True,
                          bank_spec: dict | None = None, parts_per_worker: int = 4,
                          blas_threads: int | None = 1, progress: bool = True,
                          skip_bad_frames: bool = False, log=None) -> ScoredSequence:
    """Score a long video (or image folder) with ``workers`` processes, each
    running the whole per-chunk pipeline on its parts (module docstring).

    Parameters
    ----------
    source : video file or image folder (a path); anything else — arrays,
        synth folders with labels are fine too as folders — or a video that
        cannot be split exactly is scored by
        :func:`hmmgait.run.streaming.score_frames`.
    bank : ClassifierBank (HOG features).
    bank_spec : :func:`hmmgait.run.inputs.load_bank_spec` spec the workers
        load the bank from (cheaper than unpickling a large bank); None: the
        bank is sent to each worker once.
    workers : processes (started once for the whole video).
    c4 : also score the C4s (False: C64 only, enough for the HMM decoders).
    parts_per_worker : parts per worker (load balance against one seek each).
    skip_bad_frames : as score_frames (a video with unreadable frames is
        scored by score_frames, which reports or skips them).

    Returns
    -------
    ScoredSequence — equal to ``score_frames(source, bank, params, …)``'s.
    """
    from pathlib import Path

    from hmmgait.run.streaming import score_frames
    from hmmgait.util.progress import progress_bar
    from hmmgait.vision.frames import FolderSource, VideoSource, open_frames

    def serial(why, n_workers=workers):
        if log is not None and why:
            log(f"[parallel] {why}: scoring in {n_workers} streaming worker(s) instead")
        return score_frames(source, bank, params, homography=homography, workers=n_workers,
                            progress=progress, c4=c4 or not bank.has_c64,
                            blas_threads=blas_threads, skip_bad_frames=skip_bad_frames)

    if int(workers) < 1:
        raise ValueError(f"workers must be ≥ 1, got {workers}")
    if not c4 and not bank.has_c64:
        raise ValueError("this bank has no C64: its C4s must be scored (c4=True)")
    src = open_frames(source)
    if skip_bad_frames:
        return serial(None)
    if isinstance(src, FolderSource):
        kind, path, files, total = "folder", str(src.path), [str(f) for f in src.files], len(src)
    elif isinstance(src, VideoSource):
        kind, path, files, total = "video", str(src.path), None, len(src)
    else:
        return serial(None)
    if total <= 0:
        return serial("the container gives no frame count")
    if int(workers) == 1:
        return serial(None)
    t0 = time.perf_counter()
    parts = plan_parts(total, workers, parts_per_worker)
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    import tempfile

    ctx = mp.get_context("spawn")        # the parent may already run JAX's or BLAS's threads
    tmp = tempfile.TemporaryDirectory(prefix="hmmgait-bank-")
    try:
        spec = bank_spec if bank_spec is not None else _share_bank(bank, tmp.name)
    except ValueError as exc:                 # a learner with no linear weights
        tmp.cleanup()
        return serial(f"the bank cannot be saved for the workers ({exc})")
    bar = progress_bar(total, "scoring", progress)
    got, failure = [], None
    try:
        init = (spec, params, homography, c4, blas_threads)
        with _one_thread_env() if blas_threads is not None else _nothing(), \
                ProcessPoolExecutor(max_workers=int(workers), mp_context=ctx, initializer=_init,
                                    initargs=init) as pool:
            futures = [pool.submit(_work, kind, path, a, b, files) for a, b in parts]
            for f in futures:                     # in order; later parts finish meanwhile
                try:
                    got.append(f.result())
                except _SeekError as exc:         # parts not started yet are dropped
                    failure = exc
                    pool.shutdown(wait=False, cancel_futures=True)
                    break
                bar.update(len(got[-1]["numbers"]))
    finally:
        bar.close()
        tmp.cleanup()
    if failure is not None:
        # a bad frame: the stream in this process names it (its error path
        # leaves no worker pool behind)
        return serial(f"{Path(path).name}: {failure}",
                      1 if isinstance(failure, _BadFrame) else workers)
    if kind == "video":
        # frames past the announced count (a container's count is only a hint)
        import cv2
        cap = cv2.VideoCapture(path)
        cap.set(cv2.CAP_PROP_POS_FRAMES, total)
        ok, _ = cap.read()
        cap.release()
        if ok:
            return serial(f"{Path(path).name} has more frames than the {total} it announces")
    rows = {k: np.concatenate([g["rows"][k] for g in got if g["rows"]])
            for k in got[0]["rows"]}
    numbers = np.asarray([n for g in got for n in g["numbers"]], np.int64)
    reasons = [r for g in got for r in g["reasons"]]
    bboxes = [b for g in got for b in g["bboxes"]]
    images = {}
    last = [g["last"] for g in got if g["last"] is not None]
    if last:
        number, img = last[-1]
        images[int(np.flatnonzero(numbers == number)[0])] = img
    S = bank.state_space.n_states
    arrays = ScoreArrays(
        c4_loss=rows.get("c4_loss"), c4_log_proba=rows.get("c4_log_proba"),
        c64_loss=rows.get("c64_loss"), c64_log_proba=rows.get("c64_log_proba"),
        class_log_prior=np.asarray(bank.class_log_prior_, float), missing=rows["missing"],
        c4_learners=max(bank.c4_n_learners(s) for s in range(S)),
        c64_learners=bank.c64_n_learners if bank.has_c64 else None)
    fps = getattr(src, "fps", None)
    fps = float(fps) if fps is not None and np.isfinite(fps) and fps > 0 else None
    from hmmgait.run.streaming import _params_dict
    info = {"source": str(source), "segment_params": _params_dict(params),
            "homography": None if homography is None else np.asarray(homography).tolist(),
            "features": "hog", "scoring_seconds": time.perf_counter() - t0,
            "parallel": {"workers": int(workers), "parts": len(parts)}}
    from hmmgait.run.ground import source_geometry
    info.update(source_geometry(src))
    return ScoredSequence(arrays=arrays, frame_numbers=numbers, reasons=reasons, bboxes=bboxes,
                          fps=fps, images=images, info=info)
