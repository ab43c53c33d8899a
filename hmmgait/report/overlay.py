"""``decode --overlay FILE.mp4``: the video with every decoded person drawn on it.

A second streaming pass over the frames (nothing but the per-person rows is
kept): each person's box and id, its pose and view (or "standing",
"inferred"), the image path of its foot point so far (median-smoothed as the
motion cue reads it; broken where the track jumps by more than half a body
height), and in the top-right
corner the decoded trajectories (Algorithm 2, step units) drawn so far.
Written with OpenCV's VideoWriter (``mp4v``) at the source's measured rate.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

#: BGR colours cycled over track ids
_COLOURS = ((40, 40, 230), (230, 120, 30), (40, 170, 40), (200, 40, 200), (30, 200, 220),
            (150, 90, 20), (90, 90, 90), (20, 120, 250))


def _rows_by_frame(person):
    seq = person.sequence
    return {int(n): t for t, n in enumerate(seq.frame_numbers)}


def _foot(seq, t):
    if seq.foot_xy is not None and np.all(np.isfinite(seq.foot_xy[t])):
        return float(seq.foot_xy[t][0]), float(seq.foot_xy[t][1])
    box = seq.bboxes[t] if seq.bboxes else None
    if box is None:
        return None
    return box[0] + box[2] / 2.0, box[1] + box[3]


def _smoothed_feet(seq) -> np.ndarray:
    """(T, 2) the person's foot points as the motion cue reads them: a running
    median over ±0.5 s of the observed rows (:func:`hmmgait.vision.activity.
    robust_track`), so the trail shows where the person went, not every jump
    of the box; NaN where nothing was seen nearby."""
    from hmmgait.vision.activity import robust_track

    T = len(seq.frame_numbers)
    feet = np.full((T, 2), np.nan)
    for t in range(T):
        f = _foot(seq, t)
        if f is not None and not seq.missing[t]:
            feet[t] = f
    times = (np.asarray(seq.times_s, float) if getattr(seq, "times_s", None) is not None
             else np.arange(T) / float(seq.fps or 25.0))
    pos, _, _ = robust_track(times, feet, np.all(np.isfinite(feet), axis=1), 0.5)
    return pos


def _add_to_trail(segments, point, height):
    """Append ``point`` to the last segment, or start a new one when it lies
    more than half a body height from the last point (a jump of the track is
    not a path)."""
    if segments and segments[-1]:
        last = segments[-1][-1]
        if np.hypot(point[0] - last[0], point[1] - last[1]) > 0.5 * max(height, 20.0):
            segments.append([])
    elif not segments:
        segments.append([])
    segments[-1].append(point)


def _inset(canvas, people, upto):
    """The decoded paths so far, scaled into a square at the top right
    (a quarter of the frame's smaller side, at most 160 px)."""
    import cv2

    H, W = canvas.shape[:2]
    size = int(min(160, min(H, W) // 4))
    if size < 24:
        return
    x0 = W - size

    pts = [np.asarray(p.trajectory.xy, float) for p in people]
    allxy = np.concatenate([q for q in pts if q.size]) if pts else np.zeros((0, 2))
    if allxy.size == 0:
        return
    lo, hi = allxy.min(0), allxy.max(0)
    scale = (size - 20) / max(float(np.max(hi - lo)), 1e-6)
    cv2.rectangle(canvas, (x0, 0), (W - 1, size), (255, 255, 255), -1)
    for k, (p, xy) in enumerate(zip(people, pts)):
        t = upto.get(k)
        if t is None:
            continue
        q = (xy[: t + 1] - lo) * scale + 10
        q[:, 0] += x0
        q[:, 1] = size - q[:, 1]                  # y up on the ground, down in the image
        colour = _COLOURS[(p.track_id or 1) % len(_COLOURS)]
        cv2.polylines(canvas, [np.round(q).astype(np.int32)], False, colour, 2)


def write_overlay(path, source, people, progress: bool = False) -> Path:
    """Draw ``people`` (PersonRun, :mod:`hmmgait.run.decode_video`) on every frame
    of ``source`` and write ``path`` (mp4v)."""
    import cv2

    from hmmgait.errors import HmmgaitError
    from hmmgait.util.progress import progress as progress_bar

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fps = float(getattr(source, "fps", None) or 25.0)
    index = [_rows_by_frame(p) for p in people]
    smoothed = [_smoothed_feet(p.sequence) for p in people]
    trails = [[] for _ in people]
    upto: dict[int, int] = {}
    writer = None
    try:
        total = len(source)
    except TypeError:
        total = None
    try:
        for number, rgb, _ in progress_bar(source, total, "overlay", progress):
            if rgb is None:
                continue
            frame = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
            if writer is None:
                h, w = frame.shape[:2]
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
                if not writer.isOpened():
                    raise HmmgaitError(f"--overlay {path}: OpenCV cannot write an mp4v video")
            for k, p in enumerate(people):
                t = index[k].get(int(number))
                if t is None:
                    continue
                upto[k] = t
                seq, dec = p.sequence, p.decoding
                colour = _COLOURS[(p.track_id or 1) % len(_COLOURS)]
                box = seq.bboxes[t] if seq.bboxes else None
                foot = smoothed[k][t]
                if np.all(np.isfinite(foot)) and not seq.missing[t]:
                    _add_to_trail(trails[k], (float(foot[0]), float(foot[1])),
                                  float(box[3]) if box is not None else 0.0)
                lines = [np.round(q).astype(np.int32) for q in trails[k] if len(q) > 1]
                if lines:
                    cv2.polylines(frame, lines, False, colour, 2)
                if box is None:
                    continue
                x, y, bw, bh = (int(round(v)) for v in box)
                cv2.rectangle(frame, (x, y), (x + bw, y + bh), colour, 2)
                state = ("standing" if p.standing[t] else
                         f"P{int(dec.poses[t])} V{int(dec.views[t])}"
                         + (" inferred" if p.inferred[t] else ""))
                text = (f"#{p.track_id} " if p.track_id is not None else "") + state
                cv2.putText(frame, text, (x, max(y - 6, 12)), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                            colour, 2, cv2.LINE_AA)
            _inset(frame, people, upto)
            writer.write(frame)
    finally:
        if writer is not None:
            writer.release()
    if writer is None:
        raise HmmgaitError(f"--overlay {path}: no readable frame to draw on")
    return path
