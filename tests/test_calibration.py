"""Temperature calibration, reliability figures, and the unsupervised temperature fit."""
import itertools
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.special import log_softmax, logsumexp

from hmmgait.graph.model import DEFAULT_MODEL, GaitModel
from hmmgait.graph.transitions import Transitions
from hmmgait.classify.calibration import (bank_sequence_loglik, calibrate_classifier,
                                          fit_temperature, fit_temperature_unsupervised,
                                          reliability,
                                          successor_forward_loglik, temperature_nll)
from hmmgait.classify.ecoc import ECOCClassifier
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace


def test_fit_temperature_recovers_the_generating_temperature():
    rng = np.random.default_rng(0)
    L = rng.uniform(0, 1, size=(20000, 6))
    for tau in (0.05, 0.3):
        p = np.exp(log_softmax(-L / tau, axis=1))
        y = (p.cumsum(1) > rng.uniform(size=(len(L), 1))).argmax(1)
        fit = fit_temperature(L, y)
        assert abs(fit / tau - 1) < 0.05, (tau, fit)
        # it is the minimum of the held-out NLL
        assert temperature_nll(fit, L, y) <= min(temperature_nll(fit * f, L, y)
                                                 for f in (0.9, 1.1))


def test_fit_temperature_hits_the_lower_bound_when_all_right_by_a_margin():
    L = np.array([[0.0, 1.0], [1.0, 0.0]])
    # the NLL decreases all the way to τ → 0: the fit runs into the bound's flat end
    assert fit_temperature(L, np.array([0, 1]), bounds=(1e-2, 10)) < 0.03


def test_reliability_by_hand():
    p = np.array([[0.9, 0.1], [0.6, 0.4], [0.3, 0.7]])
    y = np.array([0, 1, 1])
    r = reliability(np.log(p), y, n_bins=10)
    # bins: 0.9 right, 0.6 wrong, 0.7 right → (0.1 + 0.6 + 0.3) / 3
    assert r["ece"] == pytest.approx(1 / 3)
    assert r["brier"] == pytest.approx((0.02 + 0.72 + 0.18) / 3)
    assert r["log_loss"] == pytest.approx(-(np.log(0.9) + np.log(0.4) + np.log(0.7)) / 3)
    assert r["accuracy"] == pytest.approx(2 / 3) and r["n"] == 3


def test_calibrate_classifier_lowers_heldout_log_loss():
    rng = np.random.default_rng(1)
    centers = 3.0 * np.eye(6)
    y = rng.integers(0, 6, 900)
    X = centers[y] + rng.normal(scale=1.0, size=(900, 6))
    m = ECOCClassifier().fit(X[:300], y[:300])
    before = -np.log(m.predict_proba(X[600:])[np.arange(300), y[600:]]).mean()
    pred = m.predict(X[600:])
    calibrate_classifier(m, X[300:600], y[300:600])
    after = -np.log(m.predict_proba(X[600:])[np.arange(300), y[600:]]).mean()
    assert after < before
    assert np.array_equal(m.predict(X[600:]), pred)
    with pytest.raises(ValueError, match="classes_"):
        calibrate_classifier(m, X[:3], np.array([0, 1, 9]))


def _brute_force_loglik(E, A, succ, init, missing):
    T, S = E.shape
    E = E.copy()
    E[missing] = 0.0
    terms = []
    for path in itertools.product(range(S), repeat=T):
        lp = init[path[0]] + E[0, path[0]]
        ok = True
        for t in range(1, T):
            k = np.flatnonzero(succ[path[t - 1]] == path[t])
            if k.size == 0:
                ok = False
                break
            lp += A[t, path[t - 1], k[0]] + E[t, path[t]]
        if ok:
            terms.append(lp)
    return logsumexp(terms)


def test_successor_forward_matches_brute_force_enumeration():
    space = StateSpace(3, 3)
    S, T = space.n_states, 4
    rng = np.random.default_rng(2)
    E = rng.normal(size=(T, S))
    A = rng.normal(size=(T, S, 4))
    init = log_softmax(rng.normal(size=S))
    missing = np.array([False, False, True, False])
    got = successor_forward_loglik(E, A, space.successors, init, missing)
    assert got == pytest.approx(_brute_force_loglik(E, A, space.successors, init, missing))
    # a fixed (S, 4) table is broadcast over time
    got2 = successor_forward_loglik(E, A[1], space.successors, init)
    want2 = _brute_force_loglik(E, np.broadcast_to(A[1], A.shape), space.successors, init,
                                np.zeros(T, bool))
    assert got2 == pytest.approx(want2)


def _graph_walk(T, model=DEFAULT_MODEL, seed=0):
    # a walk under the prior the calibration assumes: the decoders' own (one model)
    rng = np.random.default_rng(seed)
    p = model.transitions.row()
    s = [0]
    for _ in range(T - 1):
        s.append(DEFAULT_STATE_SPACE.successors[s[-1], rng.choice(4, p=p)])
    return np.array(s), rng


@pytest.mark.parametrize("sigma", [0.3, 0.6])
def test_unsupervised_temperature_recovers_truth_on_a_graph_hmm(sigma):
    # o_t = e_{s_t} + N(0, σ²): log p(o | s) = o_s / σ² + c, so with L = −o the
    # true posterior is softmax(−L / τ*) with τ* = σ²
    S = 64
    # 1600 frames: under the decoders' prior (p_stay 0.733: fewer moves than the
    # 0.5 this test once assumed) the C4 fit's spread over seeds at 400 frames was
    # up to 42 %, at 1600 within 10 % (measured, seeds 0-2, both σ)
    s, rng = _graph_walk(1600)
    L = -(np.eye(S)[s] + rng.normal(scale=sigma, size=(len(s), S)))
    bank = SimpleNamespace(state_space=DEFAULT_STATE_SPACE, c64_loss=lambda X: X,
                           class_log_prior_=np.full(S, -np.log(S)),
                           c4_loss_all=lambda X: X[:, DEFAULT_STATE_SPACE.successors])
    tau = fit_temperature_unsupervised(bank_sequence_loglik(bank, L, which="c64"))
    assert abs(tau / sigma ** 2 - 1) < 0.15, tau
    tau4 = fit_temperature_unsupervised(bank_sequence_loglik(bank, L, which="c4"))
    assert abs(tau4 / sigma ** 2 - 1) < 0.35, tau4
    # documented limitation: with a uniform graph prior the C4 likelihood is flat (= 0)
    uniform = GaitModel(transitions=Transitions.from_kind_probabilities(0.25, 0.25))
    flat = bank_sequence_loglik(bank, L, which="c4", model=uniform)
    assert flat(0.01) == pytest.approx(0.0, abs=1e-9) and flat(3.0) == pytest.approx(0.0, abs=1e-9)


def test_bad_calibration_input():
    with pytest.raises(ValueError, match="held-out"):
        fit_temperature(np.zeros((0, 3)), np.zeros(0, int))
    with pytest.raises(ValueError, match="positions"):
        fit_temperature(np.zeros((2, 3)), np.array([0, 3]))
    with pytest.raises(ValueError, match="stay"):
        Transitions.from_kind_probabilities(stay=0.9, turn=0.1)
    with pytest.raises(ValueError, match="which"):
        bank_sequence_loglik(SimpleNamespace(state_space=DEFAULT_STATE_SPACE), np.zeros((2, 3)),
                             which="c8")


@pytest.mark.slow
@pytest.mark.reference
def test_unsupervised_c4_temperature_on_the_authors_frames(uav_h10):
    from hmmgait.classify.bank import DEFAULT_TEMPERATURE
    from hmmgait.classify.matlab import load_matlab_bank
    from hmmgait.run.pipeline import extract_features
    from hmmgait.vision.segment import SegmentParams
    fs = extract_features(uav_h10 / "frames", SegmentParams(roi=(100, 50, 950, 660)),
                          progress=False)
    bank = load_matlab_bank(uav_h10 / "c4")
    f = bank_sequence_loglik(bank, fs.features, which="c4", missing=fs.missing)
    bank.fit_temperature_unsupervised(fs.features, missing=fs.missing, which="c4")
    tau = bank.unsupervised_temperatures_["c4"]
    assert np.all(bank.c4_temperature_ == tau)
    # a real interior maximum, far sharper than the flat default
    assert f(tau) > f(tau * 0.7) and f(tau) > f(tau / 0.7)
    assert f(tau) > f(DEFAULT_TEMPERATURE) + 10.0


def test_pairwise_coupling_recovers_consistent_pair_probabilities():
    # r_ij = p_i / (p_i + p_j) exactly: method 2's minimum is p itself (objective 0)
    from hmmgait.classify.calibration import pairwise_coupling_log_proba
    from hmmgait.classify.ecoc import coding_onevsone
    rng = np.random.default_rng(4)
    K = 5
    M = coding_onevsone(K)
    i, j = np.argmax(M == 1, 0), np.argmax(M == -1, 0)
    p = rng.dirichlet(np.ones(K), size=3)
    slope = 2.0
    r = p[:, i] / (p[:, i] + p[:, j])
    scores = np.log(r / (1 - r)) / slope                  # σ(slope · s) = r
    lp = pairwise_coupling_log_proba(scores, M, slope)
    assert np.allclose(np.exp(lp), p, atol=1e-9)


def test_coupling_slope_minimises_heldout_log_loss():
    from hmmgait.classify.calibration import fit_coupling_slope, pairwise_coupling_log_proba
    from hmmgait.classify.ecoc import coding_onevsone
    rng = np.random.default_rng(5)
    M = coding_onevsone(4)
    y = rng.integers(0, 4, 400)
    s = M[y].astype(float) * 1.0 + rng.normal(scale=1.0, size=(400, 6))
    a = fit_coupling_slope(s, M, y)
    nll = lambda a: -pairwise_coupling_log_proba(s, M, a)[np.arange(400), y].mean()
    assert nll(a) <= min(nll(a * 0.8), nll(a * 1.25))
    with pytest.raises(ValueError, match="one-versus-one"):
        pairwise_coupling_log_proba(s[:, :4], -np.ones((4, 4)), 1.0)


def test_coupling_in_chunks_equals_one_system_batch(monkeypatch):
    import hmmgait.classify.calibration as cal
    from hmmgait.classify.ecoc import coding_onevsone
    M = coding_onevsone(6)
    s = np.random.default_rng(0).normal(size=(130, 15))
    whole = cal.pairwise_coupling_log_proba(s, M, 2.0)
    monkeypatch.setattr(cal, "_COUPLING_CHUNK", 16)
    assert np.array_equal(cal.pairwise_coupling_log_proba(s, M, 2.0), whole)
