"""Scenes with many people and ground truth for every one: ``crowd`` and ``drift``.

``crowd``: 6–12 people on textured ground (light tiles, grass or asphalt, by
seed) seen from a fixed camera 10 m up, 14 m south of the scene's centre
(elevation ≈ 35°, people 65–100 px tall at 960×540); light, dark and
coloured clothing; every body casts a shadow (a sun by seed); most people
walk straight across in every direction, crossing and occluding one
another, and some walk in, stand for seconds and walk on (or stay).
``drift``: the same on grass/asphalt from a hovering camera that drifts
(smooth, about half a metre) and shakes (high-frequency pan/tilt jitter).

Bodies are the walker of :mod:`hmmgait.synth.walker` (its public
``draw_walker`` / ``walk_track``) dressed by :mod:`hmmgait.synth.body`,
projected through :class:`~hmmgait.synth.camera.CameraTrack`; people are
painted far to near, so nearer people occlude farther ones.

Ground truth per person per frame (:class:`PersonTruth`): the track id
(1, 2, …), the box of the *whole* person (occluded parts included, clipped
to the frame), the visible fraction (pixels not hidden by nearer people or
the frame edge), the box height, the foot point, the labels of
:func:`hmmgait.synth.groundtruth.labels_table` (pose, view, state, ψ) and
the activity (walking / standing).  Frames are rendered lazily
(:meth:`CrowdScene.source`: a frame source), so a scene's memory does not
grow with its length; a person's clean mask (alone, unoccluded) is
rendered on demand (:meth:`CrowdScene.person_mask`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import zlib

import cv2
import numpy as np

from hmmgait.synth import camera as cam
from hmmgait.synth import paths
from hmmgait.synth.body import BodyShape, part_colour_groups, part_points, part_spheres
from hmmgait.synth.groundtruth import labels_table
from hmmgait.synth.walker import Motion, Subject, draw_walker, walk_track

FPS = 30.0
CROWD_SIZE = (960, 540)
GROUNDS = ("tiles", "grass", "asphalt")
_SHIFT = 4
_SCALE = float(1 << _SHIFT)

# clothing palettes, RGB: light, dark and coloured tops; trousers
_TOPS = {"light": [(236, 236, 232), (226, 214, 188), (182, 206, 232), (242, 226, 130),
                   (214, 190, 200)],
         "dark": [(34, 34, 40), (30, 40, 72), (62, 46, 36), (48, 56, 48)],
         "colour": [(176, 40, 42), (56, 122, 64), (40, 90, 170), (210, 120, 40)]}
_TROUSERS = [(40, 46, 62), (60, 82, 122), (30, 30, 32), (202, 194, 176), (120, 106, 86),
             (210, 210, 206)]


def _rng(*keys) -> np.random.Generator:
    return np.random.default_rng([k if isinstance(k, int) else zlib.crc32(str(k).encode())
                                  for k in keys])


@dataclass(frozen=True)
class Person:
    """One person of a scene: body, clothes, motion and ground truth labels."""

    track_id: int
    subject: Subject
    shape: BodyShape
    motion: Motion
    colours: np.ndarray          # (n_parts, 3) RGB
    standing: np.ndarray         # (T,) bool — not moving this frame
    labels: dict                 # labels_table columns (T,)
    clothing: str                # "light", "dark" or "colour"


@dataclass(frozen=True)
class PersonTruth:
    """Ground truth of every person, every frame (arrays over (T, n_people)).

    Attributes
    ----------
    boxes : (T, P, 4) float — (x, y, w, h) of the whole person clipped to the
        frame; NaN where the person is wholly outside it.
    visible : (T, P) float — fraction of the person's pixels that are seen
        (not behind a nearer person, inside the frame).
    height_px : (T, P) float — unclipped box height (pixels).
    foot_xy : (T, P, 2) float — projected ground point under the pelvis.
    pose, view, state : (T, P) int — DESIGN.md labels (1-based pose/view).
    heading_deg : (T, P) float — ψ.
    activity : (T, P) str — "walking" or "standing".
    track_ids : (P,) int
    """

    boxes: np.ndarray
    visible: np.ndarray
    height_px: np.ndarray
    foot_xy: np.ndarray
    pose: np.ndarray
    view: np.ndarray
    state: np.ndarray
    heading_deg: np.ndarray
    activity: np.ndarray
    track_ids: np.ndarray

    def frame(self, t: int):
        """[(track_id, box, visible, height_px)] of the people in frame ``t``."""
        out = []
        for p, tid in enumerate(self.track_ids):
            if np.isfinite(self.boxes[t, p, 0]):
                out.append((int(tid), tuple(self.boxes[t, p]), float(self.visible[t, p]),
                            float(self.height_px[t, p])))
        return out


# ---------------------------------------------------------------- textures
def ground_texture(kind: str, rng: np.random.Generator, size_px, res: float) -> np.ndarray:
    """(rows, cols, 3) uint8 RGB ground texture, ``res`` metres per pixel.

    ``tiles``: light 0.6 m tiles (each its own shade) with darker grout;
    ``grass``: :func:`hmmgait.synth.render.grass_texture` tiled;
    ``asphalt``: mid grey with fine grain and lighter aggregate.
    """
    rows, cols = (int(v) for v in size_px)
    if kind == "tiles":
        tile = max(int(round(0.6 / res)), 4)
        ny, nx = rows // tile + 2, cols // tile + 2
        shade = 196 + rng.normal(0, 5, (ny, nx))
        img = np.repeat(np.repeat(shade, tile, 0), tile, 1)[:rows, :cols]
        img = img[..., None] + np.array([2.0, 0.0, -6.0])             # warm light stone
        grout = max(int(round(0.012 / res)), 1)
        yy, xx = np.mgrid[:rows, :cols]
        line = ((yy % tile) < grout) | ((xx % tile) < grout)
        img[line] = (150.0, 146.0, 138.0)
        img += rng.normal(0, 2.5, (rows, cols, 1))
    elif kind == "grass":
        from hmmgait.synth.render import grass_texture
        g = grass_texture(rng, 512)[..., ::-1].astype(float)            # BGR → RGB
        img = np.tile(g, (rows // 512 + 1, cols // 512 + 1, 1))[:rows, :cols]
    elif kind == "asphalt":
        grain = cv2.GaussianBlur(rng.normal(0, 1, (rows, cols)).astype(np.float32), (0, 0), 0.8)
        img = 104 + 9 * grain[..., None] + np.array([0.0, 1.0, 3.0])
        speck = rng.random((rows, cols)) < 0.01
        img[speck] += 40
    else:
        raise ValueError(f"ground must be one of {', '.join(GROUNDS)}, got {kind!r}")
    return np.clip(img, 0, 255).astype(np.uint8)


# ---------------------------------------------------------------- people
def _colours(rng: np.random.Generator, kind: str) -> np.ndarray:
    tops = _TOPS[kind]
    top = np.asarray(tops[int(rng.integers(len(tops)))], float)
    trousers = np.asarray(_TROUSERS[int(rng.integers(len(_TROUSERS)))], float)
    shoes = np.full(3, float(rng.uniform(20, 60))) if rng.random() < 0.7 else np.full(3, 220.0)
    hair = np.array([40.0, 30.0, 22.0]) * rng.uniform(0.6, 2.2)
    skin = np.array([224.0, 180.0, 150.0]) * rng.uniform(0.45, 1.0)
    groups = {"shirt": top, "trousers": trousers, "shoes": shoes, "hair": hair, "skin": skin}
    return np.clip([groups[g] + rng.uniform(-5, 5, 3) for g in part_colour_groups()], 0, 255)


def _timing(n: int, fps: float, subj: Subject, moving: np.ndarray, phase0: float, s0: float):
    """Phase (cycles) and pelvis arc length (m) for a walk that pauses where not ``moving``."""
    dt = np.where(moving, 1.0 / fps, 0.0)
    tm = np.concatenate([[0.0], np.cumsum(dt[:-1])])
    return phase0 + subj.cycle_rate * tm, s0 + subj.speed * tm


def _people(rng: np.random.Generator, n_people: int, n: int, fps: float, area,
            n_stop: int | None = None) -> list[Person]:
    """Walkers crossing ``area`` = (x0, x1, y0, y1) (m) and some who stop there
    (``n_stop``, default a quarter of them and at least one)."""
    x0, x1, y0, y1 = area
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    half = np.array([(x1 - x0) / 2, (y1 - y0) / 2])
    n_stop = max(1, n_people // 4) if n_stop is None else int(n_stop)
    kinds = ["light", "dark", "colour"]
    people = []
    for i in range(n_people):
        subj = draw_walker(rng, speed_range=(0.9, 1.7))
        shape = BodyShape.for_subject(subj.height, subj.thickness, subj.looseness,
                                      subj.foot_length)
        heading = rng.uniform(0, 2 * np.pi)
        d = np.array([np.cos(heading), np.sin(heading)])
        moving = np.ones(n, bool)
        if i < n_stop:
            # walks in, stands a while in the inner area (a fifth to a third of the
            # clip, at most 5 s: a background model learns the ground from frames
            # where most pixels are not covered), then walks on
            t_stop = int(rng.uniform(0.15, 0.35) * n)
            t_go = t_stop + int(min(rng.uniform(0.2, 0.33) * n, 5.0 * fps))
            moving[t_stop:min(t_go, n)] = False
            stop_at = centre + half * rng.uniform(-0.55, 0.55, 2)
            walked_before = subj.speed * t_stop / fps
            start_xy = stop_at - walked_before * d
        else:
            # passes through a point of the area at a random time (before, during or
            # after the clip: people enter and leave at any time, not all at once)
            via = centre + half * rng.uniform(-0.85, 0.85, 2)
            t_via = rng.uniform(-0.2, 1.2) * n / fps
            start_xy = via - subj.speed * t_via * d
        length = subj.speed * n / fps + 6.0
        p = paths.straight(length, start=tuple(start_xy - 3.0 * d), heading_deg=np.rad2deg(heading))
        phase, s = _timing(n, fps, subj, moving, rng.uniform(0, 1), 3.0)
        motion = walk_track(p, subj, phase, s, fps)
        kind = kinds[i % 3]
        people.append(Person(i + 1, subj, shape, motion, _colours(rng, kind), ~moving, {}, kind))
    return people


# ---------------------------------------------------------------- the scene
@dataclass
class CrowdScene:
    """A rendered-on-demand scene of several people with per-person ground truth.

    Attributes
    ----------
    name : str — "crowd" or "drift".
    camera : CameraTrack
    people : list of Person
    fps : float
    ground : str — "tiles", "grass" or "asphalt".
    sun : (3,) float — the light's direction of travel (unit, z < 0).
    shadow_gain : float — ground brightness inside a shadow.
    noise_sigma : float — sensor noise (grey levels).
    blur_sigma : float — Gaussian blur of the finished frame (pixels; 0 = none):
        motion / focus blur of a cheap camera.
    jpeg_quality : int or None — the frame goes through JPEG at this quality
        (1–100; None = none): the compression of a streamed or recorded video.
    info : dict
    """

    name: str
    camera: cam.CameraTrack
    people: list
    fps: float
    ground: str
    sun: np.ndarray
    shadow_gain: float
    noise_sigma: float
    texture: np.ndarray
    texture_origin: np.ndarray
    texture_res: float
    seed: int
    info: dict = field(default_factory=dict)
    blur_sigma: float = 0.0
    jpeg_quality: int | None = None
    _truth: PersonTruth | None = None
    _bg: np.ndarray | None = None
    _noise: tuple | None = None

    def __len__(self) -> int:
        return len(self.camera)

    @property
    def image_size(self):
        return tuple(int(v) for v in self.camera.image_size)

    # geometry
    def _hulls(self, person: Person, t: int, points=None):
        """Projected part hulls (list of (k, 2) float) and part depths of ``person``."""
        j = person.motion.joints[t][None]
        centres, radii = part_spheres(j, person.motion.heading[t:t + 1], person.shape)
        pts = part_points(centres[0], radii) if points is None else points
        uv, z = self.camera.project(pts, t)
        hulls = [cv2.convexHull(p.astype(np.float32))[:, 0, :] for p in uv]
        return hulls, z.mean(-1), pts

    def _shadow_hulls(self, pts, t: int):
        d = self.sun
        ground = pts - (pts[..., 2:3] / d[2]) * d        # along the light onto z = 0
        ground[..., 2] = 0.0
        uv, _ = self.camera.project(ground, t)
        return [cv2.convexHull(p.astype(np.float32))[:, 0, :] for p in uv]

    def _layout(self, t: int):
        """Per person (far first): (index, hulls, depth, points) for frame ``t``."""
        items = []
        for k, p in enumerate(self.people):
            hulls, depth, pts = self._hulls(p, t)
            items.append((float(np.mean(depth)), k, hulls, depth, pts))
        items.sort(key=lambda it: -it[0])
        return items

    @staticmethod
    def _fill(canvas, hull, value, aa=False, offset=(0, 0)):
        poly = np.round((hull - np.asarray(offset, np.float32)) * _SCALE).astype(np.int32)
        cv2.fillConvexPoly(canvas, poly, value, lineType=cv2.LINE_AA if aa else cv2.LINE_8,
                           shift=_SHIFT)

    def background(self, t: int) -> np.ndarray:
        """(H, W, 3) uint8 RGB ground of frame ``t`` (no people, no shadows)."""
        if self.camera.fixed and self._bg is not None:
            return self._bg.copy()
        w, h = self.image_size
        A = np.array([[self.texture_res, 0, self.texture_origin[0]],
                      [0, self.texture_res, self.texture_origin[1]], [0, 0, 1.0]])
        M = self.camera.ground_homography(t) @ A
        img = cv2.warpPerspective(self.texture, M, (w, h), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_REFLECT)
        if self.camera.fixed:
            self._bg = img.copy()
        return img

    def frame(self, t: int) -> np.ndarray:
        """(H, W, 3) uint8 RGB frame ``t``: ground, shadows, people far to near, noise."""
        w, h = self.image_size
        img = self.background(t)
        layout = self._layout(t)
        shadow = np.zeros((h, w), np.uint8)
        for _, _, _, _, pts in layout:
            for hull in self._shadow_hulls(pts[:, ::3], t):
                self._fill(shadow, hull, 255, aa=True)
        if shadow.any():
            # gain 1 outside, shadow_gain inside (anti-aliased edge), on uint8
            gain = 255 - cv2.multiply(shadow, np.full_like(shadow, 1), scale=1.0 - self.shadow_gain)
            img = cv2.multiply(img, cv2.merge([gain] * 3), scale=1.0 / 255.0)
        for _, k, hulls, depth, _ in layout:
            colours = self.people[k].colours
            for i in np.argsort(-depth):
                self._fill(img, hulls[i], tuple(float(c) for c in colours[i]), aa=True)
        if self.noise_sigma > 0:
            if self._noise is None:
                # one tall noise field; each frame takes another window of rows
                rng = np.random.default_rng([self.seed, 17])
                nz = rng.normal(0, self.noise_sigma, (2 * h, w, 1))
                self._noise = tuple(np.repeat(np.clip(v, 0, 255).astype(np.uint8), 3, 2)
                                    for v in (nz, -nz))
            k = (t * 7919) % h
            cv2.add(img, self._noise[0][k:k + h], dst=img)
            cv2.subtract(img, self._noise[1][k:k + h], dst=img)
        return self._degrade(img)

    def _degrade(self, img: np.ndarray) -> np.ndarray:
        """Blur, then JPEG round trip (what a camera and its encoder do, in that order)."""
        if self.blur_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), float(self.blur_sigma))
        if self.jpeg_quality is not None:
            ok, buf = cv2.imencode(".jpg", img[..., ::-1],
                                   [cv2.IMWRITE_JPEG_QUALITY, int(self.jpeg_quality)])
            if not ok:                                   # pragma: no cover
                raise RuntimeError("JPEG encoding of a rendered frame failed")
            img = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1].copy()
        return img

    def person_mask(self, k: int, t: int) -> np.ndarray:
        """(H, W) bool: person ``k`` (0-based) alone in frame ``t``, unoccluded — the clean mask."""
        w, h = self.image_size
        canvas = np.zeros((h, w), np.uint8)
        hulls, _, _ = self._hulls(self.people[k], t)
        for hull in hulls:
            self._fill(canvas, hull, 1)
        return canvas.view(bool)

    def label_image(self, t: int) -> np.ndarray:
        """(H, W) int16: who is seen at each pixel of frame ``t`` (0 nobody, k + 1 person
        ``k``, 0-based), people painted far to near as :meth:`frame` paints them."""
        w, h = self.image_size
        lab = np.zeros((h, w), np.int16)
        for _, k, hulls, _, _ in self._layout(t):
            for hull in hulls:
                self._fill(lab, hull, k + 1)
        return lab

    def source(self):
        """A frame source that renders frames as they are read: iterates as the
        sources of ``hmmgait.vision.frames`` do (``(number, rgb, None)``, and
        ``iter_timed()`` with 30 fps times).  Duck-typed, so synth/ does not
        import vision/ (the layers of tests/test_import_graph.py)."""
        return _SceneSource(self)

    # ground truth
    def truth(self) -> PersonTruth:
        """Per-person, per-frame ground truth (computed once, from the masks)."""
        if self._truth is not None:
            return self._truth
        T, P = len(self), len(self.people)
        w, h = self.image_size
        boxes = np.full((T, P, 4), np.nan)
        visible = np.zeros((T, P))
        height = np.full((T, P), np.nan)
        foot = np.full((T, P, 2), np.nan)
        for t in range(T):
            layout = self._layout(t)
            # near to far: each person's pixels minus everyone nearer
            occupied = np.zeros((h, w), bool)
            for _, k, hulls, _, _ in reversed(layout):
                allpts = np.concatenate(hulls)
                x0, y0 = np.floor(allpts.min(0)).astype(int) - 1
                x1, y1 = np.ceil(allpts.max(0)).astype(int) + 2
                bw, bh = x1 - x0, y1 - y0
                canvas = np.zeros((bh, bw), np.uint8)
                for hull in hulls:
                    self._fill(canvas, hull, 1, offset=(x0, y0))
                m = canvas.view(bool)
                total = int(m.sum())
                if total == 0:
                    continue
                rows, cols = np.flatnonzero(m.any(1)), np.flatnonzero(m.any(0))
                fx0, fx1, fy0, fy1 = x0 + cols[0], x0 + cols[-1] + 1, y0 + rows[0], y0 + rows[-1] + 1
                height[t, k] = fy1 - fy0
                cx0, cx1, cy0, cy1 = max(fx0, 0), min(fx1, w), max(fy0, 0), min(fy1, h)
                if cx1 <= cx0 or cy1 <= cy0:
                    continue
                boxes[t, k] = (cx0, cy0, cx1 - cx0, cy1 - cy0)
                # the part of m inside the frame
                sx0, sy0 = max(0, -x0), max(0, -y0)
                sx1, sy1 = min(bw, w - x0), min(bh, h - y0)
                inside = m[sy0:sy1, sx0:sx1]
                region = occupied[y0 + sy0:y0 + sy1, x0 + sx0:x0 + sx1]
                visible[t, k] = float(np.count_nonzero(inside & ~region)) / total
                region |= inside
                uv, _ = self.camera.project(np.r_[self.people[k].motion.position[t], 0.0], t)
                foot[t, k] = uv
        pose = np.stack([p.labels["pose"] for p in self.people], 1)
        view = np.stack([p.labels["view"] for p in self.people], 1)
        state = np.stack([p.labels["state"] for p in self.people], 1)
        psi = np.stack([p.labels["heading_deg"] for p in self.people], 1)
        act = np.where(np.stack([p.standing for p in self.people], 1), "standing", "walking")
        self._truth = PersonTruth(boxes, visible, height, foot, pose, view, state, psi,
                                  act.astype(object), np.array([p.track_id for p in self.people]))
        return self._truth


def _shake(n: int, rng: np.random.Generator, fps: float, deg: float) -> np.ndarray:
    """(T, 2) pan/tilt jitter (radians): noise smoothed over ≈ 3 frames, ``deg`` rms."""
    if deg <= 0:
        return np.zeros((n, 2))
    x = rng.standard_normal((n + 8, 2))
    k = np.array([0.25, 0.5, 1.0, 0.5, 0.25])
    y = np.stack([np.convolve(x[:, i], k, mode="same") for i in range(2)], 1)[4:4 + n]
    return np.deg2rad(deg) * y / max(y.std(), 1e-9)


def _rotate(R: np.ndarray, pan: float, tilt: float) -> np.ndarray:
    """World → camera rotation turned by small pan (about camera y) and tilt (about camera x)."""
    cp, sp, ct, st = np.cos(pan), np.sin(pan), np.cos(tilt), np.sin(tilt)
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, ct, -st], [0, st, ct]])
    return Rx @ Ry @ R


def make_scene(name: str = "crowd", n_frames: int = 300, seed: int = 0, *,
               n_people: int | None = None, image_size=CROWD_SIZE, height: float = 10.0,
               distance: float = 14.0, ground: str | None = None, drift_m: float | None = None,
               shake_deg: float | None = None, noise_sigma: float = 2.0,
               blur_sigma: float = 0.0, jpeg_quality: int | None = None,
               n_standing: int | None = None) -> CrowdScene:
    """The ``crowd`` or ``drift`` scene (see the module docstring), deterministic for a seed.

    Parameters
    ----------
    name : "crowd" (fixed camera) or "drift" (drifting, shaking camera)
    n_frames : int — 30 fps.
    n_people : int, optional — default 6–12 by seed.
    image_size : (w, h) pixels
    height, distance : camera height and ground distance south of the centre (m)
    ground : "tiles", "grass" or "asphalt" (default by seed; drift: grass or asphalt)
    drift_m, shake_deg : camera drift amplitude (m) and shake (degrees rms);
        defaults 0 for crowd, 0.5 m and 0.15° for drift.
    blur_sigma, jpeg_quality : frame blur (pixels) and JPEG quality (None: no
        compression); defaults none, so the test scenes are as they were.
    n_standing : int, optional — people who stop and stand a while (default a
        quarter of them, at least one).
    """
    if jpeg_quality is not None and not 1 <= int(jpeg_quality) <= 100:
        raise ValueError(f"jpeg_quality must be in 1..100, got {jpeg_quality}")
    if not blur_sigma >= 0:
        raise ValueError(f"blur_sigma must be ≥ 0, got {blur_sigma}")
    if name not in ("crowd", "drift"):
        raise ValueError(f"scene must be 'crowd' or 'drift', got {name!r}")
    if int(n_frames) < 1:
        raise ValueError(f"n_frames must be ≥ 1, got {n_frames}")
    n = int(n_frames)
    rng = _rng("crowd-scene", name, int(seed))
    if ground is None:
        ground = GROUNDS[int(seed) % 3] if name == "crowd" else GROUNDS[1 + int(seed) % 2]
    if drift_m is None:
        drift_m = 0.0 if name == "crowd" else 0.5
    if shake_deg is None:
        shake_deg = 0.0 if name == "crowd" else 0.15
    cam_rng = _rng("crowd-camera", name, int(seed))
    camera = cam.hovering((0.0, 0.0), height, distance, n, image_size=tuple(image_size),
                          drift_m=drift_m, rng=cam_rng if drift_m > 0 else None, fps=FPS)
    if shake_deg > 0:
        jit = _shake(n, cam_rng, FPS, shake_deg)
        rot = np.stack([_rotate(R, a, b) for R, (a, b) in zip(camera.rotations, jit)])
        camera = cam.CameraTrack(camera.K, camera.image_size, camera.positions, rot)
    # the ground seen at frame 0 (image corners back onto z = 0)
    Hinv = np.linalg.inv(camera.ground_homography(0))
    w, h = image_size
    corners = np.array([[0, 0, 1], [w, 0, 1], [0, h, 1], [w, h, 1]], float) @ Hinv.T
    corners = corners[:, :2] / corners[:, 2:]
    lo, hi = corners.min(0) - 4.0, corners.max(0) + 4.0
    res = 0.02
    tex_rng = _rng("crowd-texture", ground, int(seed))
    texture = ground_texture(ground, tex_rng, (int((hi[1] - lo[1]) / res) + 1,
                                               int((hi[0] - lo[0]) / res) + 1), res)
    # people walk in the middle of what the camera sees
    near_y = corners[2:, 1].mean()
    far_y = corners[:2, 1].mean()
    y0, y1 = near_y + 0.08 * (far_y - near_y), far_y - 0.4 * (far_y - near_y)
    half_x = 0.5 * abs(corners[2, 0] - corners[3, 0])
    area = (-half_x * 0.9, half_x * 0.9, y0, y1)
    k = int(rng.integers(6, 13)) if n_people is None else int(n_people)
    people = _people(rng, k, n, FPS, area, n_standing)
    people = [Person(p.track_id, p.subject, p.shape, p.motion, p.colours, p.standing,
                     labels_table(p.motion.phase, p.motion.heading, p.motion.position,
                                  camera.positions[:, :2]), p.clothing) for p in people]
    az = rng.uniform(0, 2 * np.pi)
    el = np.deg2rad(rng.uniform(45, 60))
    sun = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), -np.sin(el)])
    info = {"scenario": name, "seed": int(seed), "height": float(height), "ground": ground,
            "people": k,
            "standing_people": int(sum(p.standing.any() for p in people)),
            "clothing": [p.clothing for p in people], "camera_height_m": float(height),
            "camera_distance_m": float(distance), "drift_m": float(drift_m),
            "shake_deg": float(shake_deg), "image_size": list(map(int, image_size)),
            "blur_sigma": float(blur_sigma),
            "jpeg_quality": None if jpeg_quality is None else int(jpeg_quality)}
    return CrowdScene(name, camera, people, FPS, ground, sun, float(rng.uniform(0.5, 0.65)),
                      float(noise_sigma), texture, lo, res, int(seed), info,
                      blur_sigma=float(blur_sigma),
                      jpeg_quality=None if jpeg_quality is None else int(jpeg_quality))


#: training scenes' seeds start here, far from the test scenes' (0, 1, 2, …)
TRAINING_SEED_BASE = 1_000_000


def make_training_scene(seed: int, index: int, n_frames: int = 90) -> CrowdScene:
    """Scene ``index`` of the front-end training source (``hmmgait train --masks
    front-end``), deterministic for ``(seed, index)``.

    A ``crowd`` scene (or, one time in three, ``drift``: the camera drifting
    and shaking) with 1–4 people, so that about a third of the scenes have a
    walker alone and the others people crossing and occluding one another
    (one of them standing a while when there are three or more); the ground, the camera distance (12–26 m
    at h = 10 m: elevations 21–40°, people ≈ 60–120 px tall), clothing (light,
    dark or coloured, drawn per person, not in turn), blur (none or σ 0.5–1.2
    px) and JPEG compression (none or quality 35–90) by draw.  Its seed is
    ``TRAINING_SEED_BASE + 1000 · seed + index``: never a test scene's.
    """
    from dataclasses import replace

    rng = _rng("crowd-training", int(seed), int(index))
    name = "drift" if rng.random() < 1.0 / 3.0 else "crowd"
    n_people = int(rng.choice([1, 2, 3, 4], p=[0.3, 0.25, 0.25, 0.2]))
    ground = GROUNDS[int(rng.integers(3))]
    distance = float(rng.uniform(12.0, 26.0))
    blur = float(rng.uniform(0.5, 1.2)) if rng.random() < 0.5 else 0.0
    quality = int(rng.integers(35, 91)) if rng.random() < 0.6 else None
    # standing people only as obstacles: their frames are no walking samples
    scene = make_scene(name, n_frames, TRAINING_SEED_BASE + 1000 * int(seed) + int(index),
                       n_people=n_people, distance=distance, ground=ground,
                       blur_sigma=blur, jpeg_quality=quality,
                       n_standing=1 if n_people >= 3 else 0)
    kinds = sorted(_TOPS)
    people = []
    for p in scene.people:
        kind = kinds[int(rng.integers(len(kinds)))]
        people.append(replace(p, colours=_colours(rng, kind), clothing=kind))
    scene.people = people
    scene.info.update({"clothing": [p.clothing for p in people], "training_index": int(index),
                       "training_seed": int(seed)})
    return scene


def generate_crowd(name: str, seed: int = 0, out=None, progress: bool = True,
                   frames: int | None = None, **kw):
    """``hmmgait synth --scenario crowd|drift``: a :class:`SynthResult` whose masks and
    labels are person 1's, with every person's truth in ``people.csv`` (with ``out``)."""
    from pathlib import Path

    from hmmgait.synth.result import CroppedMasks, SynthResult
    from hmmgait.util.progress import progress as progress_bar

    scene = make_scene(name, 300 if frames is None else int(frames), seed, **kw)
    T = len(scene)
    w, h = scene.image_size
    masks = CroppedMasks(T, (h, w))
    frames_arr = None if out is not None else np.empty((T, h, w, 3), np.uint8)
    writer = None
    if out is not None:
        from hmmgait.synth.io import FrameWriter
        Path(out).mkdir(parents=True, exist_ok=True)
        writer = FrameWriter(out).__enter__()
    try:
        for t in progress_bar(range(T), T, name, progress):
            img = scene.frame(t)
            masks[t] = scene.person_mask(0, t)
            if writer is None:
                frames_arr[t] = img
            else:
                writer.submit(t, img)
    finally:
        if writer is not None:
            writer.__exit__(None, None, None)
    if out is not None:
        frames_arr = writer.stack()      # the written video, read lazily
    lab = scene.people[0].labels
    result = SynthResult(masks=masks, frames=frames_arr, labels=lab,
                         camera=scene.camera.to_dict(), fps=scene.fps, info=dict(scene.info),
                         joints=scene.people[0].motion.joints)
    if out is not None:
        from hmmgait.synth.io import write_synth
        write_synth(out, result)
        write_people_csv(Path(out) / "people.csv", scene.truth())
    return result


def write_people_csv(path, truth: PersonTruth) -> None:
    """``people.csv``: track,frame,x,y,w,h,visible,height_px,foot_x,foot_y,pose,view,state,
    heading_deg,activity — one row per person per frame in view (frame 1-based)."""
    from hmmgait.util.atomic import write_text

    lines = ["track,frame,x,y,w,h,visible,height_px,foot_x,foot_y,pose,view,state,heading_deg,"
             "activity"]
    T, P = truth.visible.shape
    for p in range(P):
        for t in range(T):
            b = truth.boxes[t, p]
            if not np.isfinite(b[0]):
                continue
            lines.append(f"{truth.track_ids[p]},{t + 1},{b[0]:.0f},{b[1]:.0f},{b[2]:.0f},"
                         f"{b[3]:.0f},{truth.visible[t, p]:.3f},{truth.height_px[t, p]:.0f},"
                         f"{truth.foot_xy[t, p, 0]:.1f},{truth.foot_xy[t, p, 1]:.1f},"
                         f"{truth.pose[t, p]},{truth.view[t, p]},{truth.state[t, p]},"
                         f"{truth.heading_deg[t, p]:.1f},{truth.activity[t, p]}")
    write_text(path, "\n".join(lines) + "\n")


class _SceneSource:
    """A :class:`CrowdScene`'s frames, rendered on demand (see ``CrowdScene.source``)."""

    skip_bad_frames = False

    def __init__(self, scene: CrowdScene):
        self.scene = scene
        self.fps = scene.fps

    def __len__(self) -> int:
        return len(self.scene)

    def __iter__(self):
        for t in range(len(self.scene)):
            yield t + 1, self.scene.frame(t), None

    def iter_timed(self):
        for number, rgb, err in self:
            yield number, rgb, err, (number - 1) / self.fps
