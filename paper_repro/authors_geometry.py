"""An independent viewpoint reference for the authors' 100 frames, from the circles marked on the ground.

The authors' published run (their C4s, DCS from label 37) is another
classifier's output, not ground truth.  The ground in those frames is
marked: two circles of white discs (a figure 8), each with a disc at its
centre.  From them this module recovers the camera, then the walker's path
and heading on the ground, and so the viewpoint of every frame by pure
geometry, in DESIGN.md's convention (heading relative to the line of sight
from the camera to the walker) and in camera-aligned axes (relative to the
optical axis, the convention of the authors' trajectory code):

1. :func:`background` — per-pixel median of the frames (removes the walker,
   who would otherwise hide a disc);
2. :func:`detect_markers` — bright blobs of disc size;
3. :func:`find_rings` — RANSAC conics: the two largest sets of markers on a
   common ellipse, and the marker nearest each one's middle as its centre;
4. :func:`calibrate` — a pinhole camera one unit above flat ground (principal
   point at the image centre, no lens distortion) and two circles of equal
   radius: focal length, pitch, yaw, roll, the radius (in camera heights),
   both centres and every disc's angle, by least squares on the pixels;
5. :func:`walker_headings` — the segmentation box's bottom centre per frame
   back-projected to the ground; the walker goes round the ring whose
   centre they keep a constant distance from; the heading is that circle's
   tangent at the walker's angle (angle smoothed by a quadratic in time,
   which averages out the gait's sway).

The heading is then uncertain by what the assumptions leave open.  Frames
whose heading, over principal points ±40 px and two smoothings and give or
take ``HEADING_TOLERANCE_DEG``, falls on both sides of a view boundary are
flagged *ambiguous*; agreement is given over all frames and over the
others ("clear").

``python -m paper_repro.authors_geometry [--out DIR]`` prints the agreement
table and writes ``authors_geometry.json`` and a figure.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
import json
from pathlib import Path
import sys

import numpy as np

from hmmgait.errors import HmmgaitError

PRINCIPAL_OFFSETS_PX = (-40.0, 0.0, 40.0)
#: on top of the spread over variants, headings this close to a view boundary count as ambiguous
#: (what the variants do not cover: a walker a little off the circle's tangent, a tilted ground)
HEADING_TOLERANCE_DEG = 2.0
#: frames kept for the median background (every k-th frame, at least this many)
BACKGROUND_FRAMES = 20
#: runs compared besides every registered decoder with its defaults (our default bank; no start
#: label, as the issue asks): (row name, decoder, options)
EXTRA_RUNS = (("dcs reentry=auto", "dcs", {"reentry": "auto"}),)
#: the authors' frames were taken at 30 fps (decoders that read a frame rate get it)
AUTHORS_FPS = 30.0
#: seed of the decoders that draw random numbers (particle filters)
SEED = 0


# ---------------------------------------------------------------------------
# markers


def background(frames) -> np.ndarray:
    """Per-pixel median of ``frames`` (iterable of (H, W, 3) uint8): the ground without the walker."""
    stack = np.stack([np.asarray(f) for f in frames])
    if stack.ndim != 4 or stack.shape[-1] != 3:
        raise HmmgaitError(f"background: expected (H, W, 3) frames, got {stack.shape[1:]}")
    return np.median(stack, axis=0).astype(np.uint8)


def detect_markers(rgb: np.ndarray, level: float = 170.0, min_px: int = 5,
                   max_px: int = 400) -> np.ndarray:
    """(N, 2) image centroids (x, y) in pixels of bright blobs of ``min_px``–``max_px`` pixels."""
    from scipy import ndimage

    lum = np.asarray(rgb, float).mean(-1)
    mask = lum > level
    lab, n = ndimage.label(mask)
    if n == 0:
        return np.zeros((0, 2))
    idx = np.arange(1, n + 1)
    size = ndimage.sum(mask, lab, idx)
    cent = np.array(ndimage.center_of_mass(mask, lab, idx))
    keep = (size >= min_px) & (size <= max_px)
    return cent[keep][:, ::-1].copy()


def _conic(points: np.ndarray) -> np.ndarray:
    """Conic a x² + b xy + c y² + d x + e y + f = 0 through ≥ 5 points (unit norm, SVD)."""
    x, y = points[:, 0], points[:, 1]
    A = np.stack([x * x, x * y, y * y, x, y, np.ones_like(x)], 1)
    return np.linalg.svd(A)[2][-1]


def _sampson(conic: np.ndarray, points: np.ndarray) -> np.ndarray:
    """First-order geometric distance (pixels) of points from a conic."""
    a, b, c, d, e, f = conic
    x, y = points[:, 0], points[:, 1]
    val = a * x * x + b * x * y + c * y * y + d * x + e * y + f
    gx, gy = 2 * a * x + b * y + d, b * x + 2 * c * y + e
    return np.abs(val) / np.maximum(np.hypot(gx, gy), 1e-12)


def _is_ellipse(conic) -> bool:
    a, b, c = conic[:3]
    return b * b - 4 * a * c < 0


def find_rings(points: np.ndarray, n_rings: int = 2, tol_px: float = 3.0, trials: int = 4000,
               min_points: int = 6, seed: int = 0) -> list:
    """The ``n_rings`` largest groups of markers on a common ellipse.

    Returns a list of ``(ring_points (K, 2), centre_point (2,))``: each ring's
    markers and the remaining marker nearest the ellipse's middle (the disc
    at the circle's centre; a circle's centre does not project exactly to
    the ellipse's centre, but near it).  Raises when fewer rings are found.
    """
    pts = np.asarray(points, float)
    rng = np.random.default_rng(seed)
    free = np.ones(len(pts), bool)
    rings = []
    for _ in range(n_rings):
        idx = np.flatnonzero(free)
        if len(idx) < min_points:
            break
        best = None
        for _ in range(trials):
            pick = rng.choice(idx, 5, replace=False)
            c = _conic(pts[pick])
            if not _is_ellipse(c):
                continue
            inl = idx[_sampson(c, pts[idx]) < tol_px]
            if best is None or len(inl) > len(best):
                best = inl
        if best is None or len(best) < min_points:
            break
        # refit on the inliers, take the final consensus
        c = _conic(pts[best])
        best = idx[_sampson(c, pts[idx]) < tol_px]
        rings.append(best)
        free[best] = False
    if len(rings) < n_rings:
        raise HmmgaitError(f"found {len(rings)} ring(s) of ≥ {min_points} markers, expected "
                           f"{n_rings}: is the ground marked with circles in these frames?")
    out = []
    for r in rings:
        middle = pts[r].mean(0)
        rest = np.flatnonzero(free)
        if len(rest) == 0:
            raise HmmgaitError("no marker left for a ring's centre disc")
        k = rest[np.argmin(np.hypot(*(pts[rest] - middle).T))]
        free[k] = False
        out.append((pts[r], pts[k]))
    return out


# ---------------------------------------------------------------------------
# camera


@dataclass(frozen=True)
class Camera:
    """Pinhole camera one unit above flat ground (the unit is the camera's height).

    World: X to the right, Y forward, Z up; camera at (0, 0, 1).  ``pitch``
    (rad) tilts the optical axis down from horizontal; ``yaw`` turns it to
    the right, ``roll`` about itself.  Pixels: x right, y down.  Calibrated
    from the ground alone, yaw is a gauge (turning camera and ground together
    changes no pixel): only directions relative to the optical axis mean
    anything.
    """

    f: float
    pitch: float
    yaw: float
    roll: float
    cx: float
    cy: float

    def rotation(self) -> np.ndarray:
        """(3, 3) world → camera (rows: image right, image down, optical axis)."""
        cp, sp = np.cos(self.pitch), np.sin(self.pitch)
        tilt = np.array([[1.0, 0, 0], [0, -sp, -cp], [0, cp, -sp]])
        cy_, sy_ = np.cos(self.yaw), np.sin(self.yaw)
        turn = np.array([[cy_, -sy_, 0], [sy_, cy_, 0], [0, 0, 1.0]])
        cr, sr = np.cos(self.roll), np.sin(self.roll)
        spin = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1.0]])
        return spin @ tilt @ turn

    def project(self, X, Y):
        """Ground points (X, Y) → pixels (u, v)."""
        X, Y = np.asarray(X, float), np.asarray(Y, float)
        c = self.rotation() @ np.stack([X, Y, -np.ones_like(X)])
        return self.cx + self.f * c[0] / c[2], self.cy + self.f * c[1] / c[2]

    def ground(self, u, v):
        """Pixels (u, v) → ground points (X, Y); NaN for rays that miss the ground."""
        u, v = np.asarray(u, float), np.asarray(v, float)
        d = self.rotation().T @ np.stack([(u - self.cx) / self.f, (v - self.cy) / self.f,
                                          np.ones_like(u)])
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(d[2] < 0, -1.0 / d[2], np.nan)
        return d[0] * lam, d[1] * lam

    def optical_axis_heading(self) -> float:
        """Ground direction of the optical axis (rad, counter-clockwise from +X)."""
        X, Y = self.ground(np.array([self.cx]), np.array([self.cy]))
        return float(np.arctan2(Y[0], X[0]))


@dataclass(frozen=True)
class Calibration:
    camera: Camera
    radius: float           # the circles' radius, in camera heights
    centres: np.ndarray     # (n_rings, 2) ground centres
    rms_px: float
    max_px: float


def calibrate(rings, image_size, f_guesses=(900.0, 1500.0, 2200.0, 3000.0),
              pitch_guesses_deg=(15.0, 30.0, 45.0), principal=None,
              start: "Calibration | None" = None) -> Calibration:
    """Camera and circles from ``rings`` (:func:`find_rings`), all circles of one radius.

    ``image_size`` (W, H) px; ``principal`` (cx, cy) defaults to its centre.
    Unknowns: f, pitch, yaw, roll, radius, each centre, each disc's angle.
    Least squares from every (f, pitch) guess, or from ``start`` alone (a
    calibration of the same rings, e.g. with another principal point).
    """
    from scipy.optimize import least_squares

    W, H = image_size
    cx, cy = principal if principal is not None else (W / 2.0, H / 2.0)
    sizes = [len(r) for r, _ in rings]
    n = len(rings)

    def unpack(q):
        cam = Camera(q[0], q[1], q[2], q[3], cx, cy)
        return cam, q[4], q[5:5 + 2 * n].reshape(n, 2), np.split(q[5 + 2 * n:], np.cumsum(sizes)[:-1])

    def residual(q):
        cam, r, centres, angles = unpack(q)
        out = []
        for (ring, centre), (Xc, Yc), a in zip(rings, centres, angles):
            u, v = cam.project(Xc + r * np.cos(a), Yc + r * np.sin(a))
            out += [u - ring[:, 0], v - ring[:, 1]]
            u, v = cam.project(np.array([Xc]), np.array([Yc]))
            out += [u - centre[0], v - centre[1]]
        return np.concatenate(out)

    def guesses():
        if start is not None:
            c = start.camera
            q0 = [c.f, c.pitch, c.yaw, c.roll, start.radius] + list(np.ravel(start.centres))
            for (ring, _), (Xc, Yc) in zip(rings, start.centres):
                X, Y = c.ground(ring[:, 0], ring[:, 1])
                q0 += list(np.arctan2(Y - Yc, X - Xc))
            yield q0
            return
        for f0 in f_guesses:
            for p0 in pitch_guesses_deg:
                cam0 = Camera(f0, np.radians(p0), 0.0, 0.0, cx, cy)
                q0 = [f0, np.radians(p0), 0.0, 0.0, 0.2]
                angles0 = []
                for ring, centre in rings:
                    X, Y = cam0.ground(centre[:1], centre[1:])
                    q0 += [float(np.nan_to_num(X[0])), float(np.nan_to_num(Y[0], nan=3.0))]
                    # image angle about the centre disc, y flipped: ground angles run
                    # counter-clockwise
                    angles0 += list(np.arctan2(-(ring[:, 1] - centre[1]), ring[:, 0] - centre[0]))
                yield q0 + angles0

    best = None
    for q0 in guesses():
        try:
            s = least_squares(residual, np.asarray(q0, float))
        except ValueError:              # a start whose rays miss the ground
            continue
        if np.all(np.isfinite(s.fun)) and (best is None or s.cost < best.cost):
            best = s
    if best is None:
        raise HmmgaitError("camera calibration from the ground markers failed from every start")
    cam, r, centres, _ = unpack(best.x)
    return Calibration(_canonical(cam), abs(r), centres,
                       float(np.sqrt(np.mean(best.fun ** 2))), float(np.max(np.abs(best.fun))))


def _canonical(cam: Camera) -> Camera:
    """The same rotation written with pitch in (0, 90°) and |yaw|, |roll| < 90° when it can be.

    R(π − pitch, yaw + π, roll + π) = R(pitch, yaw, roll), so a least-squares
    solution may come out in either form.
    """
    def wrap(a):
        return float((a + np.pi) % (2 * np.pi) - np.pi)
    R = cam.rotation()
    for p, y, r in ((cam.pitch, cam.yaw, cam.roll),
                    (np.pi - cam.pitch, cam.yaw + np.pi, cam.roll + np.pi)):
        c = Camera(cam.f, wrap(p), wrap(y), wrap(r), cam.cx, cam.cy)
        if np.allclose(c.rotation(), R, atol=1e-9) and 0 < c.pitch < np.pi / 2 \
                and abs(c.yaw) < np.pi / 2 and abs(c.roll) < np.pi / 2:
            return c
    return cam


# ---------------------------------------------------------------------------
# the walker


def view_of(psi_deg) -> np.ndarray:
    """DESIGN.md's viewpoint bin (1…8) of headings ψ (deg)."""
    from hmmgait.graph.heading import heading_to_view
    return np.asarray(heading_to_view(np.asarray(psi_deg, float)), int)


def walker_headings(cal: Calibration, foot_uv: np.ndarray, window: int | None = None) -> dict:
    """Per-frame heading of a walker going round one of the calibrated circles.

    ``foot_uv``: (T, 2) pixels of the walker's foot point (NaN where missing).
    The walker is taken to go round the ring they keep nearest to its
    radius; ``radius_sd`` says how steadily.
    ``window``: None = one quadratic in time for the angle over the whole
    clip, else a local quadratic over ±window frames.  Returns ``psi_los``,
    ``psi_cam`` (deg, DESIGN.md's line-of-sight axes and camera-aligned
    axes), ``ring`` (index), ``radius`` / ``radius_sd`` (camera heights).
    """
    from hmmgait.synth.groundtruth import relative_heading_deg

    cam = cal.camera
    T = len(foot_uv)
    X, Y = cam.ground(foot_uv[:, 0], foot_uv[:, 1])
    ok = np.isfinite(X) & np.isfinite(Y)
    if ok.sum() < 10:
        raise HmmgaitError(f"only {int(ok.sum())} frames with a foot point on the ground")
    t = np.arange(T, dtype=float)
    # the ring the walker goes round: the one whose radius their distance from its centre is
    # nearest to (they walk along the discs); that distance should then stay steady
    rad = [np.hypot(X[ok] - c[0], Y[ok] - c[1]) for c in cal.centres]
    k = int(np.argmin([abs(r.mean() / cal.radius - 1.0) for r in rad]))
    Xc, Yc = cal.centres[k]
    ang = np.unwrap(np.arctan2(Y[ok] - Yc, X[ok] - Xc))
    if window is None:
        a = np.polyval(np.polyfit(t[ok], ang, 2), t)
    else:
        a = np.empty(T)
        for i in range(T):
            m = np.abs(t[ok] - i) <= window
            a[i] = np.polyval(np.polyfit(t[ok][m], ang[m], 2), i)
    sense = np.sign(a[-1] - a[0]) or 1.0
    head = a + sense * np.pi / 2                       # tangent, direction of travel
    R = rad[k].mean()
    walker = np.stack([Xc + R * np.cos(a), Yc + R * np.sin(a)], 1)
    # DESIGN.md's ψ, from the line of sight camera → walker; camera axes: from the optical axis
    opt = cam.optical_axis_heading()
    psi_los = relative_heading_deg(head, walker, np.zeros(2))
    psi_cam = relative_heading_deg(head, np.tile([np.cos(opt), np.sin(opt)], (T, 1)), np.zeros(2))
    return {"psi_los": psi_los, "psi_cam": psi_cam, "ring": k, "radius": float(R),
            "radius_sd": float(rad[k].std()), "ground_xy": np.stack([X, Y], 1)}


def reference_views(frames, foot_uv, image_size) -> dict:
    """Everything above on one clip: markers, rings, calibration, headings, ambiguity.

    ``frames``: list of (H, W, 3) uint8; ``foot_uv``: (T, 2) pixels.
    Returns a dict of numpy arrays and numbers (see :func:`summary`).
    """
    # the walker covers a pixel in a few frames only: a median over every k-th frame is as
    # clean as over all of them, at a fraction of the memory and time
    step = max(1, len(frames) // BACKGROUND_FRAMES)
    markers = detect_markers(background(frames[::step]))
    rings = find_rings(markers)
    W, H = image_size
    cal = calibrate(rings, image_size)
    main = walker_headings(cal, foot_uv)
    variants = []
    for dx in PRINCIPAL_OFFSETS_PX:
        for dy in PRINCIPAL_OFFSETS_PX:
            c = cal if (dx, dy) == (0.0, 0.0) else calibrate(
                rings, image_size, principal=(W / 2 + dx, H / 2 + dy), start=cal)
            for window in (None, 25):
                w = walker_headings(c, foot_uv, window)
                variants.append((w["psi_los"], w["psi_cam"]))
    los = np.array([v[0] for v in variants])
    camv = np.array([v[1] for v in variants])

    def ambiguous(psis):
        psis = np.concatenate([psis, psis - HEADING_TOLERANCE_DEG, psis + HEADING_TOLERANCE_DEG])
        bins = view_of(psis)
        return np.any(bins != bins[:1], axis=0)

    return {"markers": markers, "rings": rings, "calibration": cal, "walker": main,
            "psi_los_range": (los.min(0), los.max(0)), "psi_cam_range": (camv.min(0), camv.max(0)),
            "view_los": view_of(main["psi_los"]), "view_cam": view_of(main["psi_cam"]),
            "ambiguous_los": ambiguous(los), "ambiguous_cam": ambiguous(camv)}


def agreement(views: np.ndarray, ref: dict) -> dict:
    """Fraction of frames where ``views`` equals each geometric reference (all / unambiguous frames)."""
    views = np.asarray(views)
    out = {}
    for axes in ("los", "cam"):
        same = views == ref[f"view_{axes}"]
        clear = ~ref[f"ambiguous_{axes}"]
        out[f"view_same_geometry_{axes}"] = float(np.mean(same))
        out[f"view_same_geometry_{axes}_unambiguous"] = float(np.mean(same[clear])) if clear.any() \
            else None
    return out


def first_frame_of(views, v) -> int | None:
    hit = np.flatnonzero(np.asarray(views) == v)
    return int(hit[0]) if len(hit) else None


# ---------------------------------------------------------------------------
# on the authors' data


def pose_agreement(poses, published_poses, n_poses: int) -> dict:
    """Pose figures of one run against the published one: the share of frames
    within one pose (cyclic), the number of pose changes and how many of them
    go backwards (to the previous pose of the cycle, or further back)."""
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

    poses = np.asarray(poses)
    step = (np.diff(poses) % n_poses)            # 0 stay, 1 advance, n-1 back one, ...
    changed = step != 0
    return {"pose_near_published": float(np.mean(SS.pose_distance(poses, published_poses) <= 1)),
            "pose_changes": int(np.count_nonzero(changed)),
            "pose_changes_backwards": int(np.count_nonzero(changed & (step > n_poses // 2)))}


def authors_geometry(log=print, models=None) -> dict:
    """The reference on the authors' frames and every compared run; ``{"present": False, ...}``
    when the data is absent.  ``models``: a model folder instead of the default bank."""
    from paper_repro.authors import authors_inputs

    data = authors_inputs(models)
    if not data["present"]:
        return data
    from hmmgait.decode.registry import available, decode
    from hmmgait.errors import HmmgaitError
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
    from hmmgait.vision.frames import open_frames

    fs, ours = data["features"], data["ours"]
    frames = [img for _, img, _ in open_frames(data["dir"] / "frames")]
    H, W = np.asarray(frames[0]).shape[:2]
    foot = np.array([(b[0] + b[2] / 2.0, b[1] + b[3]) if b is not None else (np.nan, np.nan)
                     for b in fs.bboxes], float)
    geo = reference_views(frames, foot, (W, H))
    bank = "our default bank" if models is None else f"bank {Path(models).name}"
    runs = {"published (authors' C4s, dcs from label 37)": data["published"]}
    skipped = {}
    for row, name, opts in [(n, n, {}) for n in available()] + list(EXTRA_RUNS):
        try:
            runs[f"{row} ({bank})"] = decode(name, ours, fps=AUTHORS_FPS, seed=SEED, **opts)
        except HmmgaitError as exc:                # a decoder that refuses these frames
            skipped[row] = str(exc)
            log(f"[authors-geometry] {row}: not run ({exc})")
    published = data["published"]
    rows = []
    for name, r in runs.items():
        v = SS.view(r.states)
        row = {"run": name, "views": "".join(map(str, v)),
               "first_V6": first_frame_of(v, 6),
               "view_same_published": float(np.mean(v == SS.view(published.states)))}
        row.update(pose_agreement(SS.pose(r.states), SS.pose(published.states), SS.n_poses))
        row.update(agreement(v, geo))
        rows.append(row)
    return {"present": True, **summary(geo), "rows": rows, "not_run": skipped,
            "bank": bank if models is None else str(models)}


def summary(geo: dict) -> dict:
    """JSON-ready numbers of :func:`reference_views`."""
    cal = geo["calibration"]
    c = cal.camera
    w = geo["walker"]
    r_m = 5.0                                       # the paper's circles
    scale = r_m / cal.radius
    return {
        "markers": int(len(geo["markers"])),
        "ring_markers": [int(len(r)) for r, _ in geo["rings"]],
        "camera": {"f_px": c.f, "pitch_deg": float(np.degrees(c.pitch)),
                   "yaw_deg": float(np.degrees(c.yaw)), "roll_deg": float(np.degrees(c.roll)),
                   "principal_px": [c.cx, c.cy], "fit_rms_px": cal.rms_px,
                   "fit_max_px": cal.max_px},
        "circle_radius_camera_heights": cal.radius,
        "if_radius_5m": {"camera_height_m": scale,
                         "ring_centre_ground_distance_m": [float(np.hypot(*xy) * scale)
                                                           for xy in cal.centres],
                         "walker_circle_radius_m": w["radius"] * scale},
        "walker_ring": w["ring"], "walker_radius_sd_camera_heights": w["radius_sd"],
        "psi_los_deg": np.round(w["psi_los"], 2).tolist(),
        "psi_cam_deg": np.round(w["psi_cam"], 2).tolist(),
        "view_los": "".join(map(str, geo["view_los"])),
        "view_cam": "".join(map(str, geo["view_cam"])),
        "ambiguous_los": "".join("?" if a else "." for a in geo["ambiguous_los"]),
        "ambiguous_cam": "".join("?" if a else "." for a in geo["ambiguous_cam"]),
        "first_V6_los": first_frame_of(geo["view_los"], 6),
        "first_V6_cam": first_frame_of(geo["view_cam"], 6),
    }


def markdown(doc: dict) -> str:
    if not doc.get("present"):
        return f"*{doc['reason']}*"
    lines = ["| run | first V6 | = published | pose within one of published | pose changes "
             "(backwards) | = geometry, line of sight (all / clear) | "
             "= geometry, camera axes (all / clear) |", "|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        lines.append(f"| {r['run']} | {r['first_V6']} | {r['view_same_published']:.2f} | "
                     f"{r['pose_near_published']:.2f} | {r['pose_changes']} "
                     f"({r['pose_changes_backwards']}) | "
                     f"{r['view_same_geometry_los']:.2f} / "
                     f"{r['view_same_geometry_los_unambiguous']:.2f} | "
                     f"{r['view_same_geometry_cam']:.2f} / "
                     f"{r['view_same_geometry_cam_unambiguous']:.2f} |")
    c = doc["camera"]
    lines += ["", f"Geometry: V6 from frame {doc['first_V6_los']} (line of sight, DESIGN.md) / "
              f"{doc['first_V6_cam']} (camera axes); camera f = {c['f_px']:.0f} px, pitch "
              f"{c['pitch_deg']:.1f}°, fit {c['fit_rms_px']:.2f} px rms; with r = 5 m the camera "
              f"is {doc['if_radius_5m']['camera_height_m']:.1f} m up."]
    return "\n".join(lines)


def plot(doc: dict, path) -> None:
    """Heading over time with the V5/V6 boundary, and each run's views as a strip."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    psi_l, psi_c = np.array(doc["psi_los_deg"]), np.array(doc["psi_cam_deg"])
    T = len(psi_l)
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 6), sharex=True,
                                 gridspec_kw={"height_ratios": [2, 1.4]})
    ax.plot(psi_l, label="heading, line of sight (DESIGN.md)")
    ax.plot(psi_c, "--", label="heading, camera-aligned axes")
    ax.axhline(22.5, color="k", lw=0.8)
    ax.text(1, 23.5, "V5 | V6 boundary (22.5°)", fontsize=8)
    amb = np.array([a == "?" for a in doc["ambiguous_los"]])
    ax.fill_between(np.arange(T), psi_l.min(), psi_l.max(), where=amb, color="0.85",
                    label="ambiguous (line of sight)")
    ax.set_ylabel("heading (deg)")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Authors' 100 frames: walker's heading from the marked circles")
    names = ["geometry (line of sight)", "geometry (camera axes)"] + [r["run"] for r in doc["rows"]]
    strips = [doc["view_los"], doc["view_cam"]] + [r["views"] for r in doc["rows"]]
    img = np.array([[int(ch) for ch in s] for s in strips])
    bx.imshow(img == 6, aspect="auto", cmap="Greys", interpolation="nearest", vmin=0, vmax=1.4)
    bx.set_yticks(range(len(names)))
    bx.set_yticklabels(names, fontsize=7)
    bx.set_xlabel("frame (0-based); dark = V6, light = V5")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    p.add_argument("--out", default="paper_repro/results", help="output folder")
    p.add_argument("--figure", default="docs/figures/authors-geometry.png")
    p.add_argument("--models", default=None,
                   help="model folder to compare instead of the default bank")
    a = p.parse_args(argv)
    doc = authors_geometry(models=a.models)
    from hmmgait.util.atomic import write_text
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "authors_geometry.json", json.dumps(doc, indent=1))
    if doc.get("present"):
        Path(a.figure).parent.mkdir(parents=True, exist_ok=True)
        plot(doc, a.figure)
    print(markdown(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
