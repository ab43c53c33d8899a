"""Segmentation with MATLAB semantics: hand-checked primitives and
whole-frame behaviour on drawn figures."""
import numpy as np
import pytest

from hmmgait.vision.segment import (SegmentParams, foreground, imclearborder, imcrop, imresize,
                                    label_blobs, normalise_silhouette, rgb2gray, segment_frame,
                                    segment_mask)


def _figure_mask(h=400, w=600, top=100, height=150, left=280, width=40):
    """A standing 'person': body rectangle, a head disc, two legs apart."""
    m = np.zeros((h, w), bool)
    yy, xx = np.mgrid[0:h, 0:w]
    m[top + 25:top + 95, left:left + width] = True                          # torso
    m[((yy - (top + 12)) ** 2 + (xx - (left + width // 2)) ** 2) <= 12 ** 2] = True   # head
    m[top + 95:top + height, left:left + 12] = True                          # left leg
    m[top + 95:top + height, left + width - 12:left + width] = True          # right leg
    return m


def _render(mask, dark=30, bright=200):
    rgb = np.full(mask.shape + (3,), bright, np.uint8)
    rgb[mask] = dark
    return rgb


def test_rgb2gray_uses_matlab_luminance_and_rounding():
    px = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [100, 100, 100]]], np.uint8)
    # 0.2989·255 = 76.2, 0.5870·255 = 149.7, 0.1140·255 = 29.07
    np.testing.assert_array_equal(rgb2gray(px), [[76, 150, 29, 100]])


def test_im2bw_threshold_semantics_person_is_dark():
    grey = np.array([[94, 95, 96, 97]], np.uint8)
    rgb = np.repeat(grey[..., None], 3, axis=2)
    fg, _, _ = foreground(rgb, SegmentParams())          # level 95/255: white iff > 95
    np.testing.assert_array_equal(fg, [[True, True, False, False]])


def test_imcrop_keeps_w_plus_one_columns():
    img = np.arange(100).reshape(10, 10)
    crop, r0, c0 = imcrop(img, (2, 3, 4, 5))             # x=2, y=3, w=4, h=5 (1-based)
    assert crop.shape == (6, 5) and (r0, c0) == (2, 1)
    assert crop[0, 0] == img[2, 1]
    crop, _, _ = imcrop(img, (-5, -5, 8, 8))             # columns −5…3, clipped to 1…3
    assert crop.shape == (3, 3)


def test_blobs_are_numbered_in_matlab_column_major_order():
    m = np.zeros((10, 10), bool)
    m[0:2, 7:9] = True          # top right: first in row-major scan
    m[7:9, 1:3] = True          # bottom left: first in column-major scan
    labels, areas, boxes = label_blobs(m)
    assert labels[7, 1] == 1 and labels[0, 7] == 2
    assert boxes[0] == (7, 1, 2, 2) and list(areas) == [4, 4]


def test_imresize_class_semantics():
    a = np.zeros((20, 10), bool)
    a[5:15, 3:7] = True
    b = imresize(a, (40, None))
    assert b.dtype == bool and b.shape == (40, 20)       # columns: ceil(40·10/20)
    np.testing.assert_array_equal(imresize(np.full((7, 5), 9, np.uint8), (13, 4)),
                                  np.full((13, 4), 9, np.uint8))
    x = np.random.default_rng(0).random((9, 6))
    np.testing.assert_allclose(imresize(x, (9, 6)), x)   # identity is exact
    assert imresize(np.ones((10, 10)), (5, 5)).dtype == float


def test_imclearborder_removes_only_border_connected_structures():
    img = np.zeros((10, 10), np.uint8)
    img[0:3, 0:3] = 200         # touches the border
    img[5:8, 5:8] = 150         # interior
    out = imclearborder(img)
    assert out[:3, :3].max() == 0 and np.all(out[5:8, 5:8] == 150)


def test_blank_frame_is_a_missing_observation():
    seg = segment_frame(np.full((120, 160, 3), 220, np.uint8))
    assert seg.missing and seg.silhouette is None and "threshold" in seg.reason
    speck = np.full((120, 160, 3), 220, np.uint8)
    speck[50:52, 50:52] = 0
    seg = segment_frame(speck)
    assert seg.missing and "min_person_pixels" in seg.reason


def test_person_is_scaled_to_114_rows_and_centred():
    seg = segment_frame(_render(_figure_mask()))
    assert not seg.missing and seg.silhouette.shape == (160, 96)
    rows = np.flatnonzero(seg.silhouette.any(axis=1))
    cols = np.flatnonzero(seg.silhouette.any(axis=0))
    # 114 rows of body padded by 23 above and below (±1 for the resize edges)
    assert abs(rows[0] - 23) <= 1 and abs(rows[-1] - (23 + 113)) <= 2
    assert abs((cols[0] + cols[-1]) / 2 - 47.5) <= 2
    # the two legs stay apart (a gap between them at the bottom)
    assert not seg.silhouette[rows[-1] - 3, int(round((cols[0] + cols[-1]) / 2))]
    assert seg.bbox == (280, 100, 40, 150)


def test_roi_crops_first_and_the_box_is_in_frame_pixels():
    m = _figure_mask()
    rgb = _render(m)
    rgb[10:40, 10:200] = 0                   # a large dark area the crop removes
    seg = segment_frame(rgb, SegmentParams(roi=(200, 60, 300, 300)))
    assert not seg.missing and seg.bbox == (280, 100, 40, 150)
    seg_no_roi = segment_frame(rgb)
    assert seg_no_roi.bbox != (280, 100, 40, 150)   # the big dark area wins without the crop


def test_small_specks_vanish_and_a_second_blob_is_kept():
    m = _figure_mask()                         # one blob: rows 100…249, columns 280…319
    base = normalise_silhouette(m)
    tiny = m.copy()
    tiny[120:122, 262:264] = True              # 4 px: gone after smoothing + bwareaopen(10)
    np.testing.assert_array_equal(normalise_silhouette(tiny), base)
    second = m.copy()
    second[120:124, 264:268] = True            # 16 px inside the margin: the 2nd largest blob
    sil = normalise_silhouette(second)
    width = lambda s: np.ptp(np.flatnonzero(s.any(axis=0)))     # noqa: E731
    assert width(sil) > width(base)            # the authors keep both boxes
    assert np.array_equal(normalise_silhouette(second, SegmentParams(n_blobs=1)), base)


def test_mask_and_rendered_frame_give_the_same_silhouette():
    m = _figure_mask()
    np.testing.assert_array_equal(normalise_silhouette(m), segment_frame(_render(m)).silhouette)
    assert segment_mask(np.zeros((50, 50), bool)).missing


def test_bad_parameters_and_input_are_clear_errors():
    with pytest.raises(ValueError, match="threshold"):
        SegmentParams(threshold=95)
    with pytest.raises(ValueError, match="n_blobs"):
        SegmentParams(n_blobs=3)
    with pytest.raises(ValueError, match="RGB"):
        segment_frame(np.zeros((10, 10)))
    with pytest.raises(ValueError, match="roi"):
        segment_frame(np.zeros((10, 10, 3), np.uint8), SegmentParams(roi=(500, 500, 10, 10)))


def test_fast_im2bw_equals_the_rounded_luminance_exactly():
    from hmmgait.vision.segment import luminance_white

    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, size=(200, 300, 3)).astype(np.uint8)
    for level in (0.1, 95 / 255, 0.5, 200 / 255):
        np.testing.assert_array_equal(luminance_white(rgb, level), rgb2gray(rgb) > level * 255)


def test_imresize_uses_matlab_pixel_centre_mapping():
    # output pixel x (1-based) samples input coordinate u = x/s + (1 − 1/s)/2;
    # cubic interpolation reproduces a linear ramp exactly away from the ends
    ramp = np.tile(np.arange(1.0, 21.0), (3, 1))
    up = imresize(ramp, (3, 40))                      # scale 2
    x = np.arange(1, 41)
    np.testing.assert_allclose(up[1, 4:-4], (x / 2 + 0.25)[4:-4], atol=1e-12)
    down = imresize(ramp, (3, 10))                    # scale 1/2, antialiased (kernel ×2)
    x = np.arange(1, 11)
    np.testing.assert_allclose(down[1, 2:-2], (2 * x - 0.5)[2:-2], atol=1e-12)


def test_imclearborder_equals_skimage_reconstruction():
    from skimage.morphology import reconstruction

    rng = np.random.default_rng(3)
    img = (rng.random((40, 30)) * 255).astype(np.uint8)
    img[rng.random((40, 30)) < 0.4] = 0
    seed = np.zeros_like(img, dtype=float)
    seed[0], seed[-1], seed[:, 0], seed[:, -1] = img[0], img[-1], img[:, 0], img[:, -1]
    want = img - reconstruction(seed, img.astype(float), footprint=np.ones((3, 3)))
    np.testing.assert_array_equal(imclearborder(img), want.astype(np.uint8))


def _walk(n=6, step=7, w=600):
    for i in range(n):
        yield _render(_figure_mask(w=w, left=150 + step * i))


def test_search_window_gives_the_whole_frame_result_while_tracking():
    from hmmgait.vision.segment import segment_video

    frames = list(_walk())
    full = [segment_frame(f) for f in frames]
    near = list(segment_video(frames, keyframe_interval=100))
    for a, b in zip(full, near):
        assert a.bbox == b.bbox
        np.testing.assert_array_equal(a.image, b.image)


def test_search_window_falls_back_to_the_whole_frame_when_the_person_is_lost():
    from hmmgait.vision.segment import segment_frame_near

    frame = _render(_figure_mask(left=450))
    seen = segment_frame(frame)
    # the previous box is far away (the person jumped): the window is empty
    lost = segment_frame_near(frame, SegmentParams(), previous=(20, 20, 40, 150))
    assert lost.bbox == seen.bbox
    np.testing.assert_array_equal(lost.image, seen.image)
    # nothing anywhere: missing, with a reason, not an exception
    empty = segment_frame_near(np.full((400, 600, 3), 220, np.uint8), SegmentParams(),
                               previous=seen.bbox)
    assert empty.silhouette is None and empty.reason


def test_search_window_follows_the_person_past_a_larger_dark_blob():
    # a bigger dark patch far from the walker: the whole-frame rule takes the
    # patch, the window keeps the person it was tracking
    from hmmgait.vision.segment import segment_frame_near

    person = _figure_mask()
    frame = _render(person)
    frame[10:110, 500:590] = 30
    tracked = segment_frame_near(frame, SegmentParams(), previous=segment_frame(
        _render(person)).bbox)
    assert segment_frame(frame).bbox[0] >= 500
    assert tracked.bbox == segment_frame(_render(person)).bbox


def test_a_cut_off_blob_in_the_window_is_searched_in_full():
    # the previous box covers only the head: the body leaves the window,
    # so the whole frame is searched and the full silhouette comes back
    from hmmgait.vision.segment import segment_frame_near

    frame = _render(_figure_mask())
    seen = segment_frame(frame)
    x, y, w, h = seen.bbox
    cut = segment_frame_near(frame, SegmentParams(margin=2), previous=(x, y, w, 10))
    assert cut.bbox == segment_frame(frame, SegmentParams(margin=2)).bbox
