"""View evidence from the person's image motion, and the score source that adds it."""
import numpy as np
import pytest

from hmmgait.decode.evidence import WithViewEvidence
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError
from hmmgait.vision.motion_cue import view_log_evidence


def _boxes(T, vx, vy, h=100.0):
    """Boxes whose feet move vx, vy pixels per frame."""
    return [(500 + vx * t, 300 + vy * t, 40.0, h) for t in range(T)]


@pytest.mark.parametrize("vx,vy,view", [(0, 1, 3), (0, -1, 7), (2, 0, 5), (-2, 0, 1),
                                        (2, -0.6, 6)])
def test_evidence_points_at_the_walking_direction(vx, vy, view):
    ev = view_log_evidence(_boxes(60, vx, vy), np.zeros(60, bool), 30.0)
    assert np.all(np.argmax(ev[5:-5], 1) + 1 == view)
    # antisymmetric: the opposite view gets the opposite evidence
    np.testing.assert_allclose(ev[:, view - 1], -ev[:, (view + 3) % 8], atol=1e-9)


def test_still_or_missing_gives_no_evidence():
    T = 40
    assert np.allclose(view_log_evidence(_boxes(T, 0, 0), np.zeros(T, bool), 30.0), 0, atol=1e-12)
    miss = np.zeros(T, bool)
    miss[10:30] = True
    ev = view_log_evidence([None if m else b for m, b in zip(miss, _boxes(T, 0, 1))], miss, 30.0)
    assert np.all(ev[miss] == 0) and np.any(ev[~miss] != 0)
    # slow image motion: weak evidence (κ grows with the square of the speed)
    slow = view_log_evidence(_boxes(T, 0, 0.05), np.zeros(T, bool), 30.0)
    fast = view_log_evidence(_boxes(T, 0, 1.0), np.zeros(T, bool), 30.0)
    assert 0 < np.abs(slow).max() < 0.05 * np.abs(fast).max()


def test_bad_arguments_name_themselves():
    with pytest.raises(HmmgaitError, match="one entry per frame"):
        view_log_evidence(_boxes(3, 0, 1), np.zeros(4, bool), 30.0)
    with pytest.raises(HmmgaitError, match="fps"):
        view_log_evidence(_boxes(3, 0, 1), np.zeros(3, bool), 0.0)
    with pytest.raises(HmmgaitError, match="elevation"):
        view_log_evidence(_boxes(3, 0, 1), np.zeros(3, bool), 30.0, elevation_deg=90)


def _scores(T=6, seed=0):
    rng = np.random.default_rng(seed)
    c64 = rng.standard_normal((T, 64))
    c64 -= np.log(np.exp(c64).sum(1, keepdims=True))
    c4 = rng.standard_normal((T, 64, 4))
    c4 -= np.log(np.exp(c4).sum(2, keepdims=True))
    return ArrayScores(c64_log_proba=c64, c4_log_proba=c4, c4_loss=-c4, c64_loss=-c64)


def test_with_view_evidence_adds_and_renormalises():
    base = _scores()
    zero = WithViewEvidence(base, np.zeros((6, 8)))
    np.testing.assert_allclose(zero.c64_log_proba(), base.c64_log_proba())
    np.testing.assert_allclose(zero.conditional_log_probs(), base.conditional_log_probs())
    ev = np.zeros((6, 8))
    ev[:, 2] = 3.0                                      # evidence for V3
    w = WithViewEvidence(base, ev)
    p = np.exp(w.c64_log_proba())
    np.testing.assert_allclose(p.sum(1), 1.0)
    v3 = np.arange(16, 24)                              # states of V3
    assert np.all(p[:, v3].sum(1) > np.exp(base.c64_log_proba())[:, v3].sum(1))
    np.testing.assert_allclose(np.exp(w.conditional_log_probs()).sum(2), 1.0)
    np.testing.assert_allclose(w.conditional_log_probs_one(2, 20), w.conditional_log_probs()[2, 20])
    # losses (what DCS reads) are untouched
    np.testing.assert_array_equal(w.c4_loss_one(1, 5), base.c4_loss_one(1, 5))
    with pytest.raises(HmmgaitError, match="view_log_evidence"):
        WithViewEvidence(base, np.zeros((5, 8)))
