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


@pytest.mark.slow
def test_score_people_gives_one_sequence_per_walker():
    from hmmgait.bench._timing import random_bank
    from hmmgait.evaluation.tracking import _iou
    from hmmgait.run.people import score_people

    # four people on a 640×360 clip, 3 s
    s = make_scene("crowd", 90, seed=3, image_size=(640, 360), n_people=4)
    tr = s.truth()
    seqs, tracks = score_people(s.source(), random_bank(), c4=False)
    assert [q.track_id for q in seqs] == [t.track_id for t in tracks]
    # every person in view for at least 1.5 s has exactly one sequence, and its
    # rows cover that person's frames
    present = np.isfinite(tr.boxes[..., 0]) & (tr.visible > 0.5)
    people = [k for k in range(4) if present[:, k].sum() >= 45]
    owner = {}
    for q in seqs:
        idx = q.frame_numbers - 1
        votes = np.zeros(4)
        for row, t in enumerate(idx):
            for k in range(4):
                if present[t, k]:
                    votes[k] += _iou([q.bboxes[row]], [tr.boxes[t, k]])[0, 0] >= 0.5
        k = int(np.argmax(votes))
        assert votes[k] >= 0.8 * len(idx)           # a sequence follows one person
        owner.setdefault(k, []).append(q)
    for k in people:
        assert len(owner.get(k, [])) == 1, f"person {k + 1}: {len(owner.get(k, []))} sequences"
        q = owner[k][0]
        assert q.n_frames >= 0.9 * present[:, k].sum()
        assert q.arrays.c64_log_proba.shape == (q.n_frames, 64)
        assert q.fps == pytest.approx(30.0)
        assert q.activity.shape == (q.n_frames,) and q.foot_xy.shape == (q.n_frames, 2)
        assert np.all(np.diff(q.times_s) > 0)
        assert len(q.reasons) == q.n_frames
        assert all((r is None) != m for r, m in zip(q.reasons, q.missing))
