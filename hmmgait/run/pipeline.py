"""Features in memory, for the jobs that need the features themselves.

    frames ─► (homography) ─► segment ─► HOG / CNN ─► FeatureSet
    masks  ─────────────────► segment ─► HOG / CNN ─► FeatureSet   (training)

Decoding never goes through here: a video is scored while streaming
(:func:`hmmgait.run.streaming.score_frames`, HOG and CNN alike, or the people
front end) into a :class:`~hmmgait.run.sequence.ScoredSequence`, the one
boundary to the decoders (:func:`hmmgait.run.streaming.decode_scored`,
:func:`hmmgait.run.decode_video.decode_video` for ``hmmgait decode``).
:func:`extract_features` (a frame source → :class:`FeatureSet`, missing
observations flagged) serves training and the experiments that alter
features; :func:`features_from_masks` does the same for ground-truth masks.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

# the feature and bank checks live with the streamed front end (re-exported here)
from hmmgait.run.streaming import _featuriser, check_bank_features  # noqa: F401
from hmmgait.util.progress import progress as progress_bar
from hmmgait.vision.hog import hog_length, hog_matlab
from hmmgait.vision.segment import (Segmentation, SegmentParams, _segment_mask, segment_frame,
                                    segment_mask, segment_video)


@dataclass(frozen=True)
class FeatureSet:
    """Per-frame features of a video.

    Attributes
    ----------
    features : (T, D) float64 — zeros on missing frames.
    missing : (T,) bool — frames with no observation.
    silhouettes : (T, 160, 96) bool — all False on missing frames.
    reasons : list of T str or None — why a frame is missing.
    frame_numbers : (T,) int — 1-based input frame numbers.
    images : (T, 160, 96) uint8 or None — the exact grey-level images HOG saw.
    bboxes : list of T (x, y, w, h) or None — the person's box in the frame.
    fps : float or None — the source's frame rate where it reports one.
    """

    features: np.ndarray
    missing: np.ndarray
    silhouettes: np.ndarray
    reasons: list
    frame_numbers: np.ndarray
    images: np.ndarray | None = None
    bboxes: list = field(default_factory=list)
    fps: float | None = None

    @property
    def n_frames(self) -> int:
        return int(self.missing.shape[0])

    def image(self, t: int):
        """The (160, 96) image the features were computed from at frame index
        ``t`` (the silhouette where no grey-level image was kept); the same
        accessor as a streamed :class:`~hmmgait.run.streaming.ScoredVideo`'s."""
        return self.silhouettes[int(t)] if self.images is None else self.images[int(t)]




def _assemble(segs, numbers, params: SegmentParams, features) -> FeatureSet:
    T = len(segs)
    shape = params.out_shape
    images = np.zeros((T,) + shape, np.uint8)
    missing = np.zeros(T, bool)
    reasons = []
    for t, s in enumerate(segs):
        if s.silhouette is None:
            missing[t] = True
        else:
            images[t] = s.image if s.image is not None else s.silhouette.astype(np.uint8) * 255
        reasons.append(s.reason)
    fn = _featuriser(features)
    present = np.flatnonzero(~missing)
    if present.size:
        got = np.asarray(fn(images[present]), dtype=float)
        if got.ndim != 2 or got.shape[0] != present.size:
            raise ValueError(f"feature extractor returned shape {got.shape} for "
                             f"{present.size} silhouettes")
        if present.size == T:          # nothing missing: no second (T, D) copy
            feats = got
        else:
            feats = np.zeros((T, got.shape[1]))
            feats[present] = got
    else:                       # nothing observed: keep the feature width where known
        feats = np.zeros((T, hog_length(shape) if features == "hog" else 0))
    return FeatureSet(features=feats, missing=missing, silhouettes=images >= 128,
                      reasons=reasons, frame_numbers=np.asarray(numbers, np.int64),
                      images=images, bboxes=[s.bbox for s in segs])


def extract_features(source, params: SegmentParams = SegmentParams(), homography=None,
                     features="hog", progress: bool = True,
                     skip_bad_frames: bool = False) -> FeatureSet:
    """Segment every frame of ``source`` and compute its features, keeping them.

    The frames go through the same streamed front end as decoding
    (:func:`hmmgait.run.streaming.score_frames`: the same segmentation
    batches, HOG or CNN crops), collected instead of scored.

    Parameters
    ----------
    source : frame source, path (video / folder / synth folder) or (T, H, W, 3) array
    params : SegmentParams
    homography : (3, 3) or None
        Perspective correction applied to each frame before segmentation.
    features : "hog", a callable (N, 160, 96) uint8 → (N, D), or a CNN extractor
        with ``crop_rgb(rgb, bbox)`` (:class:`hmmgait.vision.cnn.CNNExtractor`):
        it gets the person's RGB crops instead of the silhouettes
    progress : bool — tqdm bar (only on a terminal).
    skip_bad_frames : bool — unreadable frames become missing observations.

    Returns
    -------
    FeatureSet; a frame with no person, or an unreadable one (when skipped),
    is a missing observation with its reason.
    """
    from hmmgait.run.streaming import _featurise, _segmented
    from hmmgait.vision.frames import open_frames
    from hmmgait.vision.segment import KEYFRAME_INTERVAL

    src = open_frames(source, skip_bad_frames=skip_bad_frames)
    try:
        total = len(src)
    except TypeError:
        total = None
    hog = isinstance(features, str) and features == "hog"
    crop_size = (tuple(features.input_size) if getattr(features, "crop_rgb", None) is not None
                 else None)
    fn = None if (hog or crop_size is not None) else _featuriser(features)
    numbers, imgs, bboxes, reasons, hog_parts, crops = [], [], [], [], [], []
    bar = progress_bar(None, total, "segmenting", progress) if progress else None
    if not hasattr(bar, "update"):
        bar = None
    for nums, images, boxes, why, _errors, feats, crs in _segmented(
            src, params, homography, "hog" if hog else None, 1, KEYFRAME_INTERVAL,
            crop_size=crop_size):
        numbers += nums
        imgs += images
        bboxes += boxes
        reasons += why
        if feats is not None:
            hog_parts.append(feats)
        if crs:
            crops += [c for c in crs if c is not None]
        if bar is not None:
            bar.update(len(nums))
    if bar is not None:
        bar.close()
    if not numbers:
        raise ValueError(f"{source}: no frames")
    T, shape = len(numbers), params.out_shape
    images = np.zeros((T,) + shape, np.uint8)
    missing = np.array([im is None for im in imgs], bool)
    for t, im in enumerate(imgs):
        if im is not None:
            images[t] = im
    present = np.flatnonzero(~missing)
    if present.size:
        if hog:
            got = np.concatenate(hog_parts).astype(float)
        elif crop_size is not None:
            got = _featurise(features, np.stack(crops))
        else:
            got = _featurise(fn, images[present])
        if present.size == T:          # nothing missing: no second (T, D) copy
            feats = got
        else:
            feats = np.zeros((T, got.shape[1]))
            feats[present] = got
    else:                       # nothing observed: keep the feature width where known
        feats = np.zeros((T, hog_length(shape) if hog else 0))
    fs = FeatureSet(features=feats, missing=missing, silhouettes=images >= 128,
                    reasons=reasons, frame_numbers=np.asarray(numbers, np.int64),
                    images=images, bboxes=bboxes)
    fps = getattr(src, "fps", None)
    if fps is not None and np.isfinite(fps) and fps > 0:
        fs = replace(fs, fps=float(fps))
    return fs


def features_from_masks(masks, params: SegmentParams = SegmentParams(), features="hog",
                        homography=None, progress: bool = True) -> FeatureSet:
    """FeatureSet from full-frame ground-truth person masks (T, H, W) bool
    (training on the synthetic benchmark); same steps as for frames after
    thresholding."""
    from hmmgait.synth.result import CroppedMasks
    from hmmgait.vision.perspective import warp_mask

    if getattr(features, "crop_rgb", None) is not None:
        raise ValueError("CNN features need the RGB frames, not masks only: use "
                         "hmmgait.run.cnn_workflow.crops_from_synth")
    if isinstance(masks, CroppedMasks) and homography is None and params.roi is None:
        # the person's box with room for the smoothing margin: outside it the
        # mask is all False, so segmenting it gives the whole frame's result
        pad = int(params.margin) + 2
        segs = []
        for t in progress_bar(range(len(masks)), len(masks), "silhouettes", progress):
            sub, r0, c0 = masks.region(t, pad)
            segs.append(_segment_mask(sub, params, r0, c0))
        return _assemble(segs, np.arange(1, len(segs) + 1), params, features)
    m = masks if isinstance(masks, CroppedMasks) else np.asarray(masks)
    if m.ndim != 3:
        raise ValueError(f"masks must be (T, H, W), got shape {m.shape}")
    segs = [segment_mask(warp_mask(mk, homography) if homography is not None else mk, params)
            for mk in progress_bar(iter(m) if isinstance(m, CroppedMasks) else m.astype(bool),
                                   len(m), "silhouettes", progress)]
    return _assemble(segs, np.arange(1, len(segs) + 1), params, features)
