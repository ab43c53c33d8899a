"""ClassifierBank.fit: C64 + 64 C4s from (features, state) pairs, fallbacks, calibration."""
import numpy as np
import pytest

from hmmgait.classify.bank import DEFAULT_TEMPERATURE, ClassifierBank, stratified_split
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SPACE

S = SPACE.n_states


def toy(n_per_state=10, noise=0.6, seed=0, D=24, states=None):
    """Gaussian blobs, one random centre per state (separable at this noise)."""
    rng = np.random.default_rng(123)
    centers = rng.normal(scale=3.0, size=(S, D))
    rng = np.random.default_rng(seed)
    y = np.repeat(np.arange(S) if states is None else np.asarray(states), n_per_state)
    X = centers[y] + rng.normal(scale=noise, size=(len(y), D))
    return X, y


@pytest.fixture(scope="module")
def fitted():
    X, y = toy()
    bank = ClassifierBank(seed=0).fit(X, y, progress=False)
    return bank, X, y


def test_fit_returns_self_with_c64_and_c4s(fitted):
    bank, X, y = fitted
    assert bank.has_c64 and len(bank.c4_) == S
    assert bank.c64_n_learners == 2016
    assert all(bank.c4_n_learners(s) == 6 for s in range(S))
    r = bank.fit_report_
    assert r["n_train"] + r["n_calibration"] == len(y)
    assert r["absent_states"] == [] and r["c4_without_data"] == []


def test_c64_and_every_c4_classify_a_fresh_draw(fitted):
    bank, _, _ = fitted
    Xt, yt = toy(seed=7)
    assert np.array_equal(bank.c64_loss(Xt).argmin(1), yt)
    L = bank.c4_loss_all(Xt)                                   # (n, S, 4) successor order
    for s in range(S):
        for k, t in enumerate(SPACE.successors[s]):
            m = yt == t
            assert np.all(L[m, s].argmin(1) == k), (s, k)


def test_reused_pair_learners_equal_separately_trained_c4s(fitted):
    # one-versus-one: C4's learner (a, b) sees the same samples as C64's (a, b)
    bank, X, y = fitted
    alone = ClassifierBank(seed=0, fit_c64=False).fit(X, y, progress=False)
    assert not alone.has_c64
    for s in (0, 17, 36, 63):
        assert np.allclose(alone.c4_[s].coef_, bank.c4_[s].coef_, atol=1e-9)
        assert np.allclose(alone.c4_[s].intercept_, bank.c4_[s].intercept_, atol=1e-9)


def test_calibrated_temperatures_keep_every_argmax(fitted):
    bank, _, _ = fitted
    assert bank.c64_temperature_ != DEFAULT_TEMPERATURE
    Xt, _ = toy(seed=8, noise=1.5)
    assert np.array_equal(bank.c64_log_proba(Xt).argmax(1), bank.c64_loss(Xt).argmin(1))
    assert np.array_equal(bank.conditional_log_probs(Xt).argmax(2),
                          bank.c4_loss_all(Xt).argmin(2))
    assert np.allclose(np.exp(bank.conditional_log_probs(Xt)).sum(2), 1.0)


def test_calibration_lowers_heldout_log_loss():
    X, y = toy(noise=2.2, n_per_state=12)
    bank = ClassifierBank(calibration_fraction=0.3).fit(X, y, progress=False)
    Xt, yt = toy(noise=2.2, seed=11)
    lp = bank.c64_log_proba(Xt)
    raw = ClassifierBank.from_models(bank.c4_, bank.c64_).c64_log_proba(Xt)   # τ = 1
    nll = lambda a: -a[np.arange(len(yt)), yt].mean()
    assert nll(lp) < nll(raw)
    r = bank.fit_report_
    assert r["c64"]["after"]["log_loss"] <= r["c64"]["before"]["log_loss"]
    assert r["c4"]["after"]["log_loss"] <= r["c4"]["before"]["log_loss"]


def test_absent_state_is_reported_and_never_predicted():
    gone = 36
    keep = [s for s in range(S) if s != gone]
    X, y = toy(states=keep)
    with pytest.warns(UserWarning, match="P5V5"):
        bank = ClassifierBank().fit(X, y, progress=False)
    assert bank.fit_report_["absent_states"] == [gone]
    Xt, yt = toy(seed=5)
    assert not np.any(bank.c64_loss(Xt).argmin(1) == gone)
    # the C4s that hold state 36 never choose it; the other three still work
    for s in np.flatnonzero((SPACE.successors == gone).any(1)):
        k_gone = int(np.flatnonzero(SPACE.successors[s] == gone)[0])
        L = bank.c4_loss(Xt, s)
        assert not np.any(L.argmin(1) == k_gone)
        for k, t in enumerate(SPACE.successors[s]):
            if t != gone:
                assert np.all(L[yt == t].argmin(1) == k)


def test_c4_without_any_data_is_uniform():
    s0 = 9
    gone = set(SPACE.successors[s0].tolist())
    X, y = toy(states=[s for s in range(S) if s not in gone])
    with pytest.warns(UserWarning, match="4 state"):
        bank = ClassifierBank().fit(X, y, progress=False)
    assert s0 in bank.fit_report_["c4_without_data"]
    lp = bank.conditional_log_probs(toy(seed=3)[0])[:, s0]
    assert np.allclose(lp, np.log(0.25))


def test_onevsall_bank_and_no_calibration():
    X, y = toy()
    bank = ClassifierBank(
        c64_coding="onevsall", c4_coding="onevsall", calibration_fraction=0.0,
    ).fit(X, y, progress=False)
    assert bank.c64_n_learners == 64 and bank.c4_n_learners(0) == 4
    assert bank.c64_temperature_ == DEFAULT_TEMPERATURE
    Xt, yt = toy(seed=9)
    assert np.array_equal(bank.c64_loss(Xt).argmin(1), yt)


def test_per_classifier_temperatures():
    X, y = toy(n_per_state=20, noise=2.0)
    bank = ClassifierBank(
        c4_calibration="per-classifier", min_calibration_samples=10, calibration_fraction=0.5,
    ).fit(X, y, progress=False)
    assert len(np.unique(bank.c4_temperature_)) > 1


def test_stratified_split_by_hand():
    y = np.array([0] * 10 + [1] * 1 + [2] * 3)
    train, cal = stratified_split(y, 0.2, 0, 3)
    assert sorted(np.r_[train, cal]) == list(range(14))
    assert np.bincount(y[cal], minlength=3).tolist() == [2, 0, 1]
    t2, c2 = stratified_split(y, 0.2, 0, 3)
    assert np.array_equal(cal, c2)


def test_bad_training_input_is_named():
    X, y = toy(n_per_state=2)
    with pytest.raises(ValueError, match="states must be"):
        ClassifierBank().fit(X, y[:-1], progress=False)
    X2 = X.copy()
    X2[5, 3] = np.nan
    with pytest.raises(ValueError, match="row 5"):
        ClassifierBank().fit(X2, y, progress=False)
    with pytest.raises(ValueError, match="states"):
        ClassifierBank().fit(X, np.where(y == 0, 64, y), progress=False)
    with pytest.raises(ValueError, match="calibration_fraction"):
        ClassifierBank(calibration_fraction=1.0).fit(X, y, progress=False)
    with pytest.raises(ValueError, match="at least 2 states"):
        ClassifierBank().fit(X[:2], y[:2], progress=False)


def test_unsupervised_temperature_matches_supervised_fit_on_a_walk():
    from hmmgait.classify.calibration import fit_temperature
    from hmmgait.graph.model import DEFAULT_MODEL
    X, y = toy(noise=2.0)
    bank = ClassifierBank().fit(X, y, progress=False)
    # an unlabelled "video": a walk on the graph with the prior the fit assumes
    # (the decoders' own, DEFAULT_MODEL)
    rng = np.random.default_rng(5)
    p = DEFAULT_MODEL.transitions.row()
    walk = [0]
    for _ in range(299):
        walk.append(SPACE.successors[walk[-1], rng.choice(4, p=p)])
    walk = np.array(walk)
    centers = np.random.default_rng(123).normal(scale=3.0, size=(S, 24))
    Xs = centers[walk] + np.random.default_rng(9).normal(scale=2.0, size=(len(walk), 24))
    supervised = fit_temperature(bank.c64_loss(Xs), walk)
    bank.c64_calibration_, bank.c64_pair_slope_ = "coupling", 5.0
    bank.fit_temperature_unsupervised(Xs, which="c64")
    assert bank.c64_calibration_ == "temperature"
    assert abs(bank.c64_temperature_ / supervised - 1) < 0.25
    assert bank.unsupervised_temperatures_ == {"c64": bank.c64_temperature_}
    with pytest.raises(ValueError, match="which"):
        bank.fit_temperature_unsupervised(Xs, which="c8")


def test_refit_uses_all_samples_and_keeps_heldout_temperatures():
    X, y = toy(noise=1.5)
    first = ClassifierBank(refit=False).fit(X, y, progress=False)
    final = ClassifierBank().fit(X, y, progress=False)              # refit=True default
    everything = ClassifierBank(calibration_fraction=0.0,
    ).fit(X, y, progress=False)
    assert final.fit_report_["refit_on_all"] and final.fit_report_["n_final"] == len(y)
    assert first.fit_report_["n_final"] == first.fit_report_["n_train"] < len(y)
    # the learners are those of a fit on every sample, the temperatures the held-out ones
    assert np.allclose(final.c64_.coef_, everything.c64_.coef_)
    assert np.allclose(final.c4_[12].coef_, everything.c4_[12].coef_)
    assert final.c64_temperature_ == first.c64_temperature_ != DEFAULT_TEMPERATURE
    assert np.array_equal(final.c4_temperature_, first.c4_temperature_)
    assert final.fit_report_["c64"] == first.fit_report_["c64"]


def test_stacked_c4_scores_equal_one_c4_at_a_time(fitted):
    bank, _, _ = fitted
    Xt, _ = toy(seed=21)
    Xt = Xt.astype(np.float32)
    L = bank.c4_loss_all(Xt)
    for s in range(0, S, 7):
        assert np.array_equal(L[:, s], bank.c4_loss(Xt, s))
        # one frame at a time is a matrix-vector product: equal up to rounding
        assert np.allclose(bank.conditional_log_probs(Xt)[:, s],
                           np.stack([bank.conditional_log_probs_one(x, s) for x in Xt]),
                           rtol=1e-9, atol=1e-9)


def test_c64_coupling_is_chosen_by_heldout_log_loss():
    X, y = toy(noise=2.2, n_per_state=12)
    bank = ClassifierBank(calibration_fraction=0.3).fit(X, y, progress=False)
    r = bank.fit_report_
    coupled = r["c64"]["coupling"]["after"]["log_loss"]
    chosen = "coupling" if coupled < r["c64"]["after"]["log_loss"] else "temperature"
    assert r["c64_calibration"] == bank.c64_calibration_ == chosen
    Xt, _ = toy(noise=2.2, seed=12)
    assert np.allclose(np.exp(bank.c64_log_proba(Xt)).sum(1), 1.0)
    plain = ClassifierBank(calibration_fraction=0.3, c64_coupling=False).fit(X, y, progress=False)
    assert plain.c64_calibration_ == "temperature" and "coupling" not in plain.fit_report_["c64"]
    # the C4s keep their arg-max either way (DCS = beam width 1)
    assert np.array_equal(bank.conditional_log_probs(Xt).argmax(2), bank.c4_loss_all(Xt).argmin(2))


def test_bank_follows_the_scikit_learn_estimator_contract():
    """Hyper-parameters are kept as given and round-trip through get_params /
    clone; fit learns trailing-underscore state and returns self."""
    from sklearn.base import clone
    bank = ClassifierBank(calibration_fraction=0.3, seed=4, fit_c64=False, refit=False)
    params = bank.get_params()
    assert params["calibration_fraction"] == 0.3 and params["seed"] == 4
    assert params["fit_c64"] is False and params["state_space"] == SPACE
    twin = clone(bank)
    assert twin is not bank and twin.get_params() == params
    assert not hasattr(twin, "c4_")                      # clone copies no learned state
    twin.set_params(seed=5)
    assert twin.seed == 5 and bank.seed == 4
