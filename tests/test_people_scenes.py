"""The crowd / drift scenes' ground truth, and score_people on a short crowd clip."""
from __future__ import annotations

import numpy as np
import pytest

from hmmgait.synth.crowd import make_scene


def test_scene_truth_is_consistent_and_deterministic():
    s = make_scene("crowd", 12, seed=4, image_size=(480, 270), n_people=6)
    tr = s.truth()
    assert tr.boxes.shape == (12, 6, 4)
    ok = np.isfinite(tr.boxes[..., 0])
    assert ok.any()
    assert np.all((tr.visible >= 0) & (tr.visible <= 1))
    b = tr.boxes[ok]
    assert np.all(b[:, 0] >= 0) and np.all(b[:, 0] + b[:, 2] <= 480)
    # a person's box is its clean mask's box wherever it is wholly in the frame
    t, k = map(int, np.argwhere(ok & (tr.visible > 0.99))[0])
    m = s.person_mask(k, t)
    rows, cols = np.flatnonzero(m.any(1)), np.flatnonzero(m.any(0))
    assert tuple(tr.boxes[t, k]) == (cols[0], rows[0], cols[-1] - cols[0] + 1,
                                     rows[-1] - rows[0] + 1)
    # two renders of one seed are one scene
    s2 = make_scene("crowd", 12, seed=4, image_size=(480, 270), n_people=6)
    np.testing.assert_array_equal(s.frame(7), s2.frame(7))
    assert set(np.unique(tr.activity)) <= {"walking", "standing"}
    assert tr.activity[:, 0].tolist().count("standing") == int(s.people[0].standing.sum())


def test_occlusion_is_measured():
    # the visible fraction is the share of the person not behind anyone nearer
    s = make_scene("crowd", 60, seed=0, image_size=(480, 270))
    tr = s.truth()
    assert (tr.visible < 0.9).any() and (tr.visible > 0.99).any()


def test_drift_camera_moves_and_crowd_camera_does_not():
    c = make_scene("crowd", 30, seed=1, image_size=(320, 180), n_people=6)
    d = make_scene("drift", 30, seed=1, image_size=(320, 180), n_people=6)
    assert c.camera.fixed and not d.camera.fixed
    assert not np.array_equal(d.background(0), d.background(29))


def test_scenarios_are_registered():
    from hmmgait.synth.scenarios import SCENARIOS, generate
    assert {"crowd", "drift"} <= set(SCENARIOS)
    res = generate("crowd", frames=3, progress=False)
    assert len(res) == 3 and res.frames.shape[0] == 3


def _figure(img, x, y, t, colour):
    """A 24×80 px walking figure (head, torso, two legs that swing) at (x, y)."""
    import cv2
    cv2.circle(img, (int(x + 12), int(y + 8)), 7, colour, -1)
    cv2.rectangle(img, (int(x + 4), int(y + 15)), (int(x + 20), int(y + 48)), colour, -1)
    swing = 6 * np.sin(2 * np.pi * t / 16)
    for side in (-1, 1):
        cv2.line(img, (int(x + 12), int(y + 48)), (int(x + 12 + side * swing), int(y + 80)),
                 colour, 5)


@pytest.mark.slow
def test_score_people_gives_one_sequence_per_walker():
    from hmmgait.bench._timing import random_bank
    from hmmgait.run.people import score_people

    rng = np.random.default_rng(0)
    floor = np.clip(rng.normal((150, 140, 120), 6, (240, 400, 3)), 0, 255).astype(np.uint8)
    # three walkers in their own rows: (first frame, last frame, x0, vx, y, colour)
    walkers = [(0, 59, 20, 4.0, 20, (30, 30, 40)), (10, 59, 360, -4.0, 85, (230, 230, 225)),
               (0, 39, 150, 2.5, 150, (180, 40, 40))]
    frames = []
    for t in range(60):
        f = floor.copy()
        for a, b, x0, vx, y, col in walkers:
            if a <= t <= b:
                _figure(f, x0 + vx * (t - a), y, t, col)
        frames.append(f)
    seqs, tracks = score_people(np.stack(frames), random_bank(), c4=False,
                                background_params=__import__(
                                    "hmmgait.vision.background", fromlist=["x"]
                                ).BackgroundParams(warmup_s=2.0))
    assert [q.track_id for q in seqs] == [t.track_id for t in tracks]
    assert len(seqs) == 3
    by_start = sorted(seqs, key=lambda q: (q.frame_numbers[0], q.bboxes[0][1]))
    want = sorted([(a + 1, b + 1, y) for a, b, _, _, y, _ in walkers],
                  key=lambda w: (w[0], w[2]))
    for q, (first, last, y) in zip(by_start, want):
        assert q.frame_numbers[0] == first and q.frame_numbers[-1] == last
        assert abs(q.bboxes[0][1] - y) <= 3
        assert q.n_frames == last - first + 1
        assert q.missing.mean() < 0.1
        assert q.arrays.c64_log_proba.shape == (q.n_frames, 64)
        assert q.fps == pytest.approx(30.0)
        assert q.activity.shape == (q.n_frames,) and q.foot_xy.shape == (q.n_frames, 2)
        assert {"walking"} <= set(q.activity)
        assert np.all(np.diff(q.times_s) > 0)
        assert all((r is None) != m for r, m in zip(q.reasons, q.missing))
