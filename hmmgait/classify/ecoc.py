"""Error-correcting output codes (ECOC) with MATLAB's loss-based decoding.

An ECOC model holds a coding matrix M (n_classes, n_learners) with entries
in {−1, 0, +1} and one binary learner per column; learner l scores a sample
s_l (positive = the "+1" classes).  The class of a sample is the one with
the smallest loss

    lossweighted (MATLAB's default):  L_k = Σ_l |m_kl| g(m_kl, s_l) / Σ_l |m_kl|
    lossbased:                         L_k = Σ_l g(m_kl, s_l) / n_learners

with the binary loss g of MATLAB's ``BinaryLoss`` (:data:`BINARY_LOSSES`).
``decision_function`` returns −L (higher is better), as MATLAB's
``NegLoss`` and scikit-learn's convention.

The model imported from the authors' ``.mat`` files
(:mod:`hmmgait.classify.matlab`) and the models hmmgait trains are
instances of the same :class:`ECOCClassifier`.

Why not scikit-learn's multiclass meta-estimators
---------------------------------------------------
``OneVsOneClassifier`` decodes by (confidence-tie-broken) *voting* and
``OutputCodeClassifier`` by Euclidean distance between the learners'
outputs and binary {0, 1} code words; neither supports ternary codings
(a 0 entry: "this learner ignores the class"), nor MATLAB's binary losses
and loss-weighted decoding.  The paper's classifiers (and the authors'
released C4s) are defined by the hinge, loss-weighted decoding over a
ternary one-versus-one code; DCS's hard decisions and the loss → probability
calibration both depend on those exact losses.  Neither meta-estimator
exposes one stacked (n_learners, n_features) weight matrix either, which
the bank needs to score all 64 C4s in one matrix product.

Training (:meth:`ECOCClassifier.fit`)
-------------------------------------
The default binary learner is :class:`LinearSVM`: a soft-margin linear SVM
(hinge loss, box constraint C, unregularised bias, as MATLAB's
``fitcsvm``/``templateSVM('linear')``) solved in the dual by libsvm on a
precomputed Gram matrix.  For HOG features (32292 values, ~1000 samples,
~30 per one-versus-one pair) the Gram matrix X Xᵀ is computed once and
shared by every learner, and the primal weights of all learners,
w = Σ_i α_i y_i x_i, come out of one sparse (n_learners × n_samples) × dense
product: ~10× faster than liblinear on the raw features
(``hmmgait bench --only train``: ``bank.speedup_vs_liblinear``).  Any
scikit-learn binary classifier may be plugged in instead (``estimator=``);
learners that expose a linear ``coef_`` are stacked into :attr:`coef_`.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from joblib import Parallel, delayed
from scipy.sparse import csr_matrix
from scipy.special import log_softmax
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.svm import SVC
from sklearn.utils import check_random_state
from sklearn.utils.multiclass import check_classification_targets, type_of_target
from sklearn.utils.validation import check_array, check_is_fitted, validate_data


def _hinge(y, s):
    return np.maximum(0.0, 1.0 - y * s) / 2.0


def _linear(y, s):
    return (1.0 - y * s) / 2.0


def _quadratic(y, s):
    # MATLAB defines it for scores in [0, 1]: [1 − y(2s − 1)]² / 2
    return (1.0 - y * (2.0 * s - 1.0)) ** 2 / 2.0


def _exponential(y, s):
    return np.exp(-y * s) / 2.0


def _binodeviance(y, s):
    return np.logaddexp(0.0, -2.0 * y * s) / (2.0 * np.log(2.0))


def _logit(y, s):
    return np.logaddexp(0.0, -y * s) / (2.0 * np.log(2.0))


def _hamming(y, s):
    return (1.0 - np.sign(y * s)) / 2.0


#: MATLAB's binary losses g(y, s), y ∈ {−1, 0, +1}, s the learner's score.
BINARY_LOSSES = {
    "hinge": _hinge,
    "linear": _linear,
    "quadratic": _quadratic,
    "exponential": _exponential,
    "binodeviance": _binodeviance,
    "logit": _logit,
    "hamming": _hamming,
}

DECODINGS = ("lossweighted", "lossbased")


def check_binary_loss(name: str) -> str:
    if name not in BINARY_LOSSES:
        raise ValueError(f"binary_loss must be one of {sorted(BINARY_LOSSES)}, got {name!r}")
    return name


def check_decoding(name: str) -> str:
    if name not in DECODINGS:
        raise ValueError(f"decoding must be one of {list(DECODINGS)}, got {name!r}")
    return name


def decoding_weights(coding: np.ndarray, decoding: str, valid: np.ndarray | None = None) -> np.ndarray:
    """Per-(class, learner) weights W so that L = Σ_l W g / Σ_l W.

    ``coding`` (..., n_classes, n_learners); ``valid`` (..., n_learners) marks
    real learners when codings of different widths are padded with zeros.
    """
    coding = np.asarray(coding, dtype=float)
    if valid is None:
        valid = np.ones(coding.shape[:-2] + coding.shape[-1:], dtype=bool)
    if check_decoding(decoding) == "lossweighted":
        return np.abs(coding) * valid[..., None, :]
    return np.broadcast_to(valid[..., None, :], coding.shape).astype(float)


def ecoc_losses(scores: np.ndarray, coding: np.ndarray, binary_loss: str = "hinge",
                decoding: str = "lossweighted", weights: np.ndarray | None = None) -> np.ndarray:
    """Class losses L from binary scores.

    Parameters
    ----------
    scores : (n_samples, n_learners) binary-learner scores (or (..., n_learners)
        broadcasting against ``coding``'s leading axes).
    coding : (n_classes, n_learners) coding matrix in {−1, 0, +1}
        (or (..., n_classes, n_learners) for a stack of models).
    weights : optional precomputed :func:`decoding_weights`.

    Returns
    -------
    (n_samples, n_classes) losses; smaller is better.
    """
    g = BINARY_LOSSES[check_binary_loss(binary_loss)]
    coding = np.asarray(coding, dtype=float)
    if weights is None:
        weights = decoding_weights(coding, decoding)
    s = np.asarray(scores, dtype=float)[..., None, :]           # (..., 1, L)
    # m ∈ {−1, 0, +1}: Σ_l w_kl g(m_kl, s_l) = Σ_v g(v, s) · (w [m = v])ᵀ, three matrix
    # products instead of an (n, K, L) temporary (800 frames × C64: 0.8 GB)
    total = np.zeros(np.broadcast_shapes(s.shape[:-2], coding.shape[:-2]) + coding.shape[-2:-1])
    for v in (-1.0, 0.0, 1.0):
        wv = weights * (coding == v)
        if not wv.any():
            continue
        total = total + np.matmul(g(v, s), np.swapaxes(wv, -1, -2))[..., 0, :]
    den = weights.sum(-1)
    den = np.where(den > 0, den, 1.0)
    return total / den


#: Default temperature of :meth:`ECOCClassifier.predict_proba` when nothing
#: was calibrated (:mod:`hmmgait.classify.calibration` fits a better one).
DEFAULT_TEMPERATURE = 1.0

CODINGS = ("onevsone", "onevsall", "dense", "sparse")


# ------------------------------------------------------------------ codings
def coding_onevsone(n_classes: int) -> np.ndarray:
    """(K, K(K−1)/2) ternary one-versus-one code, MATLAB's column order.

    Column for the pair (i, j), i < j, in the order (0,1), (0,2), …, (1,2), …:
    +1 for class i, −1 for class j, 0 elsewhere.
    """
    K = int(n_classes)
    pairs = [(i, j) for i in range(K) for j in range(i + 1, K)]
    M = np.zeros((K, len(pairs)), dtype=np.int8)
    for col, (i, j) in enumerate(pairs):
        M[i, col], M[j, col] = 1, -1
    return M


def is_one_vs_one(coding) -> bool:
    """True when every learner (column) of the (K, L) coding opposes exactly one
    class (+1) to one other (−1) and ignores the rest (0)."""
    M = np.asarray(coding)
    return bool(M.ndim == 2 and np.all(np.isin(M, (-1, 0, 1)))
                and np.all((M == 1).sum(0) == 1) and np.all((M == -1).sum(0) == 1))


def coding_onevsall(n_classes: int) -> np.ndarray:
    """(K, K) binary one-versus-all code: +1 on the diagonal, −1 elsewhere."""
    K = int(n_classes)
    return (2 * np.eye(K, dtype=np.int8) - 1).astype(np.int8)


def _row_distance(M: np.ndarray) -> float:
    """Smallest distance between two code words, Σ_l |m_a − m_b| / 2."""
    d = np.abs(M[:, None, :].astype(int) - M[None, :, :]).sum(-1) / 2.0
    np.fill_diagonal(d, np.inf)
    return float(d.min())


def coding_random(n_classes: int, kind: str = "dense", n_learners: int | None = None,
                  n_trials: int = 200, random_state=None) -> np.ndarray:
    """Random dense (±1) or sparse (0 with p = ½, ±1 with p = ¼) code.

    As MATLAB's ``designecoc``: ⌈10 log₂K⌉ (dense) or ⌈15 log₂K⌉ (sparse)
    learners by default; each column is redrawn until it holds both a +1 and
    a −1 class; among ``n_trials`` such matrices (rows not all 0), the one
    with the largest minimum distance between code words is kept.
    """
    K = int(n_classes)
    if kind not in ("dense", "sparse"):
        raise ValueError(f"kind must be 'dense' or 'sparse', got {kind!r}")
    if n_learners is None:
        n_learners = max(1, math.ceil((10 if kind == "dense" else 15) * math.log2(K)))
    rng = check_random_state(random_state)
    values = np.array([-1, 1] if kind == "dense" else [-1, 0, 0, 1], dtype=np.int8)

    def draw():
        M = rng.choice(values, size=(K, n_learners))
        # redraw the columns that lack a side (a one-sided learner is useless)
        while True:
            bad = ~((M == 1).any(0) & (M == -1).any(0))
            if not bad.any():
                return M
            M[:, bad] = rng.choice(values, size=(K, int(bad.sum())))

    best, best_d = None, -1.0
    for _ in range(int(n_trials)):
        M = draw()
        if not (M != 0).any(1).all():
            continue
        d = _row_distance(M)
        if d > best_d:
            best, best_d = M, d
    if best is None or best_d <= 0:
        raise ValueError(f"could not draw a valid {kind} coding for {K} classes and "
                         f"{n_learners} learners in {n_trials} trials; use more learners")
    return best.astype(np.int8)


def make_coding(coding, n_classes: int, random_state=None) -> np.ndarray:
    """The (n_classes, n_learners) int8 coding matrix named by ``coding``.

    ``coding`` is one of :data:`CODINGS` or an explicit matrix in {−1, 0, +1}.
    """
    if isinstance(coding, str):
        if coding == "onevsone":
            return coding_onevsone(n_classes)
        if coding == "onevsall":
            return coding_onevsall(n_classes)
        if coding in ("dense", "sparse"):
            return coding_random(n_classes, coding, random_state=random_state)
        raise ValueError(f"coding must be one of {list(CODINGS)} or a matrix, got {coding!r}")
    M = np.asarray(coding)
    if M.ndim != 2 or M.shape[0] != n_classes:
        raise ValueError(f"a coding matrix must be (n_classes={n_classes}, n_learners), "
                         f"got shape {M.shape}")
    if not np.all(np.isin(M, (-1, 0, 1))):
        raise ValueError("coding matrix entries must be −1, 0 or +1")
    return M.astype(np.int8)


# ---------------------------------------------------------- binary learner
def dual_to_coef(dual_coef, basis, dtype=np.float32) -> np.ndarray:
    """Dense (n_learners, n_features) weights W = dual_coef · basis.

    ``dual_coef`` (n_learners, n_basis) sparse α·y, ``basis`` (n_basis,
    n_features) sparse support vectors.  Fit and load both build the
    weights through this one function from the same arrays, so a reloaded
    model scores bit-identically.
    """
    dense = basis.toarray().astype(dtype, copy=False)
    # sparse × dense in the weights' precision: no float64 (L, D) temporary
    return np.asarray(dual_coef.astype(dtype) @ dense, dtype=dtype)


def _libsvm_precomputed(gram, yi, C, tol):
    """(support, α·y (1, n_sv), intercept) of a C-SVC on a precomputed kernel.

    Calls scikit-learn's bundled libsvm directly: ``SVC.fit``'s input
    validation costs ~2 ms a call, more than solving a 30-sample pair, and a
    C64 has 2016 pairs.  Falls back on ``SVC`` if the private module moves;
    ``tests/test_ecoc.py`` checks both against ``SVC(kernel="linear")``.
    """
    try:
        from sklearn.svm import _libsvm
        _libsvm.set_verbosity_wrap(0)                    # libsvm prints by default
        out = _libsvm.fit(np.ascontiguousarray(gram), yi.astype(np.float64), svm_type=0,
                          kernel="precomputed", C=C, tol=tol, cache_size=200.0,
                          class_weight=np.empty(0), sample_weight=np.empty(0),
                          random_seed=0, max_iter=-1)
        support, dual, intercept = out[0], out[3], out[4]
        # libsvm's first class is the first label met; its sign convention
        # (as in SVC.fit) makes −dual, −intercept score classes_[1] positive
        return support, -np.asarray(dual), -np.asarray(intercept)
    except (ImportError, AttributeError, TypeError):  # pragma: no cover - layout changed
        svc = SVC(kernel="precomputed", C=C, tol=tol).fit(gram, yi)
        return svc.support_, svc.dual_coef_, svc.intercept_


class LinearSVM(ClassifierMixin, BaseEstimator):
    """Binary soft-margin linear SVM solved in the dual on a Gram matrix.

    Minimises ½‖w‖² + C Σ_i max(0, 1 − y_i (w·x_i + b)) with an
    unregularised bias b (MATLAB's ``fitcsvm`` linear SVM; liblinear's
    ``LinearSVC`` regularises the bias and defaults to the squared hinge).
    libsvm solves the dual on K = X Xᵀ; the weights are recovered as
    w = Σ_i α_i y_i x_i, so scoring is one dot product per sample.  Fast when
    n_samples ≪ n_features (HOG: 32292 features, tens of samples a pair).

    Parameters
    ----------
    C : float
        Box constraint (MATLAB's ``BoxConstraint``; its default 1).
    tol : float
        libsvm stopping tolerance.

    Attributes
    ----------
    classes_ : (2,) ; ``classes_[1]`` is the positive class.
    coef_ : (1, n_features) ; intercept_ : (1,)
    n_support_ : int
    """

    def __init__(self, C=1.0, tol=1e-3):
        self.C = C
        self.tol = tol

    def fit(self, X, y):
        X, y = validate_data(self, X, y, dtype=[np.float64, np.float32])
        return self.fit_gram(X @ X.T, X, y)

    def fit_gram(self, gram, X, y):
        """Fit from a precomputed ``gram`` = X Xᵀ (n, n) and the samples X (n, D)."""
        if not isinstance(self.C, numbers.Real) or not self.C > 0:
            raise ValueError(f"C must be a positive number, got {self.C!r}")
        check_classification_targets(y)
        y_type = type_of_target(y, input_name="y", raise_unknown=True)
        if y_type != "binary":
            raise ValueError(f"Only binary classification is supported. The type of the target "
                             f"is {y_type}.")
        self.classes_, yi = np.unique(y, return_inverse=True)
        if self.classes_.shape[0] != 2:
            raise ValueError(f"LinearSVM needs 2 classes in y, got 1 class ({self.classes_[0]!r})")
        support, dual, intercept = _libsvm_precomputed(np.asarray(gram, dtype=np.float64),
                                                       yi, float(self.C), float(self.tol))
        # dual carries α_i y_i (y = +1 for classes_[1], −1 for classes_[0])
        self.coef_ = (dual.astype(X.dtype) @ X[support]).reshape(1, -1)
        self.intercept_ = np.asarray(intercept, dtype=float).reshape(1)
        self.n_support_ = int(support.shape[0])
        self.n_features_in_ = X.shape[1]
        return self

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags

    def decision_function(self, X):
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=[np.float64, np.float32])
        return (X @ self.coef_.T).ravel() + self.intercept_[0]

    def predict(self, X):
        positive = self.decision_function(X) > 0
        return self.classes_[positive.astype(int)]


class _ConstantLearner:
    """Stand-in learner with a constant score (a column that lacks a side)."""

    def __init__(self, score: float):
        self.score = float(score)

    def decision_function(self, X):
        return np.full(np.shape(X)[0], self.score)


# Above this many samples the default learner stops sharing one n × n Gram
# matrix (memory: n² × 8 bytes) and builds each learner's own.
_MAX_SHARED_GRAM = 6000


def _fit_column(estimator, X, target, idx):
    """Fit a clone of a plug-in binary learner on samples ``idx`` with ±1 ``target``."""
    return clone(estimator).fit(X[idx], target)


class ECOCClassifier(ClassifierMixin, BaseEstimator):
    """ECOC classifier with linear (or any scikit-learn) binary learners.

    Parameters
    ----------
    estimator : scikit-learn binary classifier or None
        Binary learner to clone per column (None: ``LinearSVM(C=1.0)``, the
        paper's linear SVM).
    coding : {"onevsone", "onevsall", "dense", "sparse"} or (K, L) array
        Coding design (one-versus-one for HOG as in the paper, one-versus-all
        for CNN features, MATLAB's random dense / sparse designs).
    binary_loss : str
        One of :data:`BINARY_LOSSES` (the paper: ``"hinge"``).
    decoding : {"lossweighted", "lossbased"}
    random_state : int or None
        Seed for the random coding designs.
    n_jobs : int or None
        Threads fitting plug-in binary learners in parallel (joblib); None = 1.
        The default learners need none: one serial libsvm pass over Gram
        sub-blocks (~1 ms a pair) and one sparse × dense product.
    temperature : float or None
        Temperature τ of :meth:`predict_proba` (P = softmax(−L/τ)); None:
        :data:`DEFAULT_TEMPERATURE`.  :func:`hmmgait.classify.calibration.
        calibrate_classifier` fits ``temperature_`` on held-out data.

    Attributes (after ``fit`` or :meth:`from_linear`)
    ----------
    classes_ : (n_classes,) class labels, sorted.
    coding_matrix_ : (n_classes, n_learners) int8 in {−1, 0, +1}.
    coef_ : (n_learners, n_features) linear learners' weights (or None when
        the learners are not linear; then ``estimators_`` is used).
    intercept_ : (n_learners,)
    temperature_ : float
    constant_learners_ : (n_learners,) bool — columns fitted without one of
        their sides (a class absent from the training data, see ``fit``).
    dual_coef_, basis_ : sparse (n_learners, n_support) α·y and sparse
        (n_support, n_features) support vectors, with coef_ = dual_coef_ ·
        basis_ (default learners only; :mod:`hmmgait.classify.store` saves
        this form: HOG is sparse, so the file is ~10× smaller than coef_).
    """

    def __init__(self, estimator=None, coding="onevsone", binary_loss="hinge",
                 decoding="lossweighted", random_state=None, n_jobs=None, temperature=None):
        self.estimator = estimator
        self.coding = coding
        self.binary_loss = binary_loss
        self.decoding = decoding
        self.random_state = random_state
        self.n_jobs = n_jobs
        self.temperature = temperature

    # ------------------------------------------------------------ building
    @classmethod
    def from_linear(cls, classes, coding_matrix, coef, intercept, binary_loss="hinge",
                    decoding="lossweighted", coding="custom"):
        """A fitted model from given linear learners (no training).

        ``classes`` (K,), ``coding_matrix`` (K, L), ``coef`` (L, D),
        ``intercept`` (L,).  Raises ``ValueError`` on inconsistent sizes.
        ``coef`` keeps its floating dtype (float32 halves a C64's memory).
        """
        classes = np.asarray(classes)
        M = np.asarray(coding_matrix)
        W = np.asarray(coef)
        if not np.issubdtype(W.dtype, np.floating):
            W = W.astype(float)
        b = np.asarray(intercept, dtype=float).reshape(-1)
        if M.ndim != 2 or M.shape[0] != classes.shape[0]:
            raise ValueError(f"coding_matrix must be (n_classes={classes.shape[0]}, n_learners), "
                             f"got shape {M.shape}")
        if not np.all(np.isin(M, (-1, 0, 1))):
            raise ValueError("coding_matrix entries must be −1, 0 or +1")
        if W.ndim != 2 or W.shape[0] != M.shape[1]:
            raise ValueError(f"coef must be (n_learners={M.shape[1]}, n_features), got shape {W.shape}")
        if b.shape[0] != M.shape[1]:
            raise ValueError(f"intercept must have n_learners={M.shape[1]} values, got {b.shape[0]}")
        model = cls(coding=coding, binary_loss=check_binary_loss(binary_loss),
                    decoding=check_decoding(decoding))
        order = np.argsort(classes, kind="stable")
        model.classes_ = classes[order]
        model.coding_matrix_ = M[order].astype(np.int8)
        model.coef_ = W
        model.intercept_ = b
        model.n_features_in_ = W.shape[1]
        model.temperature_ = DEFAULT_TEMPERATURE
        model.constant_learners_ = np.zeros(M.shape[1], dtype=bool)
        return model

    def _check_params(self):
        check_binary_loss(self.binary_loss)
        check_decoding(self.decoding)
        if self.temperature is not None and not (isinstance(self.temperature, numbers.Real)
                                                 and self.temperature > 0):
            raise ValueError(f"temperature must be a positive number or None, "
                             f"got {self.temperature!r}")

    def fit(self, X, y, classes=None, progress=None):
        """Fit one binary learner per column of the coding matrix.

        Parameters
        ----------
        X : (n_samples, n_features) float array (float32 is kept as float32).
        y : (n_samples,) class labels.
        classes : array or None
            The full class set when some classes may be absent from ``y``
            (the bank's C4s on sparse data).  Fallback rule for an absent
            class: a learner whose +1 (or −1) side holds no training sample
            gets a constant score +1 (−1) favouring the side that has data
            (0 if neither has), so under hinge decoding an absent class has
            loss ≥ that of every present class and is never predicted while
            a present class competes.  Such columns are flagged in
            ``constant_learners_``.
        progress : object with ``update(n)`` (e.g. tqdm) or None
            Advanced by one per fitted learner.
        """
        self._check_params()
        X, y = validate_data(self, X, y, dtype=[np.float64, np.float32])
        check_classification_targets(y)
        if classes is None:
            self.classes_ = np.unique(y)
        else:
            self.classes_ = np.unique(np.asarray(classes))
            unknown = np.setdiff1d(np.unique(y), self.classes_)
            if unknown.size:
                raise ValueError(f"y holds labels {list(unknown[:5])} that are not in classes")
        K = self.classes_.shape[0]
        if K < 2:
            raise ValueError(f"ECOCClassifier needs at least 2 classes, got {K} class "
                             f"({list(self.classes_)})")
        yi = np.searchsorted(self.classes_, y)
        present = np.bincount(yi, minlength=K) > 0
        M = make_coding(self.coding, K, random_state=self.random_state)
        self.coding_matrix_ = M
        estimator = LinearSVM() if self.estimator is None else self.estimator
        if self.binary_loss == "quadratic" and isinstance(estimator, LinearSVM):
            raise ValueError("binary_loss='quadratic' expects learner scores in [0, 1] (MATLAB's "
                             "rule); a linear SVM's scores are unbounded: use another loss or a "
                             "learner whose decision_function returns probabilities")
        gram = None
        if isinstance(estimator, LinearSVM) and X.shape[0] <= _MAX_SHARED_GRAM:
            gram = X @ X.T

        jobs, constants = [], {}
        for col in range(M.shape[1]):
            code = M[:, col]
            has_pos, has_neg = (present & (code == 1)).any(), (present & (code == -1)).any()
            if has_pos and has_neg:
                idx = np.flatnonzero(code[yi] != 0)
                jobs.append((col, idx, code[yi[idx]].astype(int)))
            else:
                constants[col] = 1.0 if has_pos else (-1.0 if has_neg else 0.0)
        if progress is not None and constants:
            progress.update(len(constants))

        self.constant_learners_ = np.array([c in constants for c in range(M.shape[1])])
        if isinstance(estimator, LinearSVM):
            self._fit_linear_svm(estimator, X, jobs, constants, gram, progress)
        else:
            self._fit_estimators(estimator, X, jobs, constants, progress)
        self.temperature_ = float(DEFAULT_TEMPERATURE if self.temperature is None
                                  else self.temperature)
        return self

    def _fit_linear_svm(self, svm, X, jobs, constants, gram, progress):
        """Default learners: libsvm duals on Gram sub-blocks, weights in one product.

        Each learner's w = Σ_i α_i y_i x_i; the (n_learners, n_samples) matrix
        of α y is sparse (a pair has ~30 samples), so W = A X is one sparse ×
        dense product instead of one gather + product per learner.
        """
        if not isinstance(svm.C, numbers.Real) or not svm.C > 0:
            raise ValueError(f"C must be a positive number, got {svm.C!r}")
        rows, cols, vals = [], [], []
        b = np.zeros(self.coding_matrix_.shape[1])
        for col, idx, target in jobs:
            G = gram[np.ix_(idx, idx)] if gram is not None else X[idx] @ X[idx].T
            # libsvm labels: 1 = the +1 side (classes_[1] of a ±1 LinearSVM)
            sup, dual, intercept = _libsvm_precomputed(np.asarray(G, dtype=np.float64),
                                                       (target > 0).astype(np.float64),
                                                       float(svm.C), float(svm.tol))
            rows.append(np.full(sup.shape[0], col))
            cols.append(idx[sup])
            vals.append(np.asarray(dual).ravel())
            b[col] = float(np.ravel(intercept)[0])
            if progress is not None:
                progress.update(1)
        for col, score in constants.items():
            b[col] = score
        rows = np.concatenate(rows or [np.zeros(0, int)])
        cols = np.concatenate(cols or [np.zeros(0, int)])
        vals = np.concatenate(vals or [np.zeros(0)])
        # keep the dual form too: W = A · basis with the support vectors as a
        # sparse basis (HOG is ~8 % non-zero), a model file 10× smaller than W
        used = np.unique(cols)
        A = csr_matrix((vals, (rows, np.searchsorted(used, cols))),
                       shape=(self.coding_matrix_.shape[1], used.shape[0]))
        A.sort_indices()
        basis = csr_matrix(X[used])
        basis.sort_indices()
        self.dual_coef_, self.basis_ = A, basis
        self.coef_ = dual_to_coef(A, basis, X.dtype)
        self.intercept_ = b
        self.estimators_ = None

    def _fit_estimators(self, estimator, X, jobs, constants, progress):
        """Any scikit-learn learner, cloned per column (threads via joblib)."""
        def run(job):
            col, idx, target = job
            return col, _fit_column(estimator, X, target, idx)

        fitted = {}
        results = Parallel(n_jobs=self.n_jobs, prefer="threads", return_as="generator")(
            delayed(run)(job) for job in jobs)
        for col, est in results:
            fitted[col] = est
            if progress is not None:
                progress.update(1)
        L = self.coding_matrix_.shape[1]
        linear = all(getattr(est, "coef_", None) is not None
                     and np.size(est.coef_) == X.shape[1] for est in fitted.values())
        if linear:
            W = np.zeros((L, X.shape[1]), dtype=X.dtype)
            b = np.zeros(L)
            for col, est in fitted.items():
                W[col] = np.asarray(est.coef_).ravel()
                b[col] = float(np.ravel(est.intercept_)[0])
            for col, score in constants.items():
                b[col] = score
            self.coef_, self.intercept_ = W, b
            self.estimators_ = None
        else:
            self.coef_, self.intercept_ = None, None
            self.estimators_ = [fitted[c] if c in fitted else _ConstantLearner(constants[c])
                                for c in range(L)]

    # ----------------------------------------------------------- inference
    @property
    def n_learners_(self) -> int:
        return int(self.coding_matrix_.shape[1])

    def _check_X(self, X) -> np.ndarray:
        check_is_fitted(self, "coding_matrix_")
        X = check_array(X, dtype=[np.float64, np.float32], ensure_2d=False,
                        ensure_all_finite=True, input_name="X")
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2:
            raise ValueError(f"X must be (n_samples, n_features), got shape {X.shape}")
        if X.shape[1] != self.n_features_in_:
            raise ValueError(f"X has {X.shape[1]} features, but {type(self).__name__} is "
                             f"expecting {self.n_features_in_} features as input")
        return X

    def binary_scores(self, X) -> np.ndarray:
        """(n_samples, n_learners) scores of the binary learners (float64)."""
        X = self._check_X(X)
        if getattr(self, "coef_", None) is not None:
            # score in the weights' precision: no float64 copy of a float32 C64
            W = self.coef_
            return (X.astype(W.dtype, copy=False) @ W.T).astype(float) + self.intercept_
        return np.stack([np.asarray(est.decision_function(X), dtype=float).ravel()
                         for est in self.estimators_], axis=1)

    def loss(self, X) -> np.ndarray:
        """(n_samples, n_classes) ECOC losses (smaller is better)."""
        return ecoc_losses(self.binary_scores(X), self.coding_matrix_, self.binary_loss,
                           self.decoding)

    def decision_function(self, X) -> np.ndarray:
        """(n_samples, n_classes) negative losses (MATLAB's NegLoss)."""
        return -self.loss(X)

    def predict(self, X) -> np.ndarray:
        # argmin takes the first of tied classes, as MATLAB's min does
        loss = self.loss(X)
        return self.classes_[np.argmin(loss, axis=1)]

    def predict_log_proba(self, X) -> np.ndarray:
        """(n_samples, n_classes) log softmax(−L / temperature_)."""
        return log_softmax(-self.loss(X) / self.temperature_, axis=1)

    def predict_proba(self, X) -> np.ndarray:
        """(n_samples, n_classes) softmax(−L / temperature_); rows sum to one.

        A temperature keeps the arg-max: ``predict_proba(X).argmax(1)``
        indexes ``predict(X)``.
        """
        return np.exp(self.predict_log_proba(X))

#: scikit-learn ``check_estimator`` checks :class:`ECOCClassifier` fails on
#: purpose, and why (passed as ``expected_failed_checks``; tested).
ECOC_EXPECTED_FAILED_CHECKS = {
    "check_classifiers_classes": "decision_function is always (n_samples, n_classes) negative "
                                 "losses (MATLAB's NegLoss), also for 2 classes; the bank and "
                                 "DCS rely on one loss per class",
    "check_classifiers_train": "same: 2-class decision_function is (n_samples, 2), not 1-D",
    "check_decision_proba_consistency": "same: 2-class decision_function is (n_samples, 2)",
    "check_fit2d_predict1d": "a single sample may be given as a 1-D (n_features,) vector "
                             "(as MATLAB's predict on a row); DCS scores one frame at a time",
}
