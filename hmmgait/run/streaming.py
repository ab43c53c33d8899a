"""Frames → segmentation → features → bank scores, in chunks, in bounded memory.

    frames ─► (homography) ─► segment (window search) ─► HOG ─► bank scores ─┐
       └──────── chunk of ``chunk`` frames; its features are dropped once scored ◄┘

:func:`score_frames` keeps only what decoders and outputs need per frame
(:class:`ScoreArrays`: C4 losses and probabilities, C64 losses and
posteriors — about 5 KB a frame — plus the frame number, missing flag,
reason and the person's box), so memory grows with the number of frames
by those few KB only, whatever the video's resolution.  The result is the
same as :func:`hmmgait.run.pipeline.extract_features` followed by
:func:`score_features` (same segmentation, same features, same bank calls).

``workers > 1`` segments and featurises batches of frames in worker
processes, in order; batches start on the segmentation's whole-frame
keyframes, so the result does not depend on the number of workers.
:func:`decode_scored` runs a decoder on the scores and integrates the path
(``hmmgait decode``: :func:`hmmgait.run.decode_video.decode_video`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time
from typing import Callable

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


def _featuriser(features) -> Callable[[np.ndarray], np.ndarray]:
    """(N, 160, 96) uint8 images → (N, D) features."""
    if callable(features):
        return features
    if features == "hog":
        from hmmgait.vision.hog import hog_matlab
        return hog_matlab
    if features == "cnn":
        raise ValueError("features 'cnn' need a CNN extractor of the RGB crop, not a name: "
                         "pass hmmgait.vision.cnn.load_extractor(FILE) (or the one a CNN model "
                         "folder holds, hmmgait.run.cnn_workflow.load_cnn_models)")
    raise ValueError(f"features must be 'hog', 'cnn' or a callable, got {features!r}")


def _featurise(fn, images: np.ndarray) -> np.ndarray:
    got = np.asarray(fn(images), dtype=float)
    if got.ndim != 2 or got.shape[0] != images.shape[0]:
        raise ValueError(f"feature extractor returned shape {got.shape} for "
                         f"{images.shape[0]} silhouettes")
    return got


def _score_rows(bank, feats: np.ndarray, present: np.ndarray, c4: bool = True) -> dict:
    """Score rows of one chunk: ``feats`` (n present, D) for the ``present``
    rows; zeros on the others.  The only place a bank scores features for
    decoding (chunks while streaming, :func:`score_features` in one go)."""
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


def _worker_init(params, homography, features, crop_size=None):
    _WORKER.update(params=params, homography=homography, features=features, crop_size=crop_size)


def _segment_batch(start: int, items, params, homography, features, skip_bad: bool = True,
                   crop_size=None):
    """Segment (and, for HOG, featurise) one batch of frames.

    ``items``: list of (number, rgb or None, path or None, error or None);
    a path is read here.  Returns (numbers, images or None per frame,
    bboxes, reasons, errors, features (k, D) of the present frames or None,
    crops or None): with ``crop_size`` (a CNN's input (rows, cols)) also the
    person's RGB crop per frame (None where missing), cut from the frame the
    box was found in.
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
    images, bboxes, reasons, crops = [], [], [], []
    for k, (seg, err) in enumerate(zip(segment_video(frames, params, start=start), errors)):
        if seg is None:
            seg = Segmentation(None, reason=err or "unreadable frame")
        img = crop = None
        if seg.silhouette is not None:
            img = seg.image if seg.image is not None else seg.silhouette.astype(np.uint8) * 255
            if crop_size is not None:
                from hmmgait.vision.cnn import person_crop
                crop = person_crop(frames[k], seg.bbox, crop_size)
        images.append(img)
        crops.append(crop)
        bboxes.append(seg.bbox)
        reasons.append(seg.reason)
    feats = None
    if features == "hog":
        from hmmgait.vision.hog import hog_matlab
        present = [im for im in images if im is not None]
        feats = hog_matlab(np.stack(present)) if present else None
    return numbers, images, bboxes, reasons, errors, feats, (crops if crop_size else None)


def _worker_batch(start, items):
    w = _WORKER
    return _segment_batch(start, items, w["params"], w["homography"], w["features"],
                          crop_size=w["crop_size"])


def _source_times(src):
    """Per-frame times (s) of a source that is read in workers: from its rate."""
    fps = getattr(src, "fps", None)
    return lambda i: (i - 1) / fps if fps else float("nan")


def _batches(src, batch: int, read_in_worker: bool, times: list | None = None):
    """(start position, items) batches of ``batch`` consecutive frames; each
    frame's time (s, the container's timestamp where it has one) is appended
    to ``times`` as it is read."""
    items, start = [], 0
    times = [] if times is None else times
    if read_in_worker:
        at = _source_times(src)
        for i, path in enumerate(src.files, start=1):
            items.append((i, None, str(path), None))
            times.append(at(i))
            if len(items) == batch:
                yield start, items
                start, items = start + batch, []
    else:
        for number, rgb, error, t in src.iter_timed():
            items.append((number, rgb, None, error if rgb is None else None))
            times.append(float(t))
            if len(items) == batch:
                yield start, items
                start, items = start + batch, []
    if items:
        yield start, items


def _segmented(src, params, homography, features, workers: int, batch: int,
               times: list | None = None, crop_size=None):
    """Yield per-batch results of :func:`_segment_batch`, in order (frame
    times appended to ``times``)."""
    from hmmgait.vision.frames import FolderSource

    read_in_worker = workers > 1 and isinstance(src, FolderSource)
    batches = _batches(src, batch, read_in_worker, times)
    if workers <= 1:
        for start, items in batches:
            yield _segment_batch(start, items, params, homography, features, crop_size=crop_size)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    # spawn, not fork: the parent may already run JAX's or BLAS's threads
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                             initargs=(params, homography, features, crop_size)) as pool:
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
    features : "hog", a CNN extractor (``crop_rgb`` + ``input_size``,
        :class:`hmmgait.vision.cnn.CNNExtractor`: it reads the person's RGB
        crops) or a callable (N, 160, 96) uint8 → (N, D)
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
    from hmmgait.vision.frames import open_frames

    if int(workers) < 1:
        raise ValueError(f"workers must be ≥ 1, got {workers}")
    if int(chunk) < 1:
        raise ValueError(f"chunk must be ≥ 1, got {chunk}")
    if not c4 and not bank.has_c64:
        raise ValueError("this bank has no C64: its C4s must be scored (c4=True)")
    if isinstance(features, str) and features == "hog" and hasattr(bank, "feature_info_"):
        # a bank trained on other features is refused before any frame is read
        from hmmgait.vision.hog import hog_length
        check_bank_features(bank, "hog", hog_length(params.out_shape))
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
    hog_in_workers = isinstance(features, str) and features == "hog"
    crop_size = (tuple(features.input_size) if getattr(features, "crop_rgb", None) is not None
                 else None)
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
    times = []
    for nums, imgs, boxes, why, errors, feats, crops in _segmented(
            src, params, homography, features if hog_in_workers else None, int(workers), batch,
            times, crop_size):
        for k, (number, img, box, reason, error) in enumerate(zip(nums, imgs, boxes, why,
                                                                   errors)):
            if error is not None and not skip_bad_frames:
                raise FrameError(f"frame {number}: {error}", frame=number)
            t = len(numbers)
            numbers.append(number)
            reasons.append(reason)
            bboxes.append(box)
            pend_present.append(img is not None)
            # a CNN reads the crop; HOG's image (kept for the figure) either way
            pend_imgs.append(None if hog_in_workers else (crops[k] if crops else img))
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
    arrays = _arrays(bank, {k: acc.get(k) for k in ("c4_loss", "c4_log_proba", "c64_loss",
                                                    "c64_log_proba")}, acc.get("missing"))
    # read after the pass: a video's rate is then measured on every frame's timestamp
    fps = getattr(src, "fps", None)
    fps = float(fps) if fps is not None and np.isfinite(fps) and fps > 0 else None
    times_s = np.asarray(times[:len(numbers)], float)
    info = {"source": str(source) if isinstance(source, (str, bytes)) or hasattr(
                source, "__fspath__") else type(source).__name__,
            "segment_params": _params_dict(params),
            "homography": None if homography is None else np.asarray(homography).tolist(),
            "features": (features if isinstance(features, str) else
                         "cnn" if crop_size is not None else "callable"),
            "scoring_seconds": time.perf_counter() - t0}
    from hmmgait.run.ground import source_geometry
    info.update(source_geometry(src))      # the path's camera, also for a decode of the scores
    return ScoredVideo(arrays=arrays, frame_numbers=np.asarray(numbers, np.int64),
                       reasons=reasons, bboxes=bboxes, fps=fps, images=images, info=info,
                       times_s=times_s if np.isfinite(times_s).any() else None)


def _params_dict(params: SegmentParams) -> dict:
    from dataclasses import asdict
    d = asdict(params)
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def needs_c4(decoder, options: dict | None = None) -> bool:
    """Whether ``decoder`` (a configuration, or a registry name with its
    ``options``) may ask for C4 scores: what the configuration declares
    (``needs``)."""
    from hmmgait.decode.registry import needs

    return "c4" in needs(decoder, options)


def _arrays(bank, rows: dict, missing: np.ndarray) -> ScoreArrays:
    S = bank.state_space.n_states
    return ScoreArrays(
        c4_loss=rows.get("c4_loss"), c4_log_proba=rows.get("c4_log_proba"),
        c64_loss=rows.get("c64_loss"), c64_log_proba=rows.get("c64_log_proba"),
        class_log_prior=np.asarray(bank.class_log_prior_, float), missing=missing,
        c4_learners=max(bank.c4_n_learners(s) for s in range(S)),
        c64_learners=bank.c64_n_learners if bank.has_c64 else None)


def score_features(bank, features, missing=None, c4: bool = True) -> ScoreArrays:
    """Score every present frame of an in-memory feature matrix with every
    classifier of ``bank`` once (the same bank calls as streaming).

    ``features`` (T, D) (rows of missing frames are ignored), ``missing`` (T,)
    bool or None.  ``.to_scores()`` gives the score source for decoders; its
    costs still charge each decoder what it would cost on its own (6 learners
    per C4 call, the C64's learners per C64 call), so several decoders can
    share one scoring pass.
    """
    from hmmgait.errors import HmmgaitError

    X = np.asarray(features, dtype=float)
    if X.ndim != 2:
        raise HmmgaitError(f"features must be (n_frames, n_features), got shape {X.shape}")
    T = X.shape[0]
    miss = np.zeros(T, bool) if missing is None else np.asarray(missing, bool)
    if miss.shape != (T,):
        raise HmmgaitError(f"missing must have shape ({T},), got {miss.shape}")
    present = ~miss
    return _arrays(bank, _score_rows(bank, X[present], present, c4=c4), miss)


def scored_from_feature_set(fs, bank) -> ScoredVideo:
    """A :class:`ScoredVideo` from an in-memory FeatureSet (one scoring pass)."""
    arrays = score_features(bank, fs.features, fs.missing)
    return ScoredVideo(arrays=arrays, frame_numbers=np.asarray(fs.frame_numbers, np.int64),
                       reasons=list(fs.reasons),
                       bboxes=list(fs.bboxes or [None] * arrays.n_frames), fps=fs.fps)


@dataclass(frozen=True)
class ScoredRun:
    """What :func:`decode_scored` produced: the scored sequence it decoded, the
    decoding, its trajectory and the score source."""

    feature_set: ScoredVideo       # frame numbers, missing, reasons, boxes, kept images
    decoding: object
    trajectory: object
    scores: object


def decode_scored(scored: ScoredVideo, decoder="dcs", state_space=None, init_state=None,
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


def check_bank_features(bank, name: str, length: int | None) -> None:
    """Refuse a bank trained on other features than ``name`` (``length`` values per frame).

    Raises :class:`~hmmgait.errors.HmmgaitError` naming the bank's folder, what
    it was trained on and what this run computes.
    """
    from hmmgait.errors import HmmgaitError
    src = getattr(bank, "source_", None) or "the classifier bank"
    info = getattr(bank, "feature_info_", None) or {}
    trained = info.get("name")
    if trained not in (None, "unknown") and trained != name:
        raise HmmgaitError(f"{src}: the bank was trained on {trained!r} features "
                           f"({bank.n_features} values per frame), this run computes {name!r} "
                           "features: use a bank trained on them")
    if length is not None and int(length) != bank.n_features:
        raise HmmgaitError(f"{src}: the bank expects {bank.n_features} feature values per frame "
                           f"({trained or 'unknown'} features), the {name} features here have "
                           f"{int(length)} (other extractor or segmentation settings?)")
