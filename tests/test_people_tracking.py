"""Detections and the tracker on hand-made boxes and masks; activity; tracking metrics."""
from __future__ import annotations

import numpy as np
import pytest

from hmmgait.evaluation.tracking import evaluate_tracking
from hmmgait.vision.activity import classify_activity, ground_speed
from hmmgait.vision.people import PeopleParams
from hmmgait.vision.tracking import Detection, Tracker, detect, iou


def test_iou_hand_computed():
    assert iou((0, 0, 10, 10), (5, 0, 10, 10)) == pytest.approx(50 / 150)
    assert iou((0, 0, 10, 10), (10, 0, 10, 10)) == 0.0
    assert iou((0, 0, 4, 4), (1, 1, 2, 2)) == pytest.approx(4 / 16)


def _run(tracker, frames, fps=30.0):
    """frames: per frame a list of boxes (detections).  Returns per frame [(id, box, predicted)]."""
    out = []
    for t, boxes in enumerate(frames):
        tracker.predict(t / fps)
        live = tracker.step(t / fps, [Detection(b) for b in boxes])
        out.append([(tr.track_id, tr.box if d is None else d.box, d is None)
                    for tr, d in live if tr.track_id is not None])
    return out


def _walker(t, x0, vx, y=100.0, w=30.0, h=90.0):
    return (x0 + vx * t, y, w, h)


def test_tracker_survives_a_crossing_and_an_occlusion_without_switching():
    # two people walk towards each other along one row; while they overlap only
    # the nearer one is detected (the other hidden behind), for 12 frames
    T = 60
    frames, truth = [], []
    for t in range(T):
        a, b = _walker(t, 50, 4.0), _walker(t, 290, -4.0, y=104)
        boxes = [a] if 24 <= t < 36 else [a, b]
        frames.append(boxes)
        truth.append([(1, a, 1.0, 90), (2, b, 0.2 if 24 <= t < 36 else 1.0, 90)])
    out = _run(Tracker(PeopleParams(max_missed_s=1.0)), frames)
    ids = {k for f in out for k, _, _ in f}
    assert len(ids) == 2
    rep = evaluate_tracking(truth, [[(k, b) for k, b, _ in f] for f in out])
    assert rep["id_switches"] == 0
    # the hidden person was carried on its prediction through the gap
    hidden = [f for f in out[24:36]]
    assert all(any(p for _, _, p in f) for f in hidden)
    # and found again afterwards with its own id
    assert rep["recall"] > 90


def test_tracker_ends_a_track_after_max_missed():
    frames = [[_walker(t, 50, 3.0)] if t < 20 else [] for t in range(60)]
    out = _run(Tracker(PeopleParams(max_missed_s=0.5)), frames)
    # carried for 0.5 s (15 frames) after the last detection, then gone
    carried = [t for t, f in enumerate(out) if f and f[0][2]]
    assert carried[0] == 20 and 33 <= carried[-1] <= 35
    assert all(not f for f in out[36:])


def test_tentative_clutter_never_becomes_a_track():
    # a detection that flickers (every other frame) is never confirmed
    frames = [[(300, 300, 20, 60)] if t % 2 == 0 else [] for t in range(40)]
    out = _run(Tracker(), frames)
    assert not any(out)


def test_detect_splits_a_blob_two_tracks_share():
    fg = np.zeros((200, 300), bool)
    fg[50:140, 100:130] = True              # person 1
    fg[55:145, 122:152] = True              # person 2, overlapping
    preds = [(7, (100, 50, 30, 90)), (9, (122, 55, 30, 90))]
    dets = detect(fg, 1.0, 40, preds)
    assert sorted(d.for_track for d in dets) == [7, 9]
    for d in dets:
        b = dict(preds)[d.for_track]
        assert iou(d.box, b) > 0.6
    # without predictions it is one detection (one blob, upright)
    assert len(detect(fg, 1.0, 40)) == 1


def test_detect_cuts_two_people_side_by_side():
    fg = np.zeros((200, 300), bool)
    fg[50:140, 100:132] = True
    fg[52:142, 133:165] = True
    fg[90:100, 130:134] = True               # touching arms: one blob
    dets = detect(fg, 1.0, 40)
    assert len(dets) == 2
    xs = sorted(d.box[0] for d in dets)
    assert abs(xs[0] - 100) <= 3 and abs(xs[1] - 133) <= 4


def test_detect_ignores_small_and_flat_blobs():
    fg = np.zeros((200, 300), bool)
    fg[50:70, 10:20] = True                  # 20 px: below min_height_px
    fg[150:160, 100:200] = True              # a flat strip (a bench, a shadow line)
    assert detect(fg, 1.0, 40) == []


# ------------------------------------------------------------------ activity
def test_ground_speed_is_body_heights_per_second():
    t = np.arange(90) / 30.0
    xy = np.stack([100 + 45 * t, 200 + 0 * t], 1)
    s, frac = ground_speed(t, xy, np.full(90, 90.0), smooth_s=0.5)
    np.testing.assert_allclose(s[10:-10], 0.5, rtol=1e-6)
    assert np.all(frac == 1)


def test_activity_walk_stand_walk_with_hysteresis():
    fps = 25.0
    t = np.arange(150) / fps                  # 6 s
    v = np.where((t >= 2) & (t < 4), 0.0, 60.0)              # px/s; body 100 px: 0.6 h/s
    rng = np.random.default_rng(0)
    x = np.concatenate([[0], np.cumsum(v[1:] / fps)]) + rng.normal(0, 0.5, t.size)
    # the foot point swings from foot to foot while walking (±6 px at 2 steps/s)
    x += np.where(v > 0, 6 * np.sin(2 * np.pi * 2 * t), 0)
    xy = np.stack([x, np.full_like(x, 300)], 1)
    act = classify_activity(t, xy, np.full(t.size, 100.0))
    core = lambda a, b: act[(t >= a) & (t < b)]                      # noqa: E731
    assert set(core(0.3, 1.7)) == {"walking"}
    assert set(core(2.4, 3.6)) == {"standing"}
    assert set(core(4.4, 5.7)) == {"walking"}
    assert act[0] == "unknown" and act[-1] == "unknown"


def test_activity_hysteresis_holds_a_slow_walker():
    t = np.arange(100) / 30.0
    # 0.5 h/s, then 0.18 h/s: between walk_off (0.12) and walk_on (0.25)
    v = np.where(t < 1.5, 50.0, 18.0)
    x = np.concatenate([[0], np.cumsum(v[1:] / 30.0)])
    act = classify_activity(t, np.stack([x, 0 * x], 1), np.full(t.size, 100.0))
    assert set(act[(t > 0.3) & (t < 3.0)]) == {"walking"}
    # the same slow speed from a standstill is standing
    act2 = classify_activity(t, np.stack([18.0 * t, 0 * t], 1), np.full(t.size, 100.0))
    assert set(act2[(t > 0.3) & (t < 3.0)]) == {"standing"}


def test_activity_unknown_across_a_long_gap():
    t = np.arange(90) / 30.0
    xy = np.stack([40 * t, 0 * t], 1)
    observed = np.ones(90, bool)
    observed[30:60] = False
    act = classify_activity(t, xy, np.full(90, 80.0), observed)
    assert set(act[38:52]) == {"unknown"}
    assert set(act[10:25]) == {"walking"}


# ------------------------------------------------------------------ metrics
def _gt(frames):
    return [[(g, b, 1.0, 90.0) for g, b in f] for f in frames]


def test_a_known_switch_is_counted_once():
    A, B = (0, 0, 30, 90), (200, 0, 30, 90)
    truth = _gt([[(1, A), (2, B)]] * 10)
    # person 1 is track 5 for 4 frames, then track 6 for the rest (one switch)
    pred = [[(5 if t < 4 else 6, A), (7, B)] for t in range(10)]
    r = evaluate_tracking(truth, pred)
    assert r["id_switches"] == 1
    assert r["recall"] == 100.0
    assert r["id_switches_per_1000"] == pytest.approx(1000 / 20)


def test_two_ids_swapped_are_two_switches():
    A, B = (0, 0, 30, 90), (200, 0, 30, 90)
    truth = _gt([[(1, A), (2, B)]] * 6)
    pred = [[(5, A), (7, B)] if t < 3 else [(7, A), (5, B)] for t in range(6)]
    assert evaluate_tracking(truth, pred)["id_switches"] == 2


def test_a_gap_then_the_same_id_is_no_switch():
    A = (0, 0, 30, 90)
    truth = _gt([[(1, A)]] * 8)
    pred = [[(5, A)] if t not in (3, 4) else [] for t in range(8)]
    r = evaluate_tracking(truth, pred)
    assert r["id_switches"] == 0
    assert r["matched"] == 6 and r["recall"] == pytest.approx(75.0)


def test_recall_counts_only_eligible_people_and_iou_half():
    A = (0, 0, 30, 90)
    truth = [[(1, A, 1.0, 90.0), (2, (100, 0, 20, 50), 1.0, 50.0), (3, (200, 0, 30, 90), 0.4, 90.0)]]
    # person 1 found with IoU 0.6 (counts); person 2 too small, person 3 mostly hidden
    pred = [[(1, (6, 0, 30, 90))]]
    r = evaluate_tracking(truth, pred)
    assert iou(A, (6, 0, 30, 90)) > 0.5
    assert r["person_frames"] == 1 and r["matched"] == 1
    pred2 = [[(1, (12, 0, 30, 90))]]              # IoU 0.43: not a match
    assert evaluate_tracking(truth, pred2)["matched"] == 0


def test_continuity_keeps_a_pair_through_an_ambiguous_frame():
    # two people close together; a frame where the Hungarian optimum alone would
    # swap them (the other box overlaps a little more) keeps the earlier pairs
    A, B = (0, 0, 30, 90), (10, 0, 30, 90)
    truth = _gt([[(1, A), (2, B)]] * 3)
    pred = [[(5, A), (6, B)], [(5, (6, 0, 30, 90)), (6, (4, 0, 30, 90))], [(5, A), (6, B)]]
    assert evaluate_tracking(truth, pred)["id_switches"] == 0


def test_a_confirmed_track_coasts_through_an_oversize_detection():
    # a walker moving 4 px/frame is confirmed; then for 5 frames the only detection is
    # a box over two people (flagged oversize): the track keeps its id, is reported
    # as predicted, and its filter follows the walk, not the merged box
    fps = 30.0
    tr = Tracker(PeopleParams(max_missed_s=1.0))
    for t in range(20):
        tr.predict(t / fps)
        tr.step(t / fps, [Detection(_walker(t, 50, 4.0))])
    (track,) = [k for k in tr.tracks if k.track_id is not None]
    for t in range(20, 25):
        tr.predict(t / fps)
        merged = Detection((50 + 4.0 * t - 10, 60.0, 90.0, 140.0), oversize=True)
        live = tr.step(t / fps, [merged])
        assert [(k.track_id, d) for k, d in live] == [(track.track_id, None)]
    x, y, w, h = track.box
    # where the walk is at frame 24 (x0 = 50 + 4·24 = 146), not the merged box (136, 60, 90, 140)
    assert abs(x - 146) < 4 and abs(w - 30) < 3 and abs(h - 90) < 3
    assert len(tr.tracks) == 1          # the merged box did not start a new track


def test_mark_oversize_uses_the_height_model():
    from hmmgait.vision.tracking import HeightModel, mark_oversize

    hm = HeightModel(min_samples=10)
    for i in range(40):                 # people 90 px tall wherever their feet are
        hm.add((10 * i, 100 + i, 30, 90))
    one, two = Detection((0, 110, 30, 90)), Detection((0, 60, 40, 140))
    wide = Detection((0, 110, 80, 90))
    mark_oversize([one, two, wide], hm)
    assert (one.oversize, two.oversize, wide.oversize) == (False, True, True)


def test_height_model_finds_single_people_under_a_majority_of_pairs():
    # people 0.1·row + 60 px tall; 60 % of the boxes are pairs one behind the other
    # (1.45× as tall, a little wider: they pass the one-person shape test): the
    # line is the single people's, not the pairs'
    from hmmgait.vision.tracking import HeightModel

    rng = np.random.default_rng(3)
    hm = HeightModel(seed=0)
    for i in range(300):
        bottom = rng.uniform(150, 520)
        h = (0.1 * bottom + 60) * rng.uniform(0.97, 1.03)
        w = (0.1 * bottom + 60) / 2.4
        if rng.random() < 0.6:
            h, w = 1.45 * h, 1.15 * w
        hm.add((0, bottom - h, w, h))
    for row in (200, 400, 500):
        assert hm.expected(row) == pytest.approx(0.1 * row + 60, rel=0.05)


def test_own_region_is_the_window_of_the_dilated_full_mask():
    # the old construction (whole coarse frame, dilated, then the window) as reference
    import cv2

    from hmmgait.vision.tracking import _own_region

    rng = np.random.default_rng(5)
    H, W = 40, 57
    for _ in range(200):
        pix = np.flatnonzero(rng.random(H * W) < rng.uniform(0.01, 0.3))
        full = np.zeros((H, W), np.uint8)
        full.reshape(-1)[pix] = 1
        full = cv2.dilate(full, np.ones((3, 3), np.uint8))
        y0, x0 = int(rng.integers(0, H + 3)), int(rng.integers(0, W + 3))
        y1, x1 = y0 + int(rng.integers(0, 25)), x0 + int(rng.integers(0, 25))   # as _measure: 0 ≤ start ≤ end
        np.testing.assert_array_equal(_own_region(pix, (H, W), y0, y1, x0, x1), full[y0:y1, x0:x1])


@pytest.mark.parametrize("density", [0.05, 0.3, 0.55])
def test_connected_components_are_opencvs_default_ones(density):
    import cv2

    from hmmgait.vision.tracking import connected_components

    rng = np.random.default_rng(int(density * 100))
    for _ in range(20):
        m = rng.random((int(rng.integers(1, 80)), int(rng.integers(1, 120)))) < density
        m = cv2.dilate(m.view(np.uint8), np.ones((2, 2), np.uint8)).view(bool) if rng.random() < 0.5 else m
        n, lab, st, _ = connected_components(m)
        n0, lab0, st0, _ = cv2.connectedComponentsWithStats(m.view(np.uint8), connectivity=8)
        assert n == n0
        np.testing.assert_array_equal(lab, lab0)
        np.testing.assert_array_equal(st, st0)


def test_height_model_is_the_lower_edge_of_boxes_made_taller_by_shadows():
    # people 0.1·row + 60 px tall; measured boxes never shorter, often taller (the
    # shadow at the feet, a head behind) — as measured on crowd seed 1: 40 % within
    # 4 %, the rest 4–50 % taller; the inliers' median is ~10 % too tall, the line
    # must be the people's own height (within 3 %; the unscaled line is 6–7 % high)
    from hmmgait.vision.tracking import HeightModel

    rng = np.random.default_rng(11)
    hm = HeightModel(seed=0, low_quantile=0.25)
    for i in range(300):
        bottom = rng.uniform(150, 520)
        true_h = 0.1 * bottom + 60
        h = true_h * (1.0 + (rng.uniform(0, 0.04) if rng.random() < 0.4 else rng.uniform(0.04, 0.5)))
        hm.add((0, bottom - h, true_h / 2.4, h))
    for row in (200, 400, 500):
        assert hm.expected(row) == pytest.approx(0.1 * row + 60, rel=0.03)


class _Heights:
    """A height model stand-in: everyone is ``h`` pixels tall."""

    def __init__(self, h):
        self.h = float(h)

    def expected(self, bottom):
        return self.h


def _two_people_one_behind():
    """A blob of two 90 px people, the far one (feet row 130) half behind the near
    one (feet row 150): too wide and too tall for one person."""
    fg = np.zeros((240, 300), bool)
    near, far = (100, 60, 30, 90), (124, 40, 30, 90)
    for x, y, w, h in (near, far):
        fg[y:y + h, x:x + w] = True
    return fg, near, far


@pytest.mark.parametrize("order", [1, -1])
def test_a_blob_over_two_predicted_people_is_split_for_each_track(order):
    fg, near, far = _two_people_one_behind()
    preds = [(4, near), (6, far)][::order]
    dets = detect(fg, 1.0, 40, preds, _Heights(90), seeded_fit=True)
    mine = {d.for_track: d for d in dets if d.for_track is not None}
    assert sorted(mine) == [4, 6]
    # each track's detection lies on its own person, not the other one
    assert iou(mine[4].box, near) > 0.6 and iou(mine[4].box, near) > iou(mine[4].box, far)
    assert iou(mine[6].box, far) > 0.5 and iou(mine[6].box, far) > iou(mine[6].box, near)
    # and nothing else is made of the blob (no third, untracked person)
    assert len(dets) == 2


def test_two_tracks_on_one_person_get_one_detection_the_older_one():
    fg, near, far = _two_people_one_behind()
    dup = (near[0] + 3, near[1] + 2, near[2], near[3])     # a second track on the near person
    dets = detect(fg, 1.0, 40, [(9, dup), (4, near), (6, far)], _Heights(90), seeded_fit=True)
    owners = sorted(d.for_track for d in dets if d.for_track is not None)
    assert owners == [4, 6]                  # the duplicate (9, younger) gets none


def _bounce(weight):
    """Two people walk towards each other, meet at frame 20 and both turn back;
    A wears red, B blue.  Returns the identity switches of the tracker."""
    red, blue = np.array([200.0, 40, 40, 50, 50, 60]), np.array([40.0, 60, 190, 50, 50, 60])
    frames, truth = [], []
    for t in range(45):
        s = t if t <= 20 else 40 - t          # distance walked, back after the meeting
        a, b = _walker(s, 100, 5.0), _walker(s, 300, -5.0)
        frames.append([(a, red), (b, blue)])
        truth.append([(1, a, 1.0, 90), (2, b, 1.0, 90)])
    tracker = Tracker(PeopleParams(appearance_weight=weight))
    out = []
    for t, dets in enumerate(frames):
        tracker.predict(t / 30.0)
        live = tracker.step(t / 30.0, [Detection(b, colour=c) for b, c in dets])
        out.append([(tr.track_id, d.box) for tr, d in live if tr.track_id is not None and d is not None])
    return evaluate_tracking(truth, out)["id_switches"]


def test_clothes_colour_keeps_identities_when_people_turn_back_at_a_meeting():
    # on boxes and motion alone each track follows its momentum onto the other person
    assert _bounce(0.0) >= 1
    # with the colour in the cost each keeps its own person
    assert _bounce(0.5) == 0


def test_set_colours_is_the_mean_of_each_half():
    from hmmgait.vision.tracking import set_colours

    small = np.zeros((20, 10, 3), np.uint8)
    small[2:6, 3:6] = (200, 10, 10)           # top
    small[6:10, 3:6] = (10, 10, 200)          # trousers
    rr, cc = np.nonzero(np.any(small > 0, axis=2))
    d = Detection((0, 0, 1, 1), pixels=rr * 10 + cc)
    set_colours([d], small)
    np.testing.assert_allclose(d.colour, [200, 10, 10, 10, 10, 200])
