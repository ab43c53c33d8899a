"""Dropout and occlusion of rendered frames (hmmgait.synth.occlusion)."""
import numpy as np
import pytest

from hmmgait.synth import occlusion as occ
from hmmgait.vision.segment import SegmentParams, segment_frame


@pytest.mark.parametrize("rate", [0.0, 0.1, 0.3, 0.5, 0.9])
@pytest.mark.parametrize("mode", ["random", "burst"])
def test_dropout_drops_exactly_the_rate(rate, mode):
    d = occ.dropout_frames(800, rate, mode=mode, fps=30, seed=4)
    assert d.dtype == bool and d.shape == (800,)
    assert d.sum() == round(rate * 800)
    np.testing.assert_array_equal(d, occ.dropout_frames(800, rate, mode=mode, fps=30, seed=4))
    if 0 < rate < 0.9:
        assert not np.array_equal(d, occ.dropout_frames(800, rate, mode=mode, fps=30, seed=5))


@pytest.mark.parametrize("rate", [0.1, 0.3, 0.5])
def test_bursts_last_one_to_three_seconds_and_are_separated(rate):
    for seed in range(5):
        d = occ.dropout_frames(800, rate, mode="burst", fps=30, seed=seed)
        runs = occ.bursts(d)
        assert not d[0]                                   # the video starts observed
        lengths = [b - a for a, b in runs]
        assert sum(lengths) == round(rate * 800)
        # all but the last drawn run (shortened to hit the count) are 30…90 frames
        assert sum(not 30 <= n <= 90 for n in lengths) <= 1
        assert max(lengths) <= 90
        for (a1, b1), (a2, b2) in zip(runs, runs[1:]):
            assert a2 > b1                                # at least one visible frame between


def test_bursts_of_a_mask():
    d = np.array([0, 1, 1, 0, 0, 1, 0, 1], bool)
    assert occ.bursts(d) == [(1, 3), (5, 6), (7, 8)]
    assert occ.bursts(np.zeros(4, bool)) == []


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="rate"):
        occ.dropout_frames(10, 1.0)
    with pytest.raises(ValueError, match="mode"):
        occ.dropout_frames(10, 0.1, mode="bursty")
    with pytest.raises(ValueError, match="kind"):
        occ.occluder_mask(np.ones((4, 4), bool), "wall")


def _scene(seed=0):
    """A grass-like frame with a dark person, and the person's mask."""
    rng = np.random.default_rng(seed)
    h, w = 240, 320
    rgb = np.clip(rng.normal(127, 8, (h, w, 3)), 0, 255).astype(np.uint8)
    mask = np.zeros((h, w), bool)
    mask[60:200, 140:175] = True           # body
    mask[40:62, 148:167] = True            # head
    rgb[mask] = (35, 30, 40)
    return rgb, mask


def test_removing_the_person_leaves_no_silhouette():
    rgb, mask = _scene()
    assert segment_frame(rgb, SegmentParams()).silhouette is not None
    gone = occ.remove_person(rgb, mask)
    seg = segment_frame(gone, SegmentParams())
    assert seg.silhouette is None                          # a missing observation
    untouched = np.ones_like(mask)
    untouched[20:220, 110:205] = False
    np.testing.assert_array_equal(gone[untouched], rgb[untouched])   # only the person's area


def test_bar_hides_knees_and_shins_tree_a_vertical_strip():
    rgb, mask = _scene()
    top, bottom = 40, 200
    bar = occ.occluder_mask(mask, "bar")
    rows = np.flatnonzero(bar.any(1))
    h = bottom - top
    assert rows[0] == top + round(0.55 * h) and rows[-1] + 1 == top + round(0.80 * h)
    assert bar[rows[0]].all()                              # across the whole frame
    tree = occ.occluder_mask(mask, "tree", offset=0.0)
    cols = np.flatnonzero(tree.any(0))
    assert tree[-1].any() and not tree[: top + round(0.45 * h)].any()
    assert abs(cols.mean() - 157) < 2 and len(cols) == pytest.approx(0.4 * 35, abs=1.5)
    assert 0.15 < occ.hidden_fraction(mask, "bar") < 0.35
    assert occ.hidden_fraction(np.zeros_like(mask), "bar") == 0.0


def test_occluded_frame_gives_a_partial_silhouette():
    rgb, mask = _scene()
    out = occ.occlude(rgb, mask, "bar")
    region = occ.occluder_mask(mask, "bar")
    np.testing.assert_array_equal(out[~region], rgb[~region])
    assert (out[region] == occ.OCCLUDER_RGB).all()
    # the light rail is background to the segmenter: the legs below it are cut off
    full = segment_frame(rgb, SegmentParams())
    part = segment_frame(out, SegmentParams())
    assert part.silhouette is not None
    assert part.bbox[3] < full.bbox[3] or part.silhouette.sum() < full.silhouette.sum()
