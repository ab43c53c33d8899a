"""Frames → segmentation → features → bank scores, in chunks, in bounded memory.

    frames ─► (homography) ─► segment (window search) ─► HOG ─► bank scores ─┐
       └──────── chunk of ``chunk`` frames; its features are dropped once scored ◄┘

:func:`score_frames` keeps only what decoders and outputs need per frame
(:class:`ScoreArrays`: C4 losses and probabilities, C64 losses and
posteriors — about 5 KB a frame — plus the frame number, missing flag,
reason and the person's box), so memory grows with the number of frames
by those few KB only, whatever the video's resolution.  The result is the
same as :func:`hmmgait.run.pipeline.extract_features` followed by
:func:`hmmgait.decode.scores.precompute_scores` (same segmentation, same
features, same bank calls).

``workers > 1`` segments and featurises batches of frames in worker
processes, in order; batches start on the segmentation's whole-frame
keyframes, so the result does not depend on the number of workers.
:func:`decode_scored` runs a decoder on the scores and integrates the path
(what :func:`hmmgait.run.pipeline.decode_frames` does after its features).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np

# the scored-sequence types live in run/sequence.py: the one boundary
# between the front end and the decoders
from hmmgait.run.sequence import ScoreArrays, ScoredSequence
from hmmgait.util.progress import progress as progress_bar
from hmmgait.vision.segment import KEYFRAME_INTERVAL, Segmentation, SegmentParams


# the old name of the scored-sequence type
ScoredVideo = ScoredSequence


class _Accumulator:
    """Per-frame rows appended chunk by chunk: preallocated when the length is
    known (no second copy when the video ends), else concatenated at the end."""

    def __init__(self, total):
        self.total = total
        self.parts: dict[str, list] = {}
        self.full: dict[str, np.ndarray] = {}
        self.n = 0

    def add(self, rows: dict, n: int):
        for k, v in rows.items():
            if self.total is not None and self.n + n <= self.total:
                if k not in self.full:
                    self.full[k] = np.zeros((self.total,) + v.shape[1:], v.dtype)
                self.full[k][self.n:self.n + n] = v
            else:
                self.parts.setdefault(k, []).append(v)
        if self.total is not None and self.n + n > self.total:
            self._spill()
        self.n += n

    def _spill(self):
        # more frames than announced (a video's count is only a hint): fall back
        for k, arr in self.full.items():
            self.parts.setdefault(k, []).insert(0, arr[:self.n])
        self.full, self.total = {}, None

    def get(self, key):
        if key in self.full:
            return self.full[key][:self.n]
        parts = self.parts.get(key)
        return np.concatenate(parts) if parts else None


def _featurise(fn, images: np.ndarray) -> np.ndarray:
    got = np.asarray(fn(images), dtype=float)
    if got.ndim != 2 or got.shape[0] != images.shape[0]:
        raise ValueError(f"feature extractor returned shape {got.shape} for "
                         f"{images.shape[0]} silhouettes")
    return got


def _score_rows(bank, feats: np.ndarray, present: np.ndarray, c4: bool = True) -> dict:
    """Score rows of one chunk (the same bank calls as ``precompute_scores``)."""
    n, S = present.size, bank.state_space.n_states
    idx = np.flatnonzero(present)
    rows = {}
    if c4:
        rows = {"c4_loss": np.zeros((n, S, 4)), "c4_log_proba": np.zeros((n, S, 4))}
    if bank.has_c64:
        rows["c64_loss"], rows["c64_log_proba"] = np.zeros((n, S)), np.zeros((n, S))
    if idx.size:
        if c4:
            rows["c4_loss"][idx], rows["c4_log_proba"][idx] = bank.c4_scores(feats)
        if bank.has_c64:
            rows["c64_loss"][idx], rows["c64_log_proba"][idx] = bank.c64_scores(feats)
    return rows


# -------------------------------------------------------- worker processes
_WORKER = {}


def _worker_init(params, homography, features):
    _WORKER.update(params=params, homography=homography, features=features)


def _segment_batch(start: int, items, params, homography, features, skip_bad: bool = True):
    """Segment (and, for HOG, featurise) one batch of frames.

    ``items``: list of (number, rgb or None, path or None, error or None);
    a path is read here.  Returns (numbers, images or None per frame,
    bboxes, reasons, errors, features (k, D) of the present frames or None).
    """
    from hmmgait.errors import FrameError
    from hmmgait.vision.frames import read_image
    from hmmgait.vision.perspective import warp_image
    from hmmgait.vision.segment import segment_video

    numbers, frames, errors = [], [], []
    for number, rgb, path, error in items:
        if rgb is None and path is not None and error is None:
            try:
                rgb = read_image(path)
            except FrameError as exc:
                from pathlib import Path
                error = f"{Path(path).name} is unreadable: {exc}"
        if rgb is not None and homography is not None:
            rgb = warp_image(rgb, homography)
        numbers.append(number)
        frames.append(rgb)
        errors.append(error)
    images, bboxes, reasons = [], [], []
    for seg, err in zip(segment_video(frames, params, start=start), errors):
        if seg is None:
            seg = Segmentation(None, reason=err or "unreadable frame")
        img = None
        if seg.silhouette is not None:
            img = seg.image if seg.image is not None else seg.silhouette.astype(np.uint8) * 255
        images.append(img)
        bboxes.append(seg.bbox)
        reasons.append(seg.reason)
    feats = None
    if features == "hog":
        from hmmgait.vision.hog import hog_matlab
        present = [im for im in images if im is not None]
        feats = hog_matlab(np.stack(present)) if present else None
    return numbers, images, bboxes, reasons, errors, feats


def _worker_batch(start, items):
    w = _WORKER
    return _segment_batch(start, items, w["params"], w["homography"], w["features"])


def _batches(src, batch: int, read_in_worker: bool):
    """(start position, items) batches of ``batch`` consecutive frames."""
    items, start = [], 0
    if read_in_worker:
        for i, path in enumerate(src.files, start=1):
            items.append((i, None, str(path), None))
            if len(items) == batch:
                yield start, items
                start, items = start + batch, []
    else:
        for number, rgb, error in src:
            items.append((number, rgb, None, error if rgb is None else None))
            if len(items) == batch:
                yield start, items
                start, items = start + batch, []
    if items:
        yield start, items


def _segmented(src, params, homography, features, workers: int, batch: int):
    """Yield per-batch results of :func:`_segment_batch`, in order."""
    from hmmgait.vision.frames import FolderSource

    read_in_worker = workers > 1 and isinstance(src, FolderSource)
    batches = _batches(src, batch, read_in_worker)
    if workers <= 1:
        for start, items in batches:
            yield _segment_batch(start, items, params, homography, features)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    # spawn, not fork: the parent may already run JAX's or BLAS's threads
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                             initargs=(params, homography, features)) as pool:
        pending = []
        for start, items in batches:
            pending.append(pool.submit(_worker_batch, start, items))
            while len(pending) > 2 * workers:       # bounded: frames wait in at most 2×
                yield pending.pop(0).result()
        for f in pending:
            yield f.result()


def score_frames(source, bank, params: SegmentParams = SegmentParams(), homography=None,
                 features="hog", chunk: int = 256, workers: int = 1, progress: bool = True,
                 skip_bad_frames: bool = False, keep_images="last",
                 blas_threads: int | None = 1, c4: bool = True) -> ScoredVideo:
    """Score every frame of ``source`` with ``bank`` without keeping features.

    Parameters
    ----------
    source : frame source, path (video / folder / synth folder) or (T, H, W, 3) array
    bank : ClassifierBank
    params : SegmentParams
    homography : (3, 3) or None — perspective correction before segmentation.
    features : "hog", "cnn" or callable (N, 160, 96) uint8 → (N, D)
    chunk : int — frames featurised and scored together (memory ∝ chunk).
    workers : int — processes that read (image folders), segment and
        featurise frames; 1 does everything in this process.
    skip_bad_frames : bool — unreadable frames become missing observations.
    keep_images : "last", "all" or None — which HOG input images to keep.
    c4 : bool — also score the 64 C4s (False: the C64 only, enough for the
        HMM decoders and ``c64``; refused for a bank without C64).
    blas_threads : int or None
        BLAS threads for the bank's matrix products (None: the library's
        default).  One by default: on a busy 2-core machine multi-threaded
        OpenBLAS ran these products 2–100× slower than one thread (measured),
        and the other cores are better spent on segmentation workers.

    Returns
    -------
    ScoredVideo
    """
    from hmmgait.run.pipeline import _featuriser
    from hmmgait.vision.frames import open_frames

    if int(workers) < 1:
        raise ValueError(f"workers must be ≥ 1, got {workers}")
    if int(chunk) < 1:
        raise ValueError(f"chunk must be ≥ 1, got {chunk}")
    if not c4 and not bank.has_c64:
        raise ValueError("this bank has no C64: its C4s must be scored (c4=True)")
    src = open_frames(source, skip_bad_frames=skip_bad_frames)
    try:
        total = len(src)
    except TypeError:
        total = None
    fn = _featuriser(features)

    from contextlib import nullcontext

    from threadpoolctl import threadpool_limits

    limit = (nullcontext() if blas_threads is None
             else threadpool_limits(limits=int(blas_threads), user_api="blas"))
    with limit:
        return _score_loop(src, source, bank, params, homography, features, chunk, workers,
                           progress, skip_bad_frames, keep_images, total, fn, c4)


def _score_loop(src, source, bank, params, homography, features, chunk, workers, progress,
                skip_bad_frames, keep_images, total, fn, c4=True) -> ScoredVideo:
    from hmmgait.errors import FrameError

    D = bank.n_features
    hog_in_workers = features == "hog"
    acc = _Accumulator(total)
    numbers, reasons, bboxes, images = [], [], [], {}
    last = [None, None]
    pend_imgs, pend_feats, pend_present = [], [], []
    t0 = time.perf_counter()

    def flush():
        if not pend_present:
            return
        present = np.asarray(pend_present, bool)
        if hog_in_workers:
            feats = (np.concatenate(pend_feats) if pend_feats else np.zeros((0, D)))
        else:
            imgs = [im for im in pend_imgs if im is not None]
            feats = _featurise(fn, np.stack(imgs)) if imgs else np.zeros((0, D))
        if feats.shape[0] and feats.shape[1] != D:
            raise ValueError(f"the features have {feats.shape[1]} values per frame but the "
                             f"classifiers expect {D}")
        rows = _score_rows(bank, feats, present, c4=c4)
        rows["missing"] = ~present
        acc.add(rows, present.size)
        pend_imgs.clear(), pend_feats.clear(), pend_present.clear()

    bar = progress_bar(None, total, "scoring", progress) if progress else None
    if not hasattr(bar, "update"):          # no terminal: no bar
        bar = None
    batch = KEYFRAME_INTERVAL
    for nums, imgs, boxes, why, errors, feats in _segmented(
            src, params, homography, features if hog_in_workers else None, int(workers), batch):
        for number, img, box, reason, error in zip(nums, imgs, boxes, why, errors):
            if error is not None and not skip_bad_frames:
                raise FrameError(f"frame {number}: {error}", frame=number)
            t = len(numbers)
            numbers.append(number)
            reasons.append(reason)
            bboxes.append(box)
            pend_present.append(img is not None)
            pend_imgs.append(img if not hog_in_workers else None)
            if img is not None:
                last[:] = [t, img]
                if keep_images == "all":
                    images[t] = img
        if feats is not None:
            pend_feats.append(feats)
        if bar is not None:
            bar.update(len(nums))
        if len(pend_present) >= chunk:
            flush()
    flush()
    if bar is not None:
        bar.close()
    if not numbers:
        raise ValueError(f"{source}: no frames")
    if keep_images == "last" and last[0] is not None:
        images[last[0]] = last[1]
    S = bank.state_space.n_states
    missing = acc.get("missing")
    arrays = ScoreArrays(
        c4_loss=acc.get("c4_loss"), c4_log_proba=acc.get("c4_log_proba"),
        c64_loss=acc.get("c64_loss"), c64_log_proba=acc.get("c64_log_proba"),
        class_log_prior=np.asarray(bank.class_log_prior_, float), missing=missing,
        c4_learners=max(bank.c4_n_learners(s) for s in range(S)),
        c64_learners=bank.c64_n_learners if bank.has_c64 else None)
    fps = getattr(src, "fps", None)
    fps = float(fps) if fps is not None and np.isfinite(fps) and fps > 0 else None
    info = {"source": str(source) if isinstance(source, (str, bytes)) or hasattr(
                source, "__fspath__") else type(source).__name__,
            "segment_params": _params_dict(params),
            "homography": None if homography is None else np.asarray(homography).tolist(),
            "features": features if isinstance(features, str) else "callable",
            "scoring_seconds": time.perf_counter() - t0}
    return ScoredVideo(arrays=arrays, frame_numbers=np.asarray(numbers, np.int64),
                       reasons=reasons, bboxes=bboxes, fps=fps, images=images, info=info)


def _params_dict(params: SegmentParams) -> dict:
    from dataclasses import asdict
    d = asdict(params)
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def needs_c4(decoder: str) -> bool:
    """Whether decoder ``decoder`` (a registry name) may ask for C4 scores: what
    its configuration class declares (``needs``)."""
    from hmmgait.decode.registry import needs

    return "c4" in needs(decoder)


def scored_from_feature_set(fs, bank) -> ScoredVideo:
    """A :class:`ScoredVideo` from an in-memory FeatureSet (one scoring pass)."""
    present = ~np.asarray(fs.missing, bool)
    rows = _score_rows(bank, np.asarray(fs.features, float)[present], present)
    S = bank.state_space.n_states
    arrays = ScoreArrays(
        c4_loss=rows["c4_loss"], c4_log_proba=rows["c4_log_proba"],
        c64_loss=rows.get("c64_loss"), c64_log_proba=rows.get("c64_log_proba"),
        class_log_prior=np.asarray(bank.class_log_prior_, float), missing=~present,
        c4_learners=max(bank.c4_n_learners(s) for s in range(S)),
        c64_learners=bank.c64_n_learners if bank.has_c64 else None)
    return ScoredVideo(arrays=arrays, frame_numbers=np.asarray(fs.frame_numbers, np.int64),
                       reasons=list(fs.reasons), bboxes=list(fs.bboxes or [None] * len(present)),
                       fps=fs.fps)


@dataclass(frozen=True)
class ScoredRun:
    """What :func:`decode_scored` produced (fields as :class:`~hmmgait.run.pipeline.DecodeRun`)."""

    feature_set: ScoredVideo       # frame numbers, missing, reasons, boxes, kept images
    decoding: object
    trajectory: object
    scores: object


def decode_scored(scored: ScoredVideo, decoder: str = "dcs", state_space=None, init_state=None,
                  options: dict | None = None, step: float = 1.0) -> ScoredRun:
    """Run a decoder (name or configuration) on a scored video and integrate its
    path, through the one run path (:func:`hmmgait.run.decoder.run_decoder`: options
    checked by the decoder's configuration, the video's frame rate passed on)."""
    from hmmgait.run.decoder import run_decoder
    from hmmgait.graph.states import DEFAULT_STATE_SPACE

    state_space = state_space or DEFAULT_STATE_SPACE
    scores = scored.scores(state_space)
    run = run_decoder(scores, decoder, options=dict(options or {}),
                      init_state=None if init_state is None else int(init_state),
                      fps=scored.fps, step=step)
    dec, traj = run.decoding, run.trajectory
    return ScoredRun(feature_set=scored, decoding=dec, trajectory=traj, scores=scores)
