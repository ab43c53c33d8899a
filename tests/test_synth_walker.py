"""The walker's kinematics against DESIGN.md's pose conventions and gait invariants."""
from dataclasses import replace

import numpy as np
import pytest

from hmmgait.synth import paths
from hmmgait.synth.groundtruth import pose_from_phase
from hmmgait.synth.walker import Subject, canonical_pose_skeletons, draw_subject, local_walk, walk_path

LF, RF, LK, RK, LH, RH, LHAND, RHAND = 0, 1, 2, 3, 4, 5, 6, 7


def test_canonical_skeletons_follow_the_pose_convention():
    S = canonical_pose_skeletons()
    assert S.shape == (8, 13, 3)
    # walking along +x (DESIGN.md): P1 double support left foot in front
    # (left heel strike), P5 right in front
    assert S[0, LF, 0] - S[0, RF, 0] > 0.4
    assert S[4, RF, 0] - S[4, LF, 0] > 0.4
    # both feet low at double support
    assert S[0, [LF, RF], 2].max() < 0.16 and S[4, [LF, RF], 2].max() < 0.16
    # P2-P4: the right leg swings (its foot moves forward past the left one;
    # at P2 it is just leaving the ground, ~10 % of a cycle after the strike)
    assert S[3, RF, 0] > S[2, RF, 0] > S[1, RF, 0] - 0.1
    assert S[3, RF, 0] > S[3, LF, 0]
    # arms opposite to the legs: right hand forward when the left foot is
    assert S[0, RHAND, 0] > S[0, LHAND, 0]
    assert S[4, LHAND, 0] > S[4, RHAND, 0]
    # left joints on the walker's left (+y when walking +x)
    assert np.all(S[:, [LF, LK, LH, 10], 1] > S[:, [RF, RK, RH, 11], 1])
    # mirror symmetry: pose P+4 is pose P with the sides swapped
    swap = [1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 12]
    mirrored = S[[4, 5, 6, 7, 0, 1, 2, 3]][:, swap] * [1, -1, 1]
    np.testing.assert_allclose(mirrored[:, :12, 0], S[:, :12, 0], atol=0.03)


def test_segment_lengths_are_constant_over_the_cycle():
    subj = draw_subject(np.random.default_rng(3))
    J = local_walk(np.linspace(0, 2, 97), subj)
    for a, b, expected in ((LH, LK, (subj.hip_frac - subj.knee_frac) * subj.height),
                           (RK, RF, (subj.knee_frac - subj.ankle_frac) * subj.height),
                           (10, 8, subj.upper_arm_frac * subj.height)):
        d = np.linalg.norm(J[:, a] - J[:, b], axis=-1)
        np.testing.assert_allclose(d, expected, rtol=1e-6)


def test_stance_foot_stays_planted_and_speed_is_step_times_cadence():
    subj = Subject(cadence=110.0, step_length=0.7)
    fps = 120.0
    m = walk_path(paths.straight(20.0), subj, 480, fps)
    phi = np.mod(m.phase, 1.0)
    # the left foot lands just after φ = 0 (φ = 0 is where it is furthest
    # ahead of the pelvis) and is flat on the ground a while later
    stance = (phi > 0.1) & (phi < 0.35)
    rf = m.joints[:, LF, 0]
    cycle = np.floor(m.phase)
    for c in np.unique(cycle[stance]):
        sel = stance & (cycle == c)
        assert np.ptp(rf[sel]) < 1e-3               # no sliding
    v = np.diff(m.position[:, 0]) * fps
    np.testing.assert_allclose(v, subj.step_length * subj.cadence / 60.0, rtol=1e-9)
    # successive left strikes are one stride (two steps) apart
    strikes = np.flatnonzero(np.diff(np.floor(m.phase)) > 0) + 1
    np.testing.assert_allclose(np.diff(rf[strikes]), 2 * subj.step_length, atol=0.02)


def test_pelvis_bobs_a_few_centimetres_and_knee_flexes_most_in_swing():
    subj = Subject()
    phase = np.linspace(0, 1, 200, endpoint=False)
    J = local_walk(phase, subj)
    pz = (J[:, LH, 2] + J[:, RH, 2]) / 2
    assert 0.02 < np.ptp(pz) < 0.07
    # left knee flexion angle (180° − hip-knee-ankle angle); the left heel strikes at φ = 0
    u = J[:, LH] - J[:, LK]
    w = J[:, LF] - J[:, LK]
    ang = np.degrees(np.arccos(np.sum(u * w, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(w, axis=-1)))
    flex = 180 - ang
    peak = phase[np.argmax(flex)]
    assert subj.stance_fraction - 0.07 <= peak <= 0.9   # swing peak of the left knee
    assert 40 < flex.max() < 80


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ground_truth_pose_advances_by_zero_or_one(seed):
    subj = draw_subject(np.random.default_rng(seed), cadence_range=(90, 130))
    m = walk_path(paths.circle(5.0), subj, 600, 30.0, phase0=0.37)
    pose = pose_from_phase(m.phase)
    adv = (pose[1:] - pose[:-1]) % 8
    assert set(np.unique(adv)) <= {0, 1}
    assert np.all(np.unique(pose) == np.arange(1, 9))


def test_feet_match_the_ground_truth_pose_on_a_curved_path():
    subj = draw_subject(np.random.default_rng(5))
    m = walk_path(paths.circle(5.0, clockwise=True), subj, 400, 30.0)
    pose = pose_from_phase(m.phase)
    fwd = np.stack([np.cos(m.heading), np.sin(m.heading)], -1)
    lead = np.sum((m.joints[:, LF, :2] - m.joints[:, RF, :2]) * fwd, -1)   # left ahead at P1
    assert np.all(lead[pose == 1] > 0.3)
    assert np.all(lead[pose == 5] < -0.3)


# P1 step-length bound per leg model (see the comment at the assertion)
P1_STEP_BOUND = {"classic": 0.22, "person": 0.15}


@pytest.mark.parametrize("legs", sorted(P1_STEP_BOUND))
def test_walker_resembles_real_motion_capture_pose_by_pose(reference, legs):
    """Bin the real figure-8 walk by its foot-derived pose and compare with our walker.

    Both leg models (``Subject.legs``): the default classic legs and the
    opt-in person legs; only the P1 step-length bound differs.

    Both are expressed in the walker's body frame (x forward from the hips'
    heading, y left, z up) and divided by the head joint's height.  Joint
    conventions differ (BVH wrists and skull base vs our palms and head
    centre), so the bound is loose; the orderings are exact.
    """
    from hmmgait.synth.motion import load_motion, motion_from_joints
    j, fps = load_motion(reference / "mocap" / "figure8_walk_13joints_30fps.npz")
    m = motion_from_joints(j, fps)
    pel = (j[:, 4] + j[:, 5]) / 2
    c, s = np.cos(m.heading)[:, None], np.sin(m.heading)[:, None]
    rel = j.copy()
    rel[..., :2] -= pel[:, None, :2]
    body = np.stack([rel[..., 0] * c + rel[..., 1] * s, -rel[..., 0] * s + rel[..., 1] * c,
                     rel[..., 2]], -1)
    body /= np.median(j[:, 12, 2] - j[:, :2, 2].min(1))
    pose = pose_from_phase(m.phase)
    M = np.stack([body[pose == p].mean(0) for p in range(1, 9)])
    # our walker at the capture's own stature, cadence and step length (a
    # brisk walk: long steps), so that the comparison is of the pose shapes
    from hmmgait.synth.motion import gait_events
    ev = gait_events(j, fps)
    t = ev["left_strike"]
    stride = np.median(np.linalg.norm(np.diff(j[np.round(t).astype(int), 0, :2], axis=0), axis=1))
    stature = float(np.median(j[:, 12, 2] - j[:, :2, 2].min(1))) / 0.935
    subj = Subject(height=stature, cadence=120.0 * fps / np.median(np.diff(t)),
                   step_length=stride / 2, legs=legs)
    # binned exactly like the capture (each pose's mean over its 1/8 cycle)
    phi = np.linspace(0, 1, 800, endpoint=False)
    W = local_walk(phi, subj)
    C = np.stack([W[pose_from_phase(phi) == p].mean(0) for p in range(1, 9)])
    C = C / np.mean(C[:, 12, 2] - C[:, :2, 2].min(1))
    # the same pose structure in real data: left foot leads at P1, right at P5,
    # the arm opposite the leading leg swings forward
    assert M[0, LF, 0] > M[0, RF, 0] + 0.2 and M[4, RF, 0] > M[4, LF, 0] + 0.2
    assert M[0, RHAND, 0] > M[0, LHAND, 0] and M[4, LHAND, 0] > M[4, RHAND, 0]
    # step length (feet apart at double support, P1's mean) against the real
    # one.  Classic legs (the default): within 22 %.  It was 15 % until
    # 2026-12-21, when the walker's feet were made to land at φ =
    # LANDING_PHASE = 0.04 instead of at its own furthest-ahead instant: this
    # long-stepped walker now lands at 0.04 (was 0.07), inside P1, and P1's
    # mean spread is 0.71 against the capture's 0.59 (20 %; 0.67, 13 %,
    # before).  The cause is the classic legs' stride geometry, not the
    # labels: the landing foot half a step ahead of the pelvis (the captures:
    # 0.36-0.42) and the trailing heel still flat at the other foot's landing
    # (the captures' ankles are 4-6 cm up), so the widest spread is the whole
    # step, 19 % over the capture's.  Person legs: within 15 % (measured
    # 14.5 %, 0.676 vs 0.590 of the head height) — landing 0.44 of a step
    # ahead and the terminal-stance heel rise (walker._heel_rise_deg) bring it
    # to the capture's.  The default stays classic (docs/synth.md: the person
    # legs as the bank's walker cost the s2 view and the straight capture).
    ours = C[0, LF, 0] - C[0, RF, 0]
    real = M[0, LF, 0] - M[0, RF, 0]
    assert abs(ours - real) / real < P1_STEP_BOUND[legs], (legs, ours, real)
    # whole skeletons: mean joint distance ≤ 11 % of the stature in every pose
    # (the largest single terms are the hands, 0.13–0.21: BVH wrists vs our
    # palms; the legs of this brisk, long-stepped capture are within 0.10)
    err = np.linalg.norm(M - C, axis=-1)
    assert np.all(err.mean(1) < 0.11), err.mean(1)
    assert np.all(err[:, :6].mean(1) < 0.10), err[:, :6].mean(1)
    # vertical layout of the body (knee, hip) within 5 % of the stature
    np.testing.assert_allclose(C[:, [2, 3, 4, 5], 2].mean(0), M[:, [2, 3, 4, 5], 2].mean(0), atol=0.05)


def test_walker_leans_into_turns():
    """On a circle the head leans towards the centre by half of atan(v²κ/g) (feet do the rest)."""
    subj = Subject(cadence=120.0, step_length=0.8)        # 1.6 m/s
    phase = np.linspace(0, 1, 16, endpoint=False)
    r = 3.0
    straight = local_walk(phase, subj)
    left = local_walk(phase, subj, curvature=np.full(16, 1 / r))
    right = local_walk(phase, subj, curvature=np.full(16, -1 / r))
    from hmmgait.synth.walker import TURN_LEAN_SHARE
    lean = TURN_LEAN_SHARE * np.arctan(subj.speed ** 2 / r / 9.81)
    dy = left[:, 12, 1] - straight[:, 12, 1]
    np.testing.assert_allclose(dy, left[:, 12, 2] * np.tan(lean), rtol=1e-9)
    assert np.all(dy > 0.05) and np.all(right[:, 12, 1] - straight[:, 12, 1] < -0.05)
    np.testing.assert_allclose(left[:, :2, 1], straight[:, :2, 1], atol=0.02)   # feet stay


@pytest.mark.parametrize("legs", ["classic", "person"])
@pytest.mark.parametrize("kind", ["subject", "walker"])
def test_every_walker_lands_at_the_same_label_phase(kind, legs):
    """The pose labels mean one body configuration for every walker: the left
    foot stops moving (its swing ends) at φ = LANDING_PHASE, whatever the gait.
    (The furthest-ahead instant, used before, fell anywhere from the landing to
    0.08 cycles before it: a third of the training walkers were labelled 0.04
    cycles late.)"""
    from hmmgait.synth.walker import LANDING_PHASE, draw_walker
    fps = 600.0
    for seed in range(12):
        rng = np.random.default_rng(seed)
        subj = replace(draw_subject(rng) if kind == "subject" else draw_walker(rng), legs=legs)
        m = walk_path(paths.straight(40.0), subj, int(1.6 * fps / subj.cycle_rate), fps,
                      phase0=0.3)
        v = np.abs(np.diff(m.joints[:, LF, 0])) * fps            # left foot's ground speed
        still = v < 1e-6
        starts = np.flatnonzero(still[1:] & ~still[:-1]) + 1
        ends = np.flatnonzero(still[:-1] & ~still[1:]) + 1
        # the planted stance (a tenth of a cycle or more still; the foot also
        # pauses for an instant at toe-off)
        lands = np.array([a for a in starts if (ends[ends > a][:1] - a >= 0.1 * fps / subj.cycle_rate).all()
                          and (ends > a).any()])
        assert len(lands) >= 1
        phi = np.mod(m.phase[lands], 1.0)
        # one frame at 600 fps is ≤ 0.004 of a cycle
        np.testing.assert_allclose(phi, LANDING_PHASE, atol=0.006)
        # and the feet are furthest apart there (double support, left in front)
        lead = m.joints[:, LF, 0] - m.joints[:, RF, 0]
        k = lands[0]
        window = slice(k - int(0.2 * fps / subj.cycle_rate), k + int(0.2 * fps / subj.cycle_rate))
        assert abs(np.mod(m.phase[window][np.argmax(lead[window])], 1.0) - LANDING_PHASE) < 0.006


def test_leg_models_default_classic_and_unknown_name_fails():
    """Subject.legs: "classic" by default (the default bank's walker), "person"
    opt-in; an unknown name fails at construction, naming the choices."""
    from hmmgait.synth.walker import CLASSIC_LEGS, LEG_MODELS, PERSON_LEGS, leg_model
    assert Subject().legs == "classic" and leg_model(Subject()) is CLASSIC_LEGS
    assert leg_model(Subject(legs="person")) is PERSON_LEGS
    assert sorted(LEG_MODELS) == ["classic", "person"]
    with pytest.raises(ValueError, match=r"legs='knees'.*classic.*person"):
        Subject(legs="knees")
    assert Subject(legs="person").to_dict()["legs"] == "person"


@pytest.mark.parametrize("legs, share", [("classic", 0.5), ("person", 0.44)])
def test_landing_foot_is_the_leg_models_share_of_a_step_ahead(legs, share):
    """At the left landing (φ = LANDING_PHASE) the flat left ankle is the leg
    model's landing share of the step ahead of the pelvis (classic: half a
    step; person: 0.44, the shared captures land 0.36-0.42 ahead)."""
    from hmmgait.synth.walker import LANDING_PHASE
    for subj in (Subject(legs=legs), Subject(legs=legs, height=1.9, step_length=0.85)):
        J = local_walk(np.array([LANDING_PHASE]), subj)[0]
        ahead = J[LF, 0] - (J[4, 0] + J[5, 0]) / 2
        assert abs(ahead / subj.step_length - share) < 0.01, (legs, ahead / subj.step_length)
