"""How well people are found and followed: detection recall and identity switches.

Per frame, ground-truth people and reported boxes are matched one-to-one
at IoU ≥ ``iou_threshold`` (0.5) — CLEAR-MOT style: a pair matched in the
previous frame is kept while its IoU stays above the threshold, the
others are matched by the Hungarian algorithm on IoU.  A person counts
towards recall ("eligible") when at least ``min_height_px`` tall (60) and
less than ``max_occluded`` hidden (50 %).  An *identity switch* is a
person matched to a different track than the last one it was matched to
(counted once, at the frame it happens); the rate is per 1000 eligible
person-frames.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


# one IoU for the tracker and its evaluation
from hmmgait.vision.tracking import iou_matrix as _iou  # noqa: E402


def _pred_frame(item, include_predicted: bool):
    """[(track_id, box)] of one frame: FrameObservations or a list of pairs."""
    people = getattr(item, "people", None)
    if people is None:
        return [(int(k), tuple(b)) for k, b in item]
    return [(p.track_id, tuple(p.box)) for p in people if include_predicted or not p.predicted]


def evaluate_tracking(truth_frames, pred_frames, *, iou_threshold: float = 0.5,
                      min_height_px: float = 60.0, max_occluded: float = 0.5,
                      include_predicted: bool = True, matched_out: list | None = None,
                      switches_out: list | None = None) -> dict:
    """Recall, precision and identity switches of a tracker against ground truth.

    Parameters
    ----------
    truth_frames : sequence over frames of lists of (person_id, (x, y, w, h),
        visible_fraction, height_px) — e.g. ``PersonTruth.frame(t)``.
    pred_frames : sequence over the same frames of FrameObservations or of
        lists of (track_id, (x, y, w, h)).
    include_predicted : bool — count boxes the tracker only predicted.
    matched_out : list, optional — gets ``(frame, person_id)`` of every eligible
        person-frame that was matched (for :func:`diagnose_scene`).
    switches_out : list, optional — gets ``(frame, person_id, old_track, new_track)``
        of every identity switch (for :func:`diagnose_scene`).

    Returns
    -------
    dict: ``person_frames`` (eligible), ``matched``, ``recall`` (%),
    ``precision`` (% of reported boxes matched to someone), ``id_switches``,
    ``id_switches_per_1000``, ``false_positives``, ``tracks`` (distinct ids reported).
    """
    if len(truth_frames) != len(pred_frames):
        raise ValueError(f"{len(truth_frames)} ground-truth frames but {len(pred_frames)} "
                         "tracked frames")
    last = {}                  # person → track it was last matched to
    prev_pairs = {}            # person → track matched in the previous frame
    eligible = matched = switches = reported = fp = 0
    seen_tracks = set()
    for t_index, (gt, pr) in enumerate(zip(truth_frames, pred_frames)):
        pr = _pred_frame(pr, include_predicted)
        reported += len(pr)
        seen_tracks |= {k for k, _ in pr}
        pairs = {}
        if gt and pr:
            I = _iou([g[1] for g in gt], [p[1] for p in pr])
            gid = [g[0] for g in gt]
            tid = [p[0] for p in pr]
            free_g, free_p = set(range(len(gt))), set(range(len(pr)))
            # continuity: last frame's pairs survive while they still overlap enough
            for i, g in enumerate(gid):
                k = prev_pairs.get(g)
                if k is not None and k in tid:
                    j = tid.index(k)
                    if j in free_p and I[i, j] >= iou_threshold:
                        pairs[i] = j
                        free_g.discard(i)
                        free_p.discard(j)
            fg, fp_ = sorted(free_g), sorted(free_p)
            if fg and fp_:
                sub = I[np.ix_(fg, fp_)]
                r, c = linear_sum_assignment(-sub)
                for a, b in zip(r, c):
                    if sub[a, b] >= iou_threshold:
                        pairs[fg[a]] = fp_[b]
        new_prev = {}
        for i, (g, box, vis, height) in enumerate(gt):
            ok = height >= min_height_px and vis > 1.0 - max_occluded
            if i in pairs:
                k = pr[pairs[i]][0]
                if g in last and last[g] != k:
                    switches += 1
                    if switches_out is not None:
                        switches_out.append((t_index, g, last[g], k))
                last[g] = k
                new_prev[g] = k
                if ok:
                    matched += 1
                    if matched_out is not None:
                        matched_out.append((t_index, g))
            if ok:
                eligible += 1
        prev_pairs = new_prev
        fp += len(pr) - len(pairs)
    return {"person_frames": eligible, "matched": matched,
            "recall": 100.0 * matched / eligible if eligible else float("nan"),
            "precision": 100.0 * (reported - fp) / reported if reported else float("nan"),
            "id_switches": switches,
            "id_switches_per_1000": 1000.0 * switches / eligible if eligible else float("nan"),
            "false_positives": fp, "tracks": len(seen_tracks)}


def evaluate_scene(name: str = "crowd", n_frames: int = 150, seed: int = 0, params=None,
                   image_size=None, progress: bool = False) -> dict:
    """Render a ``crowd`` / ``drift`` scene, run the people front end on it, score it."""
    import time

    from hmmgait.synth.crowd import CROWD_SIZE, make_scene
    from hmmgait.vision.people import PeopleParams
    from hmmgait.vision.tracking import observe_people

    scene = make_scene(name, n_frames, seed, image_size=image_size or CROWD_SIZE)
    t0 = time.perf_counter()
    obs = list(observe_people(scene.source(), params or PeopleParams(), progress=progress))
    seconds = time.perf_counter() - t0
    truth = scene.truth()
    frames = [truth.frame(t) for t in range(len(scene))]
    rec = evaluate_tracking(frames, obs)
    rec_obs = evaluate_tracking(frames, obs, include_predicted=False)
    return {"scenario": name, "seed": int(seed), "frames": len(scene),
            "people": len(scene.people), "ground": scene.ground, **rec,
            "recall_observed_only": rec_obs["recall"],
            "front_end_seconds": seconds}


def evaluate_scene_decoding(name: str = "crowd", n_frames: int = 150, seed: int = 0, bank=None,
                            decoder: str = "pf-heading-lag", image_size=None,
                            params=None) -> dict:
    """Per-track decode errors through the people front end against the same
    walker's clean (alone, unoccluded) mask, on the same frames
    (:func:`scene_track_errors` for one decoder on a new scene)."""
    from hmmgait.synth.crowd import CROWD_SIZE, make_scene

    if bank is None:
        from hmmgait.run.workflow import default_bank
        bank = default_bank(progress=False)
    scene = make_scene(name, n_frames, seed, image_size=image_size or CROWD_SIZE)
    out = scene_track_errors(scene, bank, (decoder,), params=params)[decoder]
    return {"scenario": name, "seed": int(seed), "frames": int(n_frames), "decoder": decoder,
            **out}


def scene_track_errors(scene, bank, decoders, params=None, observations=None,
                       min_rows: int = 15) -> dict:
    """Per-track decode errors of several decoders through the people front end
    on a CrowdScene, each beside the same walker's clean mask on the same frames.

    Each track is assigned to the person it overlaps (IoU ≥ 0.5) on most of
    its rows (:func:`match_sequence`); errors (DESIGN.md e_pose / e_view with
    and without TE, %) are taken over the rows where the track is observed,
    matched to that person and the person walks (tracks with fewer than
    ``min_rows`` such rows are left out).  The clean run scores the person's
    rendered mask on the track's frames with the same bank and decoder.
    ``observations``: the scene's FrameObservations from an earlier pass (the
    front end does not depend on the bank: several banks, one front-end pass).

    Returns
    -------
    ``{decoder: {"tracks": [per-track record], "weighted_mean": {figure: value}}}``,
    means weighted by the scored rows.
    """
    from hmmgait.evaluation.metrics import error_rates
    from hmmgait.run.people import _silhouette, score_people
    from hmmgait.run.sequence import ScoreArrays, ScoredSequence
    from hmmgait.run.streaming import _score_rows, decode_scored, needs_c4
    from hmmgait.vision.hog import hog_matlab
    from hmmgait.vision.people import PeopleParams
    from hmmgait.vision.segment import SegmentParams

    truth = scene.truth()
    c4 = any(needs_c4(d) for d in decoders)
    seqs, _ = score_people(scene.source(), bank, people_params=params or PeopleParams(), c4=c4,
                           observations=observations)
    S = bank.state_space.n_states
    figures = ("e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te")
    rows_out = {d: [] for d in decoders}
    for q in seqs:
        idx = q.frame_numbers - 1
        k, match = match_sequence(q, truth)
        use = match[:, k] & ~q.missing & (truth.activity[idx, k] == "walking")
        if use.sum() < min_rows:
            continue
        # the same walker, the same frames, its clean mask
        imgs, present = [], np.zeros(len(idx), bool)
        for r, t in enumerate(idx):
            img, _ = _silhouette(scene.person_mask(k, int(t)), SegmentParams())
            if img is not None:
                imgs.append(img)
                present[r] = True
        feats = hog_matlab(np.stack(imgs)) if imgs else np.zeros((0, bank.n_features))
        sc = _score_rows(bank, feats, present, c4=c4)
        arrays = ScoreArrays(c4_loss=sc.get("c4_loss"), c4_log_proba=sc.get("c4_log_proba"),
                             c64_loss=sc.get("c64_loss"), c64_log_proba=sc.get("c64_log_proba"),
                             class_log_prior=np.asarray(bank.class_log_prior_, float),
                             missing=~present,
                             c4_learners=max(bank.c4_n_learners(s) for s in range(S)),
                             c64_learners=bank.c64_n_learners if bank.has_c64 else None)
        clean = ScoredSequence(arrays=arrays, frame_numbers=q.frame_numbers,
                               reasons=[None] * len(idx), bboxes=[None] * len(idx), fps=q.fps)
        for d in decoders:
            e = error_rates(truth.state[idx, k], decode_scored(q, d).decoding.states, ~use)
            ec = error_rates(truth.state[idx, k], decode_scored(clean, d).decoding.states, ~use)
            rec = {"track": int(q.track_id), "person": int(truth.track_ids[k]),
                   "rows": int(len(idx)), "scored_rows": int(use.sum())}
            rec.update({f: e[f] for f in figures})
            rec.update({f"clean_{f}": ec[f] for f in figures})
            rows_out[d].append(rec)
    out = {}
    for d, rows in rows_out.items():
        mean = {}
        if rows:
            w = np.array([r["scored_rows"] for r in rows], float)
            for key in figures + tuple(f"clean_{f}" for f in figures):
                mean[key] = float(np.average([r[key] for r in rows], weights=w))
            mean["scored_rows"] = int(w.sum())
        out[d] = {"tracks": rows, "weighted_mean": mean}
    return out


def _switch_kinds(switches, obs) -> dict:
    """Identity switches by kind: ``swap`` — the person's old track is still
    reported (it went over to someone or something else); ``lost`` — the old
    track is no longer reported (ended, or not yet handed on) and a new one
    took the person over; each split by whether the new track was born in the
    last second (``new``) or existed already (``old``)."""
    seen = {}
    for fo in obs:
        for p in fo.people:
            seen.setdefault(p.track_id, set()).add(fo.index)
    first = {k: min(v) for k, v in seen.items()}
    out = {}
    for t, g, old, new in switches:
        kind = "swap" if t in seen.get(old, ()) else "lost"
        kind += "_new" if t - first.get(new, t) <= 30 else "_old"
        out[kind] = out.get(kind, 0) + 1
    return out


#: the causes :func:`diagnose_scene` tells apart, in the order they are tested
CAUSES = ("segmentation", "shadow", "filtered", "merged", "box", "tracking")


def diagnose_scene(name: str = "crowd", n_frames: int = 150, seed: int = 0, params=None,
                   image_size=None, scene=None) -> dict:
    """Why eligible person-frames are missed: one cause per missed person-frame.

    The people front end runs on the scene with a trace of each frame's
    coarse foreground, shadow mask and detections; each eligible person-frame
    that :func:`evaluate_tracking` did not match gets the first cause that holds:

    - ``shadow``: under half of the person's visible pixels are foreground, and
      the shadow test removed at least a quarter of them;
    - ``segmentation``: under half of them are foreground otherwise (a colour
      close to the ground's; light clothes on a light floor);
    - ``filtered``: foreground, but in no detection (size, shape or area filters);
    - ``merged``: the detection holding most of the person holds ≥ 30 % of the
      visible pixels of someone else too;
    - ``box``: that detection is this person's alone but its box misses the
      truth (IoU < 0.5: a part of the person, or a shadow with it);
    - ``tracking``: a good detection (IoU ≥ 0.5) the tracker did not report
      (tentative, gated out, or given to another track).

    Also for a moving camera: the stabilisation error — the largest
    corner displacement (full-resolution pixels) between the tracker's
    frame-to-reference homography and the true one from the scene's camera.

    Returns
    -------
    dict: ``tracking`` (the :func:`evaluate_tracking` record), ``causes``
    (person-frames per cause), ``by_clothing`` (missed / eligible per clothing),
    ``stabilisation_px`` (median, 90th percentile, max; moving camera only),
    ``switches`` (identity switches by kind, :func:`_switch_kinds`),
    ``mode`` (background model used).
    """
    import cv2

    from hmmgait.synth.crowd import CROWD_SIZE, make_scene
    from hmmgait.vision.people import PeopleParams
    from hmmgait.vision.tracking import observe_people

    if scene is None:
        scene = make_scene(name, n_frames, seed, image_size=image_size or CROWD_SIZE)
    traces = {}
    stab = []
    W, H = scene.image_size

    def trace(index, fg, dets, bm, heights=None):
        traces[index] = (fg.copy(), getattr(bm, "shadow_small", None),
                         [(d.box, d.pixels, d.how) for d in dets])
        if bm.mode == "stabilised":
            G_true = scene.camera.ground_homography(0) @ np.linalg.inv(
                scene.camera.ground_homography(index))
            c = np.array([[0, 0, 1], [W, 0, 1], [0, H, 1], [W, H, 1]], float)
            a, b = c @ bm._G.T, c @ G_true.T
            stab.append(float(np.abs(a[:, :2] / a[:, 2:] - b[:, :2] / b[:, 2:]).max()))
        trace.mode = bm.mode

    trace.mode = None
    obs = list(observe_people(scene.source(), params or PeopleParams(), trace=trace))
    truth = scene.truth()
    frames = [truth.frame(t) for t in range(len(scene))]
    got, sw = [], []
    rec = evaluate_tracking(frames, obs, matched_out=got, switches_out=sw)
    switch_kinds = _switch_kinds(sw, obs)
    got = set(got)
    causes = dict.fromkeys(CAUSES, 0)
    clothing = [p.clothing for p in scene.people]
    by_cloth = {c: [0, 0] for c in sorted(set(clothing))}
    merged_how = {}
    index_of = {int(tid): k for k, tid in enumerate(truth.track_ids)}
    for t, gt in enumerate(frames):
        if t not in traces:
            continue
        fg, shadow, dets = traces[t]
        lab = None
        for pid, box, vis, height in gt:
            if not (height >= 60.0 and vis > 0.5):
                continue
            k = index_of[pid]
            by_cloth[clothing[k]][1] += 1
            if (t, pid) in got:
                continue
            by_cloth[clothing[k]][0] += 1
            if lab is None:
                lab = cv2.resize(scene.label_image(t), fg.shape[::-1],
                                 interpolation=cv2.INTER_NEAREST).ravel()
            mine = np.flatnonzero(lab == k + 1)
            if mine.size == 0:
                causes["segmentation"] += 1
                continue
            on = fg.ravel()[mine]
            if on.mean() < 0.5:
                sh = shadow.ravel()[mine].mean() if shadow is not None else 0.0
                causes["shadow" if sh >= 0.25 else "segmentation"] += 1
                continue
            mine_fg = mine[on]
            best, best_n = None, 0
            for dbox, pix, how in dets:
                n_in = int(np.isin(mine_fg, pix, assume_unique=False).sum()) if pix is not None else 0
                if n_in > best_n:
                    best, best_n = (dbox, pix, how), n_in
            if best is None or best_n < 0.3 * mine_fg.size:
                causes["filtered"] += 1
                continue
            dbox, pix, how = best
            others = lab[pix]
            merged = False
            for j in np.unique(others[(others > 0) & (others != k + 1)]):
                if (others == j).sum() >= 0.3 * max((lab == j).sum(), 1):
                    merged = True
                    break
            if merged:
                causes["merged"] += 1
                merged_how[how] = merged_how.get(how, 0) + 1
            elif _iou([dbox], [box])[0, 0] < 0.5:
                causes["box"] += 1
            else:
                causes["tracking"] += 1
    out = {"scenario": scene.name, "seed": int(scene.seed), "frames": len(scene),
           "ground": scene.ground, "mode": trace.mode,
           "tracking": rec, "causes": causes, "merged_by_cut": merged_how,
           "switches": switch_kinds,
           "by_clothing": {c: {"missed": m, "eligible": e} for c, (m, e) in by_cloth.items()}}
    if stab:
        out["stabilisation_px"] = {"median": float(np.median(stab)),
                                   "p90": float(np.quantile(stab, 0.9)), "max": float(max(stab))}
    return out


def match_sequence(sequence, truth, iou_threshold: float = 0.5):
    """The rendered person a tracked sequence follows: ``(k, match)`` with
    ``match`` (T, P) bool — row r's box overlaps person p's (IoU ≥
    ``iou_threshold``, person in view) — and k the person matched on most rows."""
    idx = np.asarray(sequence.frame_numbers, np.int64) - 1
    P = truth.boxes.shape[1]
    match = np.zeros((len(idx), P), bool)
    for r, t in enumerate(idx):
        ok = np.isfinite(truth.boxes[t, :, 0])
        if ok.any() and sequence.bboxes[r] is not None:
            match[r] = (_iou([sequence.bboxes[r]], np.nan_to_num(truth.boxes[t]))[0]
                        >= iou_threshold) & ok
    return int(np.argmax(match.sum(0))), match
