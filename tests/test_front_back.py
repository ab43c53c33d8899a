"""Front and back as real people show them (issue 20, item 0).

The shared straight capture walks straight away from the ``--motion``
camera (V7, back view); turned 180° about z it walks towards it (V3, front
view).  The default bank, trained on the parametric walker only, must read
the real walker and our walker on the same path and timing (the same-path
control) the same way, in both directions.
"""
import numpy as np
import pytest

STRAIGHT = "straight_walk_youthful_13joints_30fps_metric.npz"


@pytest.fixture(scope="module")
def straight(reference):
    from hmmgait.synth.motion import load_motion
    path = reference / "mocap" / STRAIGHT
    if not path.is_file():
        pytest.skip(f"{path} not found: the shared straight walk is part of the reference data")
    return load_motion(path)


def _c64_views(bank, joints, fps, control):
    from hmmgait.run.pipeline import features_from_masks
    from hmmgait.synth.scenarios import generate_motion
    from hmmgait.vision.segment import SegmentParams
    r = generate_motion(joints, fps, height=10.0, distance=30.0, rgb=False, progress=False,
                        control=control)
    fs = features_from_masks(r.masks, SegmentParams(), progress=False)
    assert not fs.missing.any()
    s = np.argmin(bank.c64_loss(fs.features), 1)
    return s // 8 + 1, r.labels["view"]


def test_straight_walk_is_end_on_in_both_directions(straight):
    """The ground truth itself: V7 walking away as recorded, V3 turned round."""
    from hmmgait.synth.scenarios import generate_motion
    joints, fps = straight
    turned = joints * np.array([-1.0, -1.0, 1.0])
    for j, view in ((joints, 7), (turned, 3)):
        r = generate_motion(j[:40], fps, height=10.0, distance=30.0, rgb=False, progress=False)
        assert np.all(r.labels["view"] == view)


@pytest.fixture(scope="module")
def bank():
    from hmmgait.run.workflow import default_bank
    return default_bank(progress=False, log=lambda *a: None)


def _shares(bank, joints, fps, view, control):
    pred, truth = _c64_views(bank, joints, fps, control)
    assert np.all(truth == view)
    mirrored = (view + 4 - 1) % 8 + 1                     # V7 <-> V3
    return float(np.mean(pred == view)), float(np.mean(pred == mirrored))


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["away", "towards"])
def test_bank_reads_our_walker_on_the_real_path_front_and_back(straight, bank, direction):
    """The same-path control (our walker, the capture's path and timing), per frame."""
    joints, fps = straight
    j, view = (joints, 7) if direction == "away" else (joints * np.array([-1.0, -1.0, 1.0]), 3)
    right, mirrored = _shares(bank, j, fps, view, control=True)
    assert right >= 0.8, f"our walker {direction}: C64 right on {right:.0%} of frames"
    assert mirrored <= 0.15, f"our walker {direction}: C64 mirrored on {mirrored:.0%}"


def _away_fails(reason):
    """Both directions, walking away an expected (strict) failure for ``reason``."""
    return pytest.mark.parametrize("direction", [
        pytest.param("away", marks=pytest.mark.xfail(strict=True, reason=reason)), "towards"])


@pytest.mark.slow
@_away_fails("issue 20 item 0 still open: per frame, the default bank reads the real walker "
             "walking away as walking towards (V3) on most frames (2026-12-18: V7 on 22-35 %); "
             "the soft decoders get the view right over the sequence")
def test_bank_reads_the_real_walker_front_and_back(straight, bank, direction):
    """The shared capture itself, per frame: most frames right, few mirrored."""
    joints, fps = straight
    j, view = (joints, 7) if direction == "away" else (joints * np.array([-1.0, -1.0, 1.0]), 3)
    right, mirrored = _shares(bank, j, fps, view, control=False)
    assert right >= 0.7, f"the real walker {direction}: C64 right on {right:.0%} of frames"
    assert mirrored <= 0.25, f"the real walker {direction}: C64 mirrored on {mirrored:.0%}"


def _agreement(bank, joints, fps, view):
    """Per-frame C64 views of the capture and of our walker on its path: (agree, capture right,
    control right) shares."""
    real, truth = _c64_views(bank, joints, fps, control=False)
    ours, truth_c = _c64_views(bank, joints, fps, control=True)
    assert np.all(truth == view) and np.all(truth_c == view)
    return float(np.mean(real == ours)), float(np.mean(real == view)), float(np.mean(ours == view))


@pytest.mark.slow
@_away_fails("issue 20 item 0 still open: walking away, the default bank reads our walker as V7 "
             "(93 %) but the real walker mostly as V3: per-frame agreement 0.23 on masks "
             "(2026-12-24; 0.37/0.47/0.49 with the build draw, train seeds 0/1/2)")
def test_bank_reads_the_real_walker_as_our_walker_on_its_path(straight, bank, direction):
    """The shared straight walk and our walker on its path and timing, read frame by frame:
    the same view on most frames, and that view the true one (issue 20 item 0)."""
    joints, fps = straight
    j, view = (joints, 7) if direction == "away" else (joints * np.array([-1.0, -1.0, 1.0]), 3)
    agree, real, ours = _agreement(bank, j, fps, view)
    assert agree >= 0.7, (f"{direction}: the bank reads the real walker as it reads ours on "
                          f"{agree:.0%} of frames (real right {real:.0%}, ours {ours:.0%})")
    assert min(real, ours) >= 0.7, f"{direction}: real right {real:.0%}, ours {ours:.0%}"
