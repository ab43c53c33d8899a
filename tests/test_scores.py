"""Score sources and the bank's scoring API: shapes, successor order, counting, missing frames."""
import numpy as np
import pytest
from scipy.special import log_softmax

from hmmgait.classify.bank import ClassifierBank
from hmmgait.classify.ecoc import ECOCClassifier
from hmmgait.decode import registry
from hmmgait.decode.result import Decoding
from hmmgait.decode.scores import ArrayScores, BankScores
from hmmgait.graph.states import StateSpace

SS = StateSpace()
OVO4 = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                 [0, 0, -1, 0, -1, -1]])


def _random_bank(rng, d=7):
    c4 = []
    for s in range(64):
        classes = rng.permutation(SS.successors[s])          # any stored order
        c4.append(ECOCClassifier.from_linear(classes, OVO4, rng.normal(size=(6, d)),
                                             rng.normal(size=6)))
    return ClassifierBank.from_models(c4, c4_temperature=0.7)


def test_bank_maps_classes_by_value_to_successor_order():
    rng = np.random.default_rng(1)
    bank = _random_bank(rng)
    X = rng.normal(size=(5, 7))
    for s in (0, 36, 63):
        m = bank.c4_[s]
        loss_by_class = dict(zip(m.classes_.tolist(), m.loss(X).T))
        want = np.stack([loss_by_class[int(t)] for t in SS.successors[s]], 1)
        np.testing.assert_allclose(bank.c4_loss(X, s), want)
    stacked = bank.c4_loss_all(X)
    for s in range(64):
        np.testing.assert_allclose(stacked[:, s], bank.c4_loss(X, s), atol=1e-12)
    lp = bank.conditional_log_probs(X)
    np.testing.assert_allclose(np.exp(lp).sum(-1), 1.0)
    np.testing.assert_allclose(lp[:, 36], log_softmax(-stacked[:, 36] / 0.7, axis=1))
    np.testing.assert_allclose(bank.conditional_log_probs_one(X[2], 36), lp[2, 36])


def test_bank_rejects_wrong_class_sets():
    c4 = [ECOCClassifier.from_linear(SS.successors[s], OVO4, np.ones((6, 3)), np.zeros(6))
          for s in range(64)]
    c4[5] = ECOCClassifier.from_linear([0, 1, 2, 3], OVO4, np.ones((6, 3)), np.zeros(6))
    with pytest.raises(ValueError, match=r"c4\[5\]"):
        ClassifierBank.from_models(c4)
    with pytest.raises(ValueError, match="64 classifiers"):
        ClassifierBank.from_models(c4[:10])


def test_bank_scores_count_and_mark_missing():
    from hmmgait.decode.scores import CostMeter
    rng = np.random.default_rng(3)
    bank = _random_bank(rng)
    X = rng.normal(size=(4, 7))
    sc = BankScores(bank, X, missing=[False, True, False, False])
    meter = CostMeter(sc)
    meter.c4_loss_one(0, 36)
    np.testing.assert_array_equal(meter.binary_evaluations, [6, 0, 0, 0])
    with pytest.raises(ValueError, match="frame 2 is missing"):
        meter.c4_loss_one(1, 36)
    np.testing.assert_array_equal(meter.binary_evaluations, [6, 0, 0, 0])
    allp = meter.conditional_log_probs()
    assert np.isnan(allp[1]).all() and np.isfinite(allp[[0, 2, 3]]).all()
    np.testing.assert_array_equal(meter.binary_evaluations, [6 + 384, 0, 384, 384])
    meter.conditional_log_probs()             # computed once, charged once
    np.testing.assert_array_equal(meter.binary_evaluations, [6 + 384, 0, 384, 384])
    assert not hasattr(sc, "binary_evaluations")      # the source itself counts nothing
    with pytest.raises(ValueError, match="features have 5 values"):
        BankScores(bank, np.zeros((3, 5)))
    with pytest.raises(ValueError, match="no C64"):
        sc.c64_log_proba()


def test_array_scores_defaults_and_errors():
    rng = np.random.default_rng(4)
    loss = rng.random((3, 64, 4))
    sc = ArrayScores(c4_loss=loss)
    np.testing.assert_allclose(sc.conditional_log_probs(), log_softmax(-loss, axis=2))
    assert not sc.has_c64
    with pytest.raises(ValueError, match="c4_loss must have shape"):
        ArrayScores(c4_loss=np.zeros((3, 64, 3)))
    with pytest.raises(ValueError, match="different frame counts"):
        ArrayScores(c4_loss=loss, c64_loss=np.zeros((4, 64)))


def test_decoding_validates_and_derives():
    d = Decoding("x", states=[36, 37, 45], missing=[False, False, True])
    np.testing.assert_array_equal(d.poses, [5, 6, 6])
    np.testing.assert_array_equal(d.labels, [37, 38, 46])
    assert d.pose_changes == 1
    with pytest.raises(ValueError, match="states"):
        Decoding("x", states=[64], missing=[False])


def test_registry_unknown_name_lists_available():
    with pytest.raises(ValueError, match="unknown decoder 'nope'"):
        registry.get("nope")


def test_precomputed_scores_equal_lazy_bank_scores_and_count_independently():
    from hmmgait.run.streaming import score_features
    rng = np.random.default_rng(5)
    bank = _random_bank(rng)
    X = rng.normal(size=(6, 7))
    missing = [False, False, True, False, False, False]
    lazy = BankScores(bank, X, missing)
    pre = score_features(bank, X, missing).to_scores(bank.state_space)
    np.testing.assert_allclose(pre.conditional_log_probs(), lazy.conditional_log_probs())
    np.testing.assert_allclose(pre.c4_loss_one(3, 20), lazy.c4_loss_one(3, 20))
    from hmmgait.decode.scores import CostMeter
    a, b = CostMeter(pre), CostMeter(pre)
    a.c4_loss_one(0, 1)
    assert a.binary_evaluations.sum() == 6 and b.binary_evaluations.sum() == 0
    # two decoders on one source: each Decoding carries its own cost
    d1 = registry.decode("dcs", pre, init_state=36)
    d2 = registry.decode("dcs", pre, init_state=36)
    np.testing.assert_array_equal(d1.binary_evaluations, np.where(missing, 0, 6))
    np.testing.assert_array_equal(d2.binary_evaluations, d1.binary_evaluations)


def test_precomputed_c64_scores_equal_the_banks_own():
    from hmmgait.classify.ecoc import coding_onevsone
    from hmmgait.run.streaming import score_features
    rng = np.random.default_rng(6)
    c4 = _random_bank(rng).c4_
    M = coding_onevsone(64)
    c64 = ECOCClassifier.from_linear(np.arange(64), M, rng.normal(size=(M.shape[1], 7)),
                                     rng.normal(size=M.shape[1]))
    bank = ClassifierBank.from_models(c4, c64=c64, c64_temperature=0.3)
    X = rng.normal(size=(4, 7))
    pre = score_features(bank, X).to_scores(bank.state_space)
    np.testing.assert_allclose(pre.c64_loss_one(1), bank.c64_loss(X)[1])
    np.testing.assert_allclose(pre.c64_log_proba(), bank.c64_log_proba(X))
    np.testing.assert_allclose(pre.c64_log_proba(), log_softmax(-bank.c64_loss(X) / 0.3, axis=1))
