"""Import of MATLAB ECOC structs: synthetic .mat files written here with
scipy (known answers), bad files, and the authors' 64 C4s."""
import numpy as np
import pytest
from scipy.io import savemat

from hmmgait.classify.matlab import load_matlab_bank, load_matlab_ecoc
from hmmgait.errors import ModelFileError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS


def _learner(beta, bias, kernel="linear", scale=1.0, mu=None, sigma=None):
    impl = {"Alpha": np.zeros((0, 0)), "Beta": np.asarray(beta, float), "Bias": float(bias),
            "KernelParameters": {"Function": kernel, "Scale": float(scale), "Offset": 0.0},
            "Mu": np.zeros((0, 0)) if mu is None else np.asarray(mu, float),
            "Sigma": np.zeros((0, 0)) if sigma is None else np.asarray(sigma, float),
            "SupportVectors": np.zeros((0, 0))}
    return {"FromStructFcn": "classreg.learning.classif.CompactClassificationSVM.fromStruct",
            "ScoreTransform": "identity", "Impl": impl,
            "ClassSummary": {"ClassNames": np.array([-1.0, 1.0])}}


def _write_ecoc(path, labels, coding, learners, loss="hinge", weights=None):
    s = {"FromStructFcn": "classreg.learning.classif.CompactClassificationECOC.fromStruct",
         "ClassSummary": {"ClassNames": np.array([f"{l:02d}" for l in labels])},
         "CodingMatrix": np.asarray(coding, float),
         "BinaryLearners": {f"Learner_{i + 1}": l for i, l in enumerate(learners)},
         "BinaryLoss": loss, "NumBinaryLearners": len(learners),
         "LearnerWeights": np.ones(len(learners)) if weights is None else np.asarray(weights),
         "DataSummary": {"NumPredictors": len(learners[0]["Impl"]["Beta"])}}
    savemat(str(path), {"compactStruct": s})
    return path


OVO4 = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                 [0, 0, -1, 0, -1, -1]], float)


def _direct_losses(X, coding, W, b):
    """Loss-weighted hinge decoding written out by hand."""
    S = X @ W.T + b
    L = np.zeros((X.shape[0], coding.shape[0]))
    for i in range(X.shape[0]):
        for k in range(coding.shape[0]):
            num = den = 0.0
            for l in range(coding.shape[1]):
                m = coding[k, l]
                num += abs(m) * max(0.0, 1 - m * S[i, l]) / 2
                den += abs(m)
            L[i, k] = num / den
    return L


def test_decisions_equal_direct_loss_weighted_hinge(tmp_path):
    rng = np.random.default_rng(0)
    D = 7
    W = rng.normal(size=(6, D))
    b = rng.normal(size=6)
    # labels NOT in sorted order in the file: rows must follow the labels
    labels = [38, 30, 46, 37]
    f = _write_ecoc(tmp_path / "m.mat", labels, OVO4, [_learner(W[i], b[i]) for i in range(6)])
    model = load_matlab_ecoc(f)
    assert list(model.classes_) == [29, 36, 37, 45]          # state = label − 1, sorted
    X = rng.normal(size=(20, D))
    direct = _direct_losses(X, OVO4, W, b)                    # columns in file (label) order
    order = np.argsort(labels)
    np.testing.assert_allclose(model.loss(X), direct[:, order], rtol=1e-12)
    want = np.array(labels)[np.argmin(direct, axis=1)] - 1
    np.testing.assert_array_equal(model.predict(X), want)


def test_kernel_scale_and_standardisation_are_honoured(tmp_path):
    rng = np.random.default_rng(1)
    D = 5
    beta, bias = rng.normal(size=(6, D)), rng.normal(size=6)
    mu, sigma = rng.normal(size=D), rng.uniform(0.5, 2, size=D)
    scale = 2.5
    learners = [_learner(beta[i], bias[i], scale=scale, mu=mu, sigma=sigma) for i in range(6)]
    model = load_matlab_ecoc(_write_ecoc(tmp_path / "m.mat", [1, 2, 10, 58], OVO4, learners,
                                         weights=np.full(6, 0.5)))
    X = rng.normal(size=(10, D))
    want = (((X - mu) / sigma) / scale) @ beta.T + bias          # MATLAB's linear SVM score
    np.testing.assert_allclose(model.binary_scores(X), want, rtol=1e-10)
    np.testing.assert_allclose(model.learner_weights_, 0.5)


def test_kernel_svm_is_refused_with_the_file_name(tmp_path):
    learners = [_learner(np.zeros(0), 0.0, kernel="gaussian") for _ in range(6)]
    f = _write_ecoc(tmp_path / "rbf.mat", [1, 2, 10, 58], OVO4, learners)
    with pytest.raises(ModelFileError, match=r"rbf\.mat.*kernel"):
        load_matlab_ecoc(f)


def test_wrong_struct_and_size_mismatch_are_refused(tmp_path):
    savemat(str(tmp_path / "other.mat"), {"compactStruct": {"FromStructFcn": "SomethingElse",
                                                            "X": 1.0}})
    with pytest.raises(ModelFileError, match=r"other\.mat.*CompactClassificationECOC"):
        load_matlab_ecoc(tmp_path / "other.mat")
    learners = [_learner(np.ones(4), 0.0) for _ in range(5)]        # 5 learners, 6 columns
    f = _write_ecoc(tmp_path / "short.mat", [1, 2, 10, 58], OVO4, learners)
    with pytest.raises(ModelFileError, match=r"short\.mat.*6 columns.*5 binary learners"):
        load_matlab_ecoc(f)
    learners = [_learner(np.ones(4 + (i == 2)), 0.0) for i in range(6)]
    f = _write_ecoc(tmp_path / "ragged.mat", [1, 2, 10, 58], OVO4, learners)
    with pytest.raises(ModelFileError, match=r"ragged\.mat.*different numbers of weights"):
        load_matlab_ecoc(f)
    (tmp_path / "junk.mat").write_bytes(b"not a mat file at all")
    with pytest.raises(ModelFileError, match=r"junk\.mat"):
        load_matlab_ecoc(tmp_path / "junk.mat")


def test_bank_folder_maps_files_by_previous_label(tmp_path):
    rng = np.random.default_rng(2)
    D = 4
    for label in range(1, 65):
        succ = sorted(int(s) + 1 for s in SS.successors[label - 1])
        learners = [_learner(rng.normal(size=D), rng.normal()) for _ in range(6)]
        _write_ecoc(tmp_path / f"classifier{label:02d}.mat", succ, OVO4, learners)
    bank = load_matlab_bank(tmp_path)
    assert bank.c64_ is None and not bank.has_c64
    x = rng.normal(size=(3, D))
    for s in (0, 36, 63):
        # c4_loss is in successor order: column k is successors[s, k]
        m = bank.c4_[s]
        direct = m.loss(x)
        for k, succ in enumerate(SS.successors[s]):
            j = int(np.flatnonzero(m.classes_ == succ)[0])
            np.testing.assert_allclose(bank.c4_loss(x, s)[:, k], direct[:, j])
    (tmp_path / "classifier05.mat").unlink()
    with pytest.raises(ModelFileError, match="missing labels \\[5\\]"):
        load_matlab_bank(tmp_path)


def test_authors_classifiers(uav_h10):
    bank = load_matlab_bank(uav_h10 / "c4")
    assert bank.n_features == 32292 and not bank.has_c64
    m = bank.c4_[36]                                   # classifier37.mat
    assert sorted(int(c) + 1 for c in m.classes_) == [30, 37, 38, 46]
    assert m.binary_loss == "hinge" and m.coding_matrix_.shape == (4, 6)
    # the one-versus-one coding survives the re-ordering: each column has one +1 and one −1
    assert np.all((m.coding_matrix_ == 1).sum(0) == 1) and np.all((m.coding_matrix_ == -1).sum(0) == 1)
    rng = np.random.default_rng(3)
    X = np.abs(rng.normal(size=(4, 32292))) * 0.05
    S = X @ m.coef_.T + m.intercept_
    np.testing.assert_allclose(m.loss(X), _direct_losses(X, m.coding_matrix_.astype(float),
                                                         m.coef_, m.intercept_), rtol=1e-10)
    assert S.shape == (4, 6)
