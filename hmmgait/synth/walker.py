"""A parametric human walker: 13 joints driven by gait kinematics.

The walker is built in a *local straight-walk frame* (u forward along the
path's arc length, w to the walker's left, z up, metres) and then bent onto
a ground path (:mod:`hmmgait.synth.paths`) by the curvilinear map
``world_xy = path(u) + w · left_normal(u)``.  A stance foot therefore stays
planted on the ground (its u does not change while the pelvis moves on at
speed v = step length × cadence), on straight lines and on curves alike.

Kinematics (phase φ ∈ [0, 1): **left**-foot strike at 0, right strike at
0.5, DESIGN.md — P1 = left heel strike; the feet land at φ =
:data:`LANDING_PHASE` and 0.5 + that).  The body is built on the
internal right-strike cycle c = φ + ½, so the couplings below are stated
for the right strike:

* feet: stance (fraction β ≈ 0.6 of the cycle) planted, then the heel
  rises and the ankle rolls forward over the forefoot; swing moves the
  foot one stride forward with a minimum-jerk profile and an early
  clearance peak;
* knees: two-link inverse kinematics from hip to ankle, bending forward —
  knee flexion, with its swing peak, follows from the foot path;
* pelvis: height limited by the loaded leg's reach (the vertical bob of
  walking emerges from it; a pre-swing foot rolls onto its toe instead),
  lateral sway over the stance leg, transverse rotation (right hip forward
  at right strike) and obliquity (swing-side hip drops);
* trunk: slight forward lean, counter-rotation of the thorax, leaning into
  turns by atan(v²κ/g) and twisting slightly towards the turn;
* arms swing opposite to the legs (left arm forward at right strike), elbow
  flexing more on the forward swing.

Joint order (DESIGN.md): 0 left foot, 1 right foot, 2 left knee, 3 right
knee, 4 left hip, 5 right hip, 6 left hand, 7 right hand, 8 left elbow,
9 right elbow, 10 left shoulder, 11 right shoulder, 12 head (centre).
"""
from __future__ import annotations

from dataclasses import dataclass, asdict, replace

import numpy as np

JOINT_NAMES = ("left_foot", "right_foot", "left_knee", "right_knee", "left_hip",
               "right_hip", "left_hand", "right_hand", "left_elbow", "right_elbow",
               "left_shoulder", "right_shoulder", "head")
N_JOINTS = 13
GRAVITY = 9.81
TURN_LEAN_SHARE = 0.5


@dataclass(frozen=True)
class Subject:
    """Body and gait parameters of one walker (SI units, angles in degrees).

    Segment lengths are fractions of ``height`` (adult anthropometric
    proportions); thicknesses are radii in metres for a 1.75 m person and
    scale with height.

    ``legs`` names the leg model (:data:`LEG_MODELS`):

    * ``"classic"`` (default, :data:`CLASSIC_LEGS`): Perry & Burnfield's
      normative knee/thigh targets, the landing foot half a step ahead of
      the pelvis, the trailing heel flat until the leg's reach needs it to
      rise, roll-off up to 60°.  The walker the default bank is trained on.
    * ``"person"`` (:data:`PERSON_LEGS`, opt-in): the walker's own targets
      between the norm and the shared captures (more stance flexion, swing
      peak 68° at 0.70), landing 0.44 of a step ahead, a heel rise from
      terminal stance (16° at the other foot's contact) with the pelvis
      tapering down to the landing height, roll-off up to 70°.  Closer to
      the captures' knees, but as the bank's walker it costs the s2 view
      and the straight capture's pose (docs/synth.md).
    """

    height: float = 1.75
    hip_frac: float = 0.53          # hip joint height / height
    knee_frac: float = 0.285
    ankle_frac: float = 0.040
    shoulder_frac: float = 0.818
    upper_arm_frac: float = 0.186
    forearm_frac: float = 0.17      # elbow to the palm
    hip_half_width: float = 0.085   # m, hip joint centres from the midline
    shoulder_half_width: float = 0.19
    foot_length: float = 0.25
    thickness: float = 1.0          # limb radius scale (build)
    looseness: float = 0.0          # clothing looseness (0 tight … 0.3 loose)
    cadence: float = 110.0          # steps per minute
    step_length: float = 0.70       # m (heel to heel of opposite feet)
    stance_fraction: float = 0.60
    arm_swing_deg: float = 20.0
    pelvis_rotation_deg: float = 4.0
    pelvis_obliquity_m: float = 0.012
    lateral_sway_m: float = 0.02
    trunk_lean_deg: float = 3.0
    clearance_m: float = 0.05
    step_width_frac: float = 0.6    # feet's lateral offset from the midline / hip half-width
    elbow_flex_deg: float = 20.0    # resting elbow flexion (more when walking fast)
    arm_centre_deg: float = 0.0     # mean forward angle of the upper arm (negative: held back)
    arm_lead: float = 0.0           # cycles by which the arm swing leads the opposite leg
    swing_skew: float = 1.0         # < 1: the swing foot moves forward early, lands slowly
    leg_extension: float = 0.985    # pelvis height / full leg reach in stance (knee flexion)
    arm_abduction_deg: float = 9.0  # upper arm and forearm out from the body's side plane
    elbow_swing_flex_deg: float = 0.0   # extra elbow flexion at the front of the arm swing
    legs: str = "classic"           # leg model: "classic" or "person" (LEG_MODELS)

    @property
    def speed(self) -> float:
        """Walking speed in m/s (step length × cadence)."""
        return self.step_length * self.cadence / 60.0

    @property
    def cycle_rate(self) -> float:
        """Gait cycles per second (two steps per cycle)."""
        return self.cadence / 120.0

    @property
    def scale(self) -> float:
        return self.height / 1.75

    def __post_init__(self):
        leg_model(self)                 # an unknown leg model fails here, by name

    def to_dict(self) -> dict:
        """Fields as JSON-ready values: numbers as float, ``legs`` as its name."""
        return {k: v if isinstance(v, str) else float(v) for k, v in asdict(self).items()}


def draw_subject(rng: np.random.Generator, *, cadence_range=(100.0, 120.0)) -> Subject:
    """A random adult: height 1.55–1.95 m, proportions, build, cadence, step.

    Step length scales with leg length (≈ 0.41 × height) and slightly with
    cadence, as in adult walking.
    """
    height = float(rng.uniform(1.55, 1.95))
    cadence = float(rng.uniform(*cadence_range))
    step = 0.41 * height * (1 + 0.004 * (cadence - 110)) * float(rng.uniform(0.92, 1.08))
    return Subject(
        height=height,
        hip_frac=float(rng.uniform(0.51, 0.55)),
        knee_frac=float(rng.uniform(0.275, 0.295)),
        shoulder_frac=float(rng.uniform(0.80, 0.83)),
        upper_arm_frac=float(rng.uniform(0.175, 0.195)),
        forearm_frac=float(rng.uniform(0.16, 0.18)),
        hip_half_width=0.085 * height / 1.75 * float(rng.uniform(0.9, 1.1)),
        shoulder_half_width=0.19 * height / 1.75 * float(rng.uniform(0.9, 1.1)),
        foot_length=0.145 * height * float(rng.uniform(0.95, 1.05)),
        thickness=float(rng.uniform(0.85, 1.2)),
        looseness=float(rng.uniform(0.0, 0.3)),
        cadence=cadence,
        step_length=float(step),
        stance_fraction=float(rng.uniform(0.58, 0.62)),
        arm_swing_deg=float(rng.uniform(14.0, 26.0)),
        pelvis_rotation_deg=float(rng.uniform(3.0, 6.0)),
        pelvis_obliquity_m=float(rng.uniform(0.008, 0.016)),
        lateral_sway_m=float(rng.uniform(0.015, 0.03)),
        trunk_lean_deg=float(rng.uniform(1.0, 5.0)),
        clearance_m=float(rng.uniform(0.04, 0.07)),
    )


def draw_walker(rng: np.random.Generator, *, speed_range=(0.7, 2.2)) -> Subject:
    """A random adult walking at a random speed, with gait parameters that follow it.

    Real walkers reach higher speeds with both longer steps and a higher
    cadence (step length ∝ v^0.7 at a given stature, from ≈ 0.26 × height
    at 0.7 m/s to ≈ 0.55 × height at 2.2 m/s; cadence ≈ 90–135 steps/min,
    as measured on the figure-8 capture: 0.58 × height at 123), and at higher
    speed spend less of the cycle in stance, swing the arms wider with the
    elbows more bent, lean the trunk further and rotate the pelvis more.
    Body proportions, build and clothing are drawn as in
    :func:`draw_subject`, over wider ranges (slim to broad, tight to loose),
    and so are the step width and each person's deviations from the trends.
    """
    base = draw_subject(rng)
    v = float(rng.uniform(*speed_range))
    x = (v - 0.7) / 1.5                                   # 0 slow … 1 fast
    # a 1.75 m adult's comfortable 1.35 m/s; taller people reach a speed with longer steps
    v_rel = v / (1.35 * base.height / 1.75)
    step = 0.41 * base.height * v_rel ** 0.7 * float(rng.uniform(0.92, 1.08))
    sc = base.height / 1.75
    return replace(
        base,
        hip_half_width=float(rng.uniform(0.08, 0.11)) * sc,
        shoulder_half_width=float(rng.uniform(0.15, 0.21)) * sc,
        thickness=float(rng.uniform(0.85, 1.35)),
        looseness=float(rng.uniform(0.0, 0.4)),
        cadence=60.0 * v / step,
        step_length=float(step),
        stance_fraction=float(np.clip(0.64 - 0.06 * x + rng.normal(0, 0.01), 0.55, 0.67)),
        arm_swing_deg=float(np.clip(12 + 20 * x + rng.normal(0, 5), 5, 40)),
        elbow_flex_deg=float(np.clip(15 + 35 * x + rng.normal(0, 12), 5, 80)),
        arm_centre_deg=float(rng.uniform(-15.0, 5.0)),
        arm_lead=float(rng.uniform(0.0, 0.15)),
        swing_skew=float(rng.uniform(0.6, 1.0)),
        leg_extension=float(rng.uniform(0.965, 0.985)),
        pelvis_rotation_deg=float(np.clip(3 + 6 * x + rng.normal(0, 1.5), 1, 12)),
        trunk_lean_deg=float(np.clip(2 + 5 * x + rng.normal(0, 1.5), 0, 10)),
        lateral_sway_m=float(rng.uniform(0.01, 0.035)),
        clearance_m=float(rng.uniform(0.03, 0.08)),
        # step width (ankle to ankle) 0.05–0.16 m: adults walk with their feet
        # about 0.1 m apart, closer than their hip joints (0.16–0.22 m)
        step_width_frac=float(rng.uniform(0.3, 0.85)),
    )


#: The training draw of the upper body and build (:func:`draw_build`), at 1.75 m
#: (scaled with height): joint centres from the midline, arm segment
#: fractions of height, abduction (degrees).  Down to the shared straight
#: capture's narrow 0.10 m shoulders and 0.065 m hips (at its 1.59 m), its
#: short arms (0.153 / 0.14 of height) and its 17–19° abduction.
BUILD_SHOULDER_HALF_WIDTH = (0.10, 0.21)
BUILD_HIP_HALF_WIDTH = (0.065, 0.11)
BUILD_UPPER_ARM_FRAC = (0.15, 0.195)
BUILD_FOREARM_FRAC = (0.14, 0.18)
BUILD_ABDUCTION_DEG = (5.0, 20.0)
#: added to the walker's speed-driven trunk lean (degrees), then clipped to BUILD_LEAN_DEG
BUILD_LEAN_SHIFT_DEG = (-6.0, 2.0)
BUILD_LEAN_DEG = (-6.0, 10.0)


def draw_build(rng: np.random.Generator, subj: Subject) -> Subject:
    """``subj`` with a random upper body and build for training (issue 20, item 0).

    The bank learns front from back on the walker's silhouettes; drawn only
    around our default build (0.19 m shoulders, arms hanging 9° out, the
    elbow bent 20° throughout the swing) it read a real walker's back —
    narrow shoulders, arms out at 17–19°, elbow straight behind the body
    and bent 50–60° in front — as a front.  Shoulder and hip widths, arm
    lengths and abduction are drawn over ``BUILD_*``; the arm swing is
    widened by up to 1.8× (the capture swings ±36°); half the walkers bend
    the elbow with the swing as the capture does (2–10° resting, 30–60°
    more at the front), the others keep their drawn elbow flexion.  The
    trunk lean, which :func:`draw_walker` ties to speed (0–10° forward), is
    shifted by ``BUILD_LEAN_SHIFT_DEG`` (the capture leans 4° back; the
    end-on test walkers the bank reads backwards, away seeds 4 and 7, are
    slow and upright), so a lean seen from an elevated camera is no front
    or back cue.  Leg kinematics are not touched.
    """
    sc = subj.height / 1.75
    style = float(rng.uniform(0.0, 1.0))
    elbow, front = subj.elbow_flex_deg, 0.0
    if style < 0.5:
        elbow, front = float(rng.uniform(2.0, 10.0)), float(rng.uniform(30.0, 60.0))
    return replace(
        subj,
        shoulder_half_width=float(rng.uniform(*BUILD_SHOULDER_HALF_WIDTH)) * sc,
        hip_half_width=float(rng.uniform(*BUILD_HIP_HALF_WIDTH)) * sc,
        upper_arm_frac=float(rng.uniform(*BUILD_UPPER_ARM_FRAC)),
        forearm_frac=float(rng.uniform(*BUILD_FOREARM_FRAC)),
        arm_abduction_deg=float(rng.uniform(*BUILD_ABDUCTION_DEG)),
        arm_swing_deg=float(min(subj.arm_swing_deg * rng.uniform(1.0, 1.8), 45.0)),
        elbow_flex_deg=elbow,
        elbow_swing_flex_deg=front,
        trunk_lean_deg=float(np.clip(subj.trunk_lean_deg + rng.uniform(*BUILD_LEAN_SHIFT_DEG),
                                     *BUILD_LEAN_DEG)),
    )


def _minimum_jerk(x):
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x ** 2)


# Normative sagittal joint angles of level walking at a comfortable speed,
# degrees against the limb's own gait cycle (% from its initial contact),
# hand-transcribed (±3°) from Perry J. & Burnfield J. M., *Gait Analysis:
# Normal and Pathological Function*, 2nd ed., SLACK 2010, ch. 4–5: the
# motion at the end of each gait phase (loading response 0–12 %, mid-stance
# to 31 %, terminal stance to 50 %, pre-swing to 62 % = toe-off, initial
# swing to 75 %, mid-swing to 87 %, terminal swing to 100 %).  Knee:
# flexion; thigh: the thigh's angle from the vertical, forward positive
# (Perry's "hip" in the sagittal plane).  Stance points are placed against
# the subject's own stance fraction (0.62 in the source).
NORMATIVE_STANCE_FRACTION = 0.62
NORMATIVE_KNEE_DEG = ((0.00, 5.0), (0.12, 18.0), (0.31, 7.0), (0.50, 5.0), (0.62, 38.0),
                      (0.73, 62.0), (0.87, 25.0), (1.00, 5.0))
NORMATIVE_THIGH_DEG = ((0.00, 20.0), (0.12, 20.0), (0.31, 2.0), (0.50, -18.0), (0.62, -10.0),
                       (0.75, 17.0), (0.87, 25.0), (1.00, 20.0))


# The person legs' own angle targets (:data:`PERSON_LEGS`, opt-in), in the
# same form as the normative tables
# (limb-cycle position, degrees; stance points against a stance of 0.62).
# They follow Perry & Burnfield's shape but sit between that norm and the
# two shared captures (both walk with more knee flexion than the textbook
# adult): a little more flexion at initial contact and in loading response
# and mid-stance, the pre-swing flexion starting earlier (from 0.43), the
# swing peak 0.03 of a cycle earlier (0.70) and higher (68°), and a thigh
# that is not swung past its landing angle in terminal swing (the captures
# hold it: 30–31° / 23–24° from φ 0.85 to the strike; the norm drops
# 25 → 20°; a thigh still rising into the landing also keeps the
# coordinate-based strike where it was, 0.03–0.05 before the landing).
# Measured by experiments/walker_realism.py (docs/synth.md); the captures
# are compared, never fitted.
WALKER_KNEE_DEG = ((0.00, 10.0), (0.14, 22.0), (0.33, 11.0), (0.43, 11.0), (0.50, 19.0),
                   (0.56, 29.0), (0.62, 37.0), (0.70, 68.0), (0.80, 56.0), (0.85, 40.0),
                   (0.90, 20.0), (0.95, 7.0), (1.00, 10.0))
WALKER_THIGH_DEG = ((0.00, 20.0), (0.12, 20.0), (0.31, 2.0), (0.50, -18.0), (0.62, -10.0),
                    (0.75, 12.0), (0.92, 19.0), (1.00, 20.0))


@dataclass(frozen=True)
class LegModel:
    """The leg kinematics a :class:`Subject` walks with (``Subject.legs``).

    ``knee_deg`` / ``thigh_deg``: target tables (limb-cycle position,
    degrees), as :data:`NORMATIVE_KNEE_DEG`.  ``landing_share``: share of
    the step by which the landing foot is ahead of the pelvis (the rest is
    the trailing foot behind it).  ``max_roll_deg``: the trailing foot's
    greatest roll onto its ball before toe-off.  ``heel_rise_deg``: its
    roll at the other foot's initial contact (c = 0.5), risen since
    terminal stance began (:func:`_heel_rise_deg`); 0: the heel stays flat
    until the leg's reach needs it up.  ``terminal_taper_from``: limb-cycle
    position from which the trailing leg lets the pelvis down to the next
    landing height (reached at c = 0.5); None: no taper, the pelvis is held
    at least at that height through terminal stance.
    """

    name: str
    knee_deg: tuple
    thigh_deg: tuple
    landing_share: float
    max_roll_deg: float
    heel_rise_deg: float = 0.0
    terminal_taper_from: float | None = None


#: The default legs (the default bank's walker): Perry & Burnfield's
#: normative targets, landing half a step ahead, the trailing heel flat
#: until the leg's reach lifts it.
CLASSIC_LEGS = LegModel("classic", NORMATIVE_KNEE_DEG, NORMATIVE_THIGH_DEG,
                        landing_share=0.5, max_roll_deg=60.0)
#: Opt-in person-like legs (issue 20 item 1, docs/synth.md): the walker's
#: own targets; the shared captures land 0.36–0.42 of a step ahead (ankle
#: ahead of the hip midpoint at their strikes) — 0.5 with a trailing heel
#: still flat made the walker's widest foot spread the whole step, 19 % over
#: the figure-8 capture's; their ankles are 4–6 cm up at the other foot's
#: contact (≈ 20–25° of roll), hence a 16° heel rise by then.
PERSON_LEGS = LegModel("person", WALKER_KNEE_DEG, WALKER_THIGH_DEG,
                       landing_share=0.44, max_roll_deg=70.0,
                       heel_rise_deg=16.0, terminal_taper_from=0.38)
LEG_MODELS = {m.name: m for m in (CLASSIC_LEGS, PERSON_LEGS)}


def leg_model(subj: Subject) -> LegModel:
    """The :class:`LegModel` named by ``subj.legs``; ValueError naming the choices."""
    try:
        return LEG_MODELS[subj.legs]
    except KeyError:
        raise ValueError(f"Subject.legs={subj.legs!r}: unknown leg model "
                         f"(choose one of {sorted(LEG_MODELS)})") from None


def _warp_cycle(c, beta):
    """Map a limb cycle with stance fraction ``beta`` onto the normative one (stance 0.62)."""
    b0 = NORMATIVE_STANCE_FRACTION
    return np.where(c < beta, c * b0 / beta, b0 + (c - beta) * (1 - b0) / (1 - beta))


def normative_curve(c, table, beta=NORMATIVE_STANCE_FRACTION):
    """A normative angle curve (degrees) at limb-cycle positions ``c`` (periodic, C¹).

    ``table`` is one of :data:`NORMATIVE_KNEE_DEG`, :data:`NORMATIVE_THIGH_DEG`;
    ``beta`` the stance fraction the curve is stretched to (toe-off at ``beta``).
    Monotone cubic (PCHIP) through the points, so no overshoot between them.
    """
    from scipy.interpolate import PchipInterpolator
    x = np.array([t for t, _ in table])
    y = np.array([v for _, v in table])
    # one period either side, so the interpolant is smooth across the strike
    xx = np.concatenate([x[:-1] - 1, x[:-1], x + 1])
    yy = np.concatenate([y[:-1], y[:-1], y])
    f = PchipInterpolator(xx, yy)
    return f(_warp_cycle(np.mod(c, 1.0), beta))


def _ball_roll(rise, ankle_h, ball):
    """Forward shift (m) of an ankle raised by ``rise`` as the foot rolls over its ball.

    The foot pivots about the ball of the foot (``ball`` m ahead of the
    ankle, on the ground); the ankle, ``ankle_h`` m up when flat, moves on a
    circle about it.
    """
    R = np.hypot(ball, ankle_h)
    a0 = np.arctan2(ankle_h, ball)
    a = np.arcsin(np.clip((ankle_h + np.maximum(rise, 0.0)) / R, -1.0, 1.0))
    a = np.maximum(a, a0)
    return ball - R * np.cos(a)


def _heel_rise_deg(c, beta, legs: LegModel):
    """Least roll of a planted foot onto its ball (degrees) at limb-cycle ``c``.

    Heel rise begins with terminal stance (Perry & Burnfield: 31 % of the
    cycle, 0.5 of the stance) and grows smoothly (quadratic in time) to
    ``legs.heel_rise_deg`` at the other foot's initial contact (c = 0.5),
    then on at the same rate through pre-swing (capped at
    ``legs.max_roll_deg``); the leg's reach may roll it further
    (:func:`_leg_paths`).  Zero in swing (and throughout for a model
    without heel rise).
    """
    c = np.mod(np.asarray(c, float), 1.0)
    c0 = 0.5 * beta
    x = np.maximum(c - c0, 0.0) / (0.5 - c0)
    deg = legs.heel_rise_deg * np.where(x <= 1.0, x ** 2, 1.0 + 2.0 * (x - 1.0))
    return np.where(c < beta, np.minimum(deg, legs.max_roll_deg), 0.0)


def _leg_reach(knee_deg, l1, l2):
    """Hip-to-ankle distance (m) of a leg with thigh ``l1``, shank ``l2`` and knee flexion."""
    k = np.deg2rad(knee_deg)
    return np.sqrt(l1 ** 2 + l2 ** 2 + 2 * l1 * l2 * np.cos(k))


def _foot_local(c, subj: Subject):
    """Ankle path relative to the pelvis before the pelvis height is known.

    ``c`` is measured from this foot's own strike (0…1).  Returns
    ``(du, dz, swing)``: the forward offset from the pelvis (m) a flat,
    planted foot has in stance (the foot swings by
    :func:`_swing_ankle`), the flat ankle height (m) and the swing mask.
    """
    s, beta = subj.step_length, subj.stance_fraction
    a = leg_model(subj).landing_share * s   # the foot lands this far ahead of the pelvis
    ankle = subj.ankle_frac * subj.height
    c = np.mod(c, 1.0)
    du = a - 2 * s * c
    return du, np.full_like(c, ankle), c >= beta


def _thigh_gain(subj: Subject, l1, l2) -> float:
    """Scale of the normative thigh excursion that lands the foot half a step ahead.

    The normative thigh is 20° forward at initial contact for a typical
    step; a longer step (relative to the leg) swings the thigh further.
    """
    legs = leg_model(subj)
    a = legs.landing_share * subj.step_length
    th = np.deg2rad(np.linspace(0.0, 60.0, 601))
    k0 = np.deg2rad(legs.knee_deg[0][1])
    du = l1 * np.sin(th) + l2 * np.sin(th - k0)
    return float(th[int(np.argmin(np.abs(du - a)))] / np.deg2rad(legs.thigh_deg[0][1]))


def _leg_angles(u, zr, l1, l2):
    """Thigh angle from the vertical and knee flexion (radians) that put the ankle at (u, zr).

    ``u`` forward of and ``zr`` (negative) below the hip; the knee bends forward.
    """
    d = np.clip(np.hypot(u, zr), abs(l1 - l2) + 1e-6, (l1 + l2) * (1 - 1e-9))
    knee = np.pi - np.arccos(np.clip((l1 ** 2 + l2 ** 2 - d ** 2) / (2 * l1 * l2), -1, 1))
    gamma = np.arccos(np.clip((l1 ** 2 + d ** 2 - l2 ** 2) / (2 * l1 * d), -1, 1))
    return np.arctan2(u, -zr) + gamma, knee


def _swing_ankle(c, subj: Subject, hip_z, start, end, l1, l2):
    """Swing ankle (du, z) from the normative thigh and knee angles (forward kinematics).

    The normative angle curves are shifted — fully at toe-off, fading out
    with a minimum-jerk weight, and the same towards landing — so that the
    foot leaves and lands where the stance says: ``start`` and ``end`` are
    the ankle (du, dz) relative to the hip at those instants; ``hip_z`` is
    the hip height (T,).  Leg lengths stay exact.
    """
    beta = subj.stance_fraction
    gain = _thigh_gain(subj, l1, l2)
    legs = leg_model(subj)

    def norm(cc):
        return (gain * np.deg2rad(normative_curve(cc, legs.thigh_deg, beta)),
                np.deg2rad(normative_curve(cc, legs.knee_deg, beta)))

    th, kn = norm(c)
    (th0, kn0), (th1, kn1) = norm(np.array([beta])), norm(np.array([0.0]))
    ts, ks = _leg_angles(start[0], start[1], l1, l2)
    te, ke = _leg_angles(end[0], end[1], l1, l2)
    w = _minimum_jerk((np.mod(c, 1.0) - beta) / (1 - beta))
    th = th + (1 - w) * (ts - th0) + w * (te - th1)
    kn = kn + (1 - w) * (ks - kn0) + w * (ke - kn1)
    du = l1 * np.sin(th) + l2 * np.sin(th - kn)
    z = hip_z - (l1 * np.cos(th) + l2 * np.cos(th - kn))
    # the swing foot clears the ground (the toe hangs below the ankle)
    z = np.maximum(z, subj.ankle_frac * subj.height + subj.clearance_m * np.sin(np.pi * w) ** 2)
    return du, z


def _leg_paths(phase_r, subj: Subject, hip_off, drop, sway, leg_lengths, foot_w):
    """Both ankles and the pelvis height from normative knee targets (see :func:`local_walk`).

    Pelvis height: the leg in the first half of its stance (loading
    response to terminal stance) carries it, at the height its planted
    ankle and its normative knee flexion give (loading-response flexion
    included), capped at ``leg_extension`` of the full reach.  The other
    foot, from terminal stance on, lifts its heel and rolls over its ball
    as far as its knee, at the normative flexion, needs to reach the ground
    from that pelvis — so both feet agree with one pelvis (heel rise and
    roll-off) — then swings by :func:`_swing_ankle`.
    """
    l1, l2 = leg_lengths
    H = subj.height
    beta, s = subj.stance_fraction, subj.step_length
    ankle_h = subj.ankle_frac * H
    ball = 0.55 * subj.foot_length
    z_nominal = ankle_h + subj.leg_extension * (l1 + l2)
    legs_m = leg_model(subj)

    def knee_t(c):
        return normative_curve(c, legs_m.knee_deg, beta)

    R, a0 = np.hypot(ball, ankle_h), np.arctan2(ankle_h, ball)

    def carried(c, du, horiz_lat2):
        """Pelvis height a planted leg at cycle c (first half of stance) carries.

        With a heel rise (person legs), from terminal stance on its heel has
        risen (:func:`_heel_rise_deg`), which lifts and advances the ankle:
        the leg carries the pelvis from there at its target knee flexion,
        instead of bending to keep the risen heel.  Without (classic legs)
        the ankle is the flat foot's.
        """
        reach = _leg_reach(knee_t(c), l1, l2)
        if legs_m.heel_rise_deg > 0:
            theta = np.deg2rad(_heel_rise_deg(c, beta, legs_m))
            u = du + ball - R * np.cos(a0 + theta)
            z = R * np.sin(a0 + theta)
        else:
            u, z = du, ankle_h
        return z + np.sqrt(np.maximum(reach ** 2 - u ** 2 - horiz_lat2, 0.0))

    def rolled(c, du, hip_z, lat2):
        """Ankle (u, z) of a planted foot whose heel rises as far as the leg needs.

        The foot pitches about its ball by the least angle (bisection) at
        which the leg, at its target knee flexion, reaches the ankle.
        """
        reach2 = _leg_reach(knee_t(c), l1, l2) ** 2

        def ankle(theta):
            return du + ball - R * np.cos(a0 + theta), R * np.sin(a0 + theta)
        lo, hi = np.zeros_like(du), np.full_like(du, 0.5 * np.pi - a0)
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            u, z = ankle(mid)
            far = u ** 2 + (hip_z - z) ** 2 + lat2 > reach2
            lo, hi = np.where(far, mid, lo), np.where(far, hi, mid)
        u0, z0 = ankle(np.zeros_like(du))
        fits = u0 ** 2 + (hip_z - z0) ** 2 + lat2 <= reach2
        theta = np.where((c < 0.3) | fits, 0.0, hi)
        if legs_m.heel_rise_deg > 0:       # at least the terminal-stance heel rise
            theta = np.maximum(theta, np.deg2rad(_heel_rise_deg(c, beta, legs_m)))
        return ankle(theta)

    cs = (np.mod(phase_r + 0.5, 1.0), np.mod(phase_r, 1.0))          # left, right
    legs = []
    for c, off, dz, fw in zip(cs, hip_off, (-drop, drop), (foot_w, -foot_w)):
        du = _foot_local(c, subj)[0] - off[:, 0]                      # from the hip joint
        lat2 = (fw - (off[:, 1] + sway)) ** 2
        legs.append((c, du, lat2, dz))
    # hip heights at a leg's toe-off and landing, for the swing's end points
    lat0 = (foot_w - subj.hip_half_width) ** 2
    one = np.ones(1)

    def hip_when_other_at(c_other):
        du_o = _foot_local(one * c_other, subj)[0]
        return np.minimum(z_nominal, carried(one * c_other, du_o, lat0))
    def preswing_reach(c, du, lat2):
        theta = np.deg2rad(legs_m.max_roll_deg)
        u, z = du + ball - R * np.cos(a0 + theta), R * np.sin(a0 + theta)
        reach = _leg_reach(knee_t(c), l1, l2)
        return z + np.sqrt(np.maximum(reach ** 2 - u ** 2 - lat2, 0.0))
    hip_land = hip_when_other_at(0.0)
    hip_to = np.minimum(hip_when_other_at(beta - 0.5),
                        preswing_reach(one * beta, _foot_local(one * beta, subj)[0], lat0))
    # in terminal stance the heel rises rather than let the pelvis sink
    # below the height the next landing leg will carry it at
    # (person legs: its heel rising since terminal stance began lifts the
    # pelvis it carries; towards the other foot's contact the pelvis comes
    # down to that landing height, continuously, the trailing knee starting
    # to flex as it does — the captures: 8–13° / 13–17° at c ≈ 0.45–0.5)
    def terminal(c, du, lat2):
        up = np.maximum(carried(c, du, lat2), np.where(c >= 0.3, hip_land, 0.0))
        c_from = legs_m.terminal_taper_from
        if c_from is None:
            return up
        taper = 1.0 - _minimum_jerk((c - c_from) / (0.5 - c_from))
        return np.where(c >= 0.3, hip_land + (up - hip_land) * taper, up)
    heights = [np.where(c < 0.5, terminal(c, du, lat2) - dz, np.inf)
               for c, du, lat2, dz in legs]
    # in pre-swing the pelvis stays low enough for the trailing leg to reach
    # its foot, rolled at most legs.max_roll_deg onto the ball, at its target knee
    # flexion (long, fast steps: the leading knee flexes more in loading)
    heights += [np.where((c >= 0.5) & (c < beta), preswing_reach(c, du, lat2) - dz, np.inf)
                for c, du, lat2, dz in legs]
    z_pelvis = np.minimum(z_nominal, np.minimum.reduce(heights))
    u_to, z_to = rolled(one * beta, _foot_local(one * beta, subj)[0], hip_to, lat0)
    start = (u_to, z_to - hip_to)
    end = (legs_m.landing_share * s * one, ankle_h - hip_land)
    feet = []
    for (c, du, lat2, dz), off in zip(legs, hip_off):
        hip_z = z_pelvis + dz
        u, z = rolled(c, du, hip_z, lat2)
        su, sz = _swing_ankle(c, subj, hip_z, start, end, l1, l2)
        sw = c >= beta
        feet.append((np.where(sw, su, u) + off[:, 0], np.where(sw, sz, z)))
    return feet, z_pelvis


def _rot_z(angle):
    """(…, 3, 3) rotations about z by ``angle`` (radians)."""
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)


def _two_link_knee(hip, ankle, l1, l2, forward):
    """Knee positions by two-link IK, bending towards ``forward`` (all (T,3))."""
    d = ankle - hip
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    u = d / np.maximum(dist, 1e-9)
    dist = np.clip(dist, abs(l1 - l2) + 1e-6, (l1 + l2) * (1 - 1e-6))
    along = (l1 ** 2 - l2 ** 2 + dist ** 2) / (2 * dist)
    h = np.sqrt(np.maximum(l1 ** 2 - along ** 2, 0.0))
    perp = forward - np.sum(forward * u, -1, keepdims=True) * u
    perp /= np.maximum(np.linalg.norm(perp, axis=-1, keepdims=True), 1e-9)
    return hip + along * u + h * perp


def local_walk(phase, subj: Subject, curvature=None):
    """Joints in the local straight-walk frame, pelvis at u = 0.

    Parameters
    ----------
    phase : (T,) float
        Gait phase (cycles; fractional part is φ).
    subj : Subject
    curvature : (T,) float, optional
        Path curvature at the pelvis (1/m, positive = turning left), for
        leaning and twisting into turns.

    Returns
    -------
    (T, 13, 3) float64 joints as (du, w, z): forward offset from the pelvis,
    left offset from the path, height.
    """
    # DESIGN.md: φ = 0 is the LEFT heel strike.  The kinematics below are
    # written for a right foot landing at 0, so run them half a cycle on;
    # the foot lands at φ = LANDING_PHASE for every walker (see there).
    phase = np.asarray(phase, dtype=np.float64) + 0.5 - LANDING_PHASE
    return _local_walk_internal(phase, subj, curvature)


#: Label phase (cycles) at which the walker's foot lands (its swing ends:
#: initial contact, the feet furthest apart).  Fixed for every walker so that
#: a body configuration always carries the same pose label.  The value is
#: where the coordinate-based heel strike (furthest ahead of the pelvis,
#: Zeni et al. 2008, as on recorded motion) puts the feet's widest spread on
#: the two real captures (0.034 on the figure 8, 0.051 on the straight walk)
#: and on the typical walker (0.042 for the default ``Subject``).  The
#: walker's own furthest-ahead instant (:func:`strike_offset`) is no stable
#: reference: its late-swing foot hovers near its most forward position, and
#: small changes of the gait move the maximum between the landing and
#: 0.03–0.08 cycles before it (/work/notes/s4/phase: 19 of 60 training
#: walkers and s3 seed 2 had it at the landing, which shifted their pose
#: labels by ~0.04 cycles, a third of a pose, against everybody else's).
#: Measured with the retrained default bank (s2/s3 h10 seeds 0–2, e_pose with
#: TE, mean): cadence-smooth 6.7 → 5.8 / 13.1 → 5.8 (s3 seed 2 24.4 → 5.3),
#: pf-heading-lag 7.2 → 6.6 / 12.9 → 6.6.  Aligning each walker's whole leg
#: cycle to a reference walker's instead was tried and is worse (s2 7.9 /
#: 8.3): it lands the varied training walkers 0.01 cycles earlier on average
#: than the test walkers, and the bank then reads every test walker late.
LANDING_PHASE = 0.04


def strike_offset(subj: Subject) -> float:
    """Cycle position (in (−0.25, 0.25)) of the foot's furthest-ahead instant, from its landing.

    The swing foot lands at ``c = 0`` of its own cycle; the coordinate-based
    heel strike (furthest ahead of the pelvis) comes at or slightly before
    it.  A diagnostic: the labels use :data:`LANDING_PHASE` instead, since
    this instant jumps between the landing and up to 0.08 cycles before it
    with small changes of the gait.
    """
    c = np.linspace(-0.25, 0.25, 1001)
    J = _local_walk_internal(c, subj, None)
    return float(c[int(np.argmax(J[:, 1, 0] - (J[:, 4, 0] + J[:, 5, 0]) / 2))])


def _local_walk_internal(phase, subj: Subject, curvature):
    """:func:`local_walk` on the internal cycle (right foot lands at integer ``phase``)."""
    T = phase.shape[0]
    kappa = np.zeros(T) if curvature is None else np.asarray(curvature, float)
    H, sc = subj.height, subj.scale
    two_pi_phi = 2 * np.pi * phase
    thigh = (subj.hip_frac - subj.knee_frac) * H
    shank = (subj.knee_frac - subj.ankle_frac) * H

    # pelvis: rotation (right hip forward at the right strike), obliquity, sway
    yaw = np.deg2rad(subj.pelvis_rotation_deg) * np.cos(two_pi_phi)
    sway = -subj.lateral_sway_m * np.sin(two_pi_phi)
    drop = subj.pelvis_obliquity_m * np.sin(two_pi_phi)   # left hip drops in left swing
    Rz = _rot_z(yaw)
    hip_off_l = Rz @ np.array([0.0, subj.hip_half_width, 0.0])
    hip_off_r = Rz @ np.array([0.0, -subj.hip_half_width, 0.0])
    # feet and pelvis height (internal cycle: right strikes at 0, left at 0.5)
    foot_w = subj.step_width_frac * subj.hip_half_width
    ((du_l, z_l), (du_r, z_r)), z_pelvis = _leg_paths(
        phase, subj, (hip_off_l, hip_off_r), drop, sway, (thigh, shank), foot_w)
    right_foot = np.stack([du_r, np.full(T, -foot_w), z_r], -1)
    left_foot = np.stack([du_l, np.full(T, foot_w), z_l], -1)
    pelvis = np.stack([np.zeros(T), sway, z_pelvis], -1)
    left_hip = pelvis + hip_off_l + np.stack([np.zeros(T), np.zeros(T), -drop], -1)
    right_hip = pelvis + hip_off_r + np.stack([np.zeros(T), np.zeros(T), drop], -1)

    forward = np.tile([1.0, 0.0, 0.0], (T, 1))
    left_knee = _two_link_knee(left_hip, left_foot, thigh, shank, forward)
    right_knee = _two_link_knee(right_hip, right_foot, thigh, shank, forward)

    # trunk: lean forward, thorax counter-rotates, twist towards the turn
    torso = (subj.shoulder_frac - subj.hip_frac) * H
    lean = np.deg2rad(subj.trunk_lean_deg)
    twist = np.clip(0.4 * kappa, -0.12, 0.12)
    thorax_yaw = -0.5 * yaw + twist
    neck_base = pelvis + np.stack([np.full(T, torso * np.sin(lean)), np.zeros(T),
                                   np.full(T, torso * np.cos(lean))], -1)
    Rt = _rot_z(thorax_yaw)
    left_sh = neck_base + Rt @ np.array([0.0, subj.shoulder_half_width, 0.0])
    right_sh = neck_base + Rt @ np.array([0.0, -subj.shoulder_half_width, 0.0])
    head = neck_base + np.array([0.035 * sc, 0.0, (0.935 - subj.shoulder_frac) * H])

    arms = [_arm(phase, subj, side, sh, Rt) for side, sh in ((1.0, left_sh), (-1.0, right_sh))]
    (l_elbow, l_hand), (r_elbow, r_hand) = arms

    joints = np.stack([left_foot, right_foot, left_knee, right_knee, left_hip, right_hip,
                       l_hand, r_hand, l_elbow, r_elbow, left_sh, right_sh, head], 1)
    # lean into turns about the ground contact: w += z · tan(lean).  Walkers
    # meet the centripetal demand v²κ mostly by where they put their feet;
    # the body leans by about half the angle a rigid pendulum would
    # (tight turns at 2 m/s would otherwise tip it by 20°)
    turn_lean = np.clip(TURN_LEAN_SHARE * np.arctan(subj.speed ** 2 * kappa / GRAVITY),
                        -np.deg2rad(10.0), np.deg2rad(10.0))
    joints[..., 1] += joints[..., 2] * np.tan(turn_lean)[:, None]
    return joints


def _arm(phase, subj: Subject, side: float, shoulder, Rt):
    """Elbow and hand (T, 3) of one arm (``side`` +1 left, −1 right) in the local frame.

    The arm swings opposite to the legs (left forward at the right strike)
    about ``arm_centre_deg``.  The elbow flexes by ``elbow_flex_deg``, a
    little more when the upper arm points forward (15° × sin of its angle),
    and by up to ``elbow_swing_flex_deg`` more towards the front of the
    swing (weight ((1 + cos)/2)², 0 at the back): a recorded straight walk
    (the shared youthful capture) holds the elbow almost straight (2–4°)
    behind the body and bends it by 50–60° in front.  Both segments lean
    ``arm_abduction_deg`` (a) out of the body's side plane (17–19° on that
    capture, whose shoulders are narrow; exactly: the segment directions
    get a lateral component sin a before normalising, so an arm hanging
    straight leans atan(sin a) out, 8.9° at the default 9°).  ``shoulder`` (T, 3), ``Rt``
    (T, 3, 3) the thorax rotation.
    """
    T = phase.shape[0]
    amp = np.deg2rad(subj.arm_swing_deg)
    centre = np.deg2rad(subj.arm_centre_deg)
    c = side * np.cos(2 * np.pi * (phase + subj.arm_lead))      # +1 at the front of the swing
    swing = centre + amp * c
    front = ((1.0 + c) / 2) ** 2
    flex = (np.deg2rad(subj.elbow_flex_deg) + np.deg2rad(15.0) * np.maximum(0.0, np.sin(swing))
            + np.deg2rad(subj.elbow_swing_flex_deg) * front)
    lat = np.full(T, side * np.sin(np.deg2rad(subj.arm_abduction_deg)))
    upper = np.stack([np.sin(swing), lat, -np.cos(swing)], -1)
    fore = np.stack([np.sin(swing + flex), lat, -np.cos(swing + flex)], -1)
    upper = (Rt @ upper[..., None])[..., 0]
    fore = (Rt @ fore[..., None])[..., 0]
    upper /= np.linalg.norm(upper, axis=-1, keepdims=True)
    fore /= np.linalg.norm(fore, axis=-1, keepdims=True)
    elbow = shoulder + subj.upper_arm_frac * subj.height * upper
    hand = elbow + subj.forearm_frac * subj.height * fore
    return elbow, hand


@dataclass(frozen=True)
class Motion:
    """A rendered-ready motion with its ground truth.

    Attributes
    ----------
    joints : (T, 13, 3) world positions (m), DESIGN.md joint order.
    fps : float
    phase : (T,) gait phase in cycles (φ = phase mod 1), or NaN when unknown.
    heading : (T,) walking direction in the world, radians CCW from +x.
    position : (T, 2) ground position (m) of the pelvis.
    """

    joints: np.ndarray
    fps: float
    phase: np.ndarray
    heading: np.ndarray
    position: np.ndarray

    def __len__(self) -> int:
        return int(self.joints.shape[0])

    def take(self, index) -> "Motion":
        return replace(self, joints=self.joints[index], phase=self.phase[index],
                       heading=self.heading[index], position=self.position[index])


def walk_path(path, subj: Subject, n_frames: int, fps: float = 30.0, *,
              phase0: float = 0.0, start: float = 0.0, in_place: bool = False) -> Motion:
    """The walker following ``path`` for ``n_frames`` frames at its own cadence and speed.

    Parameters
    ----------
    path : hmmgait.synth.paths.Path
    subj : Subject
    n_frames : int
    fps : float
    phase0 : float
        Gait phase at frame 0 (cycles).
    start : float
        Arc length (m) of the pelvis at frame 0.
    in_place : bool
        Treadmill: the pelvis stays at ``path(start)`` and the stance foot
        slides backwards at the walking speed.
    """
    if n_frames < 1:
        raise ValueError(f"n_frames must be ≥ 1, got {n_frames}")
    t = np.arange(n_frames) / float(fps)
    phase = phase0 + subj.cycle_rate * t
    s_pelvis = np.full(n_frames, float(start)) if in_place else start + subj.speed * t
    return walk_track(path, subj, phase, s_pelvis, fps, in_place=in_place)


def walk_track(path, subj: Subject, phase, s_pelvis, fps: float = 30.0, *,
               in_place: bool = False) -> Motion:
    """The walker on ``path`` with a given timing: phase (T,) cycles and pelvis arc length (T,) m.

    :func:`walk_path` is the constant-cadence, constant-speed case.  With a
    recorded timing (phase from a capture's heel strikes, arc length along
    its pelvis path) the stance foot slides by as much as the recorded
    stride differs from ``2 × subj.step_length``.
    """
    phase = np.asarray(phase, float)
    s_pelvis = np.asarray(s_pelvis, float)
    n_frames = phase.shape[0]
    if n_frames < 1 or s_pelvis.shape != phase.shape:
        raise ValueError(f"phase and s_pelvis must be (T ≥ 1,) arrays of one length, got "
                         f"{phase.shape} and {s_pelvis.shape}")
    kappa = np.zeros(n_frames) if in_place else path.curvature(s_pelvis)
    local = local_walk(phase, subj, kappa)
    if in_place:
        start = float(s_pelvis[0])
        origin = path.point(np.array([start]))[0]
        ang = float(path.heading(np.array([start]))[0])
        fwd = np.array([np.cos(ang), np.sin(ang)])
        left = np.array([-fwd[1], fwd[0]])
        xy = origin + local[..., :1] * fwd + local[..., 1:2] * left
        heading = np.full(n_frames, ang)
        position = np.tile(origin, (n_frames, 1))
    else:
        u = s_pelvis[:, None] + local[..., 0]
        pts = path.point(u.ravel()).reshape(u.shape + (2,))
        ang = path.heading(u.ravel()).reshape(u.shape)
        left = np.stack([-np.sin(ang), np.cos(ang)], -1)
        xy = pts + local[..., 1:2] * left
        heading = path.heading(s_pelvis)
        position = path.point(s_pelvis)
    joints = np.concatenate([xy, local[..., 2:3]], -1)
    return Motion(joints=joints, fps=float(fps), phase=phase, heading=heading,
                  position=position)


def canonical_pose_skeletons(n_poses: int = 8, subject: Subject | None = None) -> np.ndarray:
    """The walker at phase (P−1)/n_poses, walking along +x, pelvis above x = y = 0.

    Parameters
    ----------
    n_poses : int
        Number of poses (the paper: 8).
    subject : Subject, optional
        Default: a 1.75 m adult with average proportions.

    Returns
    -------
    (n_poses, 13, 3) float64 joint positions in metres (DESIGN.md joint
    order, z up, ground z = 0).  Pose 1 is double support with the left
    foot in front (left heel strike), pose 5 with the right foot in front.
    """
    if int(n_poses) < 1:
        raise ValueError(f"n_poses must be ≥ 1, got {n_poses}")
    subj = subject or Subject()
    phase = np.arange(int(n_poses)) / float(n_poses)
    local = local_walk(phase, subj)
    return local.copy()
