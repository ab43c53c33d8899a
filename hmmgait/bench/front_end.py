"""Front end per 1280×720 frame, one core: JPEG decode (the baseline), the
segmentation (window search), HOG; and HOG in batches against the
every-pixel implementation it replaced.

Frames: the authors' JPEGs (their ROI) when the reference data is present,
else synthetic JPEGs of a dark figure on grass.  Ratios are of times
measured in this run (best of N).
"""
from __future__ import annotations

import tempfile

import numpy as np

from hmmgait.bench._timing import best_of, reference_frames, synthetic_jpegs


def run(quick: bool = False) -> dict:
    import cv2

    from hmmgait.vision.frames import read_image
    from hmmgait.vision.hog import _hog_dense, hog_matlab
    from hmmgait.vision.segment import SegmentParams, segment_frame, segment_video

    n = 24 if quick else 100
    repeat = 2 if quick else 5
    files, roi = reference_frames()
    tmp = None
    if files is None:
        tmp = tempfile.TemporaryDirectory()
        files, roi = synthetic_jpegs(tmp.name, n), None
        source = "synthetic 1280x720 JPEGs"
    else:
        source = "authors' 1280x720 JPEGs (ROI 100,50,950,660)"
    files = files[:n]
    params = SegmentParams(roi=roi)
    cv2.setNumThreads(1)
    try:
        t_cv, frames = best_of(lambda: [cv2.cvtColor(cv2.imread(str(f)), cv2.COLOR_BGR2RGB)
                                        for f in files], repeat)
        t_pil, _ = best_of(lambda: [read_image(f) for f in files], repeat)
        t_seg, segs = best_of(lambda: list(segment_video(frames, params)), repeat)
        t_full, _ = best_of(lambda: [segment_frame(f, params) for f in frames], repeat)
        imgs = np.stack([s.image for s in segs if s is not None and s.image is not None])
        t_hog1, _ = best_of(lambda: [hog_matlab(im) for im in imgs], repeat)
        batch = np.concatenate([imgs] * int(np.ceil((64 if quick else 256) / len(imgs))))
        batch = batch[:64 if quick else 256]
        t_hogb, _ = best_of(lambda: hog_matlab(batch), repeat)
        dense_n = 16 if quick else 64
        x = batch[:dense_n].astype(float)
        t_dense, _ = best_of(lambda: [_hog_dense(x[i:i + 4]) for i in range(0, dense_n, 4)],
                             repeat)
    finally:
        cv2.setNumThreads(-1)
        if tmp is not None:
            tmp.cleanup()
    k = len(files)
    per = lambda t: 1e3 * t / k                                   # noqa: E731
    hog_per_frame = 1e3 * t_hogb / len(batch)                     # batched, as the pipeline
    return {
        "front_end.source": source,
        "front_end.frames": k,
        "jpeg_decode.ms_per_frame": per(t_cv),
        "jpeg_decode_pil.ms_per_frame": per(t_pil),
        "segment.ms_per_frame": per(t_seg),
        "segment_whole_frame.ms_per_frame": per(t_full),
        "segment.speedup_vs_whole_frame": t_full / t_seg,
        "hog.ms_per_frame": hog_per_frame,
        "hog_one_at_a_time.ms_per_frame": per(t_hog1),
        "front_end.ratio_to_jpeg_decode": (per(t_seg) + hog_per_frame) / per(t_cv),
        "front_end.ratio_to_pil_decode": (per(t_seg) + hog_per_frame) / per(t_pil),
        "hog.silhouettes_per_s": len(batch) / t_hogb,
        "hog.dense_silhouettes_per_s": dense_n / t_dense,
        "hog.speedup_vs_dense": (t_dense / dense_n) / (t_hogb / len(batch)),
    }
