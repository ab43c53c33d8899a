"""paper_repro.authors_geometry: camera from marked circles, walker heading, reference views.

Synthetic cases have known answers by construction (a camera we chose, discs
we drew, a walker we placed); the last test runs on the authors' frames when
the reference data is present.
"""
import numpy as np
import pytest

from paper_repro import authors_geometry as G
from hmmgait.errors import HmmgaitError
from hmmgait.util.reference import reference_dir

W, H = 1280, 720
TRUE = G.Camera(f=1900.0, pitch=np.radians(26.0), yaw=np.radians(2.5), roll=np.radians(0.4),
                cx=W / 2, cy=H / 2)
R = 0.3                                   # circle radius, camera heights
CENTRES = np.array([[0.05, 1.75], [0.08, 2.36]])
RING_ANGLES = [np.linspace(0, 2 * np.pi, 12, endpoint=False) + 0.1,
               np.linspace(0, 2 * np.pi, 16, endpoint=False) + 0.05]


def _marker_pixels(cam=TRUE):
    pts = []
    for (Xc, Yc), a in zip(CENTRES, RING_ANGLES):
        u, v = cam.project(Xc + R * np.cos(a), Yc + R * np.sin(a))
        pts.append(np.stack([u, v], 1))
    centres = np.stack(cam.project(CENTRES[:, 0], CENTRES[:, 1]), 1)
    return pts, centres


def test_project_and_ground_are_inverse():
    X = np.array([0.0, 0.3, -0.4]); Y = np.array([1.5, 2.0, 3.0])
    u, v = TRUE.project(X, Y)
    X2, Y2 = TRUE.ground(u, v)
    np.testing.assert_allclose(X2, X, atol=1e-9)
    np.testing.assert_allclose(Y2, Y, atol=1e-9)
    # a pixel above the horizon has no ground point
    X3, _ = TRUE.ground(np.array([640.0]), np.array([-5000.0]))
    assert np.isnan(X3[0])


def test_image_centre_is_on_the_optical_axis_and_its_heading_follows_the_yaw():
    # yaw turns the optical axis to the right: its ground direction is 90° − yaw from +X
    assert TRUE.optical_axis_heading() == pytest.approx(np.pi / 2 - TRUE.yaw, abs=1e-9)


def test_canonical_form_keeps_the_rotation():
    flipped = G.Camera(TRUE.f, np.pi - TRUE.pitch, TRUE.yaw + np.pi, TRUE.roll + np.pi,
                       TRUE.cx, TRUE.cy)
    np.testing.assert_allclose(flipped.rotation(), TRUE.rotation(), atol=1e-12)
    c = G._canonical(flipped)
    assert c.pitch == pytest.approx(TRUE.pitch) and c.yaw == pytest.approx(TRUE.yaw)
    assert c.roll == pytest.approx(TRUE.roll)


def test_rings_are_found_among_spurious_markers_and_the_camera_is_recovered():
    rings, centres = _marker_pixels()
    rng = np.random.default_rng(3)
    spurious = np.array([[100.0, 80.0], [1200.0, 650.0], [900.0, 30.0]])
    pts = np.concatenate(rings + [centres, spurious])
    pts = pts + rng.normal(0, 0.3, pts.shape)
    found = G.find_rings(rng.permutation(pts), seed=1)
    sizes = sorted(len(r) for r, _ in found)
    assert sizes == [12, 16]
    for ring, centre in found:
        # the centre disc chosen is one of the two true centres
        assert np.min(np.hypot(*(centres - centre).T)) < 1.5
    cal = G.calibrate(found, (W, H))
    assert cal.camera.f == pytest.approx(TRUE.f, rel=0.02)
    assert np.degrees(cal.camera.pitch) == pytest.approx(np.degrees(TRUE.pitch), abs=0.3)
    assert np.degrees(cal.camera.roll) == pytest.approx(np.degrees(TRUE.roll), abs=0.3)
    # yaw alone is a gauge (turning the camera and the ground together changes no pixel);
    # what is observable is where the circles lie relative to the optical axis
    def azimuths(cam, centres):
        return np.degrees(np.arctan2(centres[:, 1], centres[:, 0]) - cam.optical_axis_heading())
    got = sorted(azimuths(cal.camera, cal.centres)); want = sorted(azimuths(TRUE, CENTRES))
    np.testing.assert_allclose(got, want, atol=0.3)
    np.testing.assert_allclose(sorted(np.hypot(*cal.centres.T)), sorted(np.hypot(*CENTRES.T)),
                               rtol=0.02)
    assert cal.radius == pytest.approx(R, rel=0.02)
    assert cal.rms_px < 1.0


def test_too_few_markers_is_a_clear_error():
    with pytest.raises(HmmgaitError, match="ring"):
        G.find_rings(np.random.default_rng(0).uniform(0, 500, (7, 2)))


def test_background_removes_a_moving_walker_and_markers_are_found_where_drawn():
    import cv2
    rng = np.random.default_rng(0)
    base = np.zeros((H, W, 3), np.uint8)
    base[:] = (60, 110, 50)
    base = np.clip(base + rng.normal(0, 6, base.shape), 0, 255).astype(np.uint8)
    rings, centres = _marker_pixels()
    drawn = np.concatenate(rings + [centres])
    for x, y in drawn:
        cv2.circle(base, (int(round(x)), int(round(y))), 3, (235, 235, 235), -1)
    frames = []
    for t in range(15):
        f = base.copy()
        # a dark walker passing over the first disc in a third of the frames
        x0, y0 = drawn[0] + (t - 7) * 4
        cv2.rectangle(f, (int(x0) - 10, int(y0) - 40), (int(x0) + 10, int(y0) + 5), (20, 20, 30), -1)
        frames.append(f)
    assert len(G.detect_markers(frames[7])) < len(drawn)        # the walker hides one
    got = G.detect_markers(G.background(frames))
    assert len(got) == len(drawn)
    d = np.hypot(*(got[:, None, :] - np.round(drawn)[None]).transpose(2, 0, 1)).min(1)
    assert d.max() < 0.5


def test_walker_heading_matches_the_ground_truth_convention():
    from hmmgait.synth.groundtruth import relative_heading_deg
    cal = G.Calibration(TRUE, R, CENTRES, 0.0, 0.0)
    T = 120
    # a walker 10 % outside the near ring, anticlockwise, from its near point
    a = -np.pi / 2 + np.linspace(0, 0.9, T)
    Xc, Yc = CENTRES[0]
    walker = np.stack([Xc + 1.1 * R * np.cos(a), Yc + 1.1 * R * np.sin(a)], 1)
    heading = a + np.pi / 2
    u, v = TRUE.project(walker[:, 0], walker[:, 1])
    rng = np.random.default_rng(1)
    foot = np.stack([u, v], 1) + rng.normal(0, 1.5, (T, 2))      # gait sway, pixels
    foot[10] = np.nan                                            # a missing frame
    w = G.walker_headings(cal, foot)
    assert w["ring"] == 0
    truth = relative_heading_deg(heading, walker, np.zeros(2))
    assert np.max(np.abs(w["psi_los"] - truth)) < 1.0
    # camera axes differ from the line of sight by the walker's azimuth from the optical axis
    az = np.degrees(np.arctan2(walker[:, 0], walker[:, 1])) - np.degrees(TRUE.yaw)
    assert np.max(np.abs((w["psi_los"] - w["psi_cam"]) - az)) < 1.0


def test_agreement_counts_frames_and_leaves_out_ambiguous_ones():
    ref = {"view_los": np.array([5, 5, 6, 6]), "ambiguous_los": np.array([0, 1, 0, 0], bool),
           "view_cam": np.array([5, 5, 5, 6]), "ambiguous_cam": np.array([0, 0, 0, 0], bool)}
    a = G.agreement(np.array([5, 6, 6, 5]), ref)
    assert a["view_same_geometry_los"] == 0.5
    assert a["view_same_geometry_los_unambiguous"] == pytest.approx(2 / 3)
    assert a["view_same_geometry_cam"] == 0.25


def test_pose_agreement_counts_cyclic_neighbours_changes_and_backward_steps():
    # poses 1..8; the published run advances one pose every two frames
    pub = np.array([8, 8, 1, 1, 2, 2, 3, 3])
    run = np.array([1, 1, 1, 8, 2, 6, 6, 3])      # 8→1 is one step forward across the cycle's end
    a = G.pose_agreement(run, pub, 8)
    # |1-8| cyclic = 1, 1-8 ok, 1-1, 8-1 = 1, 2-2, 6-2 = 4 (no), 6-3 = 3 (no), 3-3
    assert a["pose_near_published"] == pytest.approx(6 / 8)
    # changes: 1→8 (back one), 8→2 (forward two), 2→6 (four: neither way), 6→3 (back three)
    assert a["pose_changes"] == 4
    assert a["pose_changes_backwards"] == 2


REF = reference_dir()
HAVE = REF is not None and (REF / "uav-circle-h10" / "frames").is_dir() \
    and (REF / "uav-circle-h10" / "c4").is_dir()


@pytest.mark.slow
@pytest.mark.skipif(not HAVE, reason="the authors' reference data (../shared/reference or "
                                     "$HMMGAIT_REFERENCE) is absent")
def test_on_the_authors_frames():
    doc = G.authors_geometry()
    assert doc["present"]
    assert doc["camera"]["fit_rms_px"] < 1.5                   # the discs do lie on two circles
    assert sorted(doc["ring_markers"]) == [8, 17]
    # the walker keeps to a circle concentric with a ring (sd under 5 % of its radius)
    ring_r = doc["circle_radius_camera_heights"]
    scale = doc["if_radius_5m"]["camera_height_m"]
    walk_r = doc["if_radius_5m"]["walker_circle_radius_m"] / scale
    assert doc["walker_radius_sd_camera_heights"] < 0.05 * walk_r
    assert 0.9 < walk_r / ring_r < 1.4
    # the walker is right of the optical axis, so the line-of-sight heading leads
    assert doc["first_V6_los"] < doc["first_V6_cam"]
    rows = {r["run"].split(" (")[0]: r for r in doc["rows"]}
    # the published run follows camera-aligned axes better than DESIGN.md's line of sight
    pub = rows["published"]
    assert pub["view_same_geometry_cam_unambiguous"] > pub["view_same_geometry_los_unambiguous"]
    # our smoothers, in DESIGN.md's convention, read the real walker's view
    for name in ("hmm-smooth", "pf-heading-lag"):
        assert rows[name]["view_same_geometry_los_unambiguous"] >= 0.85, rows[name]
    # issue 20's figures for the exact smoothers: view >= 0.90 of clear frames, poses within
    # one of the published run on >= 0.93, 21-27 pose changes, none backwards
    for name in ("hmm-smooth", "cadence-smooth"):
        r = rows[name]
        assert r["view_same_geometry_los_unambiguous"] >= 0.90, r
        assert r["pose_near_published"] >= 0.93, r
        assert 21 <= r["pose_changes"] <= 27 and r["pose_changes_backwards"] == 0, r


def test_without_the_reference_data_it_says_so_and_writes_no_figure(tmp_path, monkeypatch, capsys):
    import json
    empty = tmp_path / "reference"
    empty.mkdir()
    monkeypatch.setenv("HMMGAIT_REFERENCE", str(empty))
    fig = tmp_path / "fig.png"
    assert G.main(["--out", str(tmp_path / "out"), "--figure", str(fig)]) == 0
    doc = json.loads((tmp_path / "out" / "authors_geometry.json").read_text())
    assert doc["present"] is False and "absent" in doc["reason"]
    assert "absent" in capsys.readouterr().out
    assert not fig.exists()
