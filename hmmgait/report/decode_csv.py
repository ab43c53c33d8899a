"""The decode CSV of DESIGN.md: one row per input frame.

Header ``frame,pose,view,state,label,x,y,missing,inferred`` (+ ``confidence``
for soft decoders): frame 1-based, pose/view 1-based, state 0-based, label
the MATLAB label (state + 1), x/y the trajectory position after that frame,
missing = 1 where the frame gave no observation (the row still carries the
decoder's estimate for it), inferred = 1 inside a gap of missing
observations longer than about a second (the path holds there; the
confidence of a soft decoder is NaN: nothing was seen to support it).
Files written before ``inferred`` existed are still read.  A decoder with
a cadence posterior (``cadence-*``) adds ``cadence_steps_per_s``
(posterior mean, steps per second) and its 5–95 % interval
``cadence_lo_steps_per_s``, ``cadence_hi_steps_per_s``.  x/y are in
trajectory steps; a path in metres (a known camera: the walker's ground
positions, :mod:`hmmgait.path.camera`) adds a last column ``xy_unit`` = ``m``.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

COLUMNS = ("frame", "pose", "view", "state", "label", "x", "y", "missing", "inferred")
INT_COLUMNS = ("frame", "pose", "view", "state", "label", "missing", "inferred")
CADENCE_COLUMNS = ("cadence_steps_per_s", "cadence_lo_steps_per_s", "cadence_hi_steps_per_s")
#: the last column of a decode CSV whose x/y are in metres
UNIT_COLUMN = "xy_unit"
#: the header before ``inferred`` (read, never written)
_OLD_COLUMNS = COLUMNS[:-1]


def write_decode_csv(path, decoding, trajectory, frame_numbers=None, inferred=None) -> Path:
    """Write ``decoding`` and its ``trajectory`` as a decode CSV.

    Parameters
    ----------
    path : output file (parent folders are created)
    decoding : Decoding
    trajectory : Trajectory (``xy`` (T, 2))
    frame_numbers : (T,) 1-based frame numbers (default 1…T)
    inferred : (T,) bool or None — rows inside a long gap (default none);
        :func:`hmmgait.run.holds.apply_holds` decides them.
    """
    path = Path(path)
    T = decoding.n_frames
    xy = np.asarray(trajectory.xy, dtype=float)
    if xy.shape != (T, 2):
        raise ValueError(f"trajectory has {xy.shape[0]} positions for {T} decoded frames")
    frames = np.arange(1, T + 1) if frame_numbers is None else np.asarray(frame_numbers)
    if frames.shape != (T,):
        raise ValueError(f"frame_numbers must have {T} entries, got {frames.shape}")
    inferred = np.zeros(T, bool) if inferred is None else np.asarray(inferred, bool)
    if inferred.shape != (T,):
        raise ValueError(f"inferred must have {T} entries, got {inferred.shape}")
    conf = decoding.confidence
    cad = getattr(decoding, "cadence_steps_per_s", None)
    metres = getattr(trajectory, "unit", "step") == "m"
    header = list(COLUMNS) + (["confidence"] if conf is not None else []) + \
        (list(CADENCE_COLUMNS) if cad is not None else []) + ([UNIT_COLUMN] if metres else [])
    path.parent.mkdir(parents=True, exist_ok=True)
    poses, views, labels = decoding.poses, decoding.views, decoding.labels
    from hmmgait.util.atomic import atomic_open
    with atomic_open(path, "w", newline="") as fh:   # never a half-written CSV
        w = csv.writer(fh)
        w.writerow(header)
        for t in range(T):
            row = [int(frames[t]), int(poses[t]), int(views[t]), int(decoding.states[t]),
                   int(labels[t]), f"{xy[t, 0]:.6f}", f"{xy[t, 1]:.6f}",
                   int(bool(decoding.missing[t])), int(inferred[t])]
            if conf is not None:
                row.append(f"{float(conf[t]):.6f}")
            if cad is not None:
                lo, hi = decoding.cadence_interval_steps_per_s[t]
                row += [f"{float(cad[t]):.4f}", f"{float(lo):.4f}", f"{float(hi):.4f}"]
            if metres:
                row.append("m")
            w.writerow(row)
    return path


def read_decode_csv(path) -> dict[str, np.ndarray]:
    """Columns of a decode CSV as arrays (int columns as int64, x/y/confidence
    float; ``xy_unit``, where present, as str)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"decode CSV not found: {path}")
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ValueError(f"{path}: empty file, expected the header {','.join(COLUMNS)}")
    header = rows[0]
    base = COLUMNS if tuple(header[:len(COLUMNS)]) == COLUMNS else _OLD_COLUMNS
    extra = header[len(base):]
    if extra[-1:] == [UNIT_COLUMN]:
        extra = extra[:-1]
    if extra[-len(CADENCE_COLUMNS):] == list(CADENCE_COLUMNS):
        extra = extra[:-len(CADENCE_COLUMNS)]
    if tuple(header[:len(base)]) != base or extra not in ([], ["confidence"]):
        raise ValueError(f"{path}: header {','.join(header)!r} is not a decode CSV header "
                         f"({','.join(COLUMNS)}[,confidence])")
    out = {}
    for j, name in enumerate(header):
        try:
            vals = [r[j] for r in rows[1:]]
            if name == UNIT_COLUMN:
                out[name] = np.array(vals, dtype=str)
            elif name in INT_COLUMNS:
                out[name] = np.array([int(v) for v in vals], dtype=np.int64)
            else:
                out[name] = np.array([float(v) for v in vals], dtype=float)
        except (ValueError, IndexError):
            raise ValueError(f"{path}: column {name!r} has a malformed value") from None
    return out
