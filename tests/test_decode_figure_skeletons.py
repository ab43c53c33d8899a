"""The figures' skeleton table is the walker's canonical poses (it is data so that
report/ does not import synth/; this test is what keeps the two together)."""
import numpy as np
import pytest

from hmmgait.report.decode_figure import pose_skeletons
from hmmgait.synth.walker import canonical_pose_skeletons


def test_table_is_the_walkers_canonical_poses():
    np.testing.assert_allclose(pose_skeletons(8), canonical_pose_skeletons(8), atol=6e-5)


def test_left_foot_in_front_at_p1_right_at_p5():
    sk = pose_skeletons(8)              # walking along +x; joint 0 left foot, 1 right foot
    assert sk[0, 0, 0] > sk[0, 1, 0] and sk[4, 1, 0] > sk[4, 0, 0]


def test_other_pose_counts_are_refused_with_a_clear_message():
    with pytest.raises(ValueError, match="8 poses"):
        pose_skeletons(6)
