"""MATLAB-compatible HOG: length, layout, orientation convention, and an
independent per-pixel loop implementation of MATLAB's block algorithm."""
import math

import numpy as np
import pytest

from hmmgait.vision.hog import feature_index, hog_length, hog_matlab


def _brute_hog(img):
    """Straight per-block, per-pixel loops following MATLAB's description:
    Gaussian-weighted magnitudes voted trilinearly into each block's own 2×2
    cell histogram, L2-Hys, column-major concatenation."""
    img = np.asarray(img, float)
    H, W = img.shape
    gx = np.zeros_like(img)
    gy = np.zeros_like(img)
    for r in range(H):
        for c in range(W):
            cl, cr = (c - 1, c + 1) if 0 < c < W - 1 else ((c, c + 1) if c == 0 else (c - 1, c))
            rl, rr = (r - 1, r + 1) if 0 < r < H - 1 else ((r, r + 1) if r == 0 else (r - 1, r))
            gx[r, c] = img[r, cr] - img[r, cl]
            gy[r, c] = img[rr, c] - img[rl, c]
    sigma = 4.0
    g = np.array([[math.exp(-((i - 3.5) ** 2 + (j - 3.5) ** 2) / (2 * sigma ** 2))
                   for j in range(8)] for i in range(8)])
    g /= g.sum()
    nbr, nbc = H // 4 - 1, W // 4 - 1
    out = []
    for bj in range(nbc):
        for bi in range(nbr):
            h = np.zeros((9, 2, 2))          # bin, cell row, cell col
            for py in range(8):
                for px in range(8):
                    r, c = 4 * bi + py, 4 * bj + px
                    m = math.hypot(gx[r, c], gy[r, c]) * g[py, px]
                    a = math.degrees(math.atan2(-gy[r, c], gx[r, c]))
                    if a < 0:
                        a += 180
                    # orientation: linear between bin centres 10, 30, ..., 170 (wrapping)
                    k = math.floor(a / 20 - 0.5)
                    wk = 1 - (a - (20 * k + 10)) / 20
                    for cy_idx in range(2):
                        for cx_idx in range(2):
                            # bilinear between cell centres at 2 and 6 (pixel units)
                            wy = max(0.0, 1 - abs((py + 0.5) - (4 * cy_idx + 2)) / 4)
                            wx = max(0.0, 1 - abs((px + 0.5) - (4 * cx_idx + 2)) / 4)
                            h[k % 9, cy_idx, cx_idx] += m * wy * wx * wk
                            h[(k + 1) % 9, cy_idx, cx_idx] += m * wy * wx * (1 - wk)
            v = h.transpose(2, 1, 0).reshape(-1)     # bins fastest, then cells column-major
            e = np.finfo(np.float32).eps
            v = v / (np.linalg.norm(v) + e)
            v = np.minimum(v, 0.2)
            v = v / (np.linalg.norm(v) + e)
            out.append(v)
    return np.concatenate(out)


def test_length_for_the_authors_silhouettes():
    assert hog_length((160, 96)) == 32292
    assert hog_matlab(np.zeros((160, 96), bool)).shape == (32292,)
    assert hog_matlab(np.zeros((3, 160, 96), np.uint8)).shape == (3, 32292)


def test_matches_independent_loop_implementation():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, size=(20, 16)).astype(np.uint8)
    img[5:12, 4:9] = 0            # some flat area (zero gradients)
    np.testing.assert_allclose(hog_matlab(img), _brute_hog(img), rtol=1e-9, atol=1e-12)


def test_batch_equals_one_by_one():
    rng = np.random.default_rng(1)
    imgs = rng.random((5, 24, 16)) > 0.5
    batch = hog_matlab(imgs, chunk=2)
    for i in range(5):
        np.testing.assert_allclose(batch[i], hog_matlab(imgs[i]))


def test_single_vertical_edge_lands_where_matlab_layout_says():
    img = np.zeros((160, 96), bool)
    img[:, 48:] = True               # one vertical edge between columns 47 and 48
    f = hog_matlab(img)
    nz = np.flatnonzero(f > 1e-9)
    assert nz.size > 0
    # decode each nonzero position with the documented layout
    per_block = 36
    bins = nz % 9
    cell = (nz % per_block) // 9
    cell_col = cell // 2
    block = nz // per_block
    block_col = block // 39
    # horizontal gradient → orientation 0° → split between the 10° and 170° bins
    assert set(bins.tolist()) == {0, 8}
    # gradient only at pixel columns 47 and 48 (cells 11 and 12): blocks 10, 11, 12
    assert set(block_col.tolist()) == {10, 11, 12}
    # in block 10 (cells 10, 11) only the right cell column sees it; in block 12 only the left
    assert set(cell_col[block_col == 10].tolist()) == {1}
    assert set(cell_col[block_col == 12].tolist()) == {0}
    # every block row of those columns sees it (the edge spans the full height)
    assert set((block % 39)[block_col == 11].tolist()) == set(range(39))
    # the documented helper agrees with the decoding
    assert feature_index(5, 11, 0, 1, 8) in set(nz.tolist())


def test_orientation_is_measured_with_the_y_axis_up():
    # brightness increases to the right and *upwards* (towards row 0): the
    # gradient points at +45° with y up (135° in scikit-image's y-down frame)
    yy, xx = np.mgrid[0:160, 0:96]
    img = (xx - yy).astype(float)
    f = hog_matlab(img).reshape(23, 39, 2, 2, 9)     # columns, rows, cell col, cell row, bins
    interior = f[5:15, 5:30].sum(axis=(0, 1, 2, 3))
    # 45° lies between bin centres 30° (weight 0.25) and 50° (weight 0.75)
    assert np.argmax(interior) == 2
    assert interior[1] > 0 and np.all(interior[[0, 3, 4, 5, 6, 7, 8]] < 1e-9 * interior[2])
    # (L2-Hys clipping changes the 1:3 ratio, not the order)
    assert interior[2] > interior[1]


def test_horizontal_edge_goes_to_the_90_degree_bin():
    img = np.zeros((160, 96), bool)
    img[80:, :] = True
    f = hog_matlab(img)
    nz = np.flatnonzero(f > 1e-9)
    assert set((nz % 9).tolist()) == {4}        # bin centred at 90°


def test_blocks_are_l2hys_normalised():
    rng = np.random.default_rng(2)
    f = hog_matlab(rng.random((160, 96))).reshape(-1, 36)
    norms = np.linalg.norm(f, axis=1)
    np.testing.assert_allclose(norms, 1.0, rtol=1e-6)


def test_bad_input_is_a_clear_error():
    with pytest.raises(ValueError, match="at least 8"):
        hog_matlab(np.zeros((4, 4)))
    with pytest.raises(ValueError, match="shape"):
        hog_matlab(np.zeros((2, 2, 2, 2)))


def test_sparse_voting_equals_dense_voting_on_silhouettes():
    # drawn silhouettes with grey (bicubic) edges, a flat image and noise:
    # the sparse accumulation must agree with the every-pixel tensordot version
    from hmmgait.vision.hog import _hog_dense, _hog_sparse
    from hmmgait.vision.segment import imresize

    rng = np.random.default_rng(3)
    imgs = np.zeros((4, 160, 96))
    body = np.zeros((60, 30), bool)
    body[5:55, 8:22] = True
    body[40:60, 2:8] = True
    imgs[0, 20:134, 20:77] = imresize(imresize(body, (114, None)).astype(np.uint8) * 255,
                                      (114, 57))
    imgs[2] = rng.integers(0, 256, (160, 96))
    imgs[3, 50:70, 10:40] = 255.0
    np.testing.assert_allclose(_hog_sparse(imgs), _hog_dense(imgs), rtol=1e-12, atol=1e-15)
    assert not _hog_sparse(imgs[1:2]).any()        # flat image: every block zero


def test_integer_and_float_inputs_give_the_same_features():
    rng = np.random.default_rng(4)
    img = rng.integers(0, 256, (2, 32, 24)).astype(np.uint8)
    np.testing.assert_array_equal(hog_matlab(img), hog_matlab(img.astype(float)))
    b = img > 128
    np.testing.assert_array_equal(hog_matlab(b), hog_matlab(b.astype(np.uint8) * 255))
