"""Sagittal joint angles of a motion, binned by each limb's own gait phase.

Used to compare the walker's kinematics with motion capture and with
published normative curves (:data:`hmmgait.synth.walker.NORMATIVE_KNEE_DEG`).

* knee flexion: the angle between the thigh (hip → knee) and the shank
  (knee → ankle), 0° straight;
* thigh angle: the thigh's inclination from the vertical in the walking
  direction, forward positive (Perry & Burnfield's sagittal "hip" angle).

A limb's own cycle starts at its heel strike: the left limb's phase is φ,
the right limb's φ − ½ (DESIGN.md: right strike at φ = 0.5).  Both limbs are
averaged into one curve per bin.
"""
from __future__ import annotations

import numpy as np

_LEGS = {"left": (4, 2, 0), "right": (5, 3, 1)}      # hip, knee, ankle joint indices


def joint_angles(joints: np.ndarray, heading: np.ndarray) -> dict:
    """Knee flexion and thigh angle (degrees, (T,) each) of both legs.

    Parameters
    ----------
    joints : (T, 13, 3) metres, DESIGN.md joint order.
    heading : (T,) walking direction, radians counter-clockwise from +x.

    Returns
    -------
    dict with ``left_knee``, ``right_knee``, ``left_thigh``, ``right_thigh``.
    """
    J = np.asarray(joints, float)
    h = np.asarray(heading, float)
    fwd = np.stack([np.cos(h), np.sin(h), np.zeros_like(h)], -1)
    out = {}
    for side, (hip, knee, ankle) in _LEGS.items():
        thigh = J[:, knee] - J[:, hip]
        shank = J[:, ankle] - J[:, knee]
        cos = np.sum(thigh * shank, -1) / (np.linalg.norm(thigh, axis=-1)
                                           * np.linalg.norm(shank, axis=-1))
        out[f"{side}_knee"] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        out[f"{side}_thigh"] = np.degrees(np.arctan2(np.sum(thigh * fwd, -1), -thigh[:, 2]))
    return out


def phase_binned(phase: np.ndarray, values: np.ndarray, n_bins: int = 20) -> np.ndarray:
    """(n_bins,) mean of ``values`` (T,) in equal bins of φ = phase mod 1 (NaN where empty)."""
    b = np.minimum((np.mod(np.asarray(phase, float), 1.0) * n_bins).astype(int), n_bins - 1)
    v = np.asarray(values, float)
    return np.array([v[b == i].mean() if np.any(b == i) else np.nan for i in range(n_bins)])


def limb_cycle_curves(joints: np.ndarray, heading: np.ndarray, phase: np.ndarray,
                      n_bins: int = 20) -> dict:
    """Knee and thigh curves (degrees, (n_bins,)) over the limb's own cycle, both legs averaged.

    ``phase`` (T,) is the gait phase in cycles (left strike at integers).
    Bin i covers limb-cycle positions [i, i + 1) / n_bins.
    """
    a = joint_angles(joints, heading)
    phase = np.asarray(phase, float)
    return {k: 0.5 * (phase_binned(phase, a[f"left_{k}"], n_bins)
                      + phase_binned(phase - 0.5, a[f"right_{k}"], n_bins))
            for k in ("knee", "thigh")}


def walker_curves(subject, n_bins: int = 20, cycles: int = 4, samples_per_cycle: int = 200) -> dict:
    """:func:`limb_cycle_curves` of the walker ``subject`` on a straight line (exact phase)."""
    from hmmgait.synth.walker import local_walk
    phase = np.arange(cycles * samples_per_cycle) / float(samples_per_cycle)
    J = local_walk(phase, subject)
    return limb_cycle_curves(J, np.zeros(len(phase)), phase, n_bins)


def motion_curves(joints: np.ndarray, fps: float, n_bins: int = 20) -> dict:
    """:func:`limb_cycle_curves` of recorded joints (phase from the heel strikes, heading from the hips)."""
    from hmmgait.synth.motion import motion_from_joints
    m = motion_from_joints(joints, fps)
    return limb_cycle_curves(m.joints, m.heading, m.phase, n_bins)


def rms_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Root-mean-square difference over the bins both curves have (degrees)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    return float(np.sqrt(np.mean((a[ok] - b[ok]) ** 2)))
