"""The walker's arm parameters and the training draw of the upper body and build (issue 20, item 0)."""
from dataclasses import replace

import numpy as np
import pytest

from hmmgait.synth import walker as W

LEGS = (0, 1, 2, 3, 4, 5)                 # feet, knees, hips
ARM = {1.0: (10, 8, 6), -1.0: (11, 9, 7)}   # side → shoulder, elbow, hand


def _elbow_flexion(J, side):
    s, e, h = ARM[side]
    ua, fa = J[:, e] - J[:, s], J[:, h] - J[:, e]
    cos = np.sum(ua * fa, -1) / np.linalg.norm(ua, axis=-1) / np.linalg.norm(fa, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1, 1)))


def _upper_arm_forward(J, side):
    s, e, _ = ARM[side]
    ua = J[:, e] - J[:, s]
    return np.degrees(np.arctan2(ua[:, 0], -ua[:, 2]))


def test_elbow_bends_at_the_front_of_the_swing_only():
    """elbow_swing_flex_deg: the elbow bends by that much more at the front, not at all at the back."""
    # no abduction: the flexion is then the angle in the sagittal plane exactly
    subj = replace(W.Subject(), elbow_flex_deg=3.0, arm_swing_deg=30.0, pelvis_rotation_deg=0.0,
                   arm_abduction_deg=0.0)
    phase = np.linspace(0, 1, 401, endpoint=False)
    base = W.local_walk(phase, subj)
    bent = W.local_walk(phase, replace(subj, elbow_swing_flex_deg=50.0))
    for side in (1.0, -1.0):
        fwd = _upper_arm_forward(base, side)
        front, back = np.argmax(fwd), np.argmin(fwd)
        assert fwd[front] == pytest.approx(30.0, abs=0.5) and fwd[back] == pytest.approx(-30.0, abs=0.5)
        extra = _elbow_flexion(bent, side) - _elbow_flexion(base, side)
        assert extra[front] == pytest.approx(50.0, abs=0.5)
        assert abs(extra[back]) < 0.5
        # the upper arm itself does not move
        assert np.allclose(bent[:, ARM[side][1]], base[:, ARM[side][1]])


def test_arm_abduction_moves_the_hands_out():
    """arm_abduction_deg a: the straight hanging arm leans atan(sin a) out of the side plane
    (8.9° at the default 9°, 18.9° at 20°), so its hand is reach · sin a / √(1 + sin² a) out."""
    subj = replace(W.Subject(), arm_swing_deg=0.0, elbow_flex_deg=0.0, pelvis_rotation_deg=0.0)
    phase = np.array([0.0, 0.3])
    for abd in (0.0, 9.0, 20.0):
        J = W.local_walk(phase, replace(subj, arm_abduction_deg=abd))
        reach = (subj.upper_arm_frac + subj.forearm_frac) * subj.height
        for side in (1.0, -1.0):
            s, _, h = ARM[side]
            out = side * (J[:, h, 1] - J[:, s, 1])
            sa = np.sin(np.deg2rad(abd))
            assert np.allclose(out, reach * sa / np.sqrt(1 + sa ** 2), atol=1e-9)


def test_default_arm_is_the_previous_walker():
    """The new parameters' defaults keep the 9° abduction and no extra front flexion."""
    s = W.Subject()
    assert s.arm_abduction_deg == 9.0 and s.elbow_swing_flex_deg == 0.0


@pytest.mark.parametrize("seed", range(20))
def test_draw_build_changes_the_upper_body_and_build_only(seed):
    """draw_build: widths and arms within the BUILD_* ranges (scaled with height); legs untouched."""
    subj = W.draw_walker(np.random.default_rng(seed))
    b = W.draw_build(np.random.default_rng(100 + seed), subj)
    sc = subj.height / 1.75
    for value, (lo, hi) in ((b.shoulder_half_width / sc, W.BUILD_SHOULDER_HALF_WIDTH),
                            (b.hip_half_width / sc, W.BUILD_HIP_HALF_WIDTH),
                            (b.upper_arm_frac, W.BUILD_UPPER_ARM_FRAC),
                            (b.forearm_frac, W.BUILD_FOREARM_FRAC),
                            (b.arm_abduction_deg, W.BUILD_ABDUCTION_DEG)):
        assert lo <= value <= hi
    lo, hi = W.BUILD_LEAN_DEG
    assert lo <= b.trunk_lean_deg <= hi
    assert b.trunk_lean_deg <= subj.trunk_lean_deg + W.BUILD_LEAN_SHIFT_DEG[1] + 1e-9
    assert subj.arm_swing_deg <= b.arm_swing_deg <= max(1.8 * subj.arm_swing_deg, 45.0)
    kept = ("height", "hip_frac", "knee_frac", "ankle_frac", "foot_length", "cadence",
            "step_length", "stance_fraction", "swing_skew", "leg_extension", "clearance_m",
            "step_width_frac", "pelvis_rotation_deg", "pelvis_obliquity_m", "lateral_sway_m")
    assert all(getattr(b, k) == getattr(subj, k) for k in kept)


def test_draw_build_reaches_the_capture_build():
    """Over 200 draws the range holds narrow (≤ 0.11 m) and broad (≥ 0.20 m) shoulders, and
    about half the walkers bend the elbow with the swing."""
    rng = np.random.default_rng(7)
    bs = [W.draw_build(rng, W.Subject()) for _ in range(200)]
    sh = np.array([b.shoulder_half_width for b in bs])
    assert (sh <= 0.11).sum() >= 10 and (sh >= 0.20).sum() >= 10
    bending = np.mean([b.elbow_swing_flex_deg >= 30.0 for b in bs])
    assert 0.35 <= bending <= 0.65


def test_train_preset_without_the_build_draw_is_unchanged():
    """TRAIN_BUILD off (the default): the varied walkers are draw_walker's, arms as before."""
    from hmmgait.synth import scenarios as S
    assert S.TRAIN_BUILD is False
    groups = S._train_groups(0, 10.0)
    for i, g in enumerate(groups[2 * S.TRAIN_SUBJECTS:2 * S.TRAIN_SUBJECTS + 5]):
        assert g.subject == W.draw_walker(S._rng("train-varied", 0, i))


def test_train_preset_varied_walkers_carry_the_drawn_build(monkeypatch):
    """TRAIN_BUILD on: the varied walkers get draw_build (narrow to broad shoulders, elbows
    bending with the swing); the paper's six circle subjects keep draw_subject's build."""
    from hmmgait.synth import scenarios as S
    from hmmgait.synth.scenarios import TRAIN_SUBJECTS, _train_groups
    monkeypatch.setattr(S, "TRAIN_BUILD", True)
    groups = _train_groups(0, 10.0)
    paper, varied = groups[:2 * TRAIN_SUBJECTS], groups[2 * TRAIN_SUBJECTS:]
    assert all(g.subject.elbow_swing_flex_deg == 0.0 and g.subject.arm_abduction_deg == 9.0
               for g in paper)
    rel = np.array([g.subject.shoulder_half_width / g.subject.scale for g in varied])
    assert rel.min() < 0.12 and rel.max() > 0.19
    assert sum(g.subject.elbow_swing_flex_deg >= 30.0 for g in varied) >= len(varied) // 4
