"""Background models for people on real ground: a fixed camera, or a moving one.

Both models are a *median of keyframes*: a few past frames (with the
people in them cut out once they are tracked) whose per-pixel median is
the empty ground.  For a fixed camera the keyframes are used as they are
(the median is recomputed only when a keyframe changes); for a moving one
("stabilised") every keyframe is first warped into the current frame by
the ground's homography, chained from frame-to-frame homographies
(Shi–Tomasi corners, pyramidal Lucas–Kanade, RANSAC seeded for
repeatability), so the subtraction happens in the current frame's
geometry.

Foreground is decided on *colour* difference (the largest per-channel
difference after a global gain correction), not on luminance, so light
clothing on a light floor stays foreground; a pixel is a *shadow* (and not
foreground) when it is darker than the ground by a ratio in
``shadow_ratio`` with the ground's chromaticity kept, and either the
ground's texture shows through (normalised cross-correlation of local
windows) or the ground there has no texture to show.

Detection runs at ``scale`` (½ by default) on the whole frame;
:meth:`BackgroundModel.refine` recomputes the mask at full resolution
inside one person's box (the silhouette the features see).

Warm-up: the first keyframes come from the first ``warmup_s`` seconds of
the video (read once before tracking starts, then read again: a bounded
look-ahead that keeps memory flat).  ``background="auto"`` estimates the
frame-to-frame homographies of the warm-up and picks ``stabilised`` when
the ground moves by more than ``motion_px`` pixels.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

MODES = ("auto", "median", "mog2", "stabilised")


@dataclass(frozen=True)
class BackgroundParams:
    """Parameters of :class:`BackgroundModel` (defaults suit 25–30 fps, 0.5–1 MP video).

    Attributes
    ----------
    scale : float — detection resolution relative to the frame.
    min_diff : float — smallest colour difference (grey levels) that is foreground.
    noise_k : float — or ``noise_k`` × the frame's median difference, if larger.
    shadow_ratio : (lo, hi) — brightness ratio of a shadow to its ground.
    shadow_chroma : float — largest per-channel deviation from that ratio, relative to it.
    shadow_ncc : float — texture correlation above which a darker pixel is shadow.
    flat_std : float — ground standard deviation (5×5, grey levels) below which
        the ground is texture-free (then ratio and chroma decide alone).
    warmup_s : float — seconds of video the first keyframes are drawn from
        (fixed camera; a moving one uses ``stabilised_span_s``).
    n_keyframes : int — keyframes of a fixed camera (odd).
    key_interval_s : float — seconds between new keyframes after the warm-up (fixed).
    stabilised_keyframes, stabilised_span_s : keyframes of a moving camera and the
        time they span.
    motion_px : float — ground motion (pixels over the warm-up) that makes ``auto``
        choose ``stabilised``.
    """

    scale: float = 0.5
    min_diff: float = 12.0
    noise_k: float = 5.0
    shadow_ratio: tuple = (0.35, 0.92)
    shadow_chroma: float = 0.12
    shadow_ncc: float = 0.45
    flat_std: float = 3.0
    warmup_s: float = 10.0
    n_keyframes: int = 15
    key_interval_s: float = 1.0
    stabilised_keyframes: int = 9
    stabilised_span_s: float = 4.0
    motion_px: float = 3.0


# ------------------------------------------------------------------ helpers
def _batcher(n: int):
    """Comparators (i < j) of Batcher's odd–even merge sort on ``n`` inputs (padded
    to a power of two with +inf at the top: comparators reaching the padding drop)."""
    N = 1
    while N < n:
        N *= 2
    out, p = [], 1
    while p < N:
        k = p
        while k >= 1:
            for j in range(k % p, N - k, 2 * k):
                for i in range(min(k, N - j - k)):
                    if (i + j) // (2 * p) == (i + j + k) // (2 * p):
                        out.append((i + j, i + j + k))
            k //= 2
        p *= 2
    return [(i, j) for i, j in out if j < n]


@lru_cache(maxsize=None)
def _median_network(n: int):
    """The comparators of :func:`_batcher` that the middle output depends on, each
    with which of its outputs (min to i, max to j) is used: (i, j, lo, hi)."""
    need, steps = {n // 2}, []
    for i, j in reversed(_batcher(n)):
        lo, hi = i in need, j in need
        if lo or hi:
            steps.append((i, j, lo, hi))
            need |= {i, j}
    return tuple(reversed(steps))


def median_stack(images) -> np.ndarray:
    """Per-pixel median of an odd number of equally shaped uint8 arrays (an even
    number: the newest odd number, the first dropped) — a median-selecting network
    of ``np.minimum``/``np.maximum`` (Batcher's sorting network pruned to what the
    middle output needs: 24 comparators for 9 images, 49 for 15), several times
    faster than ``np.median`` over a stacked copy."""
    a = [np.asarray(im) for im in images]
    n = len(a)
    if n == 0:
        raise ValueError("median of no images")
    if n % 2 == 0:
        a = a[1:]
        n -= 1
    if n == 1:
        return a[0].copy()
    for i, j, lo, hi in _median_network(n):
        x, y = a[i], a[j]
        if hi:
            a[j] = np.maximum(x, y)
        if lo:
            a[i] = np.minimum(x, y)
    return a[n // 2]


def colour_difference(rgb: np.ndarray, bg: np.ndarray, gain: float = 1.0) -> np.ndarray:
    """(H, W) uint8: the largest per-channel |rgb − gain·bg|."""
    if abs(gain - 1.0) > 1e-3:
        bg = cv2.convertScaleAbs(bg, alpha=float(gain))
    d = cv2.absdiff(rgb, bg)
    if d.ndim == 3 and d.shape[2] == 3 and d.size:
        a, b, c = cv2.split(d)                 # contiguous planes: the max runs vectorised
        return cv2.max(cv2.max(a, b), c)
    return np.maximum(np.maximum(d[..., 0], d[..., 1]), d[..., 2])


def _gather_rgb(rgb: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(k, ≥3) uint8: the pixels of an (H, W, 3) uint8 image at flat indices ``idx``
    (channels 0–2 are the pixel's)."""
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        return rgb.reshape(-1, rgb.shape[-1])[idx]
    words = cv2.cvtColor(rgb, cv2.COLOR_RGB2RGBA).reshape(-1).view(np.uint32)
    return words[idx].view(np.uint8).reshape(-1, 4)


def shadow_mask(rgb: np.ndarray, bg: np.ndarray, candidates: np.ndarray,
                params: BackgroundParams = BackgroundParams(), gain: float = 1.0) -> np.ndarray:
    """(H, W) bool: which ``candidates`` pixels are the ground in shadow.

    A shadow is darker than the ground by a ratio in ``shadow_ratio`` in
    every channel alike (its colour kept), and its ground texture shows
    through: the 5×5 normalised cross-correlation between frame and ground
    grey levels exceeds ``shadow_ncc`` — or the ground there is texture-free.
    """
    out = np.zeros(candidates.shape, bool)
    idx = np.flatnonzero(candidates)
    if idx.size == 0:
        return out
    # per channel on the candidates only (an (k, 3) array reduced along its short
    # axis costs several times more than three planes); pixels gathered as one
    # 32-bit word each (RGBA), several times faster than 3-byte rows
    I8 = _gather_rgb(rgb, idx)
    B8 = _gather_rgb(bg, idx)
    g = np.float32(gain)
    r = [(I8[:, c].astype(np.float32) + 1.0) / (B8[:, c].astype(np.float32) * g + 1.0)
         for c in range(3)]                                    # per-channel ratio
    lum = (r[0] + r[1] + r[2]) / np.float32(3)
    dev = np.maximum(np.maximum(np.abs(r[0] - lum), np.abs(r[1] - lum)), np.abs(r[2] - lum))
    lo, hi = params.shadow_ratio
    # the colour kept: every channel darkened alike (relative to the darkening;
    # dark grey clothes on green grass differ by more)
    ok = (lum >= lo) & (lum <= hi) & (dev <= params.shadow_chroma * lum)
    if not ok.any():
        return out
    # texture: correlation of local windows (the window sums over the candidates'
    # bounding region, the rest of the arithmetic at the candidates only)
    sel = idx[ok]
    rows, cols = np.divmod(sel, candidates.shape[1])
    r0, r1 = max(rows.min() - 3, 0), min(rows.max() + 4, candidates.shape[0])
    c0, c1 = max(cols.min() - 3, 0), min(cols.max() + 4, candidates.shape[1])
    gi = cv2.cvtColor(np.ascontiguousarray(rgb[r0:r1, c0:c1]), cv2.COLOR_RGB2GRAY)
    gb = cv2.cvtColor(np.ascontiguousarray(bg[r0:r1, c0:c1]), cv2.COLOR_RGB2GRAY)
    at = (rows - r0) * (c1 - c0) + (cols - c0)                # flat index into the region
    k5 = (5, 5)

    def mean5(sums):
        # 5×5 window sums of whole numbers are exact in any order; scaled as
        # cv2.blur scales them (double 1/25, then float32): cv2.blur of the float
        # grey levels, bit for bit, at the candidates only
        return (sums.reshape(-1)[at].astype(np.float64) * (1.0 / 25)).astype(np.float32)
    mi = mean5(cv2.boxFilter(gi, cv2.CV_32F, k5, normalize=False))
    mb = mean5(cv2.boxFilter(gb, cv2.CV_32F, k5, normalize=False))

    def sums5(a, b):                    # window sums of a·b (products exact in uint16)
        return cv2.boxFilter(cv2.multiply(a, b, dtype=cv2.CV_16U), cv2.CV_32F, k5,
                             normalize=False)
    vi = np.maximum(mean5(sums5(gi, gi)) - mi * mi, 0)
    vb = np.maximum(mean5(sums5(gb, gb)) - mb * mb, 0)
    cov = mean5(sums5(gi, gb)) - mi * mb
    ncc = cov / np.sqrt(vi * vb + 1e-3)
    sb, si = np.sqrt(vb), np.sqrt(vi)
    flat = (sb < params.flat_std) & (si < params.flat_std * 1.5 + 1.0)
    textured = ncc >= params.shadow_ncc
    # a shadow's soft edge (where the texture test straddles the step in
    # brightness) is shadow too when it touches the sure shadow — all of it
    # inside the region (the dilation's border adds nothing, as at the frame's)
    sure = np.zeros((r1 - r0, c1 - c0), np.uint8)
    sure.reshape(-1)[at[flat | textured]] = 1
    grown = cv2.dilate(sure, np.ones((3, 3), np.uint8), iterations=2)
    hit = grown.reshape(-1)[at] != 0            # every weak pixel touching the sure shadow
    out.reshape(-1)[sel[hit]] = True            # (sure ones included: dilation keeps them)
    return out


def _gain(rgb_small: np.ndarray, bg_small: np.ndarray) -> float:
    """Global brightness ratio frame / ground (auto exposure, clouds), robust to people."""
    # channel sums of whole grey levels (exact in float32 whatever the order)
    a = rgb_small[::4, ::4].astype(np.float32)
    b = bg_small[::4, ::4].astype(np.float32)
    a = (a[..., 0] + a[..., 1] + a[..., 2]).ravel()
    b = (b[..., 0] + b[..., 1] + b[..., 2]).ravel() + 1.0
    r = a / b
    g = float(np.median(r))
    return g if 0.5 < g < 2.0 else 1.0


def _scale_h(H: np.ndarray, s: float) -> np.ndarray:
    """A homography between full-resolution frames as one between frames scaled by ``s``."""
    S = np.diag([s, s, 1.0])
    return S @ H @ np.linalg.inv(S)


def frame_homography(prev_grey: np.ndarray, grey: np.ndarray, mask=None, seed: int = 0):
    """3×3 H mapping ``prev_grey`` pixels onto ``grey`` (the ground's motion), and the
    number of RANSAC inliers; identity with 0 inliers when it cannot be estimated.

    Corners (Shi–Tomasi) outside ``mask`` (True = people: moving, not ground)
    are tracked by pyramidal Lucas–Kanade and fitted by RANSAC (1.5 px), the
    RANSAC seeded so that a run is repeatable.
    """
    keep = None
    if mask is not None:
        keep = np.where(mask, 0, 255).astype(np.uint8)
    # a low quality level: people's high-contrast corners must not crowd out the ground's
    pts = cv2.goodFeaturesToTrack(prev_grey, maxCorners=300, qualityLevel=0.001, minDistance=10,
                                  mask=keep, blockSize=7)
    if pts is None or len(pts) < 12:
        return np.eye(3), 0
    nxt, status, _ = cv2.calcOpticalFlowPyrLK(prev_grey, grey, pts, None, winSize=(15, 15),
                                              maxLevel=2)
    good = status.ravel() == 1
    if good.sum() < 12:
        return np.eye(3), 0
    cv2.setRNGSeed(int(seed))
    H, inl = cv2.findHomography(pts[good], nxt[good], cv2.RANSAC, 1.5, maxIters=2000,
                                confidence=0.995)
    if H is None or inl is None or int(inl.sum()) < 10:
        return np.eye(3), 0
    return H / H[2, 2], int(inl.sum())


def corner_motion(H: np.ndarray, size) -> float:
    """Largest displacement (pixels) of the frame's corners under ``H``."""
    w, h = size
    c = np.array([[0, 0, 1], [w, 0, 1], [0, h, 1], [w, h, 1]], float)
    m = c @ H.T
    m = m[:, :2] / m[:, 2:]
    return float(np.abs(m - c[:, :2]).max())


# ------------------------------------------------------------------ the model
class BackgroundModel:
    """The ground behind the people of one video (one instance per video).

    Use: :meth:`warm_up` with the first frames, then per frame in order
    :meth:`foreground` (coarse mask at ``params.scale``), :meth:`refine` for
    each person's box (full resolution) and :meth:`update` (keyframes; the
    people's boxes are kept out of them).

    Parameters
    ----------
    mode : {"auto", "median", "mog2", "stabilised"}
    fps : float — the measured frame rate (keyframe spacing).
    params : BackgroundParams
    seed : int — RANSAC's seed.
    """

    def __init__(self, mode: str = "auto", fps: float = 30.0,
                 params: BackgroundParams = BackgroundParams(), seed: int = 0):
        if mode not in MODES:
            raise ValueError(f"background must be one of {', '.join(MODES)}, got {mode!r}")
        if not (np.isfinite(fps) and fps > 0):
            fps = 30.0
        self.requested = mode
        self.mode = None if mode == "auto" else mode
        self.fps = float(fps)
        self.p = params
        self.seed = int(seed)
        self.keys = []            # list of dict(full, small, G) — G: key frame → reference
        self._median = None       # fixed camera: (full, small) median, None when stale
        self._prev_grey = None
        self._G = np.eye(3)       # current frame → reference (frame 0)
        self._t = -1
        self._last_key = -10 ** 9
        self._bg_small = None
        self._gain = 1.0
        self._mog = None
        self.motion_px = 0.0
        self._warm_H = []

    # ---------------------------------------------------------- warm-up
    def warmup_frames(self) -> int:
        """How many leading frames :meth:`warm_up` reads at most."""
        span = self.p.stabilised_span_s if self.mode == "stabilised" else self.p.warmup_s
        return max(1, int(round(span * self.fps)))

    def _small(self, rgb):
        s = self.p.scale
        if s == 1.0:
            return rgb
        h, w = rgb.shape[:2]
        return cv2.resize(rgb, (max(1, int(round(w * s))), max(1, int(round(h * s)))),
                          interpolation=cv2.INTER_AREA)

    def warm_up(self, frames, n_frames: int | None = None) -> str:
        """Draw the first keyframes from ``frames`` (an iterable of the video's first
        RGB frames, None for unreadable ones; at most :meth:`warmup_frames` are
        read, ``n_frames`` if the video is known to be shorter) and pick the mode
        for ``auto``.  Only the keyframes are kept, and until the mode is known the
        grey frames of the motion test at ``scale`` (their frame-to-frame
        homographies are estimated only for ``stabilised``).  Returns the mode."""
        n_fixed = max(1, int(round(self.p.warmup_s * self.fps)))
        n_stab = max(2, int(round(self.p.stabilised_span_s * self.fps)))
        if n_frames is not None:
            n_fixed, n_stab = min(n_fixed, int(n_frames)), min(n_stab, int(n_frames))
        k_fixed = set(np.linspace(0, n_fixed - 1, min(self.p.n_keyframes, n_fixed))
                      .round().astype(int).tolist())
        k_stab = set(np.linspace(0, n_stab - 1, min(self.p.stabilised_keyframes, n_stab))
                     .round().astype(int).tolist())
        fixed_keys, stab_keys = [], []
        # the frame-to-frame homographies are chained only once the mode is known to
        # be ``stabilised`` (a fixed camera needs none): the motion test alone needs
        # the first and the last grey frame; the greys in between wait (at ``scale``)
        greys = []                # (index, grey or None) of the frames before n_stab
        prev = first_grey = None
        mode = self.mode
        it = iter(frames)
        i = -1
        if mode == "mog2":
            self._mog = cv2.createBackgroundSubtractorMOG2(history=max(50, n_fixed),
                                                           varThreshold=16, detectShadows=True)
        for i, rgb in enumerate(it):
            if rgb is None:
                if i > 0 and mode in (None, "stabilised") and i < n_stab:
                    greys.append((i, None))
                continue
            chain = mode in (None, "stabilised") and i < n_stab
            fixed_key = mode in (None, "median") and i in k_fixed
            # a frame past the motion test that is no keyframe is only read
            small = self._small(rgb) if (mode == "mog2" or chain or fixed_key) else None
            full = None                     # one copy for both kinds of keyframe
            if mode == "mog2":
                self._mog.apply(small, learningRate=-1)
            elif chain:
                grey = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY)
                if i > 0:
                    greys.append((i, grey))
                prev = grey
                if i == 0:
                    first_grey = grey
                if i in k_stab:
                    full = rgb.copy()
                    stab_keys.append(dict(full=full, small=small, index=i))
            if fixed_key:
                fixed_keys.append(dict(full=rgb.copy() if full is None else full, small=small,
                                       G=np.eye(3)))
            if i == n_stab - 1 and mode in (None, "stabilised"):
                # the ground's motion from the first frame straight to this one (a
                # chain of small noisy estimates would drift even for a still camera)
                size = prev.shape[1::-1]
                H0, n_in = frame_homography(first_grey, prev, seed=self.seed)
                self.motion_px = (corner_motion(H0, size) / self.p.scale if n_in
                                  else float("inf"))
                if mode is None:
                    mode = "stabilised" if self.motion_px > self.p.motion_px else "median"
                if mode == "stabilised":
                    break
            if i >= n_fixed - 1 and mode != "stabilised" and (mode is not None or i >= n_stab - 1):
                break
        if mode is None:        # a video shorter than the motion test: ground seen still
            mode = "median"
        self.mode = mode
        if mode == "stabilised":
            G = self._chain(first_grey, greys)
            for k in stab_keys:
                k["G"] = G[k["index"]].copy()
            chained = [k["G"].copy() for k in stab_keys]
            self.keys = self._register_keys(stab_keys)
            # the warm-up frames' chained estimates (the pass's first predictions)
            # corrected as the keyframe before them was
            G = list(G)
            for j, k in enumerate(self.keys):
                C = k["G"] @ np.linalg.inv(chained[j])
                end = self.keys[j + 1]["index"] if j + 1 < len(self.keys) else len(G)
                for f in range(k["index"], min(end, len(G))):
                    G[f] = C @ G[f]
            self._warm_H = G
        elif mode == "median":
            self.keys = fixed_keys
            self._warm_H = [np.eye(3)] * (i + 1)
        if mode != "mog2" and not self.keys:
            raise ValueError("no readable frame in the video's first "
                             f"{self.warmup_frames()} frames to learn the background from")
        if len(self.keys) % 2 == 0 and len(self.keys) > 1:
            self.keys = self.keys[1:]
        self._median = None
        return mode

    def _chain(self, first_grey, greys):
        """Frame → first frame homographies (full resolution), one per frame from
        frame 0, chained from frame-to-frame estimates at ``scale``; an unreadable
        frame keeps the last one's, the next readable one is registered to the last
        readable one (identity when frame 0 was unreadable)."""
        G = [np.eye(3)]
        prev = first_grey
        for i, grey in greys:
            if grey is None:
                G.append(G[-1])
                continue
            H = np.eye(3)
            if prev is not None:
                H, _ = frame_homography(prev, grey, seed=self.seed)
            G.append(G[-1] @ np.linalg.inv(_scale_h(H, 1.0 / self.p.scale)))
            prev = grey
        return G

    def _register_keys(self, keys, rounds: int = 2):
        """Keyframes registered straight to the first one.

        The chain of frame-to-frame homographies that placed them drifts by a
        fraction of a pixel a frame (measured on ``drift`` scenes: 20–25 px at
        full resolution after 2 s, as much as the camera moved), and a median of
        misregistered keyframes is a blurred ground: texture edges turn into
        foreground and shadows lose the texture that tells them from people.
        So each keyframe, warped into the first one's geometry by its chained
        estimate, is registered again to the first (a small residual motion),
        ``rounds`` times.
        """
        if len(keys) < 2:
            return keys
        s = self.p.scale
        g0 = cv2.cvtColor(keys[0]["small"], cv2.COLOR_RGB2GRAY)
        size = g0.shape[1::-1]
        for k in keys[1:]:
            grey = cv2.cvtColor(k["small"], cv2.COLOR_RGB2GRAY)
            for _ in range(rounds):
                warped = cv2.warpPerspective(grey, _scale_h(np.linalg.inv(keys[0]["G"]) @ k["G"], s),
                                             size, flags=cv2.INTER_LINEAR,
                                             borderMode=cv2.BORDER_REPLICATE)
                R, n_in = frame_homography(warped, g0, seed=self.seed)
                if not n_in:
                    break
                k["G"] = keys[0]["G"] @ _scale_h(R, 1.0 / s) @ np.linalg.inv(keys[0]["G"]) @ k["G"]
        return keys

    # ---------------------------------------------------------- per frame
    def _background_small(self, size):
        if self.mode == "median":
            if self._median is None:
                self._median = (median_stack([k["full"] for k in self.keys]),
                                median_stack([k["small"] for k in self.keys]))
            return self._median[1]
        w, h = size
        Ginv = np.linalg.inv(self._G)
        warped = []
        cur = self._cur_small
        for k in self.keys:
            if "rgba" not in k:
                k["rgba"] = cv2.cvtColor(k["small"], cv2.COLOR_RGB2RGBA)
            M = _scale_h(Ginv @ k["G"], self.p.scale)
            wk = cv2.warpPerspective(k["rgba"], M, (w, h), flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0))
            rgb = np.ascontiguousarray(wk[..., :3])
            # where a keyframe saw nothing, it votes for the current frame
            cv2.copyTo(cur, (wk[..., 3] < 255).view(np.uint8), rgb)
            warped.append(rgb)
        bg = median_stack(warped)
        # anchor on the keyframes: the residual motion from the ground so far to this
        # frame (a chain of frame-to-frame estimates alone drifts)
        H, n_in = frame_homography(cv2.cvtColor(bg, cv2.COLOR_RGB2GRAY),
                                   cv2.cvtColor(cur, cv2.COLOR_RGB2GRAY),
                                   mask=getattr(self, "_people_small", None), seed=self.seed)
        if n_in:
            self._G = self._G @ np.linalg.inv(_scale_h(H, 1.0 / self.p.scale))
            bg = cv2.warpPerspective(bg, H, (w, h), flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_REPLICATE)
        return bg

    def foreground(self, rgb: np.ndarray, people_mask=None) -> np.ndarray:
        """(h, w) bool coarse foreground of the next frame at ``params.scale``.

        ``people_mask`` (same coarse shape, optional): where people were in
        the previous frame — kept out of the ground's motion estimate.
        """
        self._t += 1
        small = self._small(rgb)
        self._cur_small = small
        size = small.shape[1::-1]
        if self.mode == "stabilised":
            # prediction: the warm-up's chained estimate, afterwards the last frame's
            # (corrected against the keyframes in _background_small)
            if self._t < len(self._warm_H):
                self._G = self._warm_H[self._t]
            self._people_small = people_mask
        if self.mode == "mog2":
            m = self._mog.apply(small, learningRate=-1)
            fg = m == 255                              # 127: MOG2's shadow label
            self._bg_small = self._mog.getBackgroundImage()
        else:
            bg = self._background_small(size)
            self._bg_small = bg
            self._gain = _gain(small, bg)
            d = colour_difference(small, bg, self._gain)
            thr = max(self.p.min_diff, self.p.noise_k * float(np.median(d[::4, ::4])))
            self._thr = thr
            fg = d > thr
            self.shadow_small = shadow_mask(small, bg, fg, self.p, self._gain)
            fg &= ~self.shadow_small
        fg = cv2.morphologyEx(fg.view(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 3), np.uint8))
        return fg.view(bool)

    def background_patch(self, box) -> np.ndarray | None:
        """(h, w, 3) uint8 full-resolution ground inside ``box`` (x, y, w, h) of the
        current frame."""
        x, y, w, h = (int(v) for v in box)
        if self.mode == "mog2":
            bg = self._bg_small
            s = self.p.scale
            full = cv2.resize(bg, None, fx=1 / s, fy=1 / s, interpolation=cv2.INTER_LINEAR)
            return full[y:y + h, x:x + w]
        if self.mode == "median":
            if self._median is None:
                self._background_small(None)
            return self._median[0][y:y + h, x:x + w]
        Ginv = np.linalg.inv(self._G)
        T = np.array([[1, 0, -x], [0, 1, -y], [0, 0, 1.0]])
        patches = [cv2.warpPerspective(k["full"], T @ Ginv @ k["G"], (w, h),
                                       flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                   for k in self.keys]
        return median_stack(patches)

    def refine(self, rgb: np.ndarray, box) -> np.ndarray:
        """(h, w) bool full-resolution foreground inside ``box`` (x, y, w, h), shadows out."""
        x, y, w, h = (int(v) for v in box)
        patch = rgb[y:y + h, x:x + w]
        bg = self.background_patch((x, y, w, h))
        if patch.size == 0 or bg is None or bg.shape != patch.shape:
            return np.zeros((max(h, 0), max(w, 0)), bool)
        d = colour_difference(patch, bg, self._gain)
        fg = d > getattr(self, "_thr", self.p.min_diff)
        # the shadow test on 3×3 means: at full resolution sensor noise is as
        # strong as a tiled floor's texture
        fg &= ~shadow_mask(cv2.blur(patch, (3, 3)), cv2.blur(bg, (3, 3)), fg, self.p, self._gain)
        fg = cv2.morphologyEx(fg.view(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        return fg.view(bool)

    def update(self, rgb: np.ndarray, hold_boxes=()):
        """Take a new keyframe when one is due; the people's ``hold_boxes``
        (x, y, w, h, full resolution) are filled from the current ground first,
        so that people — standing ones too — never become background."""
        if self.mode == "mog2":
            return
        interval = (self.p.stabilised_span_s / max(self.p.stabilised_keyframes - 1, 1)
                    if self.mode == "stabilised" else self.p.key_interval_s)
        if self._t < len(self._warm_H) and self.mode == "median":
            return                                      # the warm-up's keyframes stand
        if (self._t - self._last_key) < interval * self.fps:
            return
        self._last_key = self._t
        full = rgb.copy()
        small = self._cur_small.copy()
        s = self.p.scale
        for (x, y, w, h) in hold_boxes:
            pad = int(0.15 * max(w, h)) + 2
            bx = (max(int(x) - pad, 0), max(int(y) - pad, 0))
            bw = min(int(x + w) + pad, full.shape[1]) - bx[0]
            bh = min(int(y + h) + pad, full.shape[0]) - bx[1]
            if bw <= 0 or bh <= 0:
                continue
            ground = self.background_patch((bx[0], bx[1], bw, bh))
            if ground is not None and ground.shape == (bh, bw, 3):
                full[bx[1]:bx[1] + bh, bx[0]:bx[0] + bw] = ground
            sx0, sy0 = int(bx[0] * s), int(bx[1] * s)
            sx1, sy1 = int(np.ceil((bx[0] + bw) * s)), int(np.ceil((bx[1] + bh) * s))
            small[sy0:sy1, sx0:sx1] = self._bg_small[sy0:sy1, sx0:sx1]
        self.keys.append(dict(full=full, small=small, G=self._G.copy()))
        n = self.p.stabilised_keyframes if self.mode == "stabilised" else self.p.n_keyframes
        n = n if n % 2 else n - 1
        while len(self.keys) > n:
            self.keys.pop(0)
        if len(self.keys) % 2 == 0:
            # an even count: the median of the newest odd number
            pass
        self._median = None
