"""Every person in a video, scored: frames → tracks → silhouettes → features → scores.

    observe_people (vision/tracking.py) ─► per track: mask ─► segment_mask (160×96)
        ─► HOG (or a callable) in chunks ─► bank scores ─► one ScoredSequence per track

One streaming pass: each track keeps only its score rows (a few KB a
frame) and the silhouettes waiting for their chunk; features are dropped
once scored (the same bank calls as ``run/streaming.py``).  A track's rows
run from its first to its last observed frame; rows where the person was
carried on the tracker's prediction (occluded, not detected) or where the
silhouette normalisation found no person are missing observations, with
the reason.
"""
from __future__ import annotations

from dataclasses import asdict, replace
import time

import numpy as np

from hmmgait.run.sequence import ScoreArrays, ScoredSequence
from hmmgait.vision.people import PeopleParams
from hmmgait.vision.segment import SegmentParams

PREDICTED_REASON = "person not seen: box carried on the tracker's prediction (occlusion or missed detection)"


class _TrackRows:
    """One track's rows while the video streams."""

    def __init__(self):
        self.indices, self.numbers, self.times = [], [], []
        self.boxes, self.foot, self.predicted, self.reasons = [], [], [], []
        self.present = []
        self.pending_imgs = []
        self.flushed = 0            # rows already scored
        self.chunks = []            # score-row dicts, consecutive
        self.last_image = None      # (row, image)

    def add(self, fo, person, image, reason):
        self.indices.append(fo.index)
        self.numbers.append(fo.frame_number)
        self.times.append(fo.time_s)
        self.boxes.append(tuple(int(v) for v in person.box))
        self.foot.append(tuple(float(v) for v in person.foot_xy))
        self.predicted.append(bool(person.predicted))
        self.reasons.append(reason)
        self.present.append(image is not None)
        if image is not None:
            self.pending_imgs.append(image)
            self.last_image = (len(self.present) - 1, image)

    def flush(self, bank, fn, c4: bool):
        from hmmgait.run.streaming import _featurise, _score_rows

        present = np.asarray(self.present[self.flushed:], bool)
        if present.size == 0:
            return
        D = bank.n_features
        feats = (_featurise(fn, np.stack(self.pending_imgs)) if self.pending_imgs
                 else np.zeros((0, D)))
        if feats.shape[0] and feats.shape[1] != D:
            raise ValueError(f"the features have {feats.shape[1]} values per frame but the "
                             f"classifiers expect {D}")
        rows = _score_rows(bank, feats, present, c4=c4)
        rows["missing"] = ~present
        self.chunks.append(rows)
        self.pending_imgs = []
        self.flushed = len(self.present)

    def rows(self, key):
        parts = [c[key] for c in self.chunks if key in c]
        return np.concatenate(parts) if parts else None


def _silhouette(mask: np.ndarray, params: SegmentParams):
    """The HOG input image of a box-sized person mask (or None, reason)."""
    from hmmgait.vision.segment import segment_mask

    # pad by the segmentation's margin: the result is then that of the same
    # mask placed in a whole empty frame
    pad = int(params.margin) + 2
    seg = segment_mask(np.pad(np.asarray(mask, bool), pad), params)
    if seg.silhouette is None:
        return None, seg.reason
    img = seg.image if seg.image is not None else seg.silhouette.astype(np.uint8) * 255
    return img, None


def score_people(source, bank, *, people_params: PeopleParams = PeopleParams(),
                 segment_params: SegmentParams = SegmentParams(), features="hog",
                 progress: bool = False, chunk: int = 64, c4: bool = True,
                 background_params=None, observations=None):
    """Score every tracked person of a video with ``bank``.

    Parameters
    ----------
    source : frame source, path (video / folder / synth folder) or (T, H, W, 3) array
    bank : ClassifierBank
    people_params : PeopleParams — detection and tracking (vision/people.py).
    segment_params : SegmentParams — the silhouette normalisation (160×96);
        its ``roi`` is ignored (the person's box is the crop).
    features : "hog" or callable (N, 160, 96) uint8 → (N, D)
    progress : bool
    chunk : int — silhouettes featurised and scored together, per track.
    c4 : bool — also score the 64 C4s (False: the C64 only).
    background_params : hmmgait.vision.background.BackgroundParams, optional
    observations : iterable of FrameObservations, optional — what
        ``observe_people(source, people_params, …)`` gave, kept from an earlier
        pass: the front end is then not run again (scoring one video with
        several banks); ``source`` only names the video.

    Returns
    -------
    (sequences, tracks) : list of ScoredSequence (one per kept track, in the
    order of ``tracks``) and list of TrackSummary (longest first, tracks
    shorter than ``min_track_s`` dropped).  ``sequence.track_id`` matches
    ``track.track_id``; rows are the track's frames from its first to its
    last observation.
    """
    from contextlib import nullcontext

    from hmmgait.run.pipeline import _featuriser
    from hmmgait.vision.tracking import observe_people, summarise_tracks

    if int(chunk) < 1:
        raise ValueError(f"chunk must be ≥ 1, got {chunk}")
    if not c4 and not bank.has_c64:
        raise ValueError("this bank has no C64: its C4s must be scored (c4=True)")
    fn = _featuriser(features)
    seg_params = replace(segment_params, roi=None) if segment_params.roi is not None else segment_params
    try:
        from threadpoolctl import threadpool_limits
        limit = threadpool_limits(limits=1, user_api="blas")
    except ImportError:                      # pragma: no cover
        limit = nullcontext()
    t0 = time.perf_counter()
    tracks: dict[int, _TrackRows] = {}
    times = []
    n_frames = 0
    with limit:
        if observations is None:
            observations = observe_people(source, people_params, progress=progress,
                                          background_params=background_params)
        for fo in observations:
            n_frames += 1
            times.append(fo.time_s)
            for p in fo.people:
                acc = tracks.setdefault(p.track_id, _TrackRows())
                if p.mask is None:
                    acc.add(fo, p, None, PREDICTED_REASON)
                else:
                    img, why = _silhouette(p.mask, seg_params)
                    acc.add(fo, p, img, why)
                if len(acc.pending_imgs) >= int(chunk):
                    acc.flush(bank, fn, c4)
        for acc in tracks.values():
            acc.flush(bank, fn, c4)
    if n_frames == 0:
        raise ValueError(f"{source}: no frames")
    dt = np.diff(np.asarray(times, float))
    dt = dt[np.isfinite(dt) & (dt > 0)]
    fps = float(1.0 / np.median(dt)) if dt.size else None
    records = {tid: {"indices": a.indices, "times": a.times, "boxes": a.boxes, "foot": a.foot,
                     "predicted": a.predicted} for tid, a in tracks.items()}
    summaries = summarise_tracks(records, people_params)
    S = bank.state_space.n_states
    c4_learners = max(bank.c4_n_learners(s) for s in range(S))
    seconds = time.perf_counter() - t0
    sequences = []
    for summ in summaries:
        acc = tracks[summ.track_id]
        first = acc.indices.index(int(summ.indices[0]))
        sl = slice(first, first + len(summ.indices))

        def cut(key):
            v = acc.rows(key)
            return None if v is None else v[sl]
        missing = cut("missing")
        arrays = ScoreArrays(c4_loss=cut("c4_loss"), c4_log_proba=cut("c4_log_proba"),
                             c64_loss=cut("c64_loss"), c64_log_proba=cut("c64_log_proba"),
                             class_log_prior=np.asarray(bank.class_log_prior_, float),
                             missing=missing, c4_learners=c4_learners,
                             c64_learners=bank.c64_n_learners if bank.has_c64 else None)
        images = {}
        if acc.last_image is not None and sl.start <= acc.last_image[0] < sl.stop:
            images[acc.last_image[0] - sl.start] = acc.last_image[1]
        info = {"source": str(source) if isinstance(source, (str, bytes)) or hasattr(
                    source, "__fspath__") else type(source).__name__,
                "front_end": "people", "track_id": int(summ.track_id),
                "people_params": asdict(people_params),
                "segment_params": {k: (list(v) if isinstance(v, tuple) else v)
                                   for k, v in asdict(seg_params).items()},
                "features": features if isinstance(features, str) else "callable",
                "scoring_seconds": seconds}
        sequences.append(ScoredSequence(
            arrays=arrays, frame_numbers=np.asarray(acc.numbers[sl], np.int64),
            reasons=list(acc.reasons[sl]), bboxes=list(acc.boxes[sl]), fps=fps, images=images,
            info=info, times_s=np.asarray(acc.times[sl], float), track_id=int(summ.track_id),
            activity=np.asarray(summ.activity, dtype=object),
            foot_xy=np.asarray(acc.foot[sl], float)))
    return sequences, summaries
