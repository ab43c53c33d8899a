"""Import the authors' MATLAB ECOC models (``saveLearnerForCoder`` structs).

A ``CompactClassificationECOC`` saved for MATLAB Coder is a plain struct
(``compactStruct``) with ``ClassSummary.ClassNames`` (the MATLAB labels,
as strings or numbers), ``CodingMatrix`` (K × L, rows in ClassNames order),
``BinaryLearners.Learner_1 … Learner_L`` (compact SVM structs whose
``Impl`` holds ``Beta``, ``Bias``, ``KernelParameters``, ``Mu``,
``Sigma``), ``BinaryLoss`` and ``LearnerWeights``.

Each learner's score is MATLAB's linear SVM score

    s(x) = ((x − μ) / σ / scale) · β + bias     (μ, σ only when present)

which is folded into one linear map ``coef·x + intercept`` so the model is a
plain :class:`~hmmgait.classify.ecoc.ECOCClassifier` (``from_linear``).
Classes become 0-based *state indices* (MATLAB label − 1) and the coding
rows are mapped by label, never by position.  MATLAB's default ECOC
decoding (loss-weighted) is used; ``LearnerWeights`` are kept in
``learner_weights_`` (MATLAB uses them only to fit posteriors, not to
predict).

Anything else — a kernel SVM, another struct, sizes that disagree — raises
:class:`~hmmgait.errors.ModelFileError` naming the file and what was found.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from hmmgait.classify.ecoc import BINARY_LOSSES, ECOCClassifier, is_one_vs_one
from hmmgait.errors import ModelFileError, reading
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace

#: file names of the 64 C4s (NN = label of the previous state) and of a C64
C4_PATTERN = re.compile(r"classifier(\d+)\.mat$", re.IGNORECASE)
C64_NAMES = ("C64.mat", "c64.mat", "classifierC64.mat", "classifier_c64.mat")


def _field(obj, name, path, what="field"):
    if not hasattr(obj, name):
        fields = getattr(obj, "_fieldnames", None)
        raise ModelFileError(f"{path}: expected a {what} {name!r} in the model struct, found "
                             f"fields {fields}")
    return getattr(obj, name)


def _empty(x) -> bool:
    return x is None or (isinstance(x, np.ndarray) and x.size == 0)


def _labels(names, path) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(names))
    try:
        return np.array([int(str(v).strip()) for v in arr.ravel()], dtype=np.int64)
    except ValueError:
        raise ModelFileError(f"{path}: class names must be MATLAB label numbers, found "
                             f"{arr.ravel()[:6].tolist()}") from None


def _load_struct(path: Path):
    from scipy.io import loadmat

    from hmmgait.classify.mat5check import check_mat5
    try:
        # scipy crashes the interpreter (segfault) on some damaged files: check first
        check_mat5(path.read_bytes())
    except ValueError as exc:
        raise ModelFileError(f"{path}: not a readable MATLAB .mat file ({exc})") from None
    try:
        data = loadmat(str(path), squeeze_me=True, struct_as_record=False)
    except FileNotFoundError:
        raise
    except Exception as exc:           # scipy raises several types for non-.mat input
        raise ModelFileError(f"{path}: not a readable MATLAB .mat file ({exc})") from None
    names = [k for k in data if not k.startswith("__")]
    if "compactStruct" in data:
        return data["compactStruct"]
    structs = [k for k in names if hasattr(data[k], "_fieldnames")]
    if len(structs) != 1:
        raise ModelFileError(f"{path}: expected one saveLearnerForCoder struct "
                             f"('compactStruct'), found variables {names}")
    return data[structs[0]]


def _learner_linear(learner, path, index):
    """(coef (D,), intercept) of one binary learner."""
    kind = str(getattr(learner, "FromStructFcn", ""))
    impl = _field(learner, "Impl", path)
    if "Linear" in kind and "SVM" not in kind:
        beta = np.asarray(_field(impl, "Beta", path), float).ravel()
        return beta, float(np.asarray(_field(impl, "Bias", path)).ravel()[0])
    if "SVM" not in kind:
        raise ModelFileError(f"{path}: binary learner {index} is {kind or 'unknown'}, expected a "
                             "linear CompactClassificationSVM")
    kp = _field(impl, "KernelParameters", path)
    fn = str(getattr(kp, "Function", "linear")).lower()
    beta = getattr(impl, "Beta", None)
    if fn != "linear" or _empty(beta):
        raise ModelFileError(f"{path}: binary learner {index} is a kernel SVM (kernel "
                             f"{fn!r}, no Beta): only linear SVMs can be imported")
    beta = np.asarray(beta, float).ravel()
    scale = float(np.asarray(getattr(kp, "Scale", 1.0)).ravel()[0]) if not _empty(
        getattr(kp, "Scale", None)) else 1.0
    if not np.isfinite(scale) or scale <= 0:
        raise ModelFileError(f"{path}: binary learner {index} has kernel scale {scale}")
    bias = float(np.asarray(_field(impl, "Bias", path)).ravel()[0])
    coef = beta / scale
    mu, sigma = getattr(impl, "Mu", None), getattr(impl, "Sigma", None)
    if not _empty(mu):
        mu = np.asarray(mu, float).ravel()
        sigma = np.ones_like(mu) if _empty(sigma) else np.asarray(sigma, float).ravel()
        if mu.shape != beta.shape or sigma.shape != beta.shape:
            raise ModelFileError(f"{path}: binary learner {index} has Mu/Sigma of sizes "
                                 f"{mu.size}/{sigma.size} but {beta.size} weights")
        sigma = np.where(sigma == 0, 1.0, sigma)    # MATLAB does not scale constant predictors
        coef = coef / sigma
        bias = bias - float(mu @ coef)
    return coef, bias


def load_matlab_ecoc(path, state_space: StateSpace = DEFAULT_STATE_SPACE) -> ECOCClassifier:
    """Read one MATLAB ECOC model file (see :func:`_load_matlab_ecoc`); any damage ends
    in a :class:`ModelFileError` naming the file."""
    with reading(path, "MATLAB ECOC model (.mat)", ModelFileError):
        return _load_matlab_ecoc(path, state_space)


def _load_matlab_ecoc(path, state_space: StateSpace = DEFAULT_STATE_SPACE) -> ECOCClassifier:
    """Read one MATLAB ECOC model file into an :class:`ECOCClassifier`.

    Returns a fitted model whose ``classes_`` are 0-based state indices
    (MATLAB label − 1), with ``learner_weights_`` (L,) and ``source_`` (the
    file path) set.  Raises :class:`ModelFileError` for anything that is not
    a linear-SVM ECOC model.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    s = _load_struct(path)
    kind = str(getattr(s, "FromStructFcn", ""))
    if "ECOC" not in kind:
        raise ModelFileError(f"{path}: expected a CompactClassificationECOC struct, found "
                             f"{kind or 'a struct with fields ' + str(getattr(s, '_fieldnames', []))}")
    labels = _labels(_field(_field(s, "ClassSummary", path), "ClassNames", path), path)
    coding = np.atleast_2d(np.asarray(_field(s, "CodingMatrix", path), float))
    if coding.shape[0] != labels.size:
        raise ModelFileError(f"{path}: coding matrix has {coding.shape[0]} rows but there are "
                             f"{labels.size} classes")
    learners_struct = _field(s, "BinaryLearners", path)
    if hasattr(learners_struct, "_fieldnames"):
        keys = sorted((k for k in learners_struct._fieldnames if k.startswith("Learner_")),
                      key=lambda k: int(k.split("_")[1]))
        learners = [getattr(learners_struct, k) for k in keys]
    else:
        learners = list(np.atleast_1d(learners_struct))
    if len(learners) != coding.shape[1]:
        raise ModelFileError(f"{path}: coding matrix has {coding.shape[1]} columns but the file "
                             f"holds {len(learners)} binary learners")
    lin = [_learner_linear(l, path, i + 1) for i, l in enumerate(learners)]
    sizes = {c.size for c, _ in lin}
    if len(sizes) != 1:
        raise ModelFileError(f"{path}: binary learners have different numbers of weights "
                             f"{sorted(sizes)}")
    n_pred = getattr(getattr(s, "DataSummary", None), "NumPredictors", None)
    if n_pred is not None and not _empty(n_pred) and int(n_pred) != sizes.copy().pop():
        raise ModelFileError(f"{path}: {int(n_pred)} predictors but learners have "
                             f"{sizes.pop()} weights")
    loss = getattr(s, "BinaryLoss", None)
    loss = "hinge" if _empty(loss) else str(loss).lower()
    if loss not in BINARY_LOSSES:
        raise ModelFileError(f"{path}: binary loss {loss!r} is not one of {sorted(BINARY_LOSSES)}")
    if np.any(labels < 1) or np.any(labels > state_space.n_states):
        raise ModelFileError(f"{path}: class labels {labels.tolist()} are not MATLAB labels "
                             f"1…{state_space.n_states}")
    model = ECOCClassifier.from_linear(labels - 1, np.round(coding).astype(int),
                                       np.stack([c for c, _ in lin]),
                                       np.array([b for _, b in lin]), binary_loss=loss,
                                       decoding="lossweighted", coding="onevsone"
                                       if is_one_vs_one(coding) else "custom")
    w = getattr(s, "LearnerWeights", None)
    model.learner_weights_ = (np.ones(coding.shape[1]) if _empty(w)
                              else np.asarray(w, float).ravel())
    model.source_ = str(path)
    return model


def load_matlab_bank(directory, state_space: StateSpace = DEFAULT_STATE_SPACE,
                     c4_temperature: float | None = None):
    """The authors' classifier folder → :class:`~hmmgait.classify.bank.ClassifierBank`.

    ``directory`` holds ``classifierNN.mat`` for NN = 1…64, the MATLAB
    label of the *previous* state (C4 of state NN − 1), or a ``c4/``
    subfolder with them.  A C64 (``C64.mat``) is loaded if present, else
    ``bank.c64_`` is None (the authors did not release theirs).

    ``c4_temperature`` (None: :data:`~hmmgait.classify.bank.IMPORTED_C4_TEMPERATURE`)
    turns C4 losses into probabilities.  Why not 1: at τ = 1 the authors'
    C4 probabilities are nearly uniform, and the soft decoders then drift
    (on their 100 frames ``pf`` made 59 pose changes and ``cond-smooth``
    39, against DCS's 24); at the measured τ = 0.1 (the unsupervised
    sequence-likelihood fit gives 0.07–0.08) both give DCS's three clean
    cycles.  Hard decisions (DCS) do not depend on it.
    """
    from hmmgait.classify.bank import IMPORTED_C4_TEMPERATURE, ClassifierBank

    d = Path(directory)
    if not d.is_dir():
        raise NotADirectoryError(f"MATLAB model folder not found: {d}")
    if (d / "c4").is_dir() and not any(C4_PATTERN.search(p.name) for p in d.iterdir()):
        d = d / "c4"
    found = {}
    for p in d.iterdir():
        m = C4_PATTERN.search(p.name)
        if m:
            label = int(m.group(1))
            if label in found:
                raise ModelFileError(f"{d}: two files for label {label}: {found[label].name}, "
                                     f"{p.name}")
            found[label] = p
    S = state_space.n_states
    missing = [lab for lab in range(1, S + 1) if lab not in found]
    if missing:
        raise ModelFileError(f"{d}: expected classifier01.mat … classifier{S:02d}.mat, missing "
                             f"labels {missing[:10]}{'…' if len(missing) > 10 else ''}")
    c4 = []
    for label in range(1, S + 1):
        model = load_matlab_ecoc(found[label], state_space)
        want = sorted(int(v) + 1 for v in state_space.successors[label - 1])
        got = sorted(int(v) + 1 for v in model.classes_)
        if got != want:
            raise ModelFileError(f"{found[label]}: C4 of label {label} must classify the "
                                 f"successor labels {want}, found {got}")
        c4.append(model)
    c64 = None
    for name in C64_NAMES:
        for base in (d, d.parent):
            if (base / name).is_file():
                c64 = load_matlab_ecoc(base / name, state_space)
                break
        if c64 is not None:
            break
    tau = IMPORTED_C4_TEMPERATURE if c4_temperature is None else float(c4_temperature)
    if not (np.isfinite(tau) and tau > 0):
        raise ValueError(f"c4_temperature must be a positive number, got {c4_temperature!r}")
    bank = ClassifierBank.from_models(c4, c64=c64, state_space=state_space, c4_temperature=tau)
    bank.source_ = str(d)
    return bank
