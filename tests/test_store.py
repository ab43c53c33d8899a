"""save_bank / load_bank: identical scores after a round trip; tampered files refused clearly."""
import json

import numpy as np
import pytest
from sklearn.svm import SVC

from hmmgait.classify.bank import ClassifierBank
from hmmgait.classify.store import NPZ_NAME, JSON_NAME, load_bank, save_bank
from hmmgait.errors import ModelFileError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SPACE

S = SPACE.n_states
FEATURES = {"name": "toy", "params": {"scale": 3.0, "cells": [4, 4]}}


def toy(seed=0, n=6, D=16):
    rng = np.random.default_rng(42)
    centers = rng.normal(scale=3.0, size=(S, D))
    rng = np.random.default_rng(seed)
    y = np.repeat(np.arange(S), n)
    return (centers[y] + rng.normal(scale=0.8, size=(len(y), D))).astype(np.float32), y


@pytest.fixture(scope="module")
def bank():
    X, y = toy()
    return ClassifierBank().fit(X, y, progress=False)


@pytest.fixture(params=["dual", "dense"])
def saved(bank, tmp_path, request):
    return save_bank(bank, tmp_path / "model", FEATURES, storage=request.param)


def _rewrite_npz(d, change):
    with np.load(d / NPZ_NAME, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    np.savez(d / NPZ_NAME, **arrays)


def test_round_trip_gives_identical_scores(bank, saved):
    loaded = load_bank(saved)
    Xt, _ = toy(seed=3)
    assert np.array_equal(loaded.c64_loss(Xt), bank.c64_loss(Xt))
    assert np.array_equal(loaded.c4_loss_all(Xt), bank.c4_loss_all(Xt))
    assert np.array_equal(loaded.emission_log_probs(Xt), bank.emission_log_probs(Xt))
    assert np.array_equal(loaded.conditional_log_probs(Xt), bank.conditional_log_probs(Xt))
    assert np.array_equal(loaded.c4_temperature_, bank.c4_temperature_)
    assert loaded.c64_temperature_ == bank.c64_temperature_
    assert loaded.c64_.coef_.dtype == np.float32
    assert loaded.feature_info_ == {**FEATURES, "length": 16}
    for s in (0, 40):
        assert np.array_equal(loaded.c4_[s].classes_, bank.c4_[s].classes_)
        assert np.array_equal(loaded.c4_[s].constant_learners_, bank.c4_[s].constant_learners_)


def test_bank_without_c64_round_trips(tmp_path):
    X, y = toy()
    b = ClassifierBank(fit_c64=False).fit(X, y, progress=False)
    loaded = load_bank(save_bank(b, tmp_path / "c4only", FEATURES))
    assert not loaded.has_c64
    Xt, _ = toy(seed=4)
    assert np.array_equal(loaded.conditional_log_probs(Xt), b.conditional_log_probs(Xt))


def _storage(d):
    return json.loads((d / JSON_NAME).read_text())["storage"]


def test_files_are_plain_npz_and_json(saved):
    meta = json.loads((saved / JSON_NAME).read_text())
    assert meta["schema"] == "hmmgait-bank" and meta["schema_version"] == 1
    with np.load(saved / NPZ_NAME, allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)
        if meta["storage"] == "dense":
            assert z["c64_coef"].shape == (2016, 16) and z["c4_coef"].shape == (384, 16)
        else:
            assert "c64_coef" not in z.files
            n_sv = int(z["basis_shape"][0])
            assert 0 < n_sv <= len(toy()[1]) and z["basis_shape"][1] == 16
            assert z["c64_dual_shape"].tolist() == [2016, n_sv]
            assert z["c4_dual_shape"].tolist() == [384, n_sv]


def test_auto_storage_picks_dual_for_sparse_features(bank, tmp_path):
    size = lambda d: sum(p.stat().st_size for p in d.iterdir())
    # dense toy features: the dense weights are smaller
    assert _storage(save_bank(bank, tmp_path / "a1", FEATURES)) == "dense"
    # sparse, high-dimensional features (as HOG): dual
    rng = np.random.default_rng(0)
    D = 3000
    centers = np.zeros((S, D), np.float32)
    for s in range(S):
        centers[s, rng.choice(D, 30, replace=False)] = 3.0
    y = np.repeat(np.arange(S), 4)
    X = centers[y] * rng.uniform(0.7, 1.3, size=(len(y), D)).astype(np.float32)
    sparse_bank = ClassifierBank().fit(X, y, progress=False)
    auto = save_bank(sparse_bank, tmp_path / "auto", FEATURES)
    dense = save_bank(sparse_bank, tmp_path / "dense", FEATURES, storage="dense")
    assert _storage(auto) == "dual" and size(auto) < size(dense) / 5
    loaded = load_bank(auto)
    assert np.array_equal(loaded.c64_loss(X[:50]), sparse_bank.c64_loss(X[:50]))
    # a reloaded dual bank keeps its dual form: saving it again gives the same arrays
    again = save_bank(loaded, tmp_path / "again", FEATURES)
    with np.load(auto / NPZ_NAME) as a, np.load(again / NPZ_NAME) as b:
        assert sorted(a.files) == sorted(b.files)
        assert all(np.array_equal(a[k], b[k]) for k in a.files)


def test_wrong_feature_length_is_refused(saved):
    if _storage(saved) == "dense":
        _rewrite_npz(saved, lambda a: a.update(c4_coef=a["c4_coef"][:, :15]))
        match = r"array 'c4_coef' has shape \[384, 15\], bank.json declares \[384, 16\]"
    else:
        def widen(a):
            a["basis_shape"] = np.array([a["basis_shape"][0], 17])
        _rewrite_npz(saved, widen)
        match = "basis has feature length 17, expected 16"
    with pytest.raises(ModelFileError, match=match):
        load_bank(saved)


def test_wrong_feature_length_declared_in_json_is_refused(saved):
    meta = json.loads((saved / JSON_NAME).read_text())
    meta["n_features"] = 32292
    meta["features"]["length"] = 32292
    (saved / JSON_NAME).write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match="feature length 16, expected 32292"):
        load_bank(saved)


def test_corrupt_sparse_arrays_are_refused(saved):
    if _storage(saved) == "dense":
        pytest.skip("dense storage has no sparse arrays")
    def corrupt(a):
        a["c64_dual_indices"] = a["c64_dual_indices"] + 10 ** 6
    _rewrite_npz(saved, corrupt)
    with pytest.raises(ModelFileError, match="c64_dual_"):
        load_bank(saved)


@pytest.mark.parametrize("name", ["c64_coef", "basis_data", "c4_dual_indptr", "c4_intercept",
                                  "c4_classes"])
def test_missing_array_is_named(saved, name):
    with np.load(saved / NPZ_NAME) as z:
        if name not in z.files:
            pytest.skip(f"{_storage(saved)} storage has no {name}")
    _rewrite_npz(saved, lambda a: a.pop(name))
    with pytest.raises(ModelFileError, match=f"array '{name}' is missing"):
        load_bank(saved)


def test_wrong_class_set_is_refused(saved):
    def swap(a):
        a["c4_classes"][5, 0] = 63
    _rewrite_npz(saved, swap)
    with pytest.raises(ModelFileError, match=r"C4 5 \(P6V1\)"):
        load_bank(saved)


def test_unknown_schema_version_is_refused(saved):
    meta = json.loads((saved / JSON_NAME).read_text())
    meta["schema_version"] = 99
    (saved / JSON_NAME).write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match="schema_version 99"):
        load_bank(saved)


def test_other_feature_extractor_is_refused(saved):
    load_bank(saved, expect_features={"name": "toy", "length": 16})
    with pytest.raises(ModelFileError, match="feature extractor name is 'toy'.*'hog'"):
        load_bank(saved, expect_features={"name": "hog"})
    with pytest.raises(ModelFileError, match="feature extractor params"):
        load_bank(saved, expect_features={"name": "toy", "params": {"scale": 2.0}})


def test_object_array_needs_pickle_and_is_refused(saved):
    _rewrite_npz(saved, lambda a: a.update(c4_widths=np.array([None] * S, dtype=object)))
    with pytest.raises(ModelFileError, match="pickle"):
        load_bank(saved)


def test_not_a_model_directory(tmp_path):
    with pytest.raises(ModelFileError, match="bank.json is missing"):
        load_bank(tmp_path)


def test_non_linear_bank_cannot_be_saved(tmp_path):
    X, y = toy(n=3)
    b = ClassifierBank(
        fit_c64=False, estimator=SVC(kernel="rbf"), calibration_fraction=0.0,
    ).fit(X, y, progress=False)
    with pytest.raises(ValueError, match="linear"):
        save_bank(b, tmp_path / "x", FEATURES)


def test_c64_coupling_survives_a_round_trip(tmp_path):
    X, y = toy(n=8)
    b = ClassifierBank(calibration_fraction=0.3).fit(X, y, progress=False)
    b.c64_calibration_, b.c64_pair_slope_ = "coupling", 3.5      # force it, whatever fit chose
    loaded = load_bank(save_bank(b, tmp_path / "c", FEATURES))
    assert loaded.c64_calibration_ == "coupling" and loaded.c64_pair_slope_ == 3.5
    Xt, _ = toy(seed=6)
    assert np.array_equal(loaded.c64_log_proba(Xt), b.c64_log_proba(Xt))
