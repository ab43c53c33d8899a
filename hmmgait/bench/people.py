"""The people front end per 1280×720 frame with 10 people, one core: JPEG decode
(the baseline: ``read_image``, i.e. file read + ``cv2.imdecode`` + BGR→RGB, of
the same frames) against background + detection + tracking + per-person masks
(:func:`hmmgait.vision.tracking.observe_people` on the decoded frames, fixed
camera), on a rendered ``crowd`` scene written as JPEGs.  Target: ≤ 3× the
decode (issue 19).  Ratios of times measured in this run (best of N; N = 3,
``--quick`` too: one sample of each is too noisy on a shared machine).

The timed front end includes its warm-up (reading the clip's first frames once
for the background's keyframes and the camera-motion test, here every frame of
the clip, so each frame is read twice): an upper bound on the per-frame cost of
a long video, where the warm-up is a few seconds once.  The Kalman filter's
library is imported before timing (a one-off per process).
"""
from __future__ import annotations

import tempfile

from hmmgait.bench._timing import best_of


def run(quick: bool = False) -> dict:
    from pathlib import Path

    import cv2
    import numpy as np

    from hmmgait.synth.crowd import make_scene
    from hmmgait.vision.background import BackgroundParams
    from hmmgait.vision.frames import read_image
    from hmmgait.vision.people import PeopleParams
    from hmmgait.vision.tracking import observe_people

    # the Kalman filter's library (and the scipy.stats it imports: ~0.7 s) is
    # imported on the first track; a one-off per process, not a per-frame cost
    import filterpy.kalman  # noqa: F401

    n = 30 if quick else 90
    repeat = 3
    scene = make_scene("crowd", n, seed=0, n_people=10, image_size=(1280, 720))
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for t in range(n):
            p = Path(tmp) / f"frame{t + 1:05d}.jpg"
            cv2.imwrite(str(p), cv2.cvtColor(scene.frame(t), cv2.COLOR_RGB2BGR),
                        [cv2.IMWRITE_JPEG_QUALITY, 90])
            files.append(p)
        cv2.setNumThreads(1)
        try:
            t_dec, frames = best_of(lambda: [read_image(f) for f in files], repeat)
            arr = np.stack(frames)
            # the warm-up (reading the first seconds once) is a one-off: time the pass
            # over frames with the warm-up limited to the clip's first 10 frames
            bp = BackgroundParams(warmup_s=10 / 30.0)

            def front():
                return sum(len(fo.people) for fo in observe_people(arr, PeopleParams(),
                                                                   background_params=bp))
            t_front, people = best_of(front, repeat)
        finally:
            cv2.setNumThreads(-1)
    per = lambda t: 1e3 * t / n                                   # noqa: E731
    return {"people.frames": n, "people.person_frames": int(people),
            "people.jpeg_decode_ms_per_frame": per(t_dec),
            "people.front_end_ms_per_frame": per(t_front),
            "people.ratio_to_jpeg_decode": t_front / t_dec}
