"""The conditional decoders on the authors' 100 real frames with their 64 C4s.

Known answers come from outside the code under test: DCS (another module,
the paper's Algorithm 1), the MAP property (Viterbi's path scores at least
as high as any other path, DCS's included) and the authors' description of
their own run (reference/README.md: about three gait cycles, each pose once
per cycle in order, viewpoint V5 then V6).
"""
import numpy as np
import pytest

from hmmgait.decode import registry
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

pytestmark = pytest.mark.slow

LABEL_37 = SS.from_label(37)


@pytest.fixture(scope="module")
def scores(uav_h10):
    from hmmgait.classify.matlab import load_matlab_bank
    from hmmgait.run.streaming import score_features
    from hmmgait.run.pipeline import extract_features
    from hmmgait.vision.segment import SegmentParams

    fs = extract_features(uav_h10 / "frames", SegmentParams(roi=(100, 50, 950, 660)),
                          progress=False)
    bank = load_matlab_bank(uav_h10 / "c4")
    return score_features(bank, fs.features, fs.missing).to_scores(bank.state_space)


def path_log_prob(scores, path, init_state):
    """log P(path | x) under the conditional model (bare C4 probabilities)."""
    lp = scores.conditional_log_probs()
    prev = np.concatenate([[init_state], path[:-1]])
    total = 0.0
    for t, (a, b) in enumerate(zip(prev, path)):
        k = SS.successor_kind(int(a), int(b))
        assert k >= 0, f"frame {t + 1}: {a}→{b} is off the graph"
        total += lp[t, a, k]
    return total


def test_beam_one_is_dcs_on_the_real_frames(scores):
    dcs = registry.decode("dcs", scores, state_space=SS, init_state=LABEL_37)
    beam = registry.decode("beam", scores, state_space=SS, init_state=LABEL_37,
                           width=1)
    np.testing.assert_array_equal(beam.states, dcs.states)
    np.testing.assert_array_equal(beam.binary_evaluations, dcs.binary_evaluations)


def test_cond_viterbi_is_the_map_path_and_cycles_like_the_authors_run(scores):
    vit = registry.decode("cond-viterbi", scores, state_space=SS,
                          init_state=LABEL_37)
    dcs = registry.decode("dcs", scores, state_space=SS, init_state=LABEL_37)
    assert SS.path_violations(vit.states).size == 0
    lp_vit = path_log_prob(scores, vit.states, LABEL_37)
    assert vit.log_prob == pytest.approx(lp_vit, abs=1e-8)
    assert lp_vit >= path_log_prob(scores, dcs.states, LABEL_37) - 1e-9
    wider = registry.decode("beam", scores, state_space=SS, init_state=LABEL_37,
                            width=8)
    assert dcs_lp_le(scores, dcs, wider, vit)
    # the authors' run: ~3 gait cycles (≈ 24 pose changes), V5 → V6
    assert 16 <= vit.pose_changes <= 32
    assert set(np.unique(vit.views)) <= {4, 5, 6}
    assert vit.views[0] == 5 and vit.views[-1] == 6


def dcs_lp_le(scores, dcs, wider, vit):
    """Greedy ≤ exact and beam(8) ≤ exact in log P(path | x) (the MAP bound;
    greedy ≤ beam is not a theorem, so not asserted)."""
    a = path_log_prob(scores, dcs.states, LABEL_37)
    b = path_log_prob(scores, wider.states, LABEL_37)
    c = path_log_prob(scores, vit.states, LABEL_37)
    return a <= c + 1e-9 and b <= c + 1e-9 and wider.log_prob == pytest.approx(b, abs=1e-8)


def test_soft_decoders_from_a_uniform_start(scores):
    for name in ("cond-viterbi", "cond-smooth"):
        d = registry.decode(name, scores, state_space=SS)
        assert d.info["start"] == "uniform"
        assert np.isfinite(d.marginals).all()
        np.testing.assert_allclose(d.marginals.sum(1), 1.0, atol=1e-9)
        assert 16 <= d.pose_changes <= 48
