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


@pytest.mark.slow
def test_bank_reads_real_and_parametric_walker_alike_front_and_back(straight):
    from hmmgait.run.workflow import default_bank
    bank = default_bank(progress=False, log=lambda *a: None)
    joints, fps = straight
    turned = joints * np.array([-1.0, -1.0, 1.0])           # 180° about z: towards the camera
    for j, view in ((joints, 7), (turned, 3)):
        for control in (False, True):
            pred, truth = _c64_views(bank, j, fps, control)
            assert np.all(truth == view)
            right = float(np.mean(pred == view))
            mirrored = float(np.mean(pred == (view + 4 - 1) % 8 + 1))   # V7 <-> V3
            who = "our walker on its path" if control else "the real walker"
            # per frame, no temporal model: most frames right, few mirrored
            assert right >= 0.6, f"{who}, V{view}: C64 right on {right:.0%} of frames"
            assert mirrored <= 0.25, f"{who}, V{view}: C64 mirrored on {mirrored:.0%} of frames"
