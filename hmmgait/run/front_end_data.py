"""Training data that is what the people front end sees (issue 19).

The default bank trains on clean rendered silhouettes; on real footage it
gets the masks the people front end cuts (background model + tracker +
refinement) from RGB frames with textured ground, clothing, shadows, other
people, camera drift, blur and compression.  This module renders such
scenes (:func:`hmmgait.synth.crowd.make_training_scene`), runs the *same*
front end on them (:func:`hmmgait.vision.tracking.observe_people`, the call
``hmmgait decode`` makes) and keeps each tracked person's silhouette with
the label of the rendered person it is::

    make_training_scene(seed, i) ─► observe_people ─► per observed box: match to the truth
        ─► _silhouette (the 160×96 image score_people makes) ─► (image, state of that person)

Matching, per frame (box overlap, :func:`hmmgait.vision.tracking.iou_matrix`):
an observation is person k's when its box overlaps k's whole-person box
with IoU ≥ ``iou_threshold`` (0.5) and nobody else's by ≥ ``ambiguous_iou``
(0.3).  Everything else is dropped and counted, never given a guessed
label: ``predicted`` (the box is the tracker's prediction: no mask),
``unmatched`` (no person overlaps enough: clutter, a shadow, a part),
``ambiguous`` (two people overlap the box: a merged blob), ``standing``
(the person stands: the walking classes do not apply), ``no_silhouette``
(the normalisation found no person in the mask).

Then a class-balanced selection, as the clean ``train`` preset: at most
``per_class`` samples a state, spread over people (round robin over the
people that have the state).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
import time

import numpy as np

from hmmgait.vision.people import PeopleParams
from hmmgait.vision.segment import SegmentParams

__all__ = ["FrontEndDataParams", "FrontEndSamples", "scene_samples", "front_end_samples",
           "select_per_class", "load_front_end_data", "save_samples", "load_samples",
           "DROP_REASONS"]

DROP_REASONS = ("predicted", "unmatched", "ambiguous", "standing", "no_silhouette")


@dataclass(frozen=True)
class FrontEndDataParams:
    """How much front-end training data is made.

    Attributes
    ----------
    n_scenes : int — training scenes rendered (``make_training_scene(seed, 0…n−1)``).
    frames : int — frames per scene (30 fps); the background model warms up on them.
    per_class : int or None — at most this many samples per state (None: all).
    iou_threshold : float — an observation's box must overlap its person this much.
    ambiguous_iou : float — and nobody else's box this much.
    """

    n_scenes: int = 40
    frames: int = 90
    per_class: int | None = 48
    iou_threshold: float = 0.5
    ambiguous_iou: float = 0.3


@dataclass
class FrontEndSamples:
    """Front-end silhouettes with the labels of the people they are.

    Attributes
    ----------
    images : (n, 160, 96) uint8 — HOG input images (``run/people._silhouette``).
    states : (n,) int — 0-based state of the matched person in that frame.
    scene : (n,) int — training scene index.
    person : (n,) int — the matched person's track id in its scene (1-based).
    frame : (n,) int — 0-based frame index in its scene.
    dropped : dict — observations dropped, by reason (``DROP_REASONS``).
    scenes : list of dict — per scene: its info and its counts.
    seconds : float — rendering + front end + matching.
    """

    images: np.ndarray
    states: np.ndarray
    scene: np.ndarray
    person: np.ndarray
    frame: np.ndarray
    dropped: dict = field(default_factory=dict)
    scenes: list = field(default_factory=list)
    seconds: float = 0.0

    def __len__(self) -> int:
        return int(len(self.states))

    def take(self, idx) -> "FrontEndSamples":
        idx = np.asarray(idx, np.int64)
        return FrontEndSamples(self.images[idx], self.states[idx], self.scene[idx],
                               self.person[idx], self.frame[idx], dict(self.dropped),
                               list(self.scenes), self.seconds)


def match_observation(box, truth_boxes: np.ndarray, iou_threshold: float = 0.5,
                      ambiguous_iou: float = 0.3):
    """The person an observed box is: ``(k, reason)``.

    Parameters
    ----------
    box : (x, y, w, h) — the observation's box (pixels).
    truth_boxes : (P, 4) float — every person's whole box this frame, NaN when out of view.

    Returns
    -------
    ``(k, None)`` with k the 0-based person, or ``(None, "unmatched" | "ambiguous")``.
    """
    from hmmgait.vision.tracking import iou_matrix

    ok = np.isfinite(truth_boxes[:, 0])
    if not ok.any():
        return None, "unmatched"
    iou = np.where(ok, iou_matrix([tuple(box)], np.nan_to_num(truth_boxes))[0], 0.0)
    k = int(np.argmax(iou))
    if iou[k] < iou_threshold:
        return None, "unmatched"
    others = np.delete(iou, k)
    if others.size and others.max() >= ambiguous_iou:
        return None, "ambiguous"
    return k, None


def scene_samples(scene, people_params: PeopleParams = PeopleParams(),
                  segment_params: SegmentParams = SegmentParams(), iou_threshold: float = 0.5,
                  ambiguous_iou: float = 0.3, observations=None):
    """Run the people front end on ``scene`` (a CrowdScene) and label what it cuts.

    Returns
    -------
    (images (n, 160, 96) uint8, states (n,), person (n,) track ids, frame (n,) 0-based,
    boxes (n, 4) int the observations' boxes, counts dict: ``observed`` plus one
    entry per ``DROP_REASONS``).
    ``observations``: the scene's FrameObservations when already computed.
    """
    from hmmgait.run.people import _silhouette
    from hmmgait.vision.tracking import observe_people

    truth = scene.truth()
    if observations is None:
        observations = observe_people(scene.source(), people_params)
    images, states, persons, frames, boxes = [], [], [], [], []
    counts = dict.fromkeys(("observed",) + DROP_REASONS, 0)
    for fo in observations:
        t = int(fo.index)
        for p in fo.people:
            counts["observed"] += 1
            if p.mask is None:
                counts["predicted"] += 1
                continue
            k, why = match_observation(p.box, truth.boxes[t], iou_threshold, ambiguous_iou)
            if k is None:
                counts[why] += 1
                continue
            if truth.activity[t, k] != "walking":
                counts["standing"] += 1
                continue
            img, _ = _silhouette(p.mask, segment_params)
            if img is None:
                counts["no_silhouette"] += 1
                continue
            images.append(img)
            states.append(int(truth.state[t, k]))
            persons.append(int(truth.track_ids[k]))
            frames.append(t)
            boxes.append(tuple(int(v) for v in p.box))
    shape = tuple(segment_params.out_shape)
    return (np.stack(images).astype(np.uint8) if images else np.zeros((0, *shape), np.uint8),
            np.asarray(states, np.int64), np.asarray(persons, np.int64),
            np.asarray(frames, np.int64), np.asarray(boxes, np.int64).reshape(-1, 4), counts)


def select_per_class(states: np.ndarray, groups: np.ndarray, per_class: int | None,
                     seed: int = 0, n_states: int = 64) -> np.ndarray:
    """Indices of a class-balanced selection: at most ``per_class`` a state, taken
    round robin over ``groups`` (people) so one long walker does not fill a class;
    within a group in a seeded random order.  Sorted indices."""
    states = np.asarray(states)
    if per_class is None:
        return np.arange(len(states))
    rng = np.random.default_rng([int(seed), 19])
    chosen = []
    for s in range(n_states):
        idx = np.flatnonzero(states == s)
        if idx.size == 0:
            continue
        idx = idx[rng.permutation(idx.size)]
        by_group = {}
        for i in idx:
            by_group.setdefault(groups[i], []).append(int(i))
        queues = [by_group[g] for g in sorted(by_group)]
        order = [queues[q] for q in rng.permutation(len(queues))]
        take = []
        while len(take) < per_class and any(order):
            for q in order:
                if q and len(take) < per_class:
                    take.append(q.pop(0))
        chosen += take
    return np.sort(np.asarray(chosen, np.int64))


def person_groups(scene: np.ndarray, person: np.ndarray) -> np.ndarray:
    """(n,) one id per walker: a person is (scene, track id) — people of different
    scenes are different walkers (track ids are < 1000 a scene)."""
    return np.asarray(scene, np.int64) * 1000 + np.asarray(person, np.int64)


def front_end_samples(seed: int = 0, params: FrontEndDataParams = FrontEndDataParams(),
                      people_params: PeopleParams = PeopleParams(),
                      segment_params: SegmentParams = SegmentParams(),
                      progress: bool = True, log=print) -> FrontEndSamples:
    """The front-end training source: ``params.n_scenes`` scenes rendered, cut by
    the people front end, labelled, class-balanced.  Deterministic for ``seed``."""
    from hmmgait.synth.crowd import make_training_scene
    from hmmgait.util.progress import progress as progress_bar

    if int(params.n_scenes) < 1 or int(params.frames) < 1:
        raise ValueError(f"front-end data needs ≥ 1 scene of ≥ 1 frame, got "
                         f"{params.n_scenes} scenes of {params.frames} frames")
    t0 = time.perf_counter()
    parts = []
    dropped = dict.fromkeys(("observed",) + DROP_REASONS, 0)
    scenes = []
    for i in progress_bar(range(int(params.n_scenes)), int(params.n_scenes),
                          "front-end scenes", progress, unit="scene"):
        scene = make_training_scene(seed, i, int(params.frames))
        imgs, st, per, fr, _, counts = scene_samples(scene, people_params, segment_params,
                                                  params.iou_threshold, params.ambiguous_iou)
        parts.append((imgs, st, np.full(len(st), i, np.int64), per, fr))
        for k, v in counts.items():
            dropped[k] += v
        scenes.append({k: scene.info[k] for k in ("scenario", "ground", "people", "clothing",
                                                  "camera_distance_m", "blur_sigma",
                                                  "jpeg_quality")}
                      | {"kept": int(len(st)), **counts})
    images = np.concatenate([p[0] for p in parts])
    states = np.concatenate([p[1] for p in parts])
    scene_ix = np.concatenate([p[2] for p in parts])
    person = np.concatenate([p[3] for p in parts])
    frame = np.concatenate([p[4] for p in parts])
    all_samples = FrontEndSamples(images, states, scene_ix, person, frame, dropped, scenes)
    keep = select_per_class(states, person_groups(scene_ix, person), params.per_class, seed)
    out = all_samples.take(keep)
    out.seconds = time.perf_counter() - t0
    n_cls = len(np.unique(out.states))
    log(f"[train] front-end masks: {params.n_scenes} scenes × {params.frames} frames, "
        f"{dropped['observed']} observations, {len(states)} labelled, {len(out)} selected "
        f"({n_cls} classes); dropped {', '.join(f'{k} {dropped[k]}' for k in DROP_REASONS)} "
        f"({out.seconds:.0f} s)")
    return out


def _meta(seed: int, params: FrontEndDataParams) -> dict:
    """What a saved sample file was made from: the seed, the parameters and the
    code that renders and cuts (the default bank's source hash)."""
    from hmmgait.run.workflow import code_fingerprint
    return {"seed": int(seed), "params": asdict(params), "code": code_fingerprint()}


def save_samples(path, samples: FrontEndSamples, seed: int, params: FrontEndDataParams) -> None:
    """``samples`` as one ``.npz`` (arrays, and its metadata as a JSON string; no pickle)."""
    import json

    from hmmgait.util.atomic import write_bytes
    import io

    meta = {**_meta(seed, params), "dropped": samples.dropped, "scenes": samples.scenes,
            "seconds": samples.seconds}
    buf = io.BytesIO()
    np.savez_compressed(buf, images=samples.images, states=samples.states, scene=samples.scene,
                        person=samples.person, frame=samples.frame,
                        meta=np.array(json.dumps(meta)))
    write_bytes(path, buf.getvalue())


def load_samples(path, seed: int, params: FrontEndDataParams) -> FrontEndSamples:
    """The samples saved in ``path``, re-selected down to ``params.per_class`` when
    the file holds more a class; a ``ValueError`` naming the file when they were
    made with another seed, other scenes or matching, other code, or a smaller
    selection than asked for."""
    import json

    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        want = _meta(seed, params)
        have_pc, want_pc = meta.get("params", {}).get("per_class"), params.per_class
        same = {k: v for k, v in want["params"].items() if k != "per_class"}
        got = {k: v for k, v in meta.get("params", {}).items() if k != "per_class"}
        for key, a, b in (("seed", meta.get("seed"), want["seed"]), ("params", got, same),
                          ("code", meta.get("code"), want["code"])):
            if a != b:
                raise ValueError(f"{path}: front-end samples made with {key} {a}, not {b}: "
                                 "delete the file or name another one")
        if have_pc is not None and (want_pc is None or want_pc > have_pc):
            raise ValueError(f"{path}: holds at most {have_pc} samples a class, "
                             f"{want_pc or 'all'} asked for: delete the file or name another one")
        s = FrontEndSamples(z["images"], z["states"], z["scene"], z["person"], z["frame"],
                            meta["dropped"], meta["scenes"], float(meta["seconds"]))
    if want_pc is not None and want_pc != have_pc:
        s = s.take(select_per_class(s.states, person_groups(s.scene, s.person), want_pc, seed))
    return s


def load_front_end_data(seed: int = 0, params: FrontEndDataParams = FrontEndDataParams(),
                        features: str = "hog", progress: bool = True, log=print,
                        samples_file=None):
    """``(X (n, D) float32, states (n,), per-source record, SegmentParams)`` as
    :func:`hmmgait.run.training.load_training_data` returns for clean folders.
    ``samples_file``: a ``.npz`` the silhouettes are read from when it exists
    (made with the same seed, parameters and code) and written to otherwise."""
    from pathlib import Path

    from hmmgait.run.pipeline import _featuriser
    from hmmgait.run.streaming import _featurise

    if features != "hog":
        raise ValueError(f"front-end masks give silhouettes, not RGB crops: features "
                         f"{features!r} is not available (use hog)")
    seg = SegmentParams()
    if samples_file is not None and Path(samples_file).is_file():
        s = load_samples(samples_file, seed, params)
        log(f"[train] front-end masks: {len(s)} silhouettes from {samples_file}")
    else:
        s = front_end_samples(seed, params, segment_params=seg, progress=progress, log=log)
        if samples_file is not None:
            save_samples(samples_file, s, seed, params)
    if len(s) == 0:
        from hmmgait.errors import HmmgaitError
        raise HmmgaitError("the front-end training scenes gave no labelled silhouettes")
    fn = _featuriser("hog")
    # in chunks: float64 features of 3000 silhouettes would be 0.8 GB at once
    X = np.concatenate([np.asarray(_featurise(fn, s.images[i:i + 256]), np.float32)
                        for i in range(0, len(s), 256)])
    per = {"source": "front-end", "seed": int(seed), "params": asdict(params),
           "frames": int(params.n_scenes * params.frames), "used": int(len(s)),
           "dropped": s.dropped, "classes": int(len(np.unique(s.states))),
           "seconds_data": s.seconds, "scenes": s.scenes}
    return X, s.states.astype(np.int64), per, seg
