"""Ground truth for recorded motions: phase from the feet, heading from the hips.

Method (documented because a recorded motion carries no gait phase):

1. **Heading** — the hip line (right hip → left hip) on the ground, turned
   90° clockwise, points forward.  Pelvic rotation makes it oscillate by a
   few degrees within each stride, so the unit vectors are averaged over
   one gait cycle (a centred window of ``fps / cadence`` frames; about one
   second before the cadence is known) before taking the angle.
2. **Gait events** by the coordinate-based method of Zeni et al. (2008):
   each foot's position relative to the pelvis (the hip midpoint) is
   projected on the walking direction (the hip-line heading *at that
   frame*, so the method holds on curves and turns).  A **heel strike**
   is where the foot is furthest ahead of the pelvis, a **toe-off** where
   it is furthest behind; both are located to sub-frame precision by a
   parabola through the extreme sample and its neighbours.  Extremes are
   kept only if they stand out of the signal by a share of its typical
   stride excursion (``prominence``) and are at least a third of a typical
   cycle apart, so that wobble in a turn is not taken for a step.  The
   older height threshold (contact at 10 % of the swing height) took
   foot-flat on some strides and heel contact on others, up to a third of
   a cycle late.
3. **Phase** — DESIGN.md: **left** heel strikes are φ = 0 (integer
   cycles), right strikes φ = 0.5; between consecutive strikes (of either
   foot, in time order) the phase grows linearly.  Before the first and
   after the last strike it is extrapolated at the rate of the nearest
   interval.  Consecutive strikes of the same foot (a missed strike of the
   other) span a whole cycle.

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


def _parabolic_peak(x: np.ndarray, i: int) -> float:
    """Sub-sample position of the extreme at sample ``i`` (parabola through i−1, i, i+1)."""
    if i <= 0 or i >= len(x) - 1:
        return float(i)
    a, b, c = x[i - 1], x[i], x[i + 1]
    den = a - 2 * b + c
    return float(i) if den == 0 else float(i + np.clip(0.5 * (a - c) / den, -0.5, 0.5))


def foot_forward_offset(joints: np.ndarray, fps: float, foot: int,
                        heading: np.ndarray | None = None) -> np.ndarray:
    """(T,) the foot's position ahead of the pelvis along the walking direction (m).

    ``foot`` is the joint index (0 left, 1 right); the pelvis is the hip
    midpoint; the direction is ``heading`` (T,) radians, default the
    hip-line heading of :func:`heading_from_hips`.
    """
    joints = np.asarray(joints, float)
    if heading is None:
        heading = heading_from_hips(joints, fps)
    pelvis = (joints[:, 4, :2] + joints[:, 5, :2]) / 2
    rel = joints[:, foot, :2] - pelvis
    return rel[:, 0] * np.cos(heading) + rel[:, 1] * np.sin(heading)


def extremes(signal: np.ndarray, fps: float, *, prominence: float = 0.3,
             kind: str = "max") -> np.ndarray:
    """Sub-frame times (frame units) of the stride maxima (or minima) of ``signal`` (T,).

    A candidate must stand out by ``prominence`` × the signal's robust range
    (5th to 95th percentile: one stride's excursion) and be at least a third
    of the typical cycle (median spacing of the candidates) from the next.
    """
    from scipy.signal import find_peaks
    x = _smooth(np.asarray(signal, float), max(int(round(fps / 30.0)) | 1, 1))
    if kind == "min":
        x = -x
    elif kind != "max":
        raise ValueError(f"kind must be 'max' or 'min', got {kind!r}")
    if len(x) < 3 or not np.ptp(x) > 0:
        return np.zeros(0)
    # a stride's excursion: the signal's robust range (the foot swings from
    # behind the pelvis to ahead of it once per cycle)
    typical = float(np.percentile(x, 95) - np.percentile(x, 5))
    cand, _ = find_peaks(x, prominence=prominence * typical)
    if len(cand) >= 3:
        cycle = float(np.median(np.diff(cand)))
        cand, _ = find_peaks(x, prominence=prominence * typical, distance=max(int(cycle / 3), 1))
    return np.asarray([_parabolic_peak(x, int(i)) for i in cand])


def gait_events(joints: np.ndarray, fps: float, heading: np.ndarray | None = None) -> dict:
    """Heel strikes and toe-offs of both feet, in frame units (Zeni et al. 2008).

    Returns a dict of 1-D arrays: ``left_strike``, ``right_strike`` (foot
    furthest ahead of the pelvis) and ``left_toe_off``, ``right_toe_off``
    (furthest behind).
    """
    joints = np.asarray(joints, float)
    if heading is None:
        heading = heading_from_hips(joints, fps)
    out = {}
    for name, j in (("left", 0), ("right", 1)):
        f = foot_forward_offset(joints, fps, j, heading)
        out[f"{name}_strike"] = extremes(f, fps, kind="max")
        out[f"{name}_toe_off"] = extremes(f, fps, kind="min")
    return out


def phase_from_events(left: np.ndarray, right: np.ndarray, n_frames: int) -> np.ndarray:
    """(T,) phase in cycles from strike times: left = integer, right = +0.5 (DESIGN.md)."""
    ev = sorted([(float(t), 0) for t in left] + [(float(t), 1) for t in right])
    if len(ev) < 2:
        return np.full(n_frames, np.nan)
    times, phases = [ev[0][0]], [0.0 if ev[0][1] == 0 else 0.5]
    for (t, foot), (_, prev) in zip(ev[1:], ev[:-1]):
        if t <= times[-1]:
            continue                               # two events at one instant: keep the first
        times.append(t)
        phases.append(phases[-1] + (0.5 if foot != prev else 1.0))
    if len(times) < 2:
        return np.full(n_frames, np.nan)
    times, phases = np.asarray(times), np.asarray(phases)
    f = np.arange(n_frames, dtype=float)
    phase = np.interp(f, times, phases)
    r0 = (phases[1] - phases[0]) / (times[1] - times[0])
    r1 = (phases[-1] - phases[-2]) / (times[-1] - times[-2])
    phase = np.where(f < times[0], phases[0] + (f - times[0]) * r0, phase)
    phase = np.where(f > times[-1], phases[-1] + (f - times[-1]) * r1, phase)
    return phase


def phase_from_feet(joints: np.ndarray, fps: float, heading: np.ndarray | None = None) -> np.ndarray:
    """(T,) gait phase in cycles (left strike = integer, right = +0.5), NaN if < 2 strikes."""
    ev = gait_events(joints, fps, heading)
    return phase_from_events(ev["left_strike"], ev["right_strike"], np.asarray(joints).shape[0])


#: Head-joint height above the shoulder line, as a share of stature, below
#: which a recording's head joint is taken to be the base of the skull (BVH
#: "Head") rather than the head's centre (DESIGN.md, the walker: 0.117).
SKULL_BASE_BELOW = 0.085
_HEAD_CENTRE_ABOVE_SHOULDERS = 0.935 - 0.818      # the walker's proportions


def recorded_stature(joints: np.ndarray) -> float:
    """Stature (m) of a recorded walker from its hip height (hip joints ≈ 0.53 of stature).

    The hips, not the head joint, because recordings disagree on where
    the head joint is (BVH skeletons put it at the base of the skull); the
    factor 0.99 allows for the slightly bent stance leg of walking.
    """
    j = np.asarray(joints, float)
    hip = np.median((j[:, 4, 2] + j[:, 5, 2]) / 2)          # ground is z = 0 (DESIGN.md)
    return float(hip / (0.53 * 0.99))


#: Ankle-joint height above the ground with the foot flat, as a share of
#: stature (the walker's ``ankle_frac``; the lateral malleolus is at about
#: 0.039 of stature, Drillis & Contini 1966).
ANKLE_HEIGHT_FRAC = 0.040
_HIP_SHARE = 0.53 * 0.99               # hip joints / stature in walking (recorded_stature)


def ankles_above_ground(joints: np.ndarray) -> tuple[np.ndarray, bool]:
    """Joints lifted so the ankle joints stand at the ankle's height, if the ground is at them.

    Motion converted from BVH often has its ground at the ankle *joints*
    (the skeleton's lowest joints), which leaves the drawn feet half
    underground and makes the body, and the stature estimated from the
    hips, about 4 % short.  If the stance ankles (5th percentile of the
    ankle heights) sit below half the expected ankle height, the whole
    motion is lifted to put them at ``ANKLE_HEIGHT_FRAC`` × stature (stature
    from the lifted hips).  Returns ``(joints, lifted)``.
    """
    j = np.array(joints, float)
    floor = float(np.percentile(j[:, :2, 2], 5))
    hip = float(np.median((j[:, 4, 2] + j[:, 5, 2]) / 2))
    a = ANKLE_HEIGHT_FRAC / _HIP_SHARE
    if floor >= 0.5 * a * (hip - floor):
        return j, False
    # lift l: floor + l = a · (hip + l)
    lift = (a * hip - floor) / (1 - a)
    j[..., 2] += lift
    return j, True


def head_to_centre(joints: np.ndarray, stature: float | None = None) -> tuple[np.ndarray, bool]:
    """Joints with the head joint moved to the head's centre if it sits at the skull base.

    A recording whose head joint is less than ``SKULL_BASE_BELOW`` × stature
    above the shoulders has it at the base of the skull; the renderer draws
    the head around joint 13 as the head's centre, so the joint is moved up
    along the shoulders→head direction to the walker's proportion (0.117 ×
    stature).  Returns ``(joints, moved)``.
    """
    j = np.array(joints, float)
    H = recorded_stature(j) if stature is None else float(stature)
    sh = (j[:, 10] + j[:, 11]) / 2
    up = j[:, 12] - sh
    above = float(np.median(up[:, 2])) / H
    if above >= SKULL_BASE_BELOW:
        return j, False
    norm = np.maximum(np.linalg.norm(up, axis=-1, keepdims=True), 1e-6)
    j[:, 12] = sh + up / norm * (_HEAD_CENTRE_ABOVE_SHOULDERS * H)
    return j, True


def motion_from_joints(joints: np.ndarray, fps: float) -> Motion:
    """A :class:`Motion` from recorded joints: phase from the feet, heading from the hips."""
    joints = np.asarray(joints, float)
    heading0 = heading_from_hips(joints, fps)
    phase = phase_from_feet(joints, fps, heading0)
    cadence_frames = np.nan
    if np.all(np.isfinite(phase)) and phase[-1] > phase[0]:
        cadence_frames = (len(phase) - 1) / (phase[-1] - phase[0])   # frames per cycle
    window = cadence_frames / fps if np.isfinite(cadence_frames) else 1.0
    heading = heading_from_hips(joints, fps, window_s=window)
    position = (joints[:, 4, :2] + joints[:, 5, :2]) / 2
    return Motion(joints=joints, fps=float(fps), phase=phase, heading=heading, position=position)
