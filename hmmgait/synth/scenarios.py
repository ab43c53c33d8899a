"""The paper's set-ups as scenario presets, and :func:`generate`.

=========  =====================================================  ======
name       set-up                                                 frames
=========  =====================================================  ======
train      circle r=5 m, d=30 m, h=10 m, 6 training subjects ×    ≈3000
           clockwise + anticlockwise (≈8700 source frames); a     (sel.)
           stratified selection of silhouettes: all 64 classes,
           headings spread over each view's ±22.5° bin
mobo       walking in place (treadmill), side view, ground camera 35
           (h=1.2 m, 6 m away)
humaneva   a left turn (r=2.5 m arc), ground camera (h=1.6 m)     130
s1         straight line, UAV following on the walker's left at   250
           5 m, h=2 m
s2         circle r=5 m, d=30 m, h=10/20/30/40 m (``height``),    800
           hovering with drift
s3         figure 8 of two r=5 m circles, d=35 m, h=10 m          1652
toward     end-on walk straight towards the UAV (front view V3),  300
           d=30 m, h=10 m; a walker of 0.7–2.2 m/s drawn by seed
away       the same away from the UAV (back view V7)              300
=========  =====================================================  ======

Frame rate 30 fps throughout.  Test scenarios draw their subject from a
random stream keyed by (scenario, height, seed) with cadences 92–126
steps/min; training subjects come from their own stream with cadences
100–118.  The draws are continuous, so a test subject's body, cadence and
seed differ from every training subject's (the ranges overlap: a test
cadence may be close to a training one).
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, replace
from pathlib import Path
import zlib

import numpy as np

from hmmgait.util.progress import progress as progress_bar
from hmmgait.errors import HmmgaitError
from hmmgait.graph.heading import view_heading_deg, wrap_deg
from hmmgait.graph.states import DEFAULT_STATE_SPACE
from hmmgait.synth import camera as cam
from hmmgait.synth import paths
from hmmgait.synth.body import BodyShape
from hmmgait.synth.groundtruth import graph_violation_rate, labels_table, transition_summary
from hmmgait.synth.render import Renderer
from hmmgait.synth.io import FrameWriter
from hmmgait.synth.result import CroppedMasks, FrameStack, SynthResult
from hmmgait.synth.walker import Motion, Subject, draw_subject, walk_path, walk_track

FPS = 30.0
TRAIN_SUBJECTS = 6
TRAIN_VARIED = 60
# the varied walkers' upper body and build from walker.draw_build (issue 20
# item 0; tests/test_front_back.py).  Off: on the shared straight walk away
# it raises the C64's per-frame right view over train seeds 0/1/2 from
# 37.3/27.0/40.6 % to 47.1/53.7/57.0 % (target 70 %) and takes the end-on
# away seed 4 back for every soft decoder, but costs s2/s3 seed 0 up to
# +2.2 points of e_view (dcs; cadence-smooth s2 +1.5) and beam +4.6/+7.4 e_pose
TRAIN_BUILD = False
TRAIN_ELEVATION_DEG = (10.0, 45.0)     # the varied walks' camera elevations …
TRAIN_ELEVATION_CORE_DEG = (14.0, 22.0)  # … half of them here (the paper's d = 25–40 m at h = 10)
# silhouettes per class: 48 (3072 in all).  With the varied walkers and the
# 10–45° elevations, 32 a class left the bank short of samples: s2 seed 0
# e_pose (c64 / dcs / hmm-smooth / pf-heading-lag) 30.0 / 26.4 / 19.4 / 8.4 at 32,
# 24.4 / 21.2 / 16.9 / 7.2 at 48 (issue 20; /work/notes/s3/walker)
TRAIN_PER_CLASS = 48
TEST_CADENCE = (92.0, 126.0)
TRAIN_CADENCE = (100.0, 118.0)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    n_frames: int
    heights: tuple = (None,)
    default_height: float | None = None


SCENARIOS = {
    "train": Scenario("train", "circle r=5 m, d=30 m, h=10 m; training subjects, both directions; "
                      "≈3000 silhouettes covering all 64 classes", 1024, (10.0,), 10.0),
    "mobo": Scenario("mobo", "walking in place, side view, ground camera", 35, (1.2,), 1.2),
    "humaneva": Scenario("humaneva", "left turn, ground camera", 130, (1.6,), 1.6),
    "s1": Scenario("s1", "straight walk, UAV following on the left at 5 m, h=2 m", 250, (2.0,), 2.0),
    "s2": Scenario("s2", "circle r=5 m, d=30 m, hovering UAV", 800, (10.0, 20.0, 30.0, 40.0), 10.0),
    "s3": Scenario("s3", "figure 8 of two r=5 m circles, d=35 m, h=10 m", 1652, (10.0,), 10.0),
    "toward": Scenario("toward", "end-on: straight towards the hovering UAV (front view, V3), "
                       "d=30 m, h=10 m, speed 0.7-2.2 m/s by seed", 300, (10.0,), 10.0),
    "away": Scenario("away", "end-on: straight away from the hovering UAV (back view, V7), "
                     "d=30 m, h=10 m, speed 0.7-2.2 m/s by seed", 300, (10.0,), 10.0),
    # several people (synth/crowd.py): labels/masks are person 1's, people.csv has everyone
    "crowd": Scenario("crowd", "6-12 people crossing on tiles/grass/asphalt, light and dark "
                      "clothes, shadows, some standing; fixed camera h=10 m, d=14 m, 960x540",
                      300, (10.0,), 10.0),
    "drift": Scenario("drift", "as crowd on grass/asphalt, the camera drifting and shaking",
                      300, (10.0,), 10.0),
}


def _rng(*keys) -> np.random.Generator:
    ints = [k if isinstance(k, int) else zlib.crc32(str(k).encode()) for k in keys]
    return np.random.default_rng(ints)


def _shape(subj: Subject) -> BodyShape:
    return BodyShape.for_subject(subj.height, subj.thickness, subj.looseness, subj.foot_length)


def _markers(path: paths.Path, spacing: float = 2.6) -> np.ndarray:
    n = max(int(round(path.length / spacing)), 1)
    return path.point(np.arange(n) * path.length / n + 0.4)




@dataclass
class _Setup:
    motion: Motion
    camera: cam.CameraTrack
    subject: Subject
    markers: np.ndarray
    extra: dict


def _setup(name: str, height: float, seed: int, n_frames: int) -> _Setup:
    """Path, subject, motion and camera of a test scenario (deterministic)."""
    rng = _rng("scenario", name, int(round(height * 100)), seed)
    subj = draw_subject(rng, cadence_range=TEST_CADENCE)
    extra = {}
    if name == "mobo":
        p = paths.straight(5.0)
        motion = walk_path(p, subj, n_frames, FPS, phase0=rng.uniform(0, 1), in_place=True)
        centre = motion.position[0]
        camera = cam.hovering(centre, height, 6.0, n_frames, target_height=0.9)
        markers = np.zeros((0, 2))
    elif name == "humaneva":
        p = paths.left_turn(radius=2.5, angle_deg=90.0, lead_in=1.5, lead_out=3.0)
        motion = walk_path(p, subj, n_frames, FPS, phase0=rng.uniform(0, 1))
        camera = cam.hovering(p.centre, height, 9.0, n_frames, target_height=0.9)
        markers = np.zeros((0, 2))
    elif name == "s1":
        length = subj.speed * n_frames / FPS + 4.0
        p = paths.straight(length)
        motion = walk_path(p, subj, n_frames, FPS, phase0=rng.uniform(0, 1), start=1.0)
        camera = cam.following(motion.position, motion.heading, height, 5.0, side="left",
                               drift_m=0.1, rng=rng, fps=FPS)
        markers = _markers(p, 2.0)
    elif name == "s2":
        p = paths.circle(5.0, clockwise=False, start_angle_deg=-90.0 + rng.uniform(-20, 20),
                         turns=12.0)
        motion = walk_path(p, subj, n_frames, FPS, phase0=rng.uniform(0, 1))
        camera = cam.hovering((0.0, 0.0), height, 30.0, n_frames, drift_m=0.15, rng=rng, fps=FPS)
        markers = _markers(paths.circle(5.0))
    elif name == "s3":
        # one figure 8 in 1652 frames: the subject keeps its cadence, its
        # step length fits the 62.8 m path (people slow down on tight loops)
        p = paths.figure8(5.0, repeats=6.0)
        speed = 2 * (2 * np.pi * 5.0) / ((SCENARIOS["s3"].n_frames - 1) / FPS)
        subj = replace(subj, step_length=speed * 60.0 / subj.cadence)
        motion = walk_path(p, subj, n_frames, FPS, phase0=rng.uniform(0, 1), start=0.0)
        camera = cam.hovering((0.0, 0.0), height, 35.0, n_frames, drift_m=0.15, rng=rng, fps=FPS)
        markers = np.concatenate([_markers(paths.circle(5.0, (0, -5.0))),
                                  _markers(paths.circle(5.0, (0, 5.0)))])
    elif name in ("toward", "away"):
        # end-on walks, where silhouettes hardly tell front from back: a
        # walker of any speed on the camera's line of sight, passing the
        # point it looks at halfway through
        from hmmgait.synth.walker import draw_walker
        subj = draw_walker(rng)
        length = subj.speed * n_frames / FPS
        sign = -1.0 if name == "toward" else 1.0
        p = paths.straight(length + 4.0, start=(0.0, -sign * (length / 2 + 2.0)),
                           heading_deg=90.0 * sign)
        motion = walk_path(p, subj, n_frames, FPS, phase0=rng.uniform(0, 1), start=2.0)
        camera = cam.hovering((0.0, 0.0), height, 30.0, n_frames, drift_m=0.15, rng=rng, fps=FPS)
        markers = np.zeros((0, 2))
        extra["speed_m_s"] = subj.speed
    else:
        raise HmmgaitError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}")
    extra["path"] = p.name
    return _Setup(motion, camera, subj, markers, extra)


def _labels(motion: Motion, camera: cam.CameraTrack) -> dict:
    return labels_table(motion.phase, motion.heading, motion.position, camera.positions[:, :2])


def _render(setup: _Setup, *, seed: int, rgb: bool, out, progress: bool, desc: str,
            texture_seed: int | None = None):
    """Masks (T, H, W) and frames (array, FrameStack or None) of a set-up."""
    motion, camera = setup.motion, setup.camera
    T = len(motion)
    w, h = camera.image_size
    r = Renderer(camera, _shape(setup.subject), seed=seed, markers_xy=setup.markers,
                 texture_seed=texture_seed)
    masks = CroppedMasks(T, (h, w))          # person boxes + crops, not (T, H, W)
    # in memory: one preallocated array (no list + stack doubling the peak)
    frames = np.empty((T, h, w, 3), np.uint8) if (rgb and out is None) else None
    written = []
    with contextlib.ExitStack() as stack:
        writer = stack.enter_context(FrameWriter(out)) if (rgb and out is not None) else None
        for t in progress_bar(range(T), T, desc, progress):
            if rgb:
                img, masks[t] = r.frame(motion.joints[t], motion.heading[t], t, FPS)
                if writer is None:
                    frames[t] = img
                else:
                    written.append(writer.submit(t, img))
            else:
                masks[t] = r.silhouette(motion.joints[t], motion.heading[t], t)
    if not rgb:
        return masks, None
    return masks, (frames if out is None else writer.stack())


@dataclass
class _TrainGroup:
    """One training source sequence: a subject walking one path, its camera and labels."""

    subject: Subject
    clockwise: bool
    motion: Motion
    labels: dict
    camera: cam.CameraTrack        # fixed (one frame); hovering at the preset's height
    kind: str                      # "circle r=5 m" (the paper's set-up) or the varied path
    markers: np.ndarray
    distance: float                # m, ground distance of the camera south of the walk's centre
    in_view: np.ndarray | None = None   # (T,) bool: the whole body inside the image


def _in_view(motion: Motion, camera: cam.CameraTrack, margin: float = 0.03) -> np.ndarray:
    """(T,) frames whose joints all project inside the image, ``margin`` × size from its edges.

    A near camera (high elevation) sees part of a long walk cut off by the
    image border; such frames are no training samples.
    """
    uv, z = camera.project(motion.joints.reshape(-1, 3), 0)
    uv = uv.reshape(len(motion), -1, 2)
    w, h = camera.image_size
    mu, mv = margin * w, margin * h
    ok = (uv[..., 0] > mu) & (uv[..., 0] < w - mu) & (uv[..., 1] > mv) & (uv[..., 1] < h - mv)
    return ok.all(1) & (z.reshape(len(motion), -1) > 0.5).all(1)


def _varied_path(rng: np.random.Generator, subj: Subject):
    """A path for a varied training walk: tight or wide circles, figure 8s, straight
    lines in any direction (end-on walks towards and away from the camera
    included) and smooth random curves with turns down to ≈ 1.2 m radius."""
    kind = ("circle", "figure8", "straight", "random")[int(rng.integers(4))]
    if kind == "circle":
        r = float(np.exp(rng.uniform(np.log(1.2), np.log(8.0))))
        cw = bool(rng.integers(2))
        return paths.circle(r, clockwise=cw, start_angle_deg=rng.uniform(0, 360), turns=3.0), \
            f"circle r={r:.1f} m", cw, 1.1 * 2 * np.pi * r
    if kind == "figure8":
        r = float(rng.uniform(1.5, 4.0))
        return paths.figure8(r, heading_deg=rng.uniform(0, 360), repeats=2.0), \
            f"figure 8 r={r:.1f} m", False, 2.2 * 2 * np.pi * r
    if kind == "straight":
        ang = float(rng.uniform(0, 360))
        d = np.array([np.cos(np.deg2rad(ang)), np.sin(np.deg2rad(ang))])
        return paths.straight(30.0, start=tuple(-7.0 * d), heading_deg=ang), \
            f"straight heading {ang:.0f}°", False, 14.0
    k = float(rng.uniform(0.25, 0.8))
    return paths.random_smooth(60.0, k, seed=int(rng.integers(2 ** 31)), correlation_m=2.0), \
        f"random curves |κ| ≤ {k:.2f}/m", False, 25.0


def _train_groups(seed: int, height: float) -> list:
    """The training sequences.

    * The paper's set-up: ``TRAIN_SUBJECTS`` walkers × (anticlockwise,
      clockwise) laps of the r=5 m circle seen from d=30 m.
    * Varied walks (``TRAIN_VARIED`` of them): walkers at 0.7–2.2 m/s with
      the gait that goes with the speed (:func:`draw_walker`) on tight and
      wide circles, figure 8s, straight lines in every direction and random
      curves, each seen from a hovering camera ``height`` m up, south of the
      walk, at an elevation over its centre of 14–22° for half of them
      (``TRAIN_ELEVATION_CORE_DEG``, the paper's set-up) and 10–45° for the
      other half (``TRAIN_ELEVATION_DEG``); ground distance
      ``height / tan(elevation)``: 10–57 m at h = 10 m.
    """
    from hmmgait.synth.walker import draw_build, draw_walker
    groups = []
    camera0 = cam.hovering((0.0, 0.0), height, 30.0, 1)
    for i in range(TRAIN_SUBJECTS):
        rng = _rng("train-subject", seed, i)
        subj = draw_subject(rng, cadence_range=TRAIN_CADENCE)
        for clockwise in (False, True):
            p = paths.circle(5.0, clockwise=clockwise, start_angle_deg=rng.uniform(0, 360), turns=1.5)
            n = int(np.ceil(p.length / subj.speed * FPS * 0.7)) + 1   # ≈ 1.05 laps
            m = walk_path(p, subj, n, FPS, phase0=rng.uniform(0, 1))
            lab = labels_table(m.phase, m.heading, m.position, np.tile(camera0.positions[0, :2], (n, 1)))
            groups.append(_TrainGroup(subj, clockwise, m, lab, camera0, "circle r=5 m",
                                      _markers(paths.circle(5.0)), 30.0))
    for i in range(TRAIN_VARIED):
        rng = _rng("train-varied", seed, i)
        subj = draw_walker(rng)
        p, kind, clockwise, length = _varied_path(rng, subj)
        if TRAIN_BUILD:
            # a stream of its own: the walk (speed, path, timing) is as without it
            subj = draw_build(_rng("train-build", seed, i), subj)
        n = int(np.ceil(length / subj.speed * FPS)) + 1
        m = walk_path(p, subj, n, FPS, phase0=rng.uniform(0, 1))
        centre = (m.position.min(0) + m.position.max(0)) / 2
        # elevation over the walk's centre: half the walks at the paper's
        # 14–22° (d = 25–40 m at h = 10), half over 10–45° (the authors' "h =
        # 10 m" frames are at ≈ 36°); one draw, as the distance it replaced
        u = float(rng.uniform(0.0, 1.0))
        lo, hi = TRAIN_ELEVATION_DEG if u >= 0.5 else TRAIN_ELEVATION_CORE_DEG
        elevation = lo + (hi - lo) * (2 * u - (1.0 if u >= 0.5 else 0.0))
        distance = height / np.tan(np.deg2rad(elevation))
        camera = cam.hovering(centre, height, distance, 1)
        lab = labels_table(m.phase, m.heading, m.position, np.tile(camera.positions[0, :2], (n, 1)))
        groups.append(_TrainGroup(subj, clockwise, m, lab, camera, kind, np.zeros((0, 2)),
                                  distance, _in_view(m, camera)))
    return groups


def train_sequences(seed: int = 0, height: float = 10.0, out=None, rgb: bool = True,
                    progress: bool = True, frames: int | None = None):
    """The ``train`` preset's source videos, one :class:`SynthResult` at a time.

    First the paper's set-up (six training subjects × anticlockwise and
    clockwise laps of the r=5 m circle seen from d=30 m: 12 sequences), then
    the varied walks of :func:`_train_groups`.  With ``out``, sequence k is
    written to ``out/seq{k:02d}_…`` as a synth folder.  A generator, so
    only one sequence's masks are in memory at a time; ``frames`` truncates
    each sequence (tests, demos).
    """
    _check("train", height, frames)
    for g, grp in enumerate(_train_groups(int(seed), float(height))):
        m, lab = grp.motion, grp.labels
        if frames is not None:
            m = m.take(slice(0, int(frames)))
            lab = {k: v[:int(frames)] for k, v in lab.items()}
        T = len(m)
        c0 = grp.camera
        camera = _repeat_camera(c0, T)
        setup = _Setup(m, camera, grp.subject, grp.markers, {})
        if grp.kind == "circle r=5 m":
            name = f"seq{g:02d}_subject{g // 2}_{'cw' if grp.clockwise else 'ccw'}"
        else:
            name = f"seq{g:02d}_varied"
        d = None if out is None else Path(out) / name
        if d is not None:
            d.mkdir(parents=True, exist_ok=True)
        masks, fr = _render(setup, seed=int(seed) * 1000 + g, rgb=rgb, out=d, progress=progress,
                            desc=name, texture_seed=int(seed))
        info = {"scenario": "train-sequence", "sequence": g, "height": float(height),
                "seed": int(seed), "distance": grp.distance, "clockwise": bool(grp.clockwise),
                "subjects": [grp.subject.to_dict()], "path": grp.kind,
                "transitions": transition_summary(lab["state"]),
                "graph_violation_rate": graph_violation_rate(lab["state"])}
        result = SynthResult(masks=masks, frames=fr, labels=lab, camera=camera.to_dict(),
                             fps=FPS, info=info, joints=m.joints)
        if d is not None:
            from hmmgait.synth.io import write_synth
            write_synth(d, result)
        yield result


def _repeat_camera(c: cam.CameraTrack, n: int) -> cam.CameraTrack:
    """A fixed one-frame camera as an ``n``-frame track."""
    return c.take(np.zeros(n, dtype=np.int64))


def _train(seed: int, height: float, n_select, rgb: bool, out, progress: bool) -> SynthResult:
    """Stratified selection from the training sequences (:func:`_train_groups`)."""
    sp = DEFAULT_STATE_SPACE
    groups = _train_groups(seed, height)
    # candidates per class, stratified into 4 heading sub-bins of 11.25°
    rng = _rng("train-select", seed)
    picks = {s: [] for s in range(sp.n_states)}
    for s in range(sp.n_states):
        cands = []
        for g, grp in enumerate(groups):
            here = grp.labels["state"] == s
            idx = np.flatnonzero(here if grp.in_view is None else here & grp.in_view)
            cands += [(g, int(i)) for i in idx]
        if not cands:
            continue
        centre = view_heading_deg(sp.view(s), sp.n_views)
        offs = [float(wrap_deg(groups[g].labels["heading_deg"][i] - centre)) for g, i in cands]
        sub = np.clip(((np.asarray(offs) + 22.5) // 11.25).astype(int), 0, 3)
        buckets = [[c for c, b in zip(cands, sub) if b == k] for k in range(4)]
        for b in buckets:
            rng.shuffle(b)
        # round robin over sub-bins, preferring a group not used yet in this class
        chosen = []
        while len(chosen) < TRAIN_PER_CLASS and any(buckets):
            for b in buckets:
                if not b or len(chosen) >= TRAIN_PER_CLASS:
                    continue
                used = {c[0] for c in chosen}
                j = next((k for k, c in enumerate(b) if c[0] not in used), 0)
                chosen.append(b.pop(j))
        picks[s] = chosen
    # order: round k holds the k-th pick of every class, so any prefix spreads over classes
    order = [picks[s][k] for k in range(TRAIN_PER_CLASS) for s in range(sp.n_states)
             if k < len(picks[s])]
    if n_select is not None:
        order = order[:int(n_select)]
    T = len(order)
    joints = np.stack([groups[g].motion.joints[i] for g, i in order])
    heading = np.array([groups[g].motion.heading[i] for g, i in order])
    labels = {c: np.array([groups[g].labels[c][i] for g, i in order]) for c in groups[0].labels}
    labels["frame"] = np.arange(1, T + 1)
    camera = cam.hovering((0.0, 0.0), height, 30.0, T)
    w, h = camera.image_size
    masks = CroppedMasks(T, (h, w))          # person boxes + crops, not (T, H, W)
    frames = np.empty((T, h, w, 3), np.uint8) if (rgb and out is None) else None
    written = []
    renderers = {}
    with contextlib.ExitStack() as stack:
        writer = stack.enter_context(FrameWriter(out)) if (rgb and out is not None) else None
        for t in progress_bar(range(T), T, "train", progress):
            g, i = order[t]
            if g not in renderers:
                renderers[g] = Renderer(_repeat_camera(groups[g].camera, T),
                                        _shape(groups[g].subject), seed=seed * 1000 + g,
                                        markers_xy=groups[g].markers, texture_seed=seed)
            r = renderers[g]
            if rgb:
                img, masks[t] = r.frame(joints[t], heading[t], t, FPS)
                if writer is None:
                    frames[t] = img
                else:
                    written.append(writer.submit(t, img))
            else:
                masks[t] = r.silhouette(joints[t], heading[t], t)
    if rgb and out is not None:
        frames = writer.stack()
    source_rates = [graph_violation_rate(grp.labels["state"]) for grp in groups]
    n_source = int(sum(len(grp.labels["state"]) for grp in groups))
    counts = np.bincount(labels["state"], minlength=sp.n_states)
    subjects, subject_of = [], {}
    for g, grp in enumerate(groups):
        key = id(grp.subject) if grp.kind != "circle r=5 m" else ("paper", g // 2)
        if key not in subject_of:
            subject_of[key] = len(subjects)
            subjects.append(grp.subject.to_dict())
        subject_of[g] = subject_of[key]
    info = {"scenario": "train", "height": float(height), "seed": int(seed),
            "distance": 30.0,
            "path": "circle r=5 m (clockwise and anticlockwise) and varied walks",
            "subjects": subjects,
            "source_frames": n_source,
            "classes_covered": int(np.count_nonzero(counts)),
            "min_per_class": int(counts.min()),
            # the selection is not a sequence: report its source sequences' rate
            "graph_violation_rate": float(np.mean(source_rates)),
            "source_transitions": [transition_summary(grp.labels["state"]) for grp in groups],
            "source_paths": [grp.kind for grp in groups],
            "source_distances_m": [grp.distance for grp in groups],
            "selection": {"group": [g for g, _ in order], "source_frame": [i for _, i in order],
                          "subject": [subject_of[g] for g, _ in order],
                          "clockwise": [bool(groups[g].clockwise) for g, _ in order]}}
    return SynthResult(masks=masks, frames=frames, labels=labels, camera=camera.to_dict(),
                       fps=FPS, info=info, joints=joints)


def _check(name, height, frames):
    if name not in SCENARIOS:
        raise HmmgaitError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}")
    if height is not None and not (np.isfinite(height) and height > 0):
        raise HmmgaitError(f"--height must be a positive number of metres, got {height}")
    if frames is not None and int(frames) < 1:
        raise HmmgaitError(f"--frames must be ≥ 1, got {frames}")


def generate(name: str, height: float | None = None, seed: int = 0, out=None,
             progress: bool = True, frames: int | None = None,
             rgb: bool | None = None) -> SynthResult:
    """Render scenario ``name`` (see the module table) with per-frame ground truth.

    Parameters
    ----------
    name : str
        One of :data:`SCENARIOS`.
    height : float, optional
        Camera height (m); default the scenario's.
    seed : int
        Subject, path start, phase, drift, texture, colours, noise.
    out : path, optional
        Write the synth folder there (frames are streamed to disk).
    progress : bool
        tqdm progress bar.
    frames : int, optional
        Render the first ``frames`` frames (quick tests and demos); more than
        the preset's count walks on along the same path (``train``: at most
        its 1024-frame selection).
    rgb : bool or None
        Also render RGB frames (else masks only, much faster).  ``None``:
        the scenario's default — masks only for ``train`` (what the
        classifier bank trains on), RGB for the test scenarios.

    Returns
    -------
    SynthResult
    """
    _check(name, height, frames)
    spec = SCENARIOS[name]
    if rgb is None:
        rgb = name != "train"
    h = float(spec.default_height if height is None else height)
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
    if name in ("crowd", "drift"):
        from hmmgait.synth.crowd import generate_crowd
        return generate_crowd(name, seed=int(seed), out=out, progress=progress, frames=frames,
                              height=h)
    if name == "train":
        result = _train(int(seed), h, frames, rgb, out, progress)
    else:
        n = spec.n_frames if frames is None else int(frames)
        # the full set-up, then its prefix: a truncated run shows the same
        # frames; a longer one walks on along the same path
        setup = _setup(name, h, int(seed), max(n, spec.n_frames))
        if n < len(setup.motion):
            setup = _Setup(setup.motion.take(slice(0, n)), setup.camera.take(slice(0, n)),
                           setup.subject, setup.markers, setup.extra)
        masks, fr = _render(setup, seed=int(seed), rgb=rgb, out=out, progress=progress, desc=name)
        labels = _labels(setup.motion, setup.camera)
        info = {"scenario": name, "height": h, "seed": int(seed), "description": spec.description,
                "subjects": [setup.subject.to_dict()], **setup.extra,
                "transitions": transition_summary(labels["state"]),
                "graph_violation_rate": graph_violation_rate(labels["state"])}
        result = SynthResult(masks=masks, frames=fr, labels=labels, camera=setup.camera.to_dict(),
                             fps=FPS, info=info, joints=setup.motion.joints)
    if out is not None:
        from hmmgait.synth.io import write_synth
        write_synth(out, result)
    return result


def motion_control(motion: Motion, joints: np.ndarray) -> tuple[Motion, Subject]:
    """The parametric walker on a recorded walk's own path and timing (the *same-path control*).

    The recorded pelvis track, smoothed over one gait cycle (so the sway is
    not taken for the path), becomes the path; the recorded phase (from the
    heel strikes) and the pelvis's progress along that path become the
    walker's timing; stature, cadence and step length are the recording's
    medians.  Scoring the control beside the recording separates what real
    motion costs from what its path costs.
    """
    fps = motion.fps
    rate = np.gradient(motion.phase) * fps                      # cycles / s
    cycle_frames = max(int(round(fps / max(float(np.median(rate)), 1e-3))), 1)
    track = _smooth_track(motion.position, cycle_frames)
    p = paths.from_points(track, name="recorded path")
    s_pelvis = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(track, axis=0), axis=1))])
    stride = float(np.median(np.gradient(s_pelvis) * fps / np.maximum(rate, 1e-3)))
    from hmmgait.synth.motion import recorded_stature
    stature = recorded_stature(joints)
    subj = Subject(height=max(stature, 1.0), cadence=120.0 * float(np.median(rate)),
                   step_length=max(stride / 2, 0.2))
    ctrl = walk_track(p, subj, motion.phase, s_pelvis, fps)
    return ctrl, subj


def _half_width(joints: np.ndarray, left: int, right: int) -> float:
    """Median half-distance (m) between a left and a right joint of a recording."""
    return float(np.median(np.linalg.norm(joints[:, left] - joints[:, right], axis=-1)) / 2)


def _smooth_track(xy: np.ndarray, n: int) -> np.ndarray:
    """(T, 2) positions averaged over a centred window of ``n`` frames (edges: shorter windows)."""
    xy = np.asarray(xy, float)
    c = np.vstack([np.zeros((1, 2)), np.cumsum(xy, axis=0)])
    T, h = len(xy), n // 2
    lo = np.clip(np.arange(T) - h, 0, T)
    hi = np.clip(np.arange(T) + (n - h), 0, T)
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


def generate_motion(joints, fps: float, *, height: float = 10.0, distance: float = 30.0,
                    seed: int = 0, out=None, progress: bool = True, rgb: bool = True,
                    source: str = "motion", control: bool = False) -> SynthResult:
    """Render a recorded motion (T, 13, 3) through a hovering camera (DESIGN.md ``--motion``).

    The camera hovers ``height`` m up, ``distance`` m south of the path's
    centre, looking along +y at the centre; labels come from the motion
    (:mod:`hmmgait.synth.motion`: phase from the heel strikes, heading from
    the hips).  With ``control`` the parametric walker is rendered instead,
    on the recording's own path and timing (:func:`motion_control`), through
    the same camera.
    """
    from hmmgait.synth.motion import ankles_above_ground, motion_from_joints
    # feet on the ground (a BVH conversion may put the ground at the ankle joints)
    joints, ankles_lifted = ankles_above_ground(np.asarray(joints, float))
    motion = motion_from_joints(joints, fps)
    if not np.all(np.isfinite(motion.phase)):
        raise HmmgaitError(f"{source}: fewer than two foot strikes found; cannot derive the gait phase")
    T = len(motion)
    xy = motion.position
    centre = (xy.min(0) + xy.max(0)) / 2
    camera = cam.hovering(centre, height, distance, T)
    from hmmgait.synth.motion import head_to_centre, recorded_stature
    stature = recorded_stature(joints)
    if control:
        motion, subj = motion_control(motion, joints)
        joints = motion.joints
        head_moved = False
    else:
        # draw the recorded body as it is: stature from the hips, the head
        # around its centre (a BVH head joint is the skull base), the
        # recording's own hip and shoulder widths
        joints, head_moved = head_to_centre(joints, stature)
        motion = replace(motion, joints=joints)
        subj = Subject(height=max(stature, 1.0),
                       hip_half_width=_half_width(joints, 4, 5),
                       shoulder_half_width=_half_width(joints, 10, 11))
    setup = _Setup(motion, camera, subj, np.zeros((0, 2)), {})
    masks, fr = _render(setup, seed=int(seed), rgb=rgb, out=out, progress=progress,
                        desc="control" if control else "motion")
    labels = _labels(motion, camera)
    info = {"scenario": "motion-control" if control else "motion", "source": str(source),
            "height": float(height), "distance": float(distance), "seed": int(seed),
            "subjects": [subj.to_dict()],
            "phase_method": "heel strikes, coordinate-based (hmmgait.synth.motion)",
            "stature_m": stature, "head_joint": "moved from the skull base to the head's centre"
            if head_moved else "as recorded",
            "ankle_joints": "lifted from the ground to the ankle's height" if ankles_lifted
            else "as recorded",
            "transitions": transition_summary(labels["state"]),
            "graph_violation_rate": graph_violation_rate(labels["state"])}
    result = SynthResult(masks=masks, frames=fr, labels=labels, camera=camera.to_dict(),
                         fps=float(fps), info=info, joints=joints)
    if out is not None:
        from hmmgait.synth.io import write_synth
        Path(out).mkdir(parents=True, exist_ok=True)
        write_synth(out, result)
    return result
