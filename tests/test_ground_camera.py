"""The camera model (path/camera.py) and paths drawn in the camera's ground
frame (DESIGN.md, Conventions: views are line-of-sight headings; the
integrator adds the walker's bearing)."""
from __future__ import annotations

import numpy as np
import pytest

from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.path.camera import GroundCamera, foot_points, ground_track
from hmmgait.path.trajectory import integrate, integrate_on_ground


def _project(K, R, C, X):
    """Independent pinhole projection of world points X (N, 3): K R (X − C)."""
    cam = (np.asarray(X, float) - C) @ R.T
    uv = cam[:, :2] / cam[:, 2:3]
    return uv * [K[0, 0], K[1, 1]] + K[:2, 2]


@pytest.mark.parametrize("elev,h", [(20.0, 10.0), (45.0, 30.0), (8.0, 2.0)])
def test_optical_axis_lands_at_h_over_tan_e(elev, h):
    cam = GroundCamera.from_view(1280, 720, elevation_deg=elev, height_m=h)
    centre = cam.K[:2, 2]
    xy = cam.ground_xy([centre])[0]
    assert xy[0] == pytest.approx(0.0, abs=1e-9)
    assert xy[1] == pytest.approx(h / np.tan(np.radians(elev)), rel=1e-12)
    assert cam.bearing_deg([centre])[0] == pytest.approx(0.0, abs=1e-9)


def test_default_hfov_gives_half_the_field_at_the_edges():
    cam = GroundCamera.from_view(1280, 720)             # 60° HFOV, level
    # pixel centres run 0…1279, so the image's outer edges are at −0.5 and 1279.5
    b = cam.bearing_deg([[1279.5, 300.0], [-0.5, 10.0], [639.5, 700.0]])
    np.testing.assert_allclose(b, [-30.0, 30.0, 0.0], atol=1e-9)
    assert not cam.metric
    assert np.isnan(cam.ground_xy([[100.0, 600.0]])).all()


def test_hand_computed_off_axis_point():
    # level-pitched by 30°, h = 5 m; a point 200 px right of and 0 px below the centre
    e, h = 30.0, 5.0
    cam = GroundCamera.from_view(1000, 600, hfov_deg=90.0, elevation_deg=e, height_m=h)
    f = cam.K[0, 0]                                       # 500 px for 90° over 1000 px
    assert f == pytest.approx(500.0)
    u, v = cam.K[0, 2] + 200.0, cam.K[1, 2]
    # ray (0.4, 0, 1) in the camera: ground y = h / tan e, x = 0.4 · range along the axis
    rng = h / np.sin(np.radians(e))
    want = np.array([0.4 * rng, rng * np.cos(np.radians(e))])
    np.testing.assert_allclose(cam.ground_xy([[u, v]])[0], want, rtol=1e-12)
    assert cam.bearing_deg([[u, v]])[0] == pytest.approx(-np.degrees(np.arctan2(want[0], want[1])))


def test_points_above_the_horizon_have_no_ground_position():
    cam = GroundCamera.from_view(1280, 720, elevation_deg=10.0, height_m=10.0)
    f = cam.K[1, 1]
    above = cam.K[1, 2] - f * np.tan(np.radians(15.0))    # 5° above the horizon
    got = cam.ground_xy([[640.0, above]])
    assert np.isnan(got).all()


def test_synth_camera_json_round_trip_in_the_world_frame():
    from hmmgait.synth.camera import hovering

    track = hovering((1.0, -2.0), 10.0, 30.0, 5, drift_m=0.3, rng=np.random.default_rng(3))
    cam = GroundCamera.from_camera_json(track.to_json())
    X = np.array([[2.0, 3.0, 0.0], [-4.0, 1.0, 0.0], [5.0, -6.0, 0.0], [0.0, 0.0, 0.0],
                  [1.0, 1.0, 0.0]])
    frames = np.arange(5)
    uv = np.stack([track.project(X[t], t)[0] for t in frames])
    np.testing.assert_allclose(cam.ground_xy(uv, frames), X[:, :2], atol=1e-9)
    ell = X[:, :2] - track.positions[:, :2]
    want = np.degrees(np.arctan2(ell[:, 1], ell[:, 0])) - 90.0
    np.testing.assert_allclose(cam.bearing_deg(uv, frames), (want + 180) % 360 - 180, atol=1e-9)


def test_foot_points_map_back_through_the_perspective_correction():
    from hmmgait.vision.perspective import apply_homography, homography_from_elevation

    cam = GroundCamera.from_view(1280, 720, elevation_deg=25.0)
    H = homography_from_elevation(12.0, cam.K)
    foot = np.array([[700.0, 500.0]])
    fx, fy = apply_homography(H, foot)[0]
    box = (fx - 10.0, fy - 80.0, 20.0, 80.0)          # bottom centre at the corrected foot
    got = foot_points([box, None], H)
    np.testing.assert_allclose(got[0], foot[0], atol=1e-6)
    assert np.isnan(got[1]).all()


def _crossing_walk(y0=25.0, n=40, stride=0.7):
    """A walker crossing in front of a camera at the origin (looking along +y)
    on the line y = y0 with world heading 0°: one pose advance, one stride per frame."""
    x = -14.0 + stride * np.arange(n)
    pos = np.stack([x, np.full(n, y0)], axis=1)
    los = np.degrees(np.arctan2(pos[:, 1], pos[:, 0]))
    psi = 0.0 - los + 90.0                                  # DESIGN.md: ψ = θ − (los − 90°)
    poses = np.arange(n) % 8 + 1
    return pos, psi, poses


def test_straight_off_axis_walk_is_straight_on_the_ground():
    h, e = 10.0, 20.0
    cam = GroundCamera.from_view(1280, 720, elevation_deg=e, height_m=h)
    pos, psi, poses = _crossing_walk()
    # the line-of-sight view changes by ~60° along the walk, the ground heading not at all
    assert np.ptp(psi) > 50.0
    R = cam.rotations[0]
    uv = _project(cam.K, R, np.array([0.0, 0.0, h]), np.c_[pos, np.zeros(len(pos))])
    ground = ground_track(cam, uv)
    np.testing.assert_allclose(ground.ground_xy, pos, atol=1e-9)
    np.testing.assert_allclose(psi + ground.bearing_deg, 0.0, atol=1e-9)
    # unit steps: with the bearing, a straight line along +x
    flat = integrate(poses, psi, bearing_deg=ground.bearing_deg)
    np.testing.assert_allclose(flat.xy[:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(np.diff(flat.xy[:, 0]), 1.0, atol=1e-9)
    # without it (the old line-of-sight frame) the same walk bends by ~60°
    old = integrate(poses, psi)
    d = np.diff(old.xy, axis=0)
    turn = np.degrees(np.arctan2(d[-1, 1], d[-1, 0]) - np.arctan2(d[0, 1], d[0, 0]))
    assert abs(turn) > 50.0
    # in metres: the path is the walk itself (step = the stride the foot points measured)
    states = SS.index(poses, np.ones_like(poses))
    metric = integrate_on_ground(states, ground, heading_deg=psi, window=1)
    assert metric.unit == "m"
    np.testing.assert_allclose(metric.xy, pos, atol=1e-9)


def test_no_foot_points_is_the_line_of_sight_path():
    cam = GroundCamera.from_view(640, 480)
    pos, psi, poses = _crossing_walk(n=10)
    g = ground_track(cam, np.full((10, 2), np.nan))
    np.testing.assert_array_equal(g.bearing_deg, 0.0)
    assert g.unit == "step"
    g0 = ground_track(None, np.zeros((10, 2)))
    np.testing.assert_array_equal(g0.bearing_deg, 0.0)
    states = SS.index(poses, np.ones_like(poses))
    a = integrate_on_ground(states, g, heading_deg=psi)
    b = integrate_on_ground(states, None, heading_deg=psi)
    np.testing.assert_array_equal(a.xy, b.xy)


def test_gaps_in_the_foot_points_are_interpolated():
    cam = GroundCamera.from_view(1280, 720)
    u = np.array([100.0, np.nan, np.nan, 400.0, np.nan])
    feet = np.c_[u, np.full(5, 360.0)]
    g = ground_track(cam, feet)
    b = cam.bearing_deg([[100.0, 360.0], [400.0, 360.0]])
    np.testing.assert_allclose(g.bearing_deg, [b[0], b[0] + (b[1] - b[0]) / 3,
                                               b[0] + 2 * (b[1] - b[0]) / 3, b[1], b[1]])


def test_bad_camera_options_are_named():
    with pytest.raises(ValueError, match="--camera-height"):
        GroundCamera.from_view(640, 480, height_m=5.0)          # no elevation
    with pytest.raises(ValueError, match="--hfov"):
        GroundCamera.from_view(640, 480, hfov_deg=0.0)
    with pytest.raises(ValueError, match="--camera-elevation"):
        GroundCamera.from_view(640, 480, elevation_deg=95.0)
    with pytest.raises(ValueError, match="camera.json"):
        GroundCamera.from_camera_json({"K": np.eye(3).tolist()})


@pytest.mark.parametrize("name", ["s1", "s2", "s3"])
def test_true_views_with_bearings_reproduce_the_scenario_path(name):
    """The scenario's own ground truth (poses, line-of-sight headings), its
    walker's feet projected by its camera: with the bearing the integrated
    path is the true one (up to the polygonal steps); without it, it is not
    (s2, s3: the walker's bearing swings by ±10° around the circles)."""
    from hmmgait.evaluation.metrics import trajectory_error
    from hmmgait.synth.scenarios import SCENARIOS, _labels, _setup

    n = SCENARIOS[name].n_frames
    setup = _setup(name, SCENARIOS[name].default_height, 0, n)
    lab = _labels(setup.motion, setup.camera)
    feet = np.c_[setup.motion.position, np.zeros(n)]
    uv = np.stack([setup.camera.project(feet[t], t)[0] for t in range(n)])
    cam = GroundCamera.from_camera_json(setup.camera.to_json())
    ground = ground_track(cam, uv, np.arange(n))
    np.testing.assert_allclose(ground.ground_xy, setup.motion.position, atol=1e-6)
    states = np.asarray(lab["state"])
    psi = np.asarray(lab["heading_deg"], float)
    true_xy = np.c_[lab["x"], lab["y"]]
    new = integrate_on_ground(states, ground, heading_deg=psi, window=30)
    old = integrate_on_ground(states, None, heading_deg=psi)
    e_new = trajectory_error(new.xy, true_xy)["trajectory_error"]
    e_old = trajectory_error(old.xy, true_xy)["trajectory_error"]
    assert e_new < 0.01
    if name != "s1":
        assert e_old > 2 * e_new
    # no alignment needed in metres: the path starts where the walker does
    assert np.linalg.norm(new.xy[0] - true_xy[0]) < 1e-6
