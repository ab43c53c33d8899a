"""HOG exactly as MATLAB's ``extractHOGFeatures(img, 'CellSize', [4 4])``.

The authors' classifiers were trained on MATLAB's HOG, so every convention
that changes a number is reproduced (they decide whether the classifiers
work at all — see DESIGN.md, "Known pitfalls"):

* gradients by the centred difference ``I(x+1) − I(x−1)`` (not halved),
  forward differences on the image border, on the raw pixel values
  (``single(img)``: 0…255 for a uint8 silhouette);
* orientation ``atan2(−gy, gx)``: counter-clockwise with the y axis *up*
  (rows grow downwards), folded to [0°, 180°] for unsigned bins;
* 9 bins 20° wide centred at 10°, 30°, …, 170°; each vote is split
  linearly between the two nearest bin centres (wrapping 170° ↔ 10°);
* each 2×2-cell block (8×8 pixels, blocks one cell apart) builds its own
  histogram: pixel magnitudes are weighted by an 8×8 Gaussian window
  (σ = half the block width) and split bilinearly between the block's cell
  centres (votes falling outside the block are dropped);
* L2-Hys per block: L2-normalise (+ eps of single), clip at 0.2,
  L2-normalise again;
* column-major layout: 9 bins fastest, then the 4 cells of a block
  (column-major inside the block: top-left, bottom-left, top-right,
  bottom-right), then blocks down each column, then columns.

For a 160×96 silhouette that is 39 × 23 blocks × 36 = 32292 values.

Everything is vectorised: a batch of N silhouettes is one set of array
operations (no per-pixel or per-block Python loops).  Silhouettes are
mostly flat (about 6 % of a 160×96 silhouette's pixels have a gradient),
so the votes are accumulated only for pixels with a non-zero gradient
(:func:`_hog_sparse`, one ``bincount``); :func:`_hog_dense` is the same
algorithm over every pixel, kept as an independent check.
"""
from __future__ import annotations

import numpy as np

CELL = 4          # pixels per cell side ('CellSize', [4 4])
BLOCK = 2         # cells per block side (MATLAB default)
N_BINS = 9        # unsigned orientation bins (MATLAB default)
BIN_WIDTH = 180.0 / N_BINS
_EPS = float(np.finfo(np.float32).eps)     # MATLAB: eps('single')


def hog_shape(shape) -> tuple[int, int]:
    """(block rows, block columns) of an image of ``shape`` (rows, cols)."""
    h, w = int(shape[0]), int(shape[1])
    if h < CELL * BLOCK or w < CELL * BLOCK:
        raise ValueError(f"image must be at least {CELL * BLOCK}×{CELL * BLOCK} pixels for "
                         f"HOG with {CELL}×{CELL} cells, got {h}×{w}")
    # blocks step one cell; only whole blocks inside the image count
    return (h // CELL - BLOCK + 1, w // CELL - BLOCK + 1)


def hog_length(shape=(160, 96)) -> int:
    """Length of the HOG vector of an image of ``shape`` (32292 for 160×96)."""
    br, bc = hog_shape(shape)
    return br * bc * BLOCK * BLOCK * N_BINS


def feature_index(block_row: int, block_col: int, cell_row: int, cell_col: int, bin_: int,
                  shape=(160, 96)) -> int:
    """Position in the HOG vector of one value (all arguments 0-based).

    ``cell_row``/``cell_col`` are 0 or 1 inside the block; ``bin_`` 0…8 is
    the bin centred at 10° + 20°·bin_.
    """
    br, _ = hog_shape(shape)
    per_block = BLOCK * BLOCK * N_BINS
    return ((block_col * br + block_row) * per_block
            + (cell_col * BLOCK + cell_row) * N_BINS + bin_)


def _gradients(img: np.ndarray):
    """Centred-difference gradients (forward on the border) of (N, H, W)."""
    gx = np.empty_like(img)
    gy = np.empty_like(img)
    gx[:, :, 1:-1] = img[:, :, 2:] - img[:, :, :-2]
    gx[:, :, 0] = img[:, :, 1] - img[:, :, 0]
    gx[:, :, -1] = img[:, :, -1] - img[:, :, -2]
    gy[:, 1:-1, :] = img[:, 2:, :] - img[:, :-2, :]
    gy[:, 0, :] = img[:, 1, :] - img[:, 0, :]
    gy[:, -1, :] = img[:, -1, :] - img[:, -2, :]
    return gx, gy


def _block_weights() -> np.ndarray:
    """(8, 2) weight of in-block pixel position p for block cell a (1-D factor
    of MATLAB's Gaussian × bilinear spatial weight; the 2-D weight is the
    outer product divided by the Gaussian's total)."""
    size = CELL * BLOCK
    centre = np.arange(size) + 0.5                        # pixel centres in the block
    lower = np.floor(centre / CELL - 0.5)                 # cell index left of the pixel (−1…1)
    w_lower = 1.0 - (centre - CELL * (lower + 0.5)) / CELL
    weights = np.zeros((size, BLOCK))
    for a in range(BLOCK):
        weights[:, a] = np.where(lower == a, w_lower, 0.0) + np.where(lower + 1 == a,
                                                                      1.0 - w_lower, 0.0)
    sigma = 0.5 * size
    g = np.exp(-((np.arange(size) - (size - 1) / 2.0) ** 2) / (2 * sigma ** 2))
    return weights * g[:, None]


_W1 = _block_weights()
_GAUSS_TOTAL = float(np.exp(-((np.arange(8) - 3.5) ** 2) / 32.0).sum() ** 2)


def _as_images(silhouettes) -> tuple[np.ndarray, bool]:
    x = np.asarray(silhouettes)
    if x.ndim not in (2, 3):
        raise ValueError(f"silhouettes must be (H, W) or (N, H, W), got shape {x.shape}")
    single = x.ndim == 2
    if single:
        x = x[None]
    if x.dtype == bool:
        # the authors' silhouettes are uint8 0/255 (im2uint8 of a logical)
        x = x.astype(np.float64) * 255.0
    elif not (np.issubdtype(x.dtype, np.integer) or np.issubdtype(x.dtype, np.floating)):
        raise ValueError(f"silhouettes must be bool, integer or float, got dtype {x.dtype}")
    else:
        x = x.astype(np.float64)
    if not np.all(np.isfinite(x)):
        raise ValueError("silhouettes contain NaN or infinite values")
    hog_shape(x.shape[1:])
    return x, single


def hog_matlab(silhouettes, chunk: int = 16) -> np.ndarray:
    """MATLAB ``extractHOGFeatures(img, 'CellSize', [4 4])`` of one or more images.

    Parameters
    ----------
    silhouettes : (H, W) or (N, H, W) array
        bool (taken as 0/255, as the authors' uint8 silhouettes), integer
        (raw values, e.g. uint8 0…255) or float (raw values).  H, W ≥ 8.
    chunk : int
        Images per batch (small batches stay in cache; does not change results).

    Returns
    -------
    (D,) or (N, D) float64, D = :func:`hog_length` ((H, W)) — 32292 for 160×96.
    """
    raw = np.asarray(silhouettes)
    if raw.ndim in (2, 3) and (raw.dtype == bool or np.issubdtype(raw.dtype, np.integer)):
        # integer images: gradients are exact in int32 (cheaper than float64)
        single = raw.ndim == 2
        x = raw[None] if single else raw
        hog_shape(x.shape[1:])
        x = x.astype(np.int32) * 255 if x.dtype == bool else x
        if x.dtype.itemsize > 2 or x.dtype == np.uint16:
            if x.size and (x.max() > 2 ** 30 or x.min() < -2 ** 30):
                x = x.astype(np.float64)      # differences could overflow int32
    else:
        x, single = _as_images(silhouettes)
    n = x.shape[0]
    chunk = max(1, int(chunk))
    out = np.empty((n, hog_length(x.shape[1:])))
    for start in range(0, n, chunk):
        block = x[start:start + chunk]
        out[start:start + chunk] = _hog_sparse(block if block.dtype == np.float64
                                               else block.astype(np.int32))
    return out[0] if single else out


def _hog_sparse(img: np.ndarray) -> np.ndarray:
    """(N, H, W) float64 → (N, D) HOG, voting only pixels with a gradient.

    A pixel at row r lies in the blocks of rows r//4 − 1 and r//4 (in-block
    row r mod 4 + 4 and r mod 4); likewise for columns.  Each of those ≤ 4
    blocks gets its 2 × 2 cell weights (Gaussian × bilinear, separable) times
    the two orientation-bin weights: ≤ 32 (index, weight) pairs per pixel,
    summed by one ``bincount``.  Blocks without any vote are 0, as L2-Hys of
    a zero histogram is.
    """
    n, h, w = img.shape
    br, bc = hog_shape((h, w))
    per_block = BLOCK * BLOCK * N_BINS
    D = br * bc * per_block
    gx, gy = _gradients(img)
    k, r, c = np.nonzero((gx != 0) | (gy != 0))
    gxn, gyn = gx[k, r, c].astype(np.float64), gy[k, r, c].astype(np.float64)
    mag = np.hypot(gxn, gyn) / _GAUSS_TOTAL
    ang = np.degrees(np.arctan2(-gyn, gxn))               # y axis up
    ang = np.where(ang < 0, ang + 180.0, ang)             # unsigned: [0, 180]
    lower = np.floor(ang / BIN_WIDTH - 0.5)
    w_lower = 1.0 - (ang - BIN_WIDTH * (lower + 0.5)) / BIN_WIDTH
    lo = lower.astype(np.int64) % N_BINS
    hi = (lo + 1) % N_BINS
    m_lo, m_hi = mag * w_lower, mag * (1.0 - w_lower)
    image_base = k * D
    idx, wts = [], []
    for di in (0, 1):
        bi = r // CELL - 1 + di
        p = r - CELL * bi                                 # in-block row 0…7
        ok_i = (bi >= 0) & (bi < br)
        for dj in (0, 1):
            bj = c // CELL - 1 + dj
            q = c - CELL * bj
            ok = ok_i & (bj >= 0) & (bj < bc)
            if not ok.any():
                continue
            base = (image_base + (bj * br + bi) * per_block)[ok]
            pp, qq, l_, h_ = p[ok], q[ok], lo[ok], hi[ok]
            ml, mh = m_lo[ok], m_hi[ok]
            for a in range(BLOCK):                        # cell row in the block
                wa = _W1[pp, a]
                for b in range(BLOCK):                    # cell column in the block
                    wab = wa * _W1[qq, b]
                    # a quarter of the block pixels have no weight for a given
                    # cell (beyond its neighbour's centre): skip those votes
                    use = np.flatnonzero(wab)
                    cell = base[use] + (b * BLOCK + a) * N_BINS
                    wu = wab[use]
                    idx += [cell + l_[use], cell + h_[use]]
                    wts += [ml[use] * wu, mh[use] * wu]
    if not idx:
        return np.zeros((n, D))
    hist = np.bincount(np.concatenate(idx), weights=np.concatenate(wts),
                       minlength=n * D).reshape(-1, per_block)
    # most blocks of a silhouette are flat: normalise only those with a vote
    # (L2-Hys of a zero histogram is zero)
    voted = np.flatnonzero(hist.any(axis=1))
    hist[voted] = _l2hys(hist[voted])
    return hist.reshape(n, D)


def _hog_dense(img: np.ndarray) -> np.ndarray:
    """The same HOG voting every pixel (separable tensordots); an independent
    check of :func:`_hog_sparse` and the baseline its speed is measured against."""
    n, h, w = img.shape
    br, bc = hog_shape((h, w))
    gx, gy = _gradients(img)
    mag = np.hypot(gx, gy)
    ang = np.degrees(np.arctan2(-gy, gx))                 # y axis up
    ang = np.where(ang < 0, ang + 180.0, ang)             # unsigned: [0, 180]
    lower = np.floor(ang / BIN_WIDTH - 0.5)               # bin centre at or below (−1…8)
    w_lower = 1.0 - (ang - BIN_WIDTH * (lower + 0.5)) / BIN_WIDTH
    lo = lower.astype(np.int64) % N_BINS
    hi = (lo + 1) % N_BINS
    votes = np.zeros((n, h, w, N_BINS))
    flat = votes.reshape(-1)
    base = np.arange(0, flat.size, N_BINS).reshape(n, h, w)
    # lo != hi always, so plain assignment is exact (no duplicate targets)
    flat[(base + lo).ravel()] = (mag * w_lower).ravel()
    flat[(base + hi).ravel()] = (mag * (1.0 - w_lower)).ravel()

    # A block spans cells (i, i+1): its in-block pixel rows 0…3 lie in cell i and
    # 4…7 in cell i+1, so the Gaussian×bilinear weights factor into per-cell
    # sums (BLAS tensordots) added for neighbouring cells — no window copies.
    hc, wc = (br + BLOCK - 1) * CELL, (bc + BLOCK - 1) * CELL
    v = votes[:, :hc, :wc].reshape(n, br + 1, CELL, wc, N_BINS)
    top = np.einsum("ncpwk,pa->ncwka", v, _W1[:CELL])          # (n, br+1, wc, 9, 2a)
    bottom = np.einsum("ncpwk,pa->ncwka", v, _W1[CELL:])
    t = top[:, :-1] + bottom[:, 1:]                            # (n, br, wc, 9, 2a)
    t = t.reshape(n, br, bc + 1, CELL, N_BINS, BLOCK)
    left = np.einsum("nidqka,qb->nidkab", t, _W1[:CELL])       # (n, br, bc+1, 9, 2a, 2b)
    right = np.einsum("nidqka,qb->nidkab", t, _W1[CELL:])
    hist = left[:, :, :-1] + right[:, :, 1:]                   # (n, br, bc, 9, 2a, 2b)
    # MATLAB order: columns, rows, then (cell col, cell row, bin) inside a block
    hist = hist.transpose(0, 2, 1, 5, 4, 3).reshape(n, bc, br, -1) / _GAUSS_TOTAL
    hist = _l2hys(hist)
    return hist.reshape(n, -1)


def _l2hys(v: np.ndarray) -> np.ndarray:
    """L2-Hys over the last axis: normalise, clip at 0.2, normalise again."""
    v = v / (np.linalg.norm(v, axis=-1, keepdims=True) + _EPS)
    v = np.minimum(v, 0.2)
    return v / (np.linalg.norm(v, axis=-1, keepdims=True) + _EPS)
