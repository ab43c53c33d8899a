"""Our own default bank (trained only on synthetic walkers) on the authors' 100
real frames, against the run the authors published (their C4s, dcs from
label 37).  Before DESIGN.md's left/right fix our decoders were half a gait
cycle off on 93–97 % of these frames; a half-cycle error puts the pose four
steps away, so "within one pose" fails on almost every frame if it returns."""
import numpy as np
import pytest

from hmmgait.classify.matlab import load_matlab_bank
from hmmgait.decode.registry import decode
from hmmgait.decode.scores import BankScores
from hmmgait.run.streaming import score_features
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.run.pipeline import extract_features
from hmmgait.vision.segment import SegmentParams

pytestmark = [pytest.mark.reference, pytest.mark.slow]


@pytest.fixture(scope="module")
def runs(uav_h10):
    from hmmgait.run.workflow import default_bank
    fs = extract_features(uav_h10 / "frames", SegmentParams(roi=(100, 50, 950, 660)),
                          progress=False)
    published = decode("dcs", BankScores(load_matlab_bank(uav_h10 / "c4"), fs.features,
                                         fs.missing), init_state=SS.from_label(37))
    bank = default_bank(progress=False, log=lambda *a: None)
    ours = score_features(bank, fs.features, fs.missing).to_scores(bank.state_space)
    return published, ours


@pytest.mark.parametrize("name,init", [("dcs", 37), ("hmm-smooth", None),
                                       ("cond-viterbi", None), ("pf-heading", None)])
def test_own_bank_follows_the_published_gait_cycle(runs, name, init):
    published, ours = runs
    r = decode(name, ours, init_state=None if init is None else SS.from_label(init))
    near = SS.pose_distance(r.poses, published.poses) <= 1
    # the bar is 90 %; 85 % leaves room for retraining noise while a
    # half-cycle (left/right) error, the failure this guards, gives ≈ 0 %
    assert near.mean() >= 0.85, f"{name}: pose within one of the published run on {near.mean():.0%}"
    assert 19 <= r.pose_changes <= 29, f"{name}: {r.pose_changes} pose changes (published 24)"
    steps = np.diff(r.poses) % 8
    assert np.all(np.isin(steps, (0, 1))), f"{name}: a pose moved other than stay/advance"
    # the walker goes from walking right (V5) to right-and-away (V6)
    assert r.views[:20].tolist().count(5) >= 15 and r.views[-20:].tolist().count(6) >= 15
