"""Body volume around the 13 joints: each body part is the convex hull of a few spheres.

A limb is the hull of two spheres (a tapered capsule), the torso the hull of
five, the head of two (a vertical ellipsoid-like capsule), a foot of three
(ankle, heel, toe: a foot stands flat on its sole, with the heel behind the
ankle, and pitches about its ball as the heel rises).  Projecting the
sphere surface points through a pinhole camera and taking the 2-D convex
hull gives the part's true perspective outline — a camera above the walker
sees the head larger and the feet smaller, as the paper corrects for.

Works for any (T, 13, 3) motion: feet (toes), the pelvis and the neck are
derived from the joints and the walking direction.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# part name, colour group, anchors (see _anchors), radii (m, for a 1.75 m build)
_PARTS = (
    ("torso", "shirt", ("l_hip_out", "r_hip_out", "l_shoulder", "r_shoulder", "chest"),
     (0.095, 0.095, 0.065, 0.065, 0.115)),
    ("l_thigh", "trousers", ("l_hip", "l_knee"), (0.080, 0.058)),
    ("r_thigh", "trousers", ("r_hip", "r_knee"), (0.080, 0.058)),
    ("l_shank", "trousers", ("l_knee", "l_ankle"), (0.056, 0.042)),
    ("r_shank", "trousers", ("r_knee", "r_ankle"), (0.056, 0.042)),
    ("l_foot", "shoes", ("l_ankle", "l_heel", "l_toe"), (0.042, 0.036, 0.030)),
    ("r_foot", "shoes", ("r_ankle", "r_heel", "r_toe"), (0.042, 0.036, 0.030)),
    ("l_upper_arm", "shirt", ("l_shoulder", "l_elbow"), (0.050, 0.040)),
    ("r_upper_arm", "shirt", ("r_shoulder", "r_elbow"), (0.050, 0.040)),
    ("l_forearm", "shirt", ("l_elbow", "l_hand"), (0.040, 0.036)),
    ("r_forearm", "shirt", ("r_elbow", "r_hand"), (0.040, 0.036)),
    ("neck", "skin", ("neck", "chin"), (0.050, 0.050)),
    ("head", "hair", ("chin", "crown"), (0.085, 0.085)),
)
PART_NAMES = tuple(p[0] for p in _PARTS)
_LOOSE = {"torso", "l_thigh", "r_thigh", "l_upper_arm", "r_upper_arm", "l_forearm", "r_forearm",
          "l_shank", "r_shank"}
_MAX_ANCHORS = 5
#: ankle joint height / stature with the foot flat (the walker's ``ankle_frac``)
ANKLE_HEIGHT_FRAC = 0.040
#: the foot's greatest pitch (heel up, toes down) and the ball's place on the foot
MAX_FOOT_PITCH_DEG = 40.0
BALL_FRAC = 0.55


def _sphere_points(n: int = 40) -> np.ndarray:
    """(n, 3) Fibonacci points on the unit sphere, pushed out so their hull covers it."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    r = np.sqrt(1 - z ** 2)
    a = np.pi * (1 + 5 ** 0.5) * i
    pts = np.stack([r * np.cos(a), r * np.sin(a), z], -1)
    # mean angular spacing → polygon inradius deficit; cover the true outline
    spacing = np.sqrt(4 * np.pi / n)
    return pts / np.cos(spacing / 2)


SPHERE = _sphere_points()


@dataclass(frozen=True)
class BodyShape:
    """Per-part sphere radii (n_parts, 5) in metres for one subject."""

    radii: np.ndarray
    foot_length: float
    head_half_height: float
    ankle_height: float = 0.07      # m, ankle joint above the ground with the foot flat

    @classmethod
    def for_subject(cls, height: float = 1.75, thickness: float = 1.0, looseness: float = 0.0,
                    foot_length: float | None = None) -> "BodyShape":
        sc = height / 1.75
        radii = np.zeros((len(_PARTS), _MAX_ANCHORS))
        for i, (name, _, anchors, r) in enumerate(_PARTS):
            r = np.asarray(r, float) * sc
            if name not in ("head", "neck"):
                r = r * thickness
            if name in _LOOSE:
                r = r * (1 + looseness)
            idx = np.arange(_MAX_ANCHORS) % len(anchors)
            radii[i] = r[idx]
        return cls(radii, 0.145 * height if foot_length is None else foot_length, 0.035 * sc,
                   ANKLE_HEIGHT_FRAC * height)


def _anchors(joints: np.ndarray, heading: np.ndarray, shape: BodyShape) -> dict:
    """Named anchor points (T, 3) derived from joints (T, 13, 3) and heading (T,)."""
    j = joints
    fwd = np.stack([np.cos(heading), np.sin(heading), np.zeros_like(heading)], -1)
    up = np.array([0.0, 0.0, 1.0])
    a = {"l_ankle": j[:, 0], "r_ankle": j[:, 1], "l_knee": j[:, 2], "r_knee": j[:, 3],
         "l_hip": j[:, 4], "r_hip": j[:, 5], "l_hand": j[:, 6], "r_hand": j[:, 7],
         "l_elbow": j[:, 8], "r_elbow": j[:, 9], "l_shoulder": j[:, 10], "r_shoulder": j[:, 11]}
    hip_c = (j[:, 4] + j[:, 5]) / 2
    sh_c = (j[:, 10] + j[:, 11]) / 2
    a["l_hip_out"] = j[:, 4] + 0.45 * (j[:, 4] - hip_c)
    a["r_hip_out"] = j[:, 5] + 0.45 * (j[:, 5] - hip_c)
    a["chest"] = hip_c + 0.68 * (sh_c - hip_c)
    for side, k in (("l", 0), ("r", 1)):
        heel, toe = _foot_points(j[:, k], hip_c, fwd, shape)
        a[f"{side}_heel"], a[f"{side}_toe"] = heel, toe
    head = j[:, 12]
    a["crown"] = head + shape.head_half_height * up
    a["chin"] = head - shape.head_half_height * up
    a["neck"] = sh_c
    return a


def _foot_points(ankle, hip_c, fwd, shape: BodyShape):
    """Heel and toe sphere centres (T, 3) of a foot from its ankle joint (T, 3).

    Flat, the sole rests on the ground with the ankle ``shape.ankle_height``
    up, the heel just behind the ankle and the toe ``0.7 × foot_length``
    ahead.  A raised ankle pitches the foot about its ball (heel rise and
    roll-off: the ball stays down) — as far as ``MAX_FOOT_PITCH_DEG`` for a
    foot behind the hips (pre-swing, early swing), flat for one ahead of
    them (late swing, landing) — and lifts it when the ball cannot stay down.
    """
    L, a0 = shape.foot_length, shape.ankle_height
    r_heel, r_toe = shape.radii[PART_NAMES.index("l_foot")][1:3]
    ball = BALL_FRAC * L
    R, alpha = np.hypot(ball, a0), np.arctan2(a0, ball)
    z = ankle[:, 2]
    pitch = np.arcsin(np.clip(z / R, -1.0, 1.0)) - alpha
    behind = np.sum((ankle - hip_c)[:, :2] * fwd[:, :2], -1)
    limit = np.deg2rad(MAX_FOOT_PITCH_DEG) * np.clip(-behind / (0.25 * L / 0.254), 0.0, 1.0)
    pitch = np.clip(pitch, 0.0, limit)[:, None]
    up = np.array([0.0, 0.0, 1.0])

    def place(x, zf):
        # (x forward, zf up) relative to the ankle on the flat foot, pitched heel-up
        return ankle + (x * np.cos(pitch) + zf * np.sin(pitch)) * fwd + \
            (-x * np.sin(pitch) + zf * np.cos(pitch)) * up
    heel = place(-0.16 * L, r_heel - a0)
    toe = place(0.70 * L, r_toe - a0)
    # neither goes through the ground (a recording's ankle may sit low)
    heel[:, 2] = np.maximum(heel[:, 2], r_heel)
    toe[:, 2] = np.maximum(toe[:, 2], r_toe)
    return heel, toe


def part_spheres(joints: np.ndarray, heading: np.ndarray, shape: BodyShape):
    """Sphere centres (T, n_parts, 5, 3) and radii (n_parts, 5) of every body part."""
    joints = np.asarray(joints, float)
    if joints.ndim != 3 or joints.shape[1:] != (13, 3):
        raise ValueError(f"joints must have shape (T, 13, 3), got {joints.shape}")
    a = _anchors(joints, np.asarray(heading, float), shape)
    centres = np.empty((joints.shape[0], len(_PARTS), _MAX_ANCHORS, 3))
    for i, (_, _, anchors, _) in enumerate(_PARTS):
        for k in range(_MAX_ANCHORS):
            centres[:, i, k] = a[anchors[k % len(anchors)]]
    return centres, shape.radii


def part_points(centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Surface sample points (…, n_parts, 5·n_sphere, 3) of the part spheres."""
    pts = centres[..., None, :] + radii[..., None, None] * SPHERE
    return pts.reshape(pts.shape[:-3] + (-1, 3))


def part_colour_groups() -> tuple:
    return tuple(p[1] for p in _PARTS)
