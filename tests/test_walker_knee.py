"""The person legs' sagittal knee and thigh against real gait (hmmgait issue 20, item 1).

These test the opt-in leg model ``Subject(legs="person")``
(:data:`hmmgait.synth.walker.PERSON_LEGS`); the default ``"classic"`` legs
(the default bank's walker) are tested by test_synth_walker.py and
test_synth_motion.py, and are not meant to meet these bounds (their knee is
12.4° RMS from the straight capture, docs/synth.md).

Curves are binned by the limb's own gait phase (20 bins, label phase: the
left strike at φ = 0, as :mod:`hmmgait.synth.gait_angles` bins them).  The
normative comparison uses Perry & Burnfield's curve as transcribed in
:data:`hmmgait.synth.walker.NORMATIVE_KNEE_DEG` and needs no shared data;
the capture comparison skips when ../shared/reference is absent.
"""
from dataclasses import replace

import numpy as np
import pytest

from hmmgait.synth.gait_angles import motion_curves, rms_difference, walker_curves
from hmmgait.synth.walker import (LANDING_PHASE, NORMATIVE_KNEE_DEG, Subject, draw_subject,
                                  draw_walker,
                                  local_walk, normative_curve)

PERSON = Subject(legs="person")


def person(subj: Subject) -> Subject:
    """The same body and gait with the person legs."""
    return replace(subj, legs="person")

N = 20
STARTS = np.arange(N) / N


def _local_maxima(x):
    """Indices of strict local maxima of a periodic curve."""
    return np.flatnonzero((x > np.roll(x, 1)) & (x > np.roll(x, -1)))


@pytest.mark.parametrize("who", ["default", "subject0", "subject1", "subject2", "walker0", "walker2"])
def test_one_swing_knee_peak_near_0_7_and_a_loading_response(who):
    """Person legs on: the default body, test subjects (draw_subject, as in s2/s3) and two
    drawn training walkers (draw_walker seeds 0 and 2: 0.7 and 1.2 m/s).
    Not draw_walker seed 1 (1.8 m/s, 0.49 × stature steps): the other leg's
    toe-off dips its pelvis and puts a 26° spike in the loading bin."""
    rng = np.random.default_rng(int(who[-1]) if who[-1].isdigit() else 0)
    subj = person(Subject() if who == "default" else
                  draw_subject(rng) if who.startswith("subject") else draw_walker(rng))
    knee = walker_curves(subj, N)["knee"]
    swing = STARTS >= 0.5
    # one knee peak in the swing half, 55-72° in the bins starting 0.65-0.75
    peaks = [i for i in _local_maxima(knee) if swing[i] and knee[i] > 30]
    assert len(peaks) == 1, knee.round(1)
    assert 0.65 <= STARTS[peaks[0]] <= 0.75, knee.round(1)
    assert 55 <= knee[peaks[0]] <= 72, knee.round(1)
    # pre-swing flexion rises from mid-stance to the swing peak: no second
    # peak (the walker before 2026-12-18 had one of ~50° at φ 0.55–0.6); some
    # drawn walkers plateau 1–3° around the other foot's landing (φ ≈ 0.55)
    pre = knee[(STARTS >= 0.40) & (STARTS <= STARTS[peaks[0]])]
    assert np.all(np.diff(pre) > -3.0), knee.round(1)
    assert pre[-1] - pre.max(initial=0.0) >= 0 and knee[STARTS == 0.55][0] < 40, knee.round(1)
    # loading response: a stance peak of 15-25° in the bins 0.10-0.20,
    # over a mid-stance minimum at least 5° lower
    load = STARTS < 0.3
    i = int(np.argmax(np.where(load, knee, -np.inf)))
    assert 0.10 <= STARTS[i] <= 0.20 and 15 <= knee[i] <= 25, knee.round(1)
    assert knee[i] - knee[(STARTS >= 0.3) & (STARTS < 0.5)].min() >= 5, knee.round(1)


def test_knee_close_to_the_normative_curve():
    """Perry & Burnfield (2010): the default body with person legs within 11° RMS, its swing
    peak within 0.05 of a cycle of the norm's (the norm's 0 is the initial
    contact, the walker's label phase has it at LANDING_PHASE)."""
    c = (np.arange(N) + 0.5) / N
    norm = normative_curve(c, NORMATIVE_KNEE_DEG)
    knee = walker_curves(PERSON, N)["knee"]
    assert rms_difference(knee, norm) <= 11.0
    assert abs(c[np.argmax(knee)] - (c[np.argmax(norm)] + LANDING_PHASE)) <= 0.05


def test_heel_rises_before_the_other_foot_lands_and_rolls_off_in_pre_swing():
    """Terminal stance / pre-swing: the trailing (right) ankle is up at the left
    landing and higher still just before toe-off, while both feet stay on or
    above the ground and the pelvis moves smoothly (one pelvis for both feet)."""
    subj = PERSON
    phase = np.arange(400) / 400.0
    J = local_walk(phase, subj)
    flat = subj.ankle_frac * subj.height
    right_c = np.mod(phase - 0.5 - LANDING_PHASE, 1.0)       # the right foot's own cycle
    at = lambda c: int(np.argmin(np.abs(right_c - c)))        # noqa: E731
    assert J[at(0.40), 1, 2] - flat < 0.01                   # heel down in mid-stance
    assert J[at(0.50), 1, 2] - flat > 0.015                  # up at the other foot's landing
    assert J[at(0.59), 1, 2] - flat > 0.07                   # rolled onto the ball
    assert J[:, :2, 2].min() >= flat - 1e-6
    hip = (J[:, 4, 2] + J[:, 5, 2]) / 2
    assert np.abs(np.diff(hip)).max() < 0.004                 # m per 1/400 cycle


@pytest.mark.parametrize("capture", ["figure8_walk_13joints_30fps.npz",
                                     "straight_walk_youthful_13joints_30fps_metric.npz"])
def test_knee_within_10_degrees_of_the_real_captures(reference, capture):
    from hmmgait.synth.motion import load_motion
    path = reference / "mocap" / capture
    if not path.is_file():
        pytest.skip(f"{path} not found")
    real = motion_curves(*load_motion(path), N)["knee"]
    assert rms_difference(walker_curves(PERSON, N)["knee"], real) <= 10.0


def test_coordinate_based_strike_stays_just_before_the_fixed_landing():
    """The s2/s3 test walkers (seeds 0–2) with person legs, on their scenario's
    path (r = 5 m circle / figure 8), from their phase: the heel strike found by Zeni et al.'s
    coordinate-based method (foot furthest ahead of the pelvis, as on the
    captures) comes 0.02–0.06 cycles before the fixed landing
    (LANDING_PHASE; the captures' widest spread is 0.034 / 0.051 after their
    strike) and at one label phase for every walker (within ±0.01 of their
    median), so a change of the legs does not move the walkers' labels
    against the captures'."""
    from hmmgait.synth import paths
    from hmmgait.synth.motion import gait_events
    from hmmgait.synth.scenarios import FPS, _setup
    from hmmgait.synth.walker import walk_path
    strikes = []
    for name in ("s2", "s3"):
        for seed in (0, 1, 2):
            setup = _setup(name, 10.0, seed, 400)
            p = paths.circle(5.0) if name == "s2" else paths.figure8(5.0, repeats=6.0)
            m = walk_path(p, person(setup.subject), 400, FPS, phase0=float(setup.motion.phase[0]))
            ev = gait_events(m.joints, m.fps, m.heading)
            ph = np.interp(np.concatenate([ev["left_strike"], ev["right_strike"]]),
                           np.arange(len(m.phase)), m.phase)
            n_left = len(ev["left_strike"])
            ph[n_left:] -= 0.5
            strikes.append(float(np.median(np.mod(ph + 0.5, 1.0) - 0.5)))
    strikes = np.array(strikes)
    assert np.all((LANDING_PHASE - strikes >= 0.02) & (LANDING_PHASE - strikes <= 0.06)), strikes
    assert np.all(np.abs(strikes - np.median(strikes)) <= 0.01), strikes
