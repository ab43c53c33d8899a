"""Ground truth for recorded motions: phase from the feet, heading from the hips.

Method (documented because a recorded motion carries no gait phase):

1. **Heading** — the hip line (right hip → left hip) on the ground, turned
   90° clockwise, points forward.  Pelvic rotation makes it oscillate by a
   few degrees within each stride, so the unit vectors are averaged over
   one gait cycle (a centred window of ``fps / cadence`` frames; about one
   second before the cadence is known) before taking the angle.
2. **Foot strikes** — each foot's height above its own lowest level is
   lightly smoothed (≈ 33 ms); the foot is *in swing* while it is above
   30 % of its typical swing height (the median of its per-swing peaks).
   A strike is where the foot, after such a swing, first comes down to
   10 % of that height (contact), located to sub-frame precision by linear
   interpolation.  Swings shorter than 0.15 s are ignored (jitter).
3. **Phase** — right strikes are φ = 0 (integer cycles), left strikes
   φ = 0.5; between consecutive strikes (of either foot, in time order)
   the phase grows linearly.  Before the first and after the last strike
   it is extrapolated at the rate of the nearest interval.  Consecutive
   strikes of the same foot (a missed strike of the other) span half a
   cycle each way through an interpolated midpoint.

On the built-in walker this recovers the true phase within a few
hundredths of a cycle (``tests/test_synth_motion.py``).
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from hmmgait.errors import HmmgaitError, reading
from hmmgait.synth.walker import Motion


def load_motion(path) -> tuple[np.ndarray, float]:
    """``joints`` (T, 13, 3) and ``fps`` from an ``.npz`` motion file (no pickle)."""
    if Path(path).is_file() and not zipfile.is_zipfile(path):
        raise HmmgaitError(f"{path}: not a readable .npz motion file (not an .npz archive; "
                           f"expected arrays 'joints' (T, 13, 3) and 'fps')")
    with reading(path, ".npz motion file (arrays 'joints' (T, 13, 3) and 'fps')"):
        with np.load(path, allow_pickle=False) as d:
            if "joints" not in d or "fps" not in d:
                raise HmmgaitError(f"{path}: a motion file needs arrays 'joints' (T, 13, 3) "
                                   f"and 'fps'; found {sorted(d.keys())}")
            if d["joints"].dtype.kind not in "fiu" or d["fps"].dtype.kind not in "fiu":
                raise HmmgaitError(f"{path}: 'joints' and 'fps' must be real numbers, got "
                                   f"{d['joints'].dtype} and {d['fps'].dtype}")
            joints = np.asarray(d["joints"], float)
            fps = np.asarray(d["fps"], float).ravel()
            if fps.size != 1:
                raise HmmgaitError(f"{path}: 'fps' must be one number, got {fps.size} values")
            fps = float(fps[0])
    if joints.ndim != 3 or joints.shape[1:] != (13, 3) or joints.shape[0] < 2:
        raise HmmgaitError(f"{path}: 'joints' must have shape (T ≥ 2, 13, 3), got {joints.shape}")
    if not np.all(np.isfinite(joints)):
        raise HmmgaitError(f"{path}: 'joints' contains NaN or infinite values")
    if not fps > 0:
        raise HmmgaitError(f"{path}: 'fps' must be > 0, got {fps}")
    return joints, fps


def _smooth(x, n):
    if n <= 1:
        return x
    k = np.ones(n) / n
    pad = n // 2
    xp = np.pad(x, [(pad, n - 1 - pad)] + [(0, 0)] * (x.ndim - 1), mode="edge")
    return np.apply_along_axis(lambda v: np.convolve(v, k, mode="valid"), 0, xp)


def heading_from_hips(joints: np.ndarray, fps: float, window_s: float = 1.0) -> np.ndarray:
    """(T,) forward direction (radians CCW from +x) from the hip line, smoothed over ``window_s``."""
    hip = joints[:, 4, :2] - joints[:, 5, :2]            # right → left
    fwd = np.stack([hip[:, 1], -hip[:, 0]], -1)          # turned 90° clockwise
    fwd /= np.maximum(np.linalg.norm(fwd, axis=-1, keepdims=True), 1e-9)
    n = max(int(round(window_s * fps)) | 1, 1)
    fwd = _smooth(fwd, n)
    return np.unwrap(np.arctan2(fwd[:, 1], fwd[:, 0]))


def foot_strikes(foot_z: np.ndarray, fps: float, threshold: float = 0.3,
                 contact: float = 0.1) -> np.ndarray:
    """Sub-frame strike times (frame units) of one foot from its height (T,).

    Swing = above ``threshold`` × the typical swing peak; the strike is where
    the foot, after a swing, first comes down to ``contact`` × that peak.
    """
    z = _smooth(np.asarray(foot_z, float), max(int(round(fps / 30.0)), 1))   # ≈ 33 ms
    z = z - np.percentile(z, 2)
    peak = max(float(np.percentile(z, 95)), 1e-6)
    for _ in range(2):  # refine the level with the median per-swing peak
        above = z > threshold * peak
        d = np.diff(above.astype(np.int8))
        starts, ends = np.flatnonzero(d == 1) + 1, np.flatnonzero(d == -1)
        peaks = [z[a:b + 1].max() for a in starts for b in ends[ends >= a][:1]]
        if peaks:
            peak = float(np.median(peaks))
    level = contact * peak
    out = []
    for e in ends:
        s_prev = starts[starts <= e]
        begin = s_prev[-1] if s_prev.size else 0
        if e - begin + 1 < 0.15 * fps:
            continue                                   # jitter, not a swing
        k = e
        while k + 1 < len(z) and z[k + 1] > level and k - e < 0.3 * fps:
            k += 1
        if k + 1 >= len(z):
            continue
        z0, z1 = z[k], z[k + 1]
        frac = (z0 - level) / (z0 - z1) if z0 > z1 else 0.0
        out.append(k + float(np.clip(frac, 0, 1)))
    return np.asarray(out)


def phase_from_feet(joints: np.ndarray, fps: float) -> np.ndarray:
    """(T,) gait phase in cycles (right strike = integer, left = +0.5), NaN if < 2 strikes."""
    T = joints.shape[0]
    right = foot_strikes(joints[:, 1, 2], fps)
    left = foot_strikes(joints[:, 0, 2], fps)
    ev = sorted([(t, 0) for t in right] + [(t, 1) for t in left])
    if len(ev) < 2:
        return np.full(T, np.nan)
    times, phases = [ev[0][0]], [0.0 if ev[0][1] == 0 else 0.5]
    for (t, foot), (tp, fp) in zip(ev[1:], ev[:-1]):
        step = 0.5 if foot != fp else 1.0
        times.append(t)
        phases.append(phases[-1] + step)
    times, phases = np.asarray(times), np.asarray(phases)
    f = np.arange(T, dtype=float)
    phase = np.interp(f, times, phases)
    r0 = (phases[1] - phases[0]) / (times[1] - times[0])
    r1 = (phases[-1] - phases[-2]) / (times[-1] - times[-2])
    phase = np.where(f < times[0], phases[0] + (f - times[0]) * r0, phase)
    phase = np.where(f > times[-1], phases[-1] + (f - times[-1]) * r1, phase)
    return phase


def motion_from_joints(joints: np.ndarray, fps: float) -> Motion:
    """A :class:`Motion` from recorded joints: phase from the feet, heading from the hips."""
    joints = np.asarray(joints, float)
    phase = phase_from_feet(joints, fps)
    cadence_frames = np.nan
    if np.all(np.isfinite(phase)) and phase[-1] > phase[0]:
        cadence_frames = (len(phase) - 1) / (phase[-1] - phase[0])   # frames per cycle
    window = cadence_frames / fps if np.isfinite(cadence_frames) else 1.0
    heading = heading_from_hips(joints, fps, window_s=window)
    position = (joints[:, 4, :2] + joints[:, 5, :2]) / 2
    return Motion(joints=joints, fps=float(fps), phase=phase, heading=heading, position=position)
