"""The experiment scripts' own logic (experiments/noise, init_frames, reinit,
beam_width, stay_em, mask) on hand-made and small synthetic scores; one
``--quick`` smoke run (slow: renders and scores 120 frames)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.special import log_softmax, logsumexp

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments import beam_width, mask, noise, reinit, stay_em   # noqa: E402
from hmmgait.decode.scores import ArrayScores                      # noqa: E402
from hmmgait.errors import HmmgaitError                            # noqa: E402
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS         # noqa: E402
from hmmgait.run.streaming import ScoreArrays                      # noqa: E402

S = SS.n_states


def synthetic_arrays(T=40, seed=0, tau4=0.2, tau64=0.1, missing=(3, 17)):
    """ScoreArrays whose log-probabilities are exactly log_softmax(−loss / τ)."""
    rng = np.random.default_rng(seed)
    c4_loss = rng.uniform(0, 1, size=(T, S, 4))
    c64_loss = rng.uniform(0, 1, size=(T, S))
    miss = np.zeros(T, bool)
    miss[list(missing)] = True
    c4_lp, c64_lp = log_softmax(-c4_loss / tau4, axis=2), log_softmax(-c64_loss / tau64, axis=1)
    for a in (c4_loss, c64_loss, c4_lp, c64_lp):
        a[miss] = 0.0
    return ScoreArrays(c4_loss=c4_loss, c4_log_proba=c4_lp, c64_loss=c64_loss,
                       c64_log_proba=c64_lp, class_log_prior=np.full(S, -np.log(S)),
                       missing=miss, c4_learners=6, c64_learners=2016)


def walk_scores(T=60, seed=1, missing=()):
    """A score source along a random walk on the graph: C64 log-probabilities
    from :func:`hmmgait.bench.kernels.make_problem`, C4s that favour the
    walk's next move with noise (so a greedy and an exact decoder can differ)."""
    from hmmgait.bench.kernels import make_problem

    ss, _, emit = make_problem(T, seed)
    rng = np.random.default_rng(seed + 100)
    c4 = rng.normal(size=(T, S, 4))
    truth = np.argmax(emit, 1)
    for t in range(1, T):
        k = ss.successor_kind(truth[t - 1], truth[t])
        if k >= 0:
            c4[t, truth[t - 1], k] += 1.5
    miss = np.zeros(T, bool)
    miss[list(missing)] = True
    return ArrayScores(c4_log_proba=log_softmax(c4, axis=2), c64_log_proba=emit, missing=miss)


# ------------------------------------------------------------------ noise
def test_temperature_recovers_the_calibration():
    a = synthetic_arrays()
    obs = ~a.missing
    np.testing.assert_allclose(noise.temperature(a.c4_loss, a.c4_log_proba, obs), 0.2, rtol=1e-9)
    np.testing.assert_allclose(noise.temperature(a.c64_loss, a.c64_log_proba, obs), 0.1,
                               rtol=1e-9)


def test_noise_level_zero_is_the_original():
    a = synthetic_arrays()
    for kind in ("gauss", "swap"):
        b = noise.corrupt(a, kind, 0.0, seed=3)
        assert b is a
        np.testing.assert_array_equal(b.c4_log_proba, a.c4_log_proba)


def test_gauss_noise_keeps_probabilities_normalised_and_losses_consistent():
    a = synthetic_arrays()
    b = noise.corrupt(a, "gauss", 1.5, seed=3)
    obs = ~a.missing
    np.testing.assert_allclose(logsumexp(b.c4_log_proba[obs], axis=2), 0.0, atol=1e-12)
    np.testing.assert_allclose(logsumexp(b.c64_log_proba[obs], axis=1), 0.0, atol=1e-12)
    # the losses moved with the probabilities: still log_softmax(−loss / τ)
    np.testing.assert_allclose(log_softmax(-b.c4_loss[obs] / 0.2, axis=2), b.c4_log_proba[obs],
                               atol=1e-9)
    np.testing.assert_allclose(log_softmax(-b.c64_loss[obs] / 0.1, axis=1),
                               b.c64_log_proba[obs], atol=1e-9)
    assert np.abs(b.c64_log_proba[obs] - a.c64_log_proba[obs]).mean() > 0.5
    # missing rows untouched, the input not modified, the draw reproducible
    np.testing.assert_array_equal(b.c4_loss[~obs], a.c4_loss[~obs])
    np.testing.assert_array_equal(a.c4_log_proba, synthetic_arrays().c4_log_proba)
    c = noise.corrupt(a, "gauss", 1.5, seed=3)
    np.testing.assert_array_equal(b.c64_loss, c.c64_loss)
    assert not np.array_equal(b.c64_loss, noise.corrupt(a, "gauss", 1.5, seed=4).c64_loss)


def test_swap_replaces_the_fraction_by_other_frames_scores():
    a = synthetic_arrays(T=50)
    obs = np.flatnonzero(~a.missing)                       # 48 observed frames
    b = noise.corrupt(a, "swap", 0.25, seed=0)
    changed = np.flatnonzero((b.c4_loss != a.c4_loss).any((1, 2)))
    assert changed.size == round(0.25 * obs.size) == 12
    assert set(changed) <= set(obs)
    for t in changed:
        # every array of frame t now holds one other observed frame's scores
        donors = [u for u in obs if u != t and np.array_equal(b.c4_loss[t], a.c4_loss[u])]
        assert len(donors) == 1
        u = donors[0]
        np.testing.assert_array_equal(b.c64_log_proba[t], a.c64_log_proba[u])
        np.testing.assert_array_equal(b.c4_log_proba[t], a.c4_log_proba[u])


def test_noise_rejects_bad_arguments():
    a = synthetic_arrays()
    with pytest.raises(HmmgaitError, match="kind"):
        noise.corrupt(a, "salt", 0.1, 0)
    with pytest.raises(HmmgaitError, match=r"\[0, 1\]"):
        noise.corrupt(a, "swap", 1.5, 0)
    with pytest.raises(HmmgaitError, match="≥ 0"):
        noise.corrupt(a, "gauss", -1, 0)


# ------------------------------------------------------------- beam width
def test_beam_width_one_is_dcs_and_full_width_is_cond_viterbi():
    for seed in (1, 2):
        decs = beam_width.decode_grid(walk_scores(seed=seed), widths=(1, 2, 64))
        assert beam_width.differing_frames(decs["beam B=1"].states, decs["dcs"].states) == 0
        assert beam_width.differing_frames(decs["beam B=64"].states,
                                           decs["cond-viterbi (C64 start)"].states) == 0
    # with several C4s almost tied the greedy path is not the MAP path somewhere
    assert any(beam_width.differing_frames(beam_width.decode_grid(walk_scores(seed=s),
                                                                  widths=(1,))["dcs"].states,
                                           beam_width.decode_grid(walk_scores(seed=s),
                                                                  widths=(64,))["beam B=64"]
                                           .states) > 0 for s in (1, 2, 3))


def test_differing_frames_counts_and_checks_lengths():
    assert beam_width.differing_frames([1, 2, 3, 4], [1, 0, 3, 0]) == 2
    with pytest.raises(ValueError):
        beam_width.differing_frames([1, 2], [1, 2, 3])


# ------------------------------------------------------------------- mask
def test_off_graph_fraction_on_a_hand_made_path():
    # P1V1=0 → stay 0 → advance P2V1=1 → P2V2=9 (view without pose: off) →
    # P3V2=10 (advance) → P7V4=30 (off)
    assert mask.off_graph_fraction([0, 0, 1, 9, 10, 30]) == pytest.approx(40.0)
    # P1V1 → P2V8 (advance turning to V⊟1 = 57) is on the graph
    assert mask.off_graph_fraction([0, 57]) == 0.0
    assert np.isnan(mask.off_graph_fraction([5]))


def test_uniform_transitions_are_fully_connected():
    A = mask.hmm_transitions("uniform").matrix()
    np.testing.assert_allclose(A, 1.0 / S, atol=1e-12)
    B = mask.hmm_transitions(mask.NO_MASK).matrix()
    off = ~SS.mask
    np.testing.assert_allclose(B[off], 1.0 / S, atol=1e-12)     # each off-graph state: 1/64
    np.testing.assert_allclose(B.sum(1), 1.0, atol=1e-12)


def test_leaky_conditional_rows():
    rng = np.random.default_rng(0)
    lt = log_softmax(rng.normal(size=(5, S, 4)), axis=2)
    succ = SS.successors
    dsucc, hard = mask.leaky_conditional(succ, lt, 0.0)
    _, soft = mask.leaky_conditional(succ, lt, 0.1)
    np.testing.assert_array_equal(dsucc[3], np.arange(S))
    i, k = 11, 2
    assert hard[2, i, succ[i, k]] == lt[2, i, k]
    assert np.isneginf(hard[2, i][~SS.mask[i]]).all()
    np.testing.assert_allclose(logsumexp(soft, axis=2), 0.0, atol=1e-12)
    np.testing.assert_allclose(soft[2, i][~SS.mask[i]], np.log(0.1 / 60))
    assert soft[2, i, succ[i, k]] == pytest.approx(np.log(0.9) + lt[2, i, k])


def test_leak_zero_construction_is_cond_viterbi():
    from hmmgait.decode import registry

    scores = walk_scores(seed=4)
    path, _ = mask.cond_viterbi_leaky(scores, 0.0)
    np.testing.assert_array_equal(path, registry.decode("cond-viterbi", scores).states)
    leaky, _ = mask.cond_viterbi_leaky(scores, 0.5)
    assert leaky.shape == path.shape


# ----------------------------------------------------------------- reinit
def test_start_states():
    true0 = SS.index(3, 2)                                   # P3V2
    assert reinit.start_state("c64", true0) is None
    assert reinit.start_state("correct", true0) == true0
    w = reinit.start_state("wrong", true0)
    assert (SS.pose(w), SS.view(w)) == (7, 6)               # half a cycle, opposite heading
    with pytest.raises(HmmgaitError, match="start"):
        reinit.start_state("left", true0)


# ---------------------------------------------------------------- stay_em
def test_true_p_stay_hand_case():
    assert stay_em.true_p_stay([4, 4, 5, 5, 5]) == pytest.approx(0.75)   # 3 of 4 moves stay
    assert np.isnan(stay_em.true_p_stay([1]))


def test_subsample_and_flatten():
    from hmmgait.evaluation.scenarios import PreparedScenario
    from hmmgait.run.streaming import ScoredVideo

    a = synthetic_arrays(T=9, missing=(3,))
    sv = ScoredVideo(arrays=a, frame_numbers=np.arange(1, 10), reasons=[None] * 9,
                     bboxes=[None] * 9, fps=30.0)
    prep = PreparedScenario(scenario="x", height=10.0, seed=0, perspective="off",
                            features_name="hog", labels={"state": np.arange(9)},
                            feature_set=None, scored=sv)
    half = stay_em.subsample(prep, 2)
    np.testing.assert_array_equal(half.true_states, [0, 2, 4, 6, 8])
    np.testing.assert_array_equal(half.scored.arrays.c4_loss, a.c4_loss[::2])
    assert half.scored.fps == 30.0 and half.scored.n_frames == 5
    assert stay_em.subsample(prep, 1) is prep
    flat = stay_em.flatten(prep, 0.25)
    obs = ~a.missing
    lp = flat.scored.arrays.c64_log_proba
    np.testing.assert_allclose(logsumexp(lp[obs], axis=1), 0.0, atol=1e-12)
    # the same ranking, a smaller spread
    np.testing.assert_array_equal(np.argsort(lp[obs], 1), np.argsort(a.c64_log_proba[obs], 1))
    assert np.ptp(lp[obs], 1).max() < np.ptp(a.c64_log_proba[obs], 1).min()
    assert stay_em.flatten(prep, 1.0) is prep


# ------------------------------------------------------------------ smoke
@pytest.mark.slow
def test_mask_quick_run(tmp_path):
    """``experiments/mask.py --quick``: one seed, 120 frames, real bank and
    renderer; writes JSON, Markdown and PNG."""
    assert mask.main(["--quick", "--out", str(tmp_path), "--no-progress"]) == 0
    data = json.loads((tmp_path / "mask.json").read_text())
    assert (tmp_path / "mask.png").stat().st_size > 1000
    assert "**Answer.**" in (tmp_path / "mask.md").read_text()
    rows = {(r["decoder"], r["mask"]): r for r in data["rows"]}
    assert rows[("hmm-viterbi", "hard mask")]["off_graph"]["mean"] == 0.0
    assert rows[("cond-viterbi", "hard mask")]["differs_from_cond_viterbi"] == 0
    for r in data["rows"]:
        assert 0.0 <= r["e_pose_te"]["mean"] <= 100.0
