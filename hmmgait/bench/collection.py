"""Parallel decode of one long video: ``decode.speedup_2_workers_10000_frames``.

A 10 000-frame 1280×720 MP4 (a dark walking figure on textured grass,
written here with OpenCV) is decoded end to end (read → segment → HOG →
the C64 of a full-size bank → hmm-smooth → path) in one process
(:func:`hmmgait.run.streaming.score_frames`) and with two worker processes
that each run the whole chunk pipeline on their parts of the video
(:func:`hmmgait.run.parallel.score_frames_parallel`); the figure is the
ratio of the two wall times (worker start-up and bank transfer included).
``--quick``: 1000 frames.
"""
from __future__ import annotations

import tempfile
import time

import numpy as np


def write_walk_video(path, n: int, seed: int = 0, fps: float = 30.0):
    """``n`` 1280×720 frames of a dark walking figure on textured grass (MP4)."""
    import cv2

    rng = np.random.default_rng(seed)
    grass = np.clip(rng.normal([70, 140, 90], 18, size=(720, 1280, 3)), 0, 255).astype(np.uint8)
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (1280, 720))
    if not vw.isOpened():
        raise RuntimeError(f"OpenCV cannot write {path}")
    try:
        for i in range(n):
            img = grass.copy()
            x0 = 200 + int(800 * (0.5 + 0.5 * np.sin(i / 300.0)))    # back and forth
            img[520:630, x0:x0 + 30] = 25
            img[500:520, x0 + 8:x0 + 22] = 30
            img[630:660, x0 - 6 - i % 6:x0 + 8] = 25
            img[630:660, x0 + 22:x0 + 36 + i % 5] = 25
            vw.write(img)
    finally:
        vw.release()
    return path


def _cpu_s() -> float:
    import resource
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def run(quick: bool = False) -> dict:
    from pathlib import Path

    from hmmgait.bench._timing import random_bank, same_scores
    from hmmgait.run.parallel import score_frames_parallel
    from hmmgait.run.streaming import decode_scored, score_frames

    n = 1000 if quick else 10000
    bank = random_bank()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        video = write_walk_video(Path(tmp) / "walk.mp4", n)
        c0, t0 = _cpu_s(), time.perf_counter()
        one = score_frames(video, bank, progress=False, c4=False)
        decode_scored(one, "hmm-smooth", state_space=bank.state_space)
        t1, cpu1 = time.perf_counter() - t0, _cpu_s() - c0
        c0, t0 = _cpu_s(), time.perf_counter()
        two = score_frames_parallel(video, bank, workers=2, c4=False, progress=False)
        decode_scored(two, "hmm-smooth", state_space=bank.state_space)
        t2, cpu2 = time.perf_counter() - t0, _cpu_s() - c0
    key = f"decode.speedup_2_workers_{n}_frames"
    out[key] = t1 / t2
    out[f"decode.parallel_{n}_frames.seconds_1_worker"] = t1
    out[f"decode.parallel_{n}_frames.seconds_2_workers"] = t2
    # CPU seconds (this process + its finished workers): on a busy machine the
    # wall-time ratio measures the load; 2 × cpu_1 / cpu_2 is what two free
    # cores would give at most
    out[f"decode.parallel_{n}_frames.cpu_s_1_worker"] = cpu1
    out[f"decode.parallel_{n}_frames.cpu_s_2_workers"] = cpu2
    out[f"decode.parallel_{n}_frames.same_scores"] = bool(
        same_scores(one.arrays.c64_log_proba, two.arrays.c64_log_proba)
        and np.array_equal(one.missing, two.missing))
    out["decode.parallel.source"] = "synthetic 1280x720 MP4 (mp4v), full-size random bank, C64"
    return out
