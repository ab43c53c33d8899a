"""The tracks table (``decode --tracks FILE.csv``): one row per person per frame.

Header ``track,frame,time_s,x,y,w,h,foot_x,foot_y,activity,pose,view,label,
heading_deg,confidence,inferred``:

* ``track`` — the person's track id (1 for a single-person run);
* ``frame`` — 1-based frame number in decode order; ``time_s`` its timestamp
  (the container's PTS where it has them; empty when unknown);
* ``x,y,w,h`` — the person's box in image pixels, top-left origin (empty
  where the frame has no box); ``foot_x,foot_y`` its foot point;
* ``activity`` — walking / standing / unknown;
* ``pose,view,label`` — the decoder's state (1-based pose and view, MATLAB label);
* ``heading_deg`` — the walker's heading relative to the line of sight
  (DESIGN.md's ψ): continuous where the decoder has one (``pf-heading*``),
  else the view's bin centre;
* ``confidence`` — the soft decoder's posterior of the chosen state (empty
  for hard decoders; NaN on inferred rows);
* ``inferred`` — 1 inside a gap too long to bridge (the path holds there).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from hmmgait.graph.heading import view_heading_deg

TRACK_COLUMNS = ("track", "frame", "time_s", "x", "y", "w", "h", "foot_x", "foot_y",
                 "activity", "pose", "view", "label", "heading_deg", "confidence", "inferred")


def _num(v, fmt="{:.3f}") -> str:
    if v is None:
        return ""
    v = float(v)
    return "" if not np.isfinite(v) else fmt.format(v)


def track_rows(track_id: int, sequence, decoding, inferred, activity=None):
    """Rows of one person (lists of strings, in TRACK_COLUMNS order)."""
    T = decoding.n_frames
    ss = decoding.state_space
    heading = (np.asarray(decoding.heading_deg, float) if decoding.heading_deg is not None
               else view_heading_deg(decoding.views, ss.n_views))
    times = sequence.times_s
    feet = sequence.foot_xy
    act = (np.asarray(activity) if activity is not None
           else (np.asarray(sequence.activity) if sequence.activity is not None
                 else np.full(T, "unknown")))
    conf = decoding.confidence
    boxes = sequence.bboxes or [None] * T
    rows = []
    for t in range(T):
        box = boxes[t]
        if feet is not None:
            fx, fy = feet[t]
        elif box is not None:
            fx, fy = box[0] + box[2] / 2.0, box[1] + box[3]
        else:
            fx = fy = None
        rows.append([str(int(track_id)), str(int(sequence.frame_numbers[t])),
                     _num(None if times is None else times[t], "{:.4f}"),
                     *(["", "", "", ""] if box is None else [_num(b, "{:g}") for b in box]),
                     _num(fx, "{:.1f}"), _num(fy, "{:.1f}"), str(act[t]),
                     str(int(decoding.poses[t])), str(int(decoding.views[t])),
                     str(int(decoding.labels[t])), f"{float(heading[t]):.2f}",
                     "" if conf is None else f"{float(conf[t]):.6f}",
                     str(int(bool(inferred[t])))])
    return rows


def write_tracks_csv(path, people) -> Path:
    """Write the tracks table for ``people``: an iterable of
    ``(track_id, sequence, decoding, inferred)``, rows by track then frame."""
    from hmmgait.util.atomic import atomic_open

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TRACK_COLUMNS)
        for track_id, seq, dec, inferred in sorted(people, key=lambda p: p[0]):
            w.writerows(track_rows(track_id, seq, dec, inferred))
    return path


def read_tracks_csv(path) -> dict[str, np.ndarray]:
    """Columns of a tracks table (numbers as float, NaN where empty; ``activity`` as str)."""
    path = Path(path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(rows[0]) != TRACK_COLUMNS:
        raise ValueError(f"{path}: header is not {','.join(TRACK_COLUMNS)}")
    out = {}
    for j, name in enumerate(TRACK_COLUMNS):
        vals = [r[j] for r in rows[1:]]
        if name == "activity":
            out[name] = np.array(vals, dtype=str)
        else:
            out[name] = np.array([float(v) if v != "" else np.nan for v in vals], float)
    return out
