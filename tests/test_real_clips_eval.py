"""Scoring real clips without ground truth (hmmgait/evaluation/real_clips.py):
the reference heading from the image, and the per-track figures."""
from __future__ import annotations

import numpy as np
import pytest

from hmmgait.evaluation.real_clips import (assumed_camera, cadence_steps_per_s, los_heading,
                                           motion_heading, score_track)

W, H = 1280, 720


def ground_points(uv, size, elevation_deg):
    """Pixels on the ground of the assumed camera (the one back-projection,
    hmmgait.path.camera.GroundCamera), in camera heights."""
    return assumed_camera(size, elevation_deg).ground_xy(uv)


def _project(ground_xy, elevation_deg, hfov_deg=60.0, size=(W, H)):
    """Independent forward model: world (X, Y, 0) → pixel, camera at (0, 0, 1)
    pitched down by the elevation, through an explicit rotation matrix and K."""
    phi = np.radians(elevation_deg)
    f = 0.5 * size[0] / np.tan(np.radians(hfov_deg) / 2)
    K = np.array([[f, 0, (size[0] - 1) / 2], [0, f, (size[1] - 1) / 2], [0, 0, 1]])
    # rows: camera x, y, z axes expressed in the world
    R = np.array([[1, 0, 0], [0, -np.sin(phi), -np.cos(phi)], [0, np.cos(phi), -np.sin(phi)]])
    P = np.c_[ground_xy, np.zeros(len(ground_xy))] - np.array([0, 0, 1.0])
    q = (K @ (R @ P.T)).T
    return q[:, :2] / q[:, 2:3]


def test_centre_pixel_hand_computed():
    # φ = 45°: the centre's ray meets the ground 1 camera height ahead
    g = ground_points([[(W - 1) / 2, (H - 1) / 2]], (W, H), 45.0)
    assert np.allclose(g, [[0.0, 1.0]])
    # image motion (+1, −1) px at the centre: the ground Jacobian there is
    # dX/du = 1/(f sin φ), dY/dv = −1/(f sin² φ) → ground (√2, 2)/f → ψ = atan(√2)
    c = np.array([(W - 1) / 2, (H - 1) / 2])
    g2 = ground_points([c + [0.01, -0.01]], (W, H), 45.0)
    psi = los_heading(g, g2 - g)
    assert psi[0] == pytest.approx(np.degrees(np.arctan(np.sqrt(2))), abs=0.01)   # 54.74°


def test_cardinal_directions_at_centre():
    c = np.array([[(W - 1) / 2, (H - 1) / 2]])
    g = ground_points(c, (W, H), 45.0)
    for d, want in (((1, 0), 0.0), ((0, -1), 90.0), ((-1, 0), 180.0), ((0, 1), -90.0)):
        g2 = ground_points(c + 0.01 * np.array(d), (W, H), 45.0)
        assert abs(((los_heading(g, g2 - g)[0] - want) + 180) % 360 - 180) < 1e-6


def test_inverse_of_an_independent_projection():
    rng = np.random.default_rng(0)
    for elev in (20.0, 45.0, 70.0):
        pts = np.c_[rng.uniform(-0.4, 0.4, 50), rng.uniform(0.7, 2.5, 50)] / np.tan(
            np.radians(elev)) * 1.0
        uv = _project(pts, elev)
        ok = (uv[:, 0] > 0) & (uv[:, 0] < W) & (uv[:, 1] > 0) & (uv[:, 1] < H)
        assert ok.sum() > 10
        assert np.allclose(ground_points(uv[ok], (W, H), elev), pts[ok], atol=1e-9)


def test_radial_motion_is_away_at_any_bearing():
    # walking straight away from the camera is ψ = 90° (V7) wherever the walker
    # is in the image, although off-centre that is not image-up
    for x in (-0.5, 0.0, 0.4):
        start = np.array([x, 1.5])
        path = start[None] * np.linspace(1.0, 1.2, 30)[:, None]
        uv = _project(path, 40.0)
        psi = motion_heading(np.arange(30) / 25.0, uv, assumed_camera((W, H), 40.0),
                             smooth_s=0.2)
        assert np.nanmax(np.abs(psi - 90.0)) < 1e-6, x
        # across the line of sight, counter-clockwise seen from above → ψ = 180° (V1);
        # the line of sight turns as the walker moves (0.01 / 1.5 rad ≈ 0.4° here)
        l = start / np.linalg.norm(start)
        left = start[None] + np.outer(np.linspace(0, 0.01, 30), [-l[1], l[0]])
        psi = motion_heading(np.arange(30) / 250.0, _project(left, 40.0),
                             assumed_camera((W, H), 40.0), smooth_s=0.02)
        assert np.nanmax(np.abs(np.abs(psi) - 180.0)) < 0.5, x


def test_a_world_frame_camera_measures_the_line_of_sight_from_its_own_position():
    # a synth-style camera.json camera standing at (5, −3), 1 m up: the line of
    # sight runs from (5, −3), not from the world origin; walking straight away
    # from the camera is ψ = 90° (from the origin it would be about 61° here)
    from hmmgait.path.camera import GroundCamera

    phi = np.radians(40.0)
    f = 0.5 * W / np.tan(np.radians(30.0))
    K = [[f, 0, (W - 1) / 2], [0, f, (H - 1) / 2], [0, 0, 1]]
    R = [[1, 0, 0], [0, -np.sin(phi), -np.cos(phi)], [0, np.cos(phi), -np.sin(phi)]]
    cam = GroundCamera.from_camera_json({"K": K, "rotation": R, "position": [5.0, -3.0, 1.0]})
    rel = np.array([0.3, 1.5])[None] * np.linspace(1.0, 1.2, 30)[:, None]
    uv = _project(rel, 40.0)                        # the camera's own view of it
    psi = motion_heading(np.arange(30) / 25.0, uv, cam, smooth_s=0.2)
    assert np.nanmax(np.abs(psi - 90.0)) < 1e-6
    world = cam.ground_xy(uv)
    assert np.allclose(world, rel + [5.0, -3.0])
    wrong = los_heading(world[10:11], world[11:12] - world[10:11])   # ℓ from the origin
    assert abs(wrong[0] - 90.0) > 20


def test_above_horizon_is_nan():
    assert np.isnan(ground_points([[640, -2000]], (W, H), 10.0)).all()
    with pytest.raises(ValueError, match="elevation"):
        ground_points([[0, 0]], (W, H), 0.0)


def test_standing_has_no_reference():
    t = np.arange(50) / 25.0
    foot = np.tile([[600.0, 500.0]], (50, 1))
    assert np.isnan(motion_heading(t, foot, assumed_camera((W, H)))).all()


def test_cadence_counts_pose_advances():
    # 8 poses per cycle, a pose every 3 frames at 24 fps: 1 cycle per second = 2 steps/s
    poses = (np.arange(96) // 3) % 8 + 1
    t = np.arange(96) / 24.0
    assert cadence_steps_per_s(poses, t) == pytest.approx(2.0, rel=0.03)
    # rows not selected are not counted, and a held pose is no step
    assert cadence_steps_per_s(np.full(10, 3), np.arange(10) / 25.0) == 0.0
    assert np.isnan(cadence_steps_per_s(poses, t, rows=np.zeros(96, bool)))


def test_score_track_hand_case():
    # a walker moving right across the image centre at φ = 45° (ψ = 0°),
    # decoded at ψ = 20° and view V5: MAE 20°, all views within one bin
    T = 60
    t = np.arange(T) / 25.0
    foot = np.c_[np.linspace(500, 780, T), np.full(T, (H - 1) / 2)]
    poses = (np.arange(T) // 3) % 8 + 1
    r = score_track(t, foot, np.full(T, 120.0), np.full(T, "walking"), np.ones(T, bool),
                    np.zeros(T, bool), np.full(T, 20.0), np.full(T, 5), poses, (W, H),
                    elevation_deg=45.0)
    assert r["scored"] > 0.7 * T
    assert r["heading_mae_deg"] == pytest.approx(20.0, abs=1.0)
    assert r["view_within_one"] == 1.0
    assert r["cadence_steps_per_s"] == pytest.approx(25.0 / 3 / 4, rel=0.05)
    # the same decode at V1 (walking left) is 180° off and never within one bin
    r2 = score_track(t, foot, np.full(T, 120.0), np.full(T, "walking"), np.ones(T, bool),
                     np.zeros(T, bool), np.full(T, 180.0), np.full(T, 1), poses, (W, H))
    assert r2["heading_mae_deg"] > 150 and r2["view_within_one"] == 0.0


@pytest.fixture(scope="module")
def crowd():
    from hmmgait.synth.crowd import make_scene

    scene = make_scene("crowd", n_frames=150, seed=0)
    return scene, scene.truth()


def test_reference_heading_matches_the_crowd_truth(crowd):
    # the rendered crowd's own camera (zero roll, principal point at the centre):
    # the back-projected motion of each walker's ground point is its true ψ
    from hmmgait.synth.camera import DEFAULT_HFOV_DEG

    scene, truth = crowd
    elev = scene.camera.elevation_deg(0)
    t = np.arange(len(scene)) / 30.0
    errs = []
    for p in range(truth.track_ids.size):
        foot = truth.foot_xy[:, p]
        walking = (truth.activity[:, p] == "walking") & np.isfinite(foot).all(1)
        if walking.sum() < 60:
            continue
        psi = motion_heading(t, np.where(np.isfinite(foot), foot, 0.0),
                             assumed_camera(scene.image_size, elev, DEFAULT_HFOV_DEG),
                             walking, smooth_s=0.5)
        ok = walking & np.isfinite(psi)
        errs.append(np.abs((psi[ok] - truth.heading_deg[ok, p] + 180) % 360 - 180))
    e = np.concatenate(errs)
    assert len(errs) >= 3 and e.size > 200
    # the truth is the hips' heading (it sways a few degrees over a stride)
    assert np.median(e) < 4.0 and np.mean(e) < 8.0
    # a wrong elevation makes it measurably worse: the function uses it
    psi20 = [motion_heading(t, np.where(np.isfinite(truth.foot_xy[:, p]), truth.foot_xy[:, p], 0),
                            assumed_camera(scene.image_size, elev + 40),
                            truth.activity[:, p] == "walking", smooth_s=0.5)
             for p in range(truth.track_ids.size)]
    e2 = np.concatenate([np.abs((q[np.isfinite(q) & (truth.activity[:, p] == "walking")]
                                 - truth.heading_deg[np.isfinite(q) & (truth.activity[:, p]
                                                                       == "walking"), p]
                                 + 180) % 360 - 180) for p, q in enumerate(psi20)])
    assert np.mean(e2) > np.mean(e) + 3.0


def test_a_crowd_walker_who_stops_is_reported_standing(crowd):
    # the activity classifier on a rendered crowd person's own box and foot
    # point: the stretch the scene holds still is standing, the walk walking
    from hmmgait.vision.activity import classify_activity

    scene, truth = crowd
    t = np.arange(len(scene)) / 30.0
    checked = 0
    for p in range(truth.track_ids.size):
        stand = truth.activity[:, p] == "standing"
        seen = np.isfinite(truth.boxes[:, p, 0])
        if stand.sum() < 30 or not seen.all():
            continue
        act = classify_activity(t, truth.foot_xy[:, p], truth.boxes[:, p, 3])
        # a second inside the stop (the smoothing window blurs its edges)
        core = stand & np.r_[np.zeros(15, bool), stand[:-15]] & np.r_[stand[15:], np.zeros(15, bool)]
        assert np.mean(act[core] == "standing") >= 0.95, p
        walk_core = ~stand & np.r_[np.zeros(15, bool), ~stand[:-15]] & np.r_[~stand[15:],
                                                                               np.zeros(15, bool)]
        known = act[walk_core] != "unknown"
        assert np.mean(act[walk_core][known] == "walking") >= 0.95, p
        checked += 1
    assert checked >= 1


def test_standing_rows_hold_the_pose_and_keep_the_view():
    from hmmgait.decode.result import Decoding
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
    from hmmgait.run.holds import hold_standing_pose

    poses = np.array([1, 2, 3, 4, 5, 6, 7, 8, 1, 2])
    views = np.array([5, 5, 5, 6, 6, 6, 6, 7, 7, 7])
    dec = Decoding("x", SS.index(poses, views), np.zeros(10, bool))
    standing = np.zeros(10, bool)
    standing[3:6] = True                          # stops after pose 3
    standing[0:1] = True                          # and starts standing
    out = hold_standing_pose(dec, standing)
    np.testing.assert_array_equal(SS.pose(out.states), [1, 2, 3, 3, 3, 3, 7, 8, 1, 2])
    np.testing.assert_array_equal(SS.view(out.states), views)
    assert hold_standing_pose(dec, np.zeros(10, bool)) is dec


def test_motion_cue_favours_the_direction_of_motion_and_is_silent_when_still():
    from hmmgait.path.los import los_view_log_evidence

    T = 60
    t = np.arange(T) / 25.0
    c = np.array([(W - 1) / 2, (H - 1) / 2])
    heights = np.full(T, 100.0)
    obs = np.ones(T, bool)
    # 120 px in 59 frames at 25 fps = 50.8 px/s = 0.51 body heights per second:
    # at or above full speed (0.5), κ = κ_max
    right = c + np.c_[np.linspace(-60, 60, T), np.zeros(T)]
    ev = los_view_log_evidence(t, right, heights, obs, (W, H), elevation_deg=45.0, kappa_max=8.0)
    mid = ev[T // 2]
    assert np.argmax(mid) == 4                                     # V5: walking right
    assert mid[4] == pytest.approx(8.0, abs=0.05) and mid[0] == pytest.approx(-8.0, abs=0.05)
    # image-up at the centre is straight away from the camera: V7
    up = c + np.c_[np.zeros(T), np.linspace(30, -30, T)]
    assert np.argmax(los_view_log_evidence(t, up, heights, obs, (W, H))[T // 2]) == 6
    # standing still: no evidence at all; a missing row: none either
    still = np.tile(c, (T, 1))
    assert not np.any(los_view_log_evidence(t, still, heights, obs, (W, H)))
    obs[30] = False
    assert not np.any(los_view_log_evidence(t, right, heights, obs, (W, H))[30])
    # slower: κ ramps with the square of the speed (50 px in 59 frames: 0.21 heights/s)
    slow = c + np.c_[np.linspace(-25, 25, T), np.zeros(T)]
    ev2 = los_view_log_evidence(t, slow, heights, np.ones(T, bool), (W, H), kappa_max=8.0,
                                full_speed=0.5)
    speed = 50 / (59 / 25.0) / 100.0
    assert ev2[T // 2, 4] == pytest.approx(8.0 * (speed / 0.5) ** 2, rel=0.02)


@pytest.mark.slow
def test_a_real_clip_through_the_experiment():
    """The first 60 frames of the smallest clip in $HMMGAIT_CLIPS (stock footage,
    github.com/anubhav666/Distance-Check---People-Counter @1bbc165, videos/)."""
    import os
    from pathlib import Path

    clips = os.environ.get("HMMGAIT_CLIPS")
    if not clips or not Path(clips).is_dir():
        pytest.skip("no real clips: set $HMMGAIT_CLIPS to a folder of videos "
                    "(e.g. the stock clips of github.com/anubhav666/Distance-Check---People-Counter)")
    vids = sorted((f for f in Path(clips).iterdir() if f.suffix.lower() in (".mp4", ".avi")),
                  key=lambda f: f.stat().st_size)
    if not vids:
        pytest.skip(f"{clips}: no .mp4/.avi videos")
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from experiments.real_clips import run_clip
    from hmmgait.run.inputs import load_models

    bank, feats = load_models(None, None, progress=False)
    rows, cam = run_clip(vids[0], ["pf-heading-lag"], [0.0, 8.0], bank, feats, frames=60,
                         log=lambda *a: None)
    assert rows and {r["motion_cue"] for r in rows} == {0.0, 8.0}
    for r in rows:
        assert r["frames"] >= 1 and 0 <= r["walking_fraction"] <= 1
        assert r["scored"] == 0 or 0 <= r["heading_mae_deg"] <= 180
    cued = [r for r in rows if r["motion_cue"] == 8.0 and r["scored"] >= 10]
    if not cued:
        pytest.skip(f"{vids[0].name}: no track walked long enough in 60 frames")
    n = sum(r["scored"] for r in cued)
    agree = sum(r["view_within_one"] * r["scored"] for r in cued) / n
    assert agree > 0.5          # chance is 3/8 within one bin


def test_the_reference_heading_ignores_a_box_that_jumps():
    # a walker crossing the image centre to the right (ψ = 0°) whose foot point
    # drops 40 px for 3 frames in every 10, at varying phase (the box taking in
    # a shadow now and then): the running median keeps the direction; a
    # running mean turns it by the jumps entering and leaving its window
    T = 75
    t = np.arange(T) / 25.0
    rng = np.random.default_rng(1)
    jump = np.zeros(T, bool)
    for s in range(0, T, 10):
        o = s + int(rng.integers(0, 7))
        jump[o:o + 3] = True
    foot = np.c_[np.linspace(560, 720, T), (H - 1) / 2 + np.where(jump, 40.0, 0.0)]
    psi = motion_heading(t, foot, assumed_camera((W, H), 45.0))
    ok = np.isfinite(psi)
    assert ok.sum() > T // 2
    assert np.max(np.abs(psi[ok])) < 5.0
    from hmmgait.vision.activity import robust_track
    pos, vel, frac = robust_track(t, foot, None, 0.5)
    assert np.allclose(vel[10:-10, 1], 0.0) and np.allclose(vel[10:-10, 0], 160 / (74 / 25.0))


def test_a_track_is_matched_to_the_person_it_overlaps_most():
    from types import SimpleNamespace

    from hmmgait.evaluation.tracking import match_sequence

    nan = [np.nan] * 4
    # two people; the track follows person 1 on frames 1-3, person 0 on frame 4
    boxes = np.array([[[0, 0, 10, 20], [50, 0, 10, 20]],
                      [[0, 0, 10, 20], [52, 0, 10, 20]],
                      [[0, 0, 10, 20], [54, 0, 10, 20]],
                      [[0, 0, 10, 20], nan]], float)
    truth = SimpleNamespace(boxes=boxes)
    seq = SimpleNamespace(frame_numbers=np.arange(1, 5),
                          bboxes=[(50, 0, 10, 20), (52, 1, 10, 20), (54, 0, 10, 20), (0, 0, 10, 20)])
    k, match = match_sequence(seq, truth)
    assert k == 1
    np.testing.assert_array_equal(match, [[0, 1], [0, 1], [0, 1], [1, 0]])
    seq.bboxes[1] = None                               # an unseen row matches nobody
    assert not match_sequence(seq, truth)[1][1].any()
