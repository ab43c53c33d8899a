"""Rendering throughput of the synthetic benchmark at 1280×720 (one process):
silhouettes/s and RGB frames/s for a hovering camera (the paper's circle,
h = 10 m, d = 30 m) — fixed and drifting — and for Scenario 1's following
camera, plus PNG writes/s; each as a ratio to its target (100 silhouettes/s,
50 RGB frames/s) and to a baseline timed in the same run (filling one
1280×720 frame with cv2, the cheapest possible "render").  Drifting and
following cameras re-project the ground texture every frame.
"""
from __future__ import annotations

import tempfile
import time

import numpy as np


def _rate(fn, n: int) -> float:
    fn(0)                                  # warm-up (texture, caches)
    t0 = time.perf_counter()
    for t in range(n):
        fn(t)
    return n / (time.perf_counter() - t0)


def run(quick: bool = False) -> dict:
    import cv2

    from hmmgait.synth import camera as cam
    from hmmgait.synth import paths
    from hmmgait.synth.io import write_frame
    from hmmgait.synth.render import Renderer
    from hmmgait.synth.scenarios import _markers, _setup, _shape
    from hmmgait.synth.walker import Subject, walk_path

    n = 30 if quick else 300
    subj = Subject()
    m = walk_path(paths.circle(5.0), subj, n + 1, 30.0)
    fixed = cam.hovering((0, 0), 10.0, 30.0, n + 1)
    drifting = cam.hovering((0, 0), 10.0, 30.0, n + 1, drift_m=0.15,
                            rng=np.random.default_rng(0))
    mk = _markers(paths.circle(5.0))
    r_fixed = Renderer(fixed, _shape(subj), seed=0, markers_xy=mk)
    r_drift = Renderer(drifting, _shape(subj), seed=0, markers_xy=mk)
    s1 = _setup("s1", 2.0, 0, n + 1)
    r_s1 = Renderer(s1.camera, _shape(s1.subject), seed=0, markers_xy=s1.markers)
    canvas = np.zeros((720, 1280, 3), np.uint8)

    def baseline(t):
        cv2.rectangle(canvas, (0, 0), (1279, 719), (90, 130, 110), -1)
        cv2.rectangle(canvas, (600, 300), (640, 380), (30, 30, 30), -1)

    base = _rate(baseline, n)
    sil = _rate(lambda t: r_fixed.silhouette(m.joints[t], m.heading[t], t), n)
    rgb = _rate(lambda t: r_fixed.frame(m.joints[t], m.heading[t], t), n)
    out = {
        "synth.frames": n,
        "synth.silhouettes_per_s": sil,
        "synth.silhouettes_per_s_s1_following": _rate(
            lambda t: r_s1.silhouette(s1.motion.joints[t], s1.motion.heading[t], t), n),
        "synth.rgb_frames_per_s_fixed_camera": rgb,
        "synth.rgb_frames_per_s_drifting_camera": _rate(
            lambda t: r_drift.frame(m.joints[t], m.heading[t], t), n),
        "synth.rgb_frames_per_s_s1_following": _rate(
            lambda t: r_s1.frame(s1.motion.joints[t], s1.motion.heading[t], t), n),
        "synth.silhouettes_ratio_to_target_100": sil / 100.0,
        "synth.rgb_ratio_to_target_50": rgb / 50.0,
        "synth.silhouettes_ratio_to_cv2_fill": sil / base,
        "synth.rgb_ratio_to_cv2_fill": rgb / base,
    }
    img, _ = r_fixed.frame(m.joints[0], m.heading[0], 0)
    with tempfile.TemporaryDirectory() as d:
        out["synth.png_writes_per_s"] = _rate(lambda t: write_frame(d, t, img), min(n, 60))
    return out
