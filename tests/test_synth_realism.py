"""Realism pieces of the benchmark: speed-dependent gait, varied training walks,
recorded motions drawn as recorded, the same-path control, end-on scenarios."""
import numpy as np
import pytest

from hmmgait.synth import paths
from hmmgait.synth.groundtruth import pose_from_phase
from hmmgait.synth.walker import Subject, draw_walker, walk_path, walk_track


def test_draw_walker_covers_real_speeds_with_the_gait_that_goes_with_them():
    rng = np.random.default_rng(0)
    ws = [draw_walker(rng) for _ in range(400)]
    v = np.array([w.speed for w in ws])
    assert v.min() < 0.8 and v.max() > 2.1                # 0.7–2.2 m/s
    step = np.array([w.step_length / w.height for w in ws])
    cad = np.array([w.cadence for w in ws])
    # faster walking: longer steps AND higher cadence (both rise with speed)
    assert np.corrcoef(v, step)[0, 1] > 0.8 and np.corrcoef(v, cad)[0, 1] > 0.8
    assert 80 < cad.min() and cad.max() < 160
    # at speed: less stance, wider arm swing, more trunk lean
    fast, slow = v > 1.8, v < 1.0
    for attr, sign in (("stance_fraction", -1), ("arm_swing_deg", 1), ("trunk_lean_deg", 1)):
        a = np.array([getattr(w, attr) for w in ws])
        assert sign * (a[fast].mean() - a[slow].mean()) > 0, attr


def test_walk_track_with_constant_timing_is_walk_path():
    subj = draw_walker(np.random.default_rng(3))
    p = paths.circle(3.0)
    m = walk_path(p, subj, 90, 30.0, phase0=0.3, start=1.0)
    t = np.arange(90) / 30.0
    m2 = walk_track(p, subj, 0.3 + subj.cycle_rate * t, 1.0 + subj.speed * t, 30.0)
    np.testing.assert_allclose(m2.joints, m.joints)
    with pytest.raises(ValueError, match="one length"):
        walk_track(p, subj, np.zeros(3), np.zeros(4))


def test_path_from_points_recovers_a_circle():
    a = np.linspace(0, 2 * np.pi, 400)
    xy = 2.0 * np.stack([np.cos(a), np.sin(a)], -1)
    p = paths.from_points(xy)
    assert p.length == pytest.approx(2 * np.pi * 2.0, rel=1e-3)
    k = p.curvature(np.linspace(1.0, p.length - 1.0, 50))
    np.testing.assert_allclose(k, 0.5, atol=0.02)
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        paths.from_points(np.zeros((5, 3)))


def test_ankles_at_the_ground_are_lifted_to_the_ankle_height():
    from hmmgait.synth.motion import ANKLE_HEIGHT_FRAC, ankles_above_ground, recorded_stature
    subj = Subject(height=1.70)
    m = walk_path(paths.straight(20.0), subj, 120, 30.0)
    same, lifted = ankles_above_ground(m.joints)
    assert not lifted and np.array_equal(same, m.joints)      # the walker's feet are on the ground
    # a BVH-style conversion: the ground put at the ankle joints
    low = m.joints.copy()
    low[..., 2] -= np.percentile(low[:, :2, 2], 5)
    fixed, lifted = ankles_above_ground(low)
    assert lifted
    H = recorded_stature(fixed)
    assert np.percentile(fixed[:, :2, 2], 5) == pytest.approx(ANKLE_HEIGHT_FRAC * H, rel=1e-6)
    # the lift restores the walker's own ankle height within a centimetre
    np.testing.assert_allclose(fixed[..., 2], m.joints[..., 2], atol=0.01)


def test_recorded_stature_and_head_joint_on_the_walker():
    from hmmgait.synth.motion import head_to_centre, recorded_stature
    subj = Subject(height=1.62)
    m = walk_path(paths.straight(20.0), subj, 120, 30.0)
    # the walker's pelvis sinks in double support (normative knee flexion,
    # the leading leg half a step ahead): its median hip height is ≈ 0.965 of
    # standing, the stature heuristic assumes 0.99
    assert recorded_stature(m.joints) == pytest.approx(1.62, rel=0.04)
    same, moved = head_to_centre(m.joints)
    assert not moved and np.array_equal(same, m.joints)
    # a BVH-like head joint at the skull base, 6 cm above the shoulders
    low = m.joints.copy()
    low[:, 12] = (low[:, 10] + low[:, 11]) / 2 + [0, 0, 0.06]
    fixed, moved = head_to_centre(low)
    assert moved
    np.testing.assert_allclose(fixed[:, 12, 2], m.joints[:, 12, 2], atol=0.04)


def test_capture_is_drawn_as_recorded_and_its_control_shares_its_timing(reference):
    from hmmgait.synth.motion import head_to_centre, load_motion, motion_from_joints, recorded_stature
    from hmmgait.synth.scenarios import motion_control
    j, fps = load_motion(reference / "mocap" / "figure8_walk_13joints_30fps.npz")
    # README: the BVH "Head" joint is the base of the skull
    assert head_to_centre(j)[1]
    # README: 1.2 × life size, so ≈ 1.8–2.2 m
    assert 1.75 < recorded_stature(j) < 2.25
    m = motion_from_joints(j, fps)
    ctrl, subj = motion_control(m, j)
    np.testing.assert_array_equal(pose_from_phase(ctrl.phase), pose_from_phase(m.phase))
    assert 110 < subj.cadence < 135 and 1.6 < subj.speed < 2.4
    # the control walks the recording's own (sway-free) path
    d = np.linalg.norm(ctrl.position - m.position, axis=1)
    assert np.median(d) < 0.1
    dh = np.abs(np.angle(np.exp(1j * (ctrl.heading - m.heading))))
    assert np.median(np.rad2deg(dh)) < 15


@pytest.mark.parametrize("name,view", [("toward", 3), ("away", 7)])
def test_end_on_scenarios_walk_the_line_of_sight(name, view):
    from hmmgait.synth.scenarios import generate
    r = generate(name, rgb=False, progress=False, frames=60, seed=2)
    assert np.all(r.labels["view"] == view)
    assert np.all(r.masks.any(axis=(1, 2)))
    rows = [np.flatnonzero(mk.any(1)).max() for mk in r.masks[::20]]
    # towards the camera the feet move down the image (rows grow); away, up
    assert np.all(np.diff(rows) > 0) if view == 3 else np.all(np.diff(rows) < 0)


def test_train_preset_holds_varied_walks():
    from hmmgait.synth.scenarios import TRAIN_SUBJECTS, _train_groups
    groups = _train_groups(0, 10.0)
    kinds = [g.kind.split()[0] for g in groups[2 * TRAIN_SUBJECTS:]]
    assert set(kinds) == {"circle", "figure", "straight", "random"}
    speeds = [g.subject.speed for g in groups]
    assert min(speeds) < 0.9 and max(speeds) > 1.9
    assert min(g.distance for g in groups) < 27 and max(g.distance for g in groups) > 38
    # every class is present in the pool many times over
    counts = np.zeros(64, int)
    for g in groups:
        counts += np.bincount(g.labels["state"], minlength=64)
    assert counts.min() >= 100


def test_evaluate_motion_arguments_are_checked_before_any_work(tmp_path, capsys, monkeypatch):
    from hmmgait.cli import main

    def tripwire(*a, **k):
        raise AssertionError("slow work reached before the argument check")
    monkeypatch.setattr("hmmgait.run.workflow.default_bank", tripwire)
    cases = [(["--scenario", "s2", "--control"], "--control needs --motion"),
             (["--motion", str(tmp_path / "nope.npz")], "no such file"),
             (["--motion", str(tmp_path / "nope.npz"), "--distance", "-3"], "--distance"),
             (["--scenario", "s2", "--motion-cue", "-1"], "--motion-cue"),
             ([], "--scenario NAME")]
    for extra, needle in cases:
        assert main(["evaluate", *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], (extra, err)
