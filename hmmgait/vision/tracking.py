"""People found in the foreground and followed through the video.

    frame ─► BackgroundModel.foreground (coarse) ─► detect() ─► Tracker.step ─► boxes
                     └── refine() inside each observed box (full resolution) ─► mask

Detection: connected components of the coarse foreground; fragments of
one person (a light top lost on a light floor, a shoe) are grouped when
they are stacked in one column; a blob that covers two or more tracks'
predicted boxes (people crossing) is split between them, each pixel to the
track whose prediction holds it, the nearer person (lower foot point)
taking the pixels both hold; an untracked blob too wide for one person is
cut at the minima of its column profile.

Tracking: one constant-velocity Kalman filter per track (filterpy; state
centre, size and their rates, time steps from the frames' timestamps),
Hungarian assignment (scipy's ``linear_sum_assignment``) on 1 − IoU,
gated by IoU or a centre distance of half a body height.  A track is
confirmed after ``N_INIT`` detections in a row; a confirmed track that is
not detected is carried on its prediction (``predicted=True``, no mask) for
up to ``max_missed_s`` seconds, so crossings and short occlusions keep the
identity.  Observations are handed on ``N_INIT`` frames late, so that a
track's first frames (before it was confirmed) belong to it too.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from itertools import islice
from typing import Iterator

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from hmmgait.vision.people import FrameObservations, PeopleParams, PersonObservation, TrackSummary

N_INIT = 3
MIN_ASPECT = 1.1           # height / width of one upright person's blob, at least
MAX_ASPECT = 6.0


@dataclass
class Detection:
    """A person candidate: box (x, y, w, h) full-resolution pixels, float; the
    coarse pixels that make it (``pixels``: (k,) flat indices into the coarse
    mask) and, when it was split from a shared blob, the track it was cut for."""

    box: tuple
    pixels: np.ndarray | None = None
    for_track: int | None = None
    how: str = "blob"             # how it was cut: blob, fit, tracks, rows, columns
    oversize: bool = False        # bigger than one person where its feet are (people merged)
    colour: np.ndarray | None = None   # (6,) mean RGB of its upper and lower half (appearance)


#: a detection taller or wider than these (× the expected height at its feet) is
#: taken to hold more than one person: a confirmed track that gets it is carried on
#: its prediction (the merged box would drag its filter and its box over two people)
OVERSIZE_H, OVERSIZE_W = 1.3, 0.75


def mark_oversize(detections, heights) -> None:
    """Set ``oversize`` on the detections bigger than one person (:data:`OVERSIZE_H`)."""
    if heights is None:
        return
    for d in detections:
        x, y, w, h = d.box
        e = heights.expected(y + h)
        d.oversize = e is not None and (h > OVERSIZE_H * e or w > OVERSIZE_W * e)


def iou(a, b) -> float:
    """Intersection over union of two (x, y, w, h) boxes."""
    ax0, ay0, aw, ah = a
    bx0, by0, bw, bh = b
    iw = min(ax0 + aw, bx0 + bw) - max(ax0, bx0)
    ih = min(ay0 + ah, by0 + bh) - max(ay0, by0)
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    return float(inter / (aw * ah + bw * bh - inter))


def iou_matrix(A, B) -> np.ndarray:
    """(len(A), len(B)) IoU of two lists of (x, y, w, h) boxes."""
    A = np.asarray(A, float).reshape(-1, 4)
    B = np.asarray(B, float).reshape(-1, 4)
    x0 = np.maximum(A[:, None, 0], B[None, :, 0])
    y0 = np.maximum(A[:, None, 1], B[None, :, 1])
    x1 = np.minimum(A[:, None, 0] + A[:, None, 2], B[None, :, 0] + B[None, :, 2])
    y1 = np.minimum(A[:, None, 1] + A[:, None, 3], B[None, :, 1] + B[None, :, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    union = A[:, None, 2] * A[:, None, 3] + B[None, :, 2] * B[None, :, 3] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-9), 0.0)


# ------------------------------------------------------------------ detection
def connected_components(fg: np.ndarray):
    """8-connected components of a bool mask: (n, labels int32, stats, centroids) as
    ``cv2.connectedComponentsWithStats`` gives them (the same labels), by the
    block-based algorithm (Grana's BBDT), which with stats costs a third of the
    default's (Spaghetti's) time here."""
    return cv2.connectedComponentsWithStatsWithAlgorithm(fg.view(np.uint8), 8, cv2.CV_32S,
                                                         cv2.CCL_GRANA)


def _components(fg: np.ndarray, min_area: int):
    n, lab, stats, _ = connected_components(fg)
    big = 1 + np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= min_area)
    comps = [[int(x), int(y), int(w), int(h), int(a), [int(i)]]
             for i, (x, y, w, h, a) in zip(big, stats[big, :5].tolist())]
    return lab, comps


def _group_fragments(comps):
    """Merge components stacked in one column (one person broken up by a
    colour close to the ground's) — horizontal overlap ≥ ½ of the narrower,
    vertical gap ≤ ⅓ of the taller."""
    changed = True
    while changed:
        changed = False
        for i in range(len(comps)):
            for j in range(i + 1, len(comps)):
                a, b = comps[i], comps[j]
                ox = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
                gap = max(a[1], b[1]) - min(a[1] + a[3], b[1] + b[3])
                small = min(a[3], b[3]) < 0.6 * max(a[3], b[3])   # a piece, not a person
                if small and ox >= 0.5 * min(a[2], b[2]) and gap <= max(a[3], b[3]) / 3.0:
                    x0, y0 = min(a[0], b[0]), min(a[1], b[1])
                    x1, y1 = max(a[0] + a[2], b[0] + b[2]), max(a[1] + a[3], b[1] + b[3])
                    # a group no longer shaped like one person is two people
                    if (y1 - y0) < MIN_ASPECT * 0.8 * (x1 - x0):
                        continue
                    comps[i] = [x0, y0, x1 - x0, y1 - y0, a[4] + b[4], a[5] + b[5]]
                    comps.pop(j)
                    changed = True
                    break
            if changed:
                break
    return comps


def _split_columns(mask: np.ndarray, k: int):
    """Cut a (h, w) blob into ``k`` column bands at the minima of its column profile."""
    prof = mask.sum(0).astype(float)
    w = prof.size
    cuts = []
    for q in range(1, k):
        c = int(round(q * w / k))
        lo, hi = max(1, c - w // (2 * k)), min(w - 1, c + w // (2 * k))
        cuts.append(lo + int(np.argmin(prof[lo:hi])) if hi > lo else c)
    return [0] + cuts + [w]


class HeightModel:
    """A person's expected box height (pixels) from the box's bottom row.

    On flat ground and through a pinhole camera the image height of an
    upright person grows linearly with the row of their feet (zero at the
    horizon).  The line is fitted to the boxes of tracked people by RANSAC
    (seeded; inliers within ``tol`` of the line, relative), then by least
    squares on its inliers: the samples hold merged pairs (taller) and
    fragments (shorter) as well as single people, and only the single people
    agree on one line.  A line on which people would shrink towards the
    camera (negative slope) or reach zero height inside the image is not
    trusted.
    """

    def __init__(self, min_samples: int = 30, tol: float = 0.12, seed: int = 0,
                 low_quantile: float | None = None):
        self.samples: deque = deque(maxlen=600)
        self.low_quantile = None if low_quantile is None else float(low_quantile)
        self.min_samples = int(min_samples)
        self.tol = float(tol)
        self.seed = int(seed)
        self._fit = None
        self._dirty = 0
        self._bottom_max = 0.0

    def add(self, box):
        x, y, w, h = box
        if 1.6 <= h / max(w, 1e-6) <= 3.4:      # one upright person (99 % of them)
            self.samples.append((y + h, h))
            self._bottom_max = max(self._bottom_max, y + h)
            self._dirty += 1

    def _ransac(self, a: np.ndarray):
        """The single people's line: the best-supported line, unless a line
        0.55–0.8 as high under it has at least ``LOWER_SHARE`` of its support — in
        a dense crowd pairs one behind the other (1.3–1.8 people tall) can
        outnumber single people, and their line is then the best supported."""
        c = self._ransac_once(a)
        if c is None:
            return None
        y, h = a[:, 0], a[:, 1]
        pred = c[0] * y + c[1]
        n_top = int((np.abs(h - pred) <= self.tol * np.maximum(pred, 1.0)).sum())
        below = h < 0.85 * pred
        if below.sum() >= max(15, self.LOWER_SHARE * n_top):
            c2 = self._ransac_once(a[below])
            if c2 is not None:
                p2 = c2[0] * y + c2[1]
                ratio = float(np.median(p2 / np.maximum(pred, 1e-6)))
                n2 = int((np.abs(h - p2) <= self.tol * np.maximum(p2, 1.0)).sum())
                if 0.55 <= ratio <= 0.8 and n2 >= self.LOWER_SHARE * n_top:
                    c = c2
        return self._lower_edge(a, c)

    def _lower_edge(self, a: np.ndarray, c):
        """With ``low_quantile`` (opt-in; e.g. 0.25): scale the line to that
        quantile of its inliers' height / line ratio.  A measured box is rarely
        shorter than its person but often taller (the shadow at the feet, the
        head of someone just behind), so the inliers' line sits ~10 % above the
        people's true height (crowd seed 1); a low quantile of them does not.
        Off by default: on the crowd/drift subset it raised recall but also
        identity switches (docs/results/people/tracking_recall.md)."""
        if self.low_quantile is None:
            return c
        y, h = a[:, 0], a[:, 1]
        pred = np.maximum(c[0] * y + c[1], 1e-6)
        inl = np.abs(h - pred) <= self.tol * pred
        if inl.sum() < 10:
            return c
        k = float(np.quantile(h[inl] / pred[inl], self.low_quantile))
        return np.asarray(c, float) * k

    #: support (inliers), relative to the best line's, that a lower line needs
    LOWER_SHARE = 0.5

    def _ransac_once(self, a: np.ndarray):
        y, h = a[:, 0], a[:, 1]
        rng = np.random.default_rng(self.seed)
        n = len(a)
        if n < 2:
            return None
        best, best_in = None, 0
        for _ in range(200):
            i, j = rng.choice(n, 2, replace=False)
            if abs(y[i] - y[j]) < 5:
                c = np.array([0.0, 0.5 * (h[i] + h[j])])
            else:
                k = (h[j] - h[i]) / (y[j] - y[i])
                c = np.array([k, h[i] - k * y[i]])
            if c[0] < 0 or c[1] <= 0 and -c[1] / max(c[0], 1e-9) > 0:
                continue                  # shrinking towards the camera; horizon in view
            pred = c[0] * y + c[1]
            inl = np.abs(h - pred) <= self.tol * np.maximum(pred, 1.0)
            if inl.sum() > best_in:
                best, best_in = inl, int(inl.sum())
        if best is None or best_in < max(0.3 * n, 15):
            return None
        c = np.polyfit(y[best], h[best], 1) if np.ptp(y[best]) > 20 else \
            np.array([0.0, float(np.median(h[best]))])
        if c[0] < 0:
            c = np.array([0.0, float(np.median(h[best]))])
        if c[1] <= 0 and -c[1] / max(c[0], 1e-9) > 0:
            return None
        return c

    def expected(self, bottom: float):
        if len(self.samples) < self.min_samples:
            return None
        if self._fit is None or self._dirty > 20:
            self._fit, self._dirty = self._ransac(np.asarray(self.samples, float)), 0
        if self._fit is None:
            return None
        e = float(self._fit[0] * bottom + self._fit[1])
        return e if e > 5 else None


def _split_rows(blob: np.ndarray, bottom_h: float):
    """Cut a tall blob (people one behind the other) into bands from the bottom up,
    each about one expected person tall (the nearer person's feet lowest)."""
    h = blob.shape[0]
    parts, end = [], h
    while end > 0:
        start = max(0, int(round(end - bottom_h)))
        if start < 0.35 * bottom_h:          # what is left above is this person's head
            start = 0
        part = np.zeros_like(blob)
        part[start:end] = blob[start:end]
        parts.append(part)
        end = start
    return parts


#: a blob taller or wider than these (× the expected height where its feet are)
#: is fitted with :func:`fit_people`
BIG_H, BIG_W = 1.15, 0.5
#: a person's box width relative to its height, for fitting (mid-stride side views
#: are wider, frontal ones narrower; limbs outside the window join it afterwards)
FIT_WIDTH = 0.35
#: smallest share of a fitted window that must be foreground (a person's fill of
#: their own box is 0.4–0.6)
FIT_FILL = 0.3
#: how far (× the expected height) a track's window is searched from its
#: predicted feet: rows, and columns either side of its predicted centre
SEED_ROWS, SEED_COLS = 0.1, 0.15
#: a free window of a blob with tracks in it that overlaps one of their predicted
#: boxes by more than this is dropped
FREE_IOU = 0.3
#: the same for the second and later windows of a blob (a person partly hidden
#: behind one found already; what one walker's stride leaves outside its window
#: fills under a tenth)
FIT_FILL_NEXT = 0.2


def _window_sums(ii: np.ndarray, top, bottom, left, right):
    """Sums of a mask over windows [top, bottom) × [left, right) from its integral image."""
    return ii[bottom, right] - ii[top, right] - ii[bottom, left] + ii[top, left]


def fit_people(blob: np.ndarray, expected_h, max_people: int = 8, seeds=None,
               with_owners: bool = False):
    """Explain a blob as people of the expected size, one window at a time.

    A window is a person's box where the feet are: ``expected_h(bottom_row)``
    rows tall (blob pixels; None where unknown) and ``FIT_WIDTH`` of that
    wide.  The window holding the most foreground, less a third of the ground
    it also holds (so it sits on the feet and does not hang below them), is
    taken first — the nearest person usually, who is largest; its pixels are
    explained away and the next window is sought, until no window is at least
    ``FIT_FILL`` foreground.  Pixels no window holds (arms, a stride wider
    than the window) join the window nearest them.

    Parameters
    ----------
    blob : (h, w) bool
    expected_h : callable — bottom row (0-based, blob pixels) → expected height
        (blob pixels) of a person whose feet are on that row, or None.
    max_people : int
    seeds : list of (key, bottom_row, centre_col), optional — people known to be
        in the blob (tracks' predicted feet, blob pixels): each is fitted first,
        nearest (lowest feet) first, with a window searched only within
        ``SEED_ROWS`` / ``SEED_COLS`` × its expected height of the prediction, so
        a track keeps its own person when a group merges into one blob; a seed
        with no window there (hidden) gets none.  Free windows follow.
    with_owners : bool — also return each mask's seed key (None: a free window).

    Returns
    -------
    list of (h, w) bool masks, one per person found (may be empty); with
    ``with_owners``, ``(masks, keys)``.
    """
    h, w = blob.shape
    rows = np.arange(h)
    eh = np.array([expected_h(r) or 0.0 for r in rows], float)
    eh = np.minimum(eh, h + 0.5 * eh)        # a window may stick out of the blob's top
    ok = eh >= 4
    empty = ([], []) if with_owners else []
    if not ok.any():
        return empty
    ew = np.maximum(FIT_WIDTH * eh, 2.0)
    remaining = blob.copy()
    windows, keys = [], []
    cx = np.arange(w) + 0.5
    queue = sorted(seeds or [], key=lambda q: -q[1])       # nearest (lowest feet) first
    free_left = max_people
    while free_left > 0:
        seed = queue.pop(0) if queue else None
        ii = np.zeros((h + 1, w + 1), np.int64)
        ii[1:, 1:] = remaining.astype(np.int64).cumsum(0).cumsum(1)
        best = None
        rows_ok = ok.copy()
        if seed is not None:
            e0 = expected_h(int(np.clip(round(seed[1]) - 1, 0, h - 1))) or float(np.max(eh))
            rows_ok &= np.abs(rows + 1 - seed[1]) <= SEED_ROWS * e0
        for r in np.flatnonzero(rows_ok):
            bottom = r + 1
            top = max(int(round(bottom - eh[r])), 0)
            half = ew[r] / 2.0
            left = np.clip(np.round(cx - half).astype(int), 0, w)
            right = np.clip(np.round(cx + half).astype(int), 0, w)
            n = _window_sums(ii, top, bottom, left, right)
            area = eh[r] * ew[r]                           # the full window's area
            score = n - (area - n) / 3.0
            if seed is not None:
                score = np.where(np.abs(cx - seed[2]) <= SEED_COLS * eh[r], score, -np.inf)
            j = int(np.argmax(score))
            # later windows: people partly behind the ones found already show less
            fill = FIT_FILL if not windows else FIT_FILL_NEXT
            if (np.isfinite(score[j]) and n[j] >= fill * area
                    and (best is None or score[j] > best[0])):
                best = (score[j], top, bottom, int(left[j]), int(right[j]))
        if seed is None:
            free_left -= 1
        if best is None:
            if seed is None:
                break
            continue
        _, top, bottom, left, right = best
        remaining[top:bottom, left:right] = False
        windows.append((top, bottom, left, right))
        keys.append(None if seed is None else seed[0])
    if not windows:
        return empty
    # every blob pixel to the window nearest it — by column from the window's centre
    # (people side by side meet half-way), by row outside the window's span (one
    # behind the other); pixels over a window's width from every window, or a
    # quarter of its height above or below it (the edge of a shadow), are dropped
    rr, cc = np.nonzero(blob)
    d = np.empty((len(windows), rr.size))
    for i, (t, b, l, r) in enumerate(windows):
        wdt = max(r - l, 1)
        dx = np.abs(cc + 0.5 - 0.5 * (l + r)) / wdt
        dy = np.maximum(np.maximum(t - rr, rr - (b - 1)), 0) / max(b - t, 1)
        d[i] = dx + 4.0 * dy
    near = np.argmin(d, 0)
    close = d[near, np.arange(rr.size)] <= 1.0
    out = []
    for i in range(len(windows)):
        m = np.zeros_like(blob)
        sel = close & (near == i)
        m[rr[sel], cc[sel]] = True
        out.append(m)
    return (out, keys) if with_owners else out


def detect(fg: np.ndarray, scale: float, min_height_px: float, predictions=(), heights=None,
           seeded_fit: bool = False):
    """Person detections in a coarse foreground mask.

    Parameters
    ----------
    fg : (h, w) bool — coarse foreground (``scale`` × the frame).
    scale : float
    min_height_px : float — smallest person (full-resolution pixels) a new
        detection may be; parts of tracked people may be smaller.
    predictions : list of (track_id, (x, y, w, h)) — confirmed tracks'
        predicted boxes (full resolution), used to split blobs they share.
    heights : HeightModel or None — expected person height by feet row.
    seeded_fit : bool — opt-in: a blob too big for one person is fitted with the
        windows of the tracks that own it first, each near its prediction
        (:func:`fit_people` ``seeds``; detections ``for_track``, ``how="fit-track"``).
        Off by default: on the crowd/drift subset it raised recall by 2–19 points
        but roughly doubled identity switches on three of six scenes.

    Returns
    -------
    list of Detection (full-resolution boxes).
    """
    s = float(scale)
    min_area = max(4, int(0.02 * (min_height_px * s) ** 2))
    lab, comps = _components(fg, min_area)
    comps = _group_fragments(comps)
    preds = []
    for tid, b in predictions:
        e = heights.expected(b[1] + b[3]) if heights is not None else None
        if e is not None and (b[3] > 1.45 * e or b[2] > 0.7 * e):
            continue       # a track that grew over two people: its blob is cut afresh
        preds.append((tid, np.asarray(b, float) * s))
    out = []
    for x, y, w, h, _, ids in comps:
        sub = lab[y:y + h, x:x + w]
        blob = sub == ids[0] if len(ids) == 1 else np.isin(sub, ids)
        owners = []
        for tid, pb in preds:
            # a track owns a blob when most of its predicted box's area is in it
            ix = min(x + w, pb[0] + pb[2]) - max(x, pb[0])
            iy = min(y + h, pb[1] + pb[3]) - max(y, pb[1])
            if ix > 0 and iy > 0 and ix * iy >= 0.35 * pb[2] * pb[3]:
                owners.append((tid, pb))
        exp = heights.expected((y + h) / s) if heights is not None else None
        big = exp is not None and (h / s > BIG_H * exp or w / s > BIG_W * exp)
        if len(owners) >= 2 and not big:
            out += _split_by_predictions(blob, x, y, owners, s, fg.shape)
            continue
        if big:
            # bigger than one person where its feet are: people side by side, one
            # behind the other, or a person with the edge of a shadow — fitted with
            # windows of the expected size
            def eh(r, y=y):
                e = heights.expected((y + r + 1) / s)
                return None if e is None else e * s
            # the tracks that own the blob are fitted first, each near its
            # prediction, so the people of a merged group keep their identities
            seeds = ([(tid, pb[1] + pb[3] - y, pb[0] + pb[2] / 2.0 - x)
                      for tid, pb in _distinct(owners)] if seeded_fit else None)
            parts, keys = fit_people(blob, eh, seeds=seeds, with_owners=True)
            for part, key in zip(parts, keys):
                d = _detection(part, x, y, s, fg.shape, for_track=key)
                if d is not None and key is None and seeded_fit and owners and max(
                        iou(d.box, pb / s) for _, pb in owners) > FREE_IOU:
                    continue          # what a tracked person's window left: not a new person
                if d is not None and (key is not None or d.box[3] >= 0.5 * min_height_px):
                    d.how = "fit" if key is None else "fit-track"
                    out.append(d)
            continue
        if not owners and exp is not None and (h / s > 1.45 * exp or w / s > 0.7 * exp):
            # bigger than one person where its feet are: people one behind the
            # other (rows) and/or side by side (columns)
            parts = _split_rows(blob, exp * s) if h / s > 1.45 * exp else [blob]
            for part in parts:
                rows = np.flatnonzero(part.any(1))
                cols = np.flatnonzero(part.any(0))
                if rows.size == 0:
                    continue
                pw = cols[-1] - cols[0] + 1
                k = int(np.clip(round(pw / (0.45 * exp * s)), 1, 6))
                band = part[:, cols[0]:cols[-1] + 1]
                cuts = _split_columns(band, k) if k > 1 else [0, pw]
                prof = band.sum(0)
                if k > 1 and not all(prof[c] < 0.75 * np.median(prof[prof > 0])
                                     for c in cuts[1:-1]):
                    cuts = [0, pw]           # no dip between them: one wide walker
                for c0, c1 in zip(cuts[:-1], cuts[1:]):
                    sub = np.zeros_like(blob)
                    sub[:, cols[0] + c0:cols[0] + c1] = part[:, cols[0] + c0:cols[0] + c1]
                    d = _detection(sub, x, y, s, fg.shape)
                    if d is not None and d.box[3] >= 0.5 * min_height_px:
                        out.append(d)
            continue
        if not owners and w > 0.6 * h and h / s >= min_height_px:
            # an untracked wide blob: several people side by side, when its column
            # profile dips between them (one walker's stride dips less: the torso
            # fills the middle columns)
            k = int(np.clip(round(w / (0.42 * h)), 2, 6))
            cuts = _split_columns(blob, k)
            prof = blob.sum(0)
            if all(prof[c] < 0.5 * np.median(prof[prof > 0]) for c in cuts[1:-1]):
                for c0, c1 in zip(cuts[:-1], cuts[1:]):
                    part = np.zeros_like(blob)
                    part[:, c0:c1] = blob[:, c0:c1]
                    d = _detection(part, x, y, s, fg.shape)
                    if d is not None:
                        out.append(d)
                continue
        if not owners and h / s < min_height_px:
            continue
        if not owners and not (h >= MIN_ASPECT * 0.8 * w and h <= MAX_ASPECT * w):
            continue
        d = _detection(blob, x, y, s, fg.shape)
        if d is not None:
            out.append(d)
    return out


#: two tracks whose predicted boxes overlap more than this are taken to follow one
#: person (a duplicate): only the older one is fitted as a seed
DUPLICATE_IOU = 0.5


def _distinct(owners):
    """The owners (track id, predicted box) without duplicates: of tracks whose
    predicted boxes overlap by IoU > :data:`DUPLICATE_IOU`, the older (smaller
    internal id) only — two seeds on one person would take it in turns."""
    keep = []
    for tid, pb in sorted(owners, key=lambda o: o[0]):
        if all(iou(pb, kb) <= DUPLICATE_IOU for _, kb in keep):
            keep.append((tid, pb))
    return keep


def _detection(part: np.ndarray, x0: int, y0: int, s: float, shape, for_track=None):
    rr, cc = np.nonzero(part)
    if rr.size == 0:
        return None
    flat = (rr + y0) * shape[1] + (cc + x0)
    r0, r1 = int(rr[0]), int(rr[-1])               # row-major: rows ascending
    c0, c1 = int(cc.min()), int(cc.max())
    box = ((x0 + c0) / s, (y0 + r0) / s, (c1 - c0 + 1) / s, (r1 - r0 + 1) / s)
    return Detection(box, flat, for_track)


def _split_by_predictions(blob, x0, y0, owners, s, shape):
    """One detection per owning track: each pixel to the track whose predicted box
    holds it; pixels several boxes hold go to the nearest person (lowest box bottom)."""
    h, w = blob.shape
    yy, xx = np.arange(y0, y0 + h)[:, None], np.arange(x0, x0 + w)[None, :]
    order = sorted(owners, key=lambda o: -(o[1][1] + o[1][3]))      # nearest first
    taken = np.zeros_like(blob)
    out = []
    for tid, pb in order:
        inside = (((xx >= pb[0] - 0.1 * pb[2]) & (xx < pb[0] + 1.1 * pb[2]))
                  & ((yy >= pb[1] - 0.05 * pb[3]) & (yy < pb[1] + 1.05 * pb[3])))
        part = blob & inside & ~taken
        taken |= part
        d = _detection(part, x0, y0, s, shape, for_track=tid)
        if d is not None:
            d.how = "tracks"
            out.append(d)
    return out


# ------------------------------------------------------------------ tracking
class _Track:
    """A constant-velocity Kalman filter on (cx, cy, w, h) and its bookkeeping."""

    def __init__(self, internal_id: int, box, t: float):
        from filterpy.kalman import KalmanFilter

        kf = KalmanFilter(dim_x=8, dim_z=4)
        kf.H = np.hstack([np.eye(4), np.zeros((4, 4))])
        x, y, w, h = box
        kf.x = np.array([x + w / 2, y + h / 2, w, h, 0, 0, 0, 0], float)
        kf.P = np.diag([4.0, 4.0, 4.0, 4.0, 0.5 * h, 0.5 * h, 0.05 * h, 0.05 * h]) ** 2
        self.kf = kf
        self.internal_id = internal_id
        self.track_id = None          # public id, given on confirmation
        self.hits = 1
        self.t_last = t               # last detection time
        self.t = t                    # time of the state
        self.age_frames = 1
        self.colour = None            # (6,) running mean RGB, upper and lower half

    @property
    def box(self):
        cx, cy, w, h = self.kf.x[:4]
        return (cx - w / 2, cy - h / 2, max(w, 1.0), max(h, 1.0))

    def predict(self, t: float):
        dt = max(t - self.t, 1e-3)
        F = np.eye(8)
        F[:4, 4:] = dt * np.eye(4)
        h = max(self.kf.x[3], 10.0)
        # walkers change speed and the box breathes with the gait: velocity noise
        # ~ 0.5 body heights/s², size noise ~ 5 % of the height per frame
        q = np.array([0.02 * h, 0.02 * h, 0.03 * h, 0.02 * h, 0.5 * h * dt, 0.5 * h * dt,
                      0.1 * h * dt, 0.05 * h * dt]) ** 2
        self.kf.predict(F=F, Q=np.diag(q))
        self.kf.x[5] = float(np.clip(self.kf.x[5], -3 * h, 3 * h))
        self.t = t

    def update(self, box, t: float):
        x, y, w, h = box
        hp = max(self.kf.x[3], 10.0)
        R = np.diag([0.05 * hp, 0.04 * hp, 0.15 * hp, 0.06 * hp]) ** 2
        self.kf.update(np.array([x + w / 2, y + h / 2, w, h]), R=R)
        self.hits += 1
        self.t_last = t


#: how fast a track's colour follows its detections' (per matched frame)
COLOUR_RATE = 0.2
#: RGB distance (per channel mean, 0–255) that counts as "a different person" (cost 1)
COLOUR_SCALE = 60.0


def _colour_cost(tracks, detections) -> np.ndarray:
    """(K, D) appearance cost: the RMS difference of the track's running colour and
    the detection's (upper and lower half mean RGB) over :data:`COLOUR_SCALE`,
    capped at 1.5; 0 where either has no colour yet.  Clothes tell crossing people
    apart where boxes and motion do not."""
    out = np.zeros((len(tracks), len(detections)))
    tc = [tr.colour for tr in tracks]
    dc = [d.colour for d in detections]
    ti = [i for i, c in enumerate(tc) if c is not None]
    dj = [j for j, c in enumerate(dc) if c is not None]
    if ti and dj:
        A = np.stack([tc[i] for i in ti])
        B = np.stack([dc[j] for j in dj])
        dist = np.sqrt(((A[:, None, :] - B[None, :, :]) ** 2).mean(-1)) / COLOUR_SCALE
        out[np.ix_(ti, dj)] = np.minimum(dist, 1.5)
    return out


def set_colours(detections, small_rgb: np.ndarray) -> None:
    """Set each detection's ``colour``: the mean RGB of its coarse pixels in the
    upper and in the lower half of its rows (top and trousers), from the frame
    resized to the coarse mask (``small_rgb`` (h, w, 3))."""
    flat = small_rgb.reshape(-1, 3).astype(np.float32)
    W = small_rgb.shape[1]
    for d in detections:
        if d.pixels is None or len(d.pixels) < 4:
            continue
        px = np.asarray(d.pixels, np.int64)
        rows = px // W
        mid = 0.5 * (rows.min() + rows.max())
        up, lo = px[rows <= mid], px[rows > mid]
        if up.size == 0 or lo.size == 0:
            continue
        d.colour = np.concatenate([flat[up].mean(0), flat[lo].mean(0)])


class Tracker:
    """Multi-object tracker over detections (see the module docstring).

    Parameters
    ----------
    params : PeopleParams — ``max_missed_s``.
    """

    def __init__(self, params: PeopleParams = PeopleParams()):
        self.p = params
        self.tracks: list[_Track] = []
        self._next_internal = 1
        self._next_public = 1
        self.public: dict = {}        # internal id → public id, for every confirmed track

    def predictions(self):
        return [(tr.internal_id, tr.box) for tr in self.tracks if tr.track_id is not None]

    def predict(self, t: float):
        for tr in self.tracks:
            tr.predict(t)

    def step(self, t: float, detections: list) -> list:
        """Associate one frame's detections (after :meth:`predict`).

        Returns a list of (track, detection or None) for every live track
        (tentative ones included; ``track.track_id`` is None until confirmed).
        """
        tracks = self.tracks
        D, K = len(detections), len(tracks)
        matches = {}
        if D and K:
            P = [tr.box for tr in tracks]
            I = iou_matrix(P, [d.box for d in detections])
            pc = np.array([(b[0] + b[2] / 2, b[1] + b[3] / 2, b[3]) for b in P])
            dc = np.array([(d.box[0] + d.box[2] / 2, d.box[1] + d.box[3] / 2) for d in detections])
            dist = np.hypot(pc[:, None, 0] - dc[None, :, 0], pc[:, None, 1] - dc[None, :, 1])
            ndist = dist / np.maximum(pc[:, None, 2], 1.0)
            cost = (1.0 - I) + 0.5 * ndist
            if self.p.appearance_weight > 0:
                cost = cost + self.p.appearance_weight * _colour_cost(tracks, detections)
            gate = (I >= 0.1) | (ndist < 0.5)
            for j, d in enumerate(detections):
                if d.for_track is not None:
                    # cut for a track: only that track may take it
                    for i, tr in enumerate(tracks):
                        if tr.internal_id != d.for_track:
                            gate[i, j] = False
                        else:
                            cost[i, j] -= 1.0
            # confirmed tracks first: a tentative one never steals a detection
            conf = np.array([tr.track_id is not None for tr in tracks])
            cost = cost + np.where(conf, 0.0, 0.5)[:, None]
            big = 1e6
            rows, cols = linear_sum_assignment(np.where(gate, cost, big))
            for r, c in zip(rows, cols):
                if gate[r, c]:
                    matches[r] = c
        out, keep = [], []
        used = set(matches.values())
        for i, tr in enumerate(tracks):
            if i in matches:
                d = detections[matches[i]]
                if d.oversize and tr.track_id is not None:
                    # seen, but merged with someone: keep the identity, coast on the prediction
                    tr.t_last = t
                    tr.age_frames += 1
                    out.append((tr, None))
                    keep.append(tr)
                    continue
                tr.update(d.box, t)
                if d.colour is not None:
                    tr.colour = (d.colour.copy() if tr.colour is None
                                 else (1 - COLOUR_RATE) * tr.colour + COLOUR_RATE * d.colour)
                tr.age_frames += 1
                if tr.track_id is None and tr.hits >= N_INIT:
                    tr.track_id = self._next_public
                    self.public[tr.internal_id] = tr.track_id
                    self._next_public += 1
                out.append((tr, d))
                keep.append(tr)
            else:
                tr.age_frames += 1
                if tr.track_id is None:
                    continue              # tentative: one miss ends it
                if t - tr.t_last > self.p.max_missed_s:
                    continue
                out.append((tr, None))
                keep.append(tr)
        for j, d in enumerate(detections):
            if j not in used and d.for_track is None:
                tr = _Track(self._next_internal, d.box, t)
                self._next_internal += 1
                keep.append(tr)
                out.append((tr, d))
        self.tracks = keep
        return out


# ------------------------------------------------------------------ the front end
def _foot(mask: np.ndarray, box) -> tuple:
    """Bottom centre of a silhouette (image pixels): the mean column of its lowest tenth."""
    x, y, w, h = box
    rows = np.flatnonzero(mask.any(1))
    if rows.size == 0:
        return (x + w / 2.0, y + h)
    r1 = rows[-1]
    r0 = max(rows[0], r1 - max(1, int(0.1 * (r1 - rows[0] + 1))))
    cols = np.nonzero(mask[r0:r1 + 1])[1]
    return (float(x + cols.mean() + 0.5), float(y + r1 + 1))


def _clip_box(box, shape):
    x, y, w, h = box
    H, W = shape[:2]
    x0, y0 = max(int(np.floor(x)), 0), max(int(np.floor(y)), 0)
    x1, y1 = min(int(np.ceil(x + w)), W), min(int(np.ceil(y + h)), H)
    return (x0, y0, max(x1 - x0, 0), max(y1 - y0, 0))


def _own_region(pixels, fg_shape, y0, y1, x0, x1) -> np.ndarray:
    """``[y0:y1, x0:x1]`` of the coarse mask of ``pixels`` (flat indices) dilated by
    3×3, built over that window and its one-pixel margin only (not the whole frame)."""
    H, W = fg_shape
    y0, x0 = min(max(y0, 0), H), min(max(x0, 0), W)
    y1, x1 = min(max(y1, y0), H), min(max(x1, x0), W)
    if y1 <= y0 or x1 <= x0:
        return np.zeros((y1 - y0, x1 - x0), np.uint8)
    my0, mx0 = max(y0 - 1, 0), max(x0 - 1, 0)
    my1, mx1 = min(y1 + 1, H), min(x1 + 1, W)
    rr, cc = np.divmod(np.asarray(pixels, np.int64), W)
    inside = (rr >= my0) & (rr < my1) & (cc >= mx0) & (cc < mx1)
    m = np.zeros((my1 - my0, mx1 - mx0), np.uint8)
    m[rr[inside] - my0, cc[inside] - mx0] = 1
    m = cv2.dilate(m, np.ones((3, 3), np.uint8))
    return m[y0 - my0:y1 - my0, x0 - mx0:x1 - mx0]


def _measure(bm, rgb, det: Detection, fg_shape, scale):
    """Full-resolution mask and tight box of one observed person (None if empty)."""
    H, W = rgb.shape[:2]
    x, y, w, h = det.box
    pad = 2.0 / scale + 2
    box = _clip_box((x - pad, y - pad, w + 2 * pad, h + 2 * pad), rgb.shape)
    if box[2] < 2 or box[3] < 2:
        return None
    m = bm.refine(rgb, box)
    # only the pixels of this detection (people near it, or sharing its blob)
    bx, by, bw, bh = box
    sx0, sy0 = int(bx * scale), int(by * scale)
    sx1, sy1 = int(np.ceil((bx + bw) * scale)), int(np.ceil((by + bh) * scale))
    region = _own_region(det.pixels, fg_shape, sy0, sy1, sx0, sx1)
    if region.size == 0:
        return None
    up = cv2.resize(region, (int(round((sx1 - sx0) / scale)), int(round((sy1 - sy0) / scale))),
                    interpolation=cv2.INTER_NEAREST)
    ox, oy = int(round(sx0 / scale)) - bx, int(round(sy0 / scale)) - by
    keep = np.zeros((bh, bw), bool)
    ys0, xs0 = max(oy, 0), max(ox, 0)
    ys1, xs1 = min(oy + up.shape[0], bh), min(ox + up.shape[1], bw)
    if ys1 > ys0 and xs1 > xs0:
        keep[ys0:ys1, xs0:xs1] = up[ys0 - oy:ys1 - oy, xs0 - ox:xs1 - ox].astype(bool)
    m = m & keep
    rows, cols = np.flatnonzero(m.any(1)), np.flatnonzero(m.any(0))
    if rows.size == 0:
        return None
    tight = (bx + int(cols[0]), by + int(rows[0]), int(cols[-1] - cols[0] + 1),
             int(rows[-1] - rows[0] + 1))
    crop = m[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    return tight, crop


def _coarse_people(fg_shape, boxes, scale) -> np.ndarray:
    m = np.zeros(fg_shape, bool)
    for x, y, w, h in boxes:
        x0, y0 = max(int(x * scale) - 2, 0), max(int(y * scale) - 2, 0)
        m[y0:int((y + h) * scale) + 3, x0:int((x + w) * scale) + 3] = True
    return m


def observe_people(source, params: PeopleParams = PeopleParams(), progress: bool = False,
                   background_params=None, trace=None) -> Iterator[FrameObservations]:
    """Everyone in a video, frame by frame, in one streaming pass (memory flat in its length).

    Parameters
    ----------
    source : frame source, path or (T, H, W, 3) array (``hmmgait.vision.frames.open_frames``)
    params : PeopleParams
    progress : bool — a progress bar.
    background_params : hmmgait.vision.background.BackgroundParams, optional
    trace : callable, optional — called once per readable frame as
        ``trace(index, fg, detections, background_model, height_model)`` (diagnostics:
        :func:`hmmgait.evaluation.tracking.diagnose_scene`).

    Yields
    ------
    FrameObservations, one per input frame in order: each confirmed track's
    box, its silhouette inside the box (full resolution; None where the
    track was carried on its prediction) and foot point.  Unreadable frames
    (with ``skip_bad_frames``) come with ``error`` and no people.

    Notes
    -----
    The background is learned from the video's first seconds, read once
    before the pass (``BackgroundParams.warmup_s``; a bounded look-ahead).
    """
    from hmmgait.util.progress import progress as progress_bar
    from hmmgait.vision.background import BackgroundModel, BackgroundParams
    from hmmgait.vision.frames import open_frames

    src = open_frames(source)
    bp = background_params or BackgroundParams()
    try:
        total = len(src)
    except TypeError:
        total = None
    fps = getattr(src, "fps", None)
    fps = float(fps) if fps and np.isfinite(fps) and fps > 0 else None
    # warm-up: the first frames, read once (their timestamps give the rate)
    bm = BackgroundModel(params.background, fps or 30.0, bp, seed=params.seed)
    n_warm = max(int(round(max(bp.warmup_s, bp.stabilised_span_s) * (fps or 30.0))), 1)
    times = []

    def warm_frames():
        for number, rgb, err, t in islice(src.iter_timed(), n_warm):
            times.append(t)
            yield rgb
    if fps is None:
        head = list(islice(src.iter_timed(), 16))
        ts = np.array([h[3] for h in head], float)
        dt = np.diff(ts[np.isfinite(ts)])
        fps = 1.0 / float(np.median(dt)) if dt.size and np.median(dt) > 0 else 30.0
        bm.fps = fps
        del head
    bm.warm_up(warm_frames(), n_frames=total)
    tracker = Tracker(params)
    heights = HeightModel(low_quantile=params.height_low_quantile)
    pending: deque = deque()
    obs_of: dict = {}                 # internal id → {index: PersonObservation}
    bar = progress_bar(None, total, "people", progress) if progress else None
    if not hasattr(bar, "update"):
        bar = None
    last_t = None
    people_small = None
    for index, (number, rgb, err, t) in enumerate(src.iter_timed()):
        if not np.isfinite(t):
            t = index / fps
        if last_t is not None and t <= last_t:
            t = last_t + 1e-3          # a repeated timestamp: keep time increasing
        last_t = t
        tracker.predict(t)
        frame_people = {}
        if rgb is None:
            live = tracker.step(t, [])
        else:
            fg = bm.foreground(rgb, people_small)
            dets = detect(fg, bp.scale, params.min_height_px, tracker.predictions(), heights,
                          seeded_fit=params.seeded_fit)
            mark_oversize(dets, heights)
            if params.appearance_weight > 0:
                set_colours(dets, cv2.resize(rgb, fg.shape[::-1], interpolation=cv2.INTER_AREA))
            if trace is not None:
                trace(index, fg, dets, bm, heights)
            live = tracker.step(t, dets)
            boxes_now = []
            for tr, det in live:
                if det is not None:
                    got = _measure(bm, rgb, det, fg.shape, bp.scale)
                    if got is not None:
                        tight, crop = got
                        if tr.track_id is not None and det.for_track is None:
                            heights.add(tight)
                        ob = PersonObservation(tr.internal_id, tight, crop, _foot(crop, tight), False)
                        frame_people[tr.internal_id] = ob
                        boxes_now.append(tight)
                        continue
                box = _clip_box(tr.box, rgb.shape)
                if box[2] < 1 or box[3] < 1 or tr.track_id is None:
                    continue
                ob = PersonObservation(tr.internal_id, box, None,
                                       (box[0] + box[2] / 2.0, float(box[1] + box[3])), True)
                frame_people[tr.internal_id] = ob
                boxes_now.append(box)
            people_small = _coarse_people(fg.shape, boxes_now, bp.scale)
            bm.update(rgb, hold_boxes=[tr.box for tr in tracker.tracks
                                       if tr.track_id is not None] + boxes_now)
        for iid, ob in frame_people.items():
            obs_of.setdefault(iid, {})[index] = ob
        pending.append((index, number, t, err, list(frame_people)))
        if bar is not None:
            bar.update(1)
        while len(pending) > N_INIT:
            yield _emit(pending.popleft(), tracker, obs_of)
    while pending:
        yield _emit(pending.popleft(), tracker, obs_of)
    if bar is not None:
        bar.close()


def _emit(item, tracker: Tracker, obs_of: dict) -> FrameObservations:
    index, number, t, err, iids = item
    public = tracker.public
    people = []
    for iid in iids:
        ob = obs_of.get(iid, {}).pop(index, None)
        tid = public.get(iid)
        if ob is None or tid is None:
            continue
        people.append(PersonObservation(tid, ob.box, ob.mask, ob.foot_xy, ob.predicted))
    for iid in [k for k, v in obs_of.items() if not v]:
        del obs_of[iid]
    return FrameObservations(index=index, frame_number=int(number), time_s=float(t),
                             people=tuple(sorted(people, key=lambda p: p.track_id)), error=err)


# ------------------------------------------------------------------ summaries
def track_records(observations) -> dict:
    """Per-track lists (index, time, box, foot, predicted) from FrameObservations."""
    rec = {}
    for fo in observations:
        for p in fo.people:
            r = rec.setdefault(p.track_id, {"indices": [], "times": [], "boxes": [], "foot": [],
                                            "predicted": []})
            r["indices"].append(fo.index)
            r["times"].append(fo.time_s)
            r["boxes"].append(tuple(float(v) for v in p.box))
            r["foot"].append(tuple(float(v) for v in p.foot_xy))
            r["predicted"].append(bool(p.predicted))
    return rec


def summarise_tracks(observations_or_records, params: PeopleParams = PeopleParams(),
                     activity_params=None) -> list[TrackSummary]:
    """Finished tracks, longest first: predicted frames after a track's last
    observation dropped, tracks observed for less than ``min_track_s`` dropped,
    activity per frame from :mod:`hmmgait.vision.activity`.

    ``observations_or_records``: an iterable of FrameObservations, or the dict
    of :func:`track_records`.
    """
    from hmmgait.vision.activity import ActivityParams, classify_activity

    rec = (observations_or_records if isinstance(observations_or_records, dict)
           else track_records(observations_or_records))
    out = []
    for tid, r in rec.items():
        pred = np.asarray(r["predicted"], bool)
        seen = np.flatnonzero(~pred)
        if seen.size == 0:
            continue
        sl = slice(int(seen[0]), int(seen[-1]) + 1)
        times = np.asarray(r["times"], float)[sl]
        if times[-1] - times[0] < params.min_track_s:
            continue
        boxes = np.asarray(r["boxes"], float)[sl]
        foot = np.asarray(r["foot"], float)[sl]
        act = classify_activity(times, foot, boxes[:, 3], ~pred[sl],
                                activity_params or ActivityParams())
        out.append(TrackSummary(track_id=int(tid), indices=np.asarray(r["indices"], np.int64)[sl],
                                boxes=boxes, foot_xy=foot, predicted=pred[sl], activity=act))
    out.sort(key=lambda s: (-len(s.indices), s.track_id))
    return out
