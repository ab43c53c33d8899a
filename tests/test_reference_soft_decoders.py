"""Soft decoders on the authors' 100 frames with their C4s, at the imported
bank's default temperature: the gait cycle the authors published (about
three cycles, poses in order, V5 then V6), as DCS gives it."""
import numpy as np
import pytest

from hmmgait.classify.matlab import load_matlab_bank
from hmmgait.decode.registry import decode
from hmmgait.decode.scores import BankScores
from hmmgait.run.pipeline import extract_features
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.vision.segment import SegmentParams

pytestmark = [pytest.mark.reference, pytest.mark.slow]


@pytest.fixture(scope="module")
def authors(uav_h10):
    bank = load_matlab_bank(uav_h10 / "c4")
    fs = extract_features(uav_h10 / "frames", SegmentParams(roi=(100, 50, 950, 660)),
                          progress=False)
    return bank, fs


@pytest.mark.parametrize("name", ["cond-viterbi", "cond-smooth", "pf"])
def test_soft_decoders_give_the_published_cycle(authors, name):
    bank, fs = authors
    r = decode(name, BankScores(bank, fs.features, fs.missing), init_state=SS.from_label(37))
    steps = (np.diff(r.poses) % 8)
    assert 21 <= r.pose_changes <= 27, f"{name}: {r.pose_changes} pose changes"
    odd = int(np.count_nonzero(~np.isin(steps, (0, 1))))
    assert r.views[0] == 5 and r.views[-1] == 6
    if name == "cond-smooth":   # per-frame maxima of marginals need not follow the graph
        assert odd <= 4, f"{name}: {odd} pose moves other than stay/advance"
    else:
        assert odd == 0 and SS.path_violations(r.states).size == 0


def test_flat_temperature_is_what_breaks_them(authors):
    """The reason for the imported default: at τ = 1 the discrete PF races."""
    bank, fs = authors
    flat = load_matlab_bank(bank.source_, c4_temperature=1.0)
    r = decode("pf", BankScores(flat, fs.features, fs.missing), init_state=SS.from_label(37))
    assert r.pose_changes > 35
