"""The one place that wires the stages for a video.

    frames ─► (homography) ─► segment ─► HOG ─► BankScores ─► decoder ─► trajectory

:func:`extract_features` turns a frame source into a :class:`FeatureSet`
(features per frame, with missing observations flagged instead of
crashing); :func:`features_from_masks` does the same for ground-truth
masks (training); :func:`decode_frames` runs everything and returns a
:class:`DecodeRun` (used by ``hmmgait decode``, ``evaluate`` and ``demo``).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from hmmgait.progress import progress as progress_bar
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




def _featuriser(features) -> Callable[[np.ndarray], np.ndarray]:
    """(N, 160, 96) uint8 images → (N, D) features."""
    if callable(features):
        return features
    if features == "hog":
        return hog_matlab
    if features == "cnn":
        try:
            from hmmgait.vision import cnn
        except ModuleNotFoundError as exc:
            raise ValueError("features 'cnn' are not available in this version "
                             "(hmmgait.vision.cnn is missing)") from exc
        fn = getattr(cnn, "cnn_features", None) or getattr(cnn, "extract_features", None)
        if fn is None:
            raise ValueError("hmmgait.vision.cnn has no cnn_features(images) function")
        return fn
    raise ValueError(f"features must be 'hog', 'cnn' or a callable, got {features!r}")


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
    """Segment every frame of ``source`` and compute its features.

    Parameters
    ----------
    source : frame source, path (video / folder / synth folder) or (T, H, W, 3) array
    params : SegmentParams
    homography : (3, 3) or None
        Perspective correction applied to each frame before segmentation.
    features : "hog", "cnn" or callable (N, 160, 96) uint8 → (N, D)
    progress : bool — tqdm bar (only on a terminal).
    skip_bad_frames : bool — unreadable frames become missing observations.

    Returns
    -------
    FeatureSet; a frame with no person, or an unreadable one (when skipped),
    is a missing observation with its reason.
    """
    from hmmgait.vision.frames import open_frames
    from hmmgait.vision.perspective import warp_image

    src = open_frames(source, skip_bad_frames=skip_bad_frames)
    try:
        total = len(src)
    except TypeError:
        total = None
    numbers, errors = [], []

    def frames():
        for number, rgb, error in progress_bar(src, total, "segmenting", progress):
            numbers.append(number)
            errors.append(error)
            yield None if rgb is None else (rgb if homography is None
                                            else warp_image(rgb, homography))

    # each frame is searched near the previous one's box (whole frame on keyframes)
    segs = [Segmentation(None, reason=errors[t] or "unreadable frame") if s is None else s
            for t, s in enumerate(segment_video(frames(), params))]
    if not segs:
        raise ValueError(f"{source}: no frames")
    fs = _assemble(segs, numbers, params, features)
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


def _check_options(decoder: str, options: dict) -> None:
    """Fail before the (slow) feature extraction on a misspelt decoder option."""
    import inspect

    from hmmgait.decode.registry import get

    sig = inspect.signature(get(decoder))
    if any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
        return
    unknown = sorted(set(options) - set(sig.parameters))
    if unknown:
        allowed = [n for n, p in sig.parameters.items()
                   if p.kind is p.KEYWORD_ONLY and n not in ("state_space",)]
        raise ValueError(f"decoder {decoder!r} has no option(s) {unknown}; its options are "
                         f"{allowed}")


@dataclass(frozen=True)
class DecodeRun:
    """Everything :func:`decode_frames` produced."""

    feature_set: FeatureSet
    decoding: object          # hmmgait.decode.result.Decoding
    trajectory: object        # hmmgait.trajectory.Trajectory
    scores: object            # the score source (evaluation counts)


def _accepts(decoder: str, name: str) -> bool:
    """True when registered decoder ``decoder`` takes keyword ``name``."""
    import inspect

    from hmmgait.decode.registry import get
    return name in inspect.signature(get(decoder)).parameters


def decode_frames(frames, bank, decoder: str = "dcs", params: SegmentParams = SegmentParams(),
                  init_state=None, homography=None, options: dict | None = None,
                  step: float = 1.0, progress: bool = True, skip_bad_frames: bool = False,
                  feature_set: FeatureSet | None = None) -> DecodeRun:
    """Frames → features → :class:`~hmmgait.decode.scores.BankScores` → decoder → path.

    Parameters
    ----------
    frames : frame source, path or array (ignored when ``feature_set`` is given)
    bank : ClassifierBank
    decoder : registry name (``dcs``, ``c64``, ``hmm-viterbi`` …)
    init_state : 0-based state before frame 1 (MATLAB label − 1) or None
    options : extra keyword options for the decoder
    step : trajectory step length
    """
    from hmmgait.decode.registry import decode
    from hmmgait.decode.scores import BankScores
    from hmmgait.trajectory import integrate_states

    _check_options(decoder, dict(options or {}))
    fs = feature_set or extract_features(frames, params, homography=homography,
                                         progress=progress, skip_bad_frames=skip_bad_frames)
    if fs.features.shape[1] != bank.n_features:
        raise ValueError(f"the features have {fs.features.shape[1]} values per frame but the "
                         f"classifiers expect {bank.n_features}")
    scores = BankScores(bank, fs.features, missing=fs.missing)
    opts = dict(options or {})
    if init_state is not None:
        opts["init_state"] = int(init_state)
    if fs.fps is not None and "fps" not in opts and _accepts(decoder, "fps"):
        opts["fps"] = fs.fps          # e.g. pf-heading's cadence prior is per frame
    try:
        dec = decode(decoder, scores, state_space=bank.state_space, **opts)
    except TypeError as exc:          # an option the decoder does not take
        if "argument" not in str(exc):
            raise
        raise ValueError(f"decoder {decoder!r} does not accept the options "
                         f"{sorted(opts)}: {exc}") from None
    traj = integrate_states(dec.states, step=step, state_space=bank.state_space,
                            heading_deg=dec.heading_deg)
    return DecodeRun(feature_set=fs, decoding=dec, trajectory=traj, scores=scores)
