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
                      include_predicted: bool = True) -> dict:
    """Recall, precision and identity switches of a tracker against ground truth.

    Parameters
    ----------
    truth_frames : sequence over frames of lists of (person_id, (x, y, w, h),
        visible_fraction, height_px) — e.g. ``PersonTruth.frame(t)``.
    pred_frames : sequence over the same frames of FrameObservations or of
        lists of (track_id, (x, y, w, h)).
    include_predicted : bool — count boxes the tracker only predicted.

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
    for gt, pr in zip(truth_frames, pred_frames):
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
                last[g] = k
                new_prev[g] = k
                if ok:
                    matched += 1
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
    walker's clean (alone, unoccluded) mask, on the same frames.

    Each track is assigned to the person it overlaps (IoU ≥ 0.5) on most of
    its rows; errors (DESIGN.md e_pose / e_view with TE, %) are taken over the
    rows where the track is observed, matched to that person and the person
    walks.  The clean run scores the person's rendered mask on the track's
    frames with the same bank and decoder.
    """
    from hmmgait.evaluation.metrics import error_rates
    from hmmgait.run.people import _silhouette, score_people
    from hmmgait.run.sequence import ScoreArrays, ScoredSequence
    from hmmgait.run.streaming import _score_rows, decode_scored, needs_c4
    from hmmgait.synth.crowd import CROWD_SIZE, make_scene
    from hmmgait.vision.hog import hog_matlab
    from hmmgait.vision.people import PeopleParams
    from hmmgait.vision.segment import SegmentParams

    if bank is None:
        from hmmgait.run.workflow import default_bank
        bank = default_bank(progress=False)
    scene = make_scene(name, n_frames, seed, image_size=image_size or CROWD_SIZE)
    truth = scene.truth()
    c4 = needs_c4(decoder)
    seqs, _ = score_people(scene.source(), bank, people_params=params or PeopleParams(), c4=c4)
    S = bank.state_space.n_states
    rows_out = []
    for q in seqs:
        idx = q.frame_numbers - 1
        P = truth.boxes.shape[1]
        match = np.zeros((len(idx), P), bool)
        for r, t in enumerate(idx):
            ok = np.isfinite(truth.boxes[t, :, 0])
            if ok.any() and q.bboxes[r] is not None:
                m = _iou([q.bboxes[r]], np.nan_to_num(truth.boxes[t]))[0] >= 0.5
                match[r] = m & ok
        k = int(np.argmax(match.sum(0)))
        use = match[:, k] & ~q.missing & (truth.activity[idx, k] == "walking")
        if use.sum() < 15:
            continue
        dec = decode_scored(q, decoder)
        e = error_rates(truth.state[idx, k], dec.decoding.states, ~use)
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
        dc = decode_scored(clean, decoder)
        ec = error_rates(truth.state[idx, k], dc.decoding.states, ~use)
        rows_out.append({"track": int(q.track_id), "person": int(truth.track_ids[k]),
                         "rows": int(len(idx)), "scored_rows": int(use.sum()),
                         "e_pose_te": e["e_pose_te"], "e_view_te": e["e_view_te"],
                         "clean_e_pose_te": ec["e_pose_te"], "clean_e_view_te": ec["e_view_te"]})
    mean = {}
    if rows_out:
        w = np.array([r["scored_rows"] for r in rows_out], float)
        for key in ("e_pose_te", "e_view_te", "clean_e_pose_te", "clean_e_view_te"):
            mean[key] = float(np.average([r[key] for r in rows_out], weights=w))
    return {"scenario": name, "seed": int(seed), "frames": int(n_frames), "decoder": decoder,
            "tracks": rows_out, "weighted_mean": mean}
