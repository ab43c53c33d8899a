"""Save and load a :class:`~hmmgait.classify.bank.ClassifierBank`: .npz + JSON, no pickle.

A model directory holds two files:

``bank.json``
    ``schema`` (``"hmmgait-bank"``), ``schema_version``, the state space,
    the feature extractor (``features``: ``name``, ``params``, ``length``),
    ``n_features``, each classifier's coding name, binary loss, decoding and
    temperature(s), the class log-prior, and the name, shape and dtype of
    every array in ``bank.npz``.
``bank.npz``
    ``c64_intercept`` (L64,), ``c64_coding`` (S, L64), ``c64_classes`` (S,),
    ``c64_constant`` (L64,) — absent when there is no C64; ``c4_intercept``
    (ΣL,) every C4's learners stacked, ``c4_widths`` (S,) learners per C4,
    ``c4_classes`` (S, 4) in each model's class order, ``c4_coding``
    (S, 4, Lmax) zero-padded, ``c4_constant`` (ΣL,); and the weights either
    dense (``storage: "dense"``: ``c64_coef`` (L64, D), ``c4_coef`` (ΣL, D))
    or in dual form (``storage: "dual"``, banks fitted by hmmgait: sparse
    ``basis_*`` (n_support, D) support vectors and ``c64_dual_*`` /
    ``c4_dual_*`` (L, n_support) α·y, each as ``_data``, ``_indices``,
    ``_indptr``, ``_shape``), W = dual · basis rebuilt on load by the same
    function that built it in ``fit`` — scores reload bit-identically.

:func:`load_bank` reads with ``np.load(allow_pickle=False)`` and refuses,
with a :class:`~hmmgait.errors.ModelFileError` naming the file and what
is wrong, a schema or version it does not know, a missing array, arrays
whose shapes disagree with each other or with ``bank.json`` (e.g. a wrong
feature length), a class set that does not match the state space, and a
feature extractor different from the one the caller expects.
"""
from __future__ import annotations

import json
from pathlib import Path
import zipfile

import numpy as np
import scipy.sparse

from hmmgait.classify.bank import ClassifierBank
from hmmgait.classify.ecoc import ECOCClassifier, dual_to_coef
from hmmgait.errors import ModelFileError, reading
from hmmgait.graph.states import StateSpace

SCHEMA = "hmmgait-bank"
SCHEMA_VERSION = 1
JSON_NAME = "bank.json"
NPZ_NAME = "bank.npz"

_C64_ARRAYS = ("c64_intercept", "c64_coding", "c64_classes", "c64_constant")
_C4_ARRAYS = ("c4_intercept", "c4_widths", "c4_classes", "c4_coding", "c4_constant")
_CSR_PARTS = ("data", "indices", "indptr", "shape")


def _csr_arrays(prefix, m) -> dict:
    m = scipy.sparse.csr_matrix(m)
    m.sort_indices()
    return {f"{prefix}_data": m.data, f"{prefix}_indices": m.indices.astype(np.int64),
            f"{prefix}_indptr": m.indptr.astype(np.int64),
            f"{prefix}_shape": np.asarray(m.shape, dtype=np.int64)}


def _csr_from(arrays, prefix, path):
    try:
        shape = tuple(int(v) for v in arrays[f"{prefix}_shape"])
        m = scipy.sparse.csr_matrix((arrays[f"{prefix}_data"], arrays[f"{prefix}_indices"],
                                     arrays[f"{prefix}_indptr"]), shape=shape)
        m.check_format(full_check=True)
    except (ValueError, TypeError, IndexError) as exc:
        _fail(path, f"arrays {prefix}_* are not a valid sparse matrix ({exc})")
    return m


def _jsonable(value):
    """Feature parameters as plain JSON (tuples → lists, numpy scalars → Python)."""
    return json.loads(json.dumps(value, default=lambda o: o.tolist() if hasattr(o, "tolist")
                                 else str(o)))


def describe_features(features: str, params) -> dict:
    """The extractor description stored with the bank (name, params, segmentation)."""
    info = {"name": features, "params": {}}
    if features == "hog":
        info["params"] = {"cell_size": [4, 4], "shape": [160, 96]}
    info["segment"] = {k: (list(v) if isinstance(v, tuple) else v)
                       for k, v in vars(params).items()}
    return info


def save_bank(bank: ClassifierBank, directory, feature_info: dict | None = None,
              storage: str = "auto") -> Path:
    """Write ``bank`` to ``directory``/bank.json + bank.npz; return the directory.

    Parameters
    ----------
    bank : ClassifierBank with linear learners (``coef_``): a learner with no
        linear weights cannot be stored without pickle, so it is refused.
    directory : path, created if needed.
    feature_info : dict with at least ``name`` (e.g. ``"hog"``) and optionally
        ``params``; ``length`` is set to the bank's feature length.
    storage : {"auto", "dual", "dense"}
        ``"dual"`` stores every learner as sparse dual coefficients over one
        shared sparse basis of support vectors (banks fitted by hmmgait with
        the default SVMs: ~10× smaller files for HOG); ``"dense"`` the weight
        matrices; ``"auto"``: dual when the bank has it and it is smaller.
    """
    d = Path(directory)
    models = list(bank.c4_) + ([bank.c64_] if bank.has_c64 else [])
    for m in models:
        if getattr(m, "coef_", None) is None:
            raise ValueError("only banks of linear binary learners (coef_) can be saved: "
                             f"a {type(m.estimators_[0]).__name__} learner has no weights")
    D = bank.n_features
    info = dict(feature_info or {"name": "unknown"})
    if "name" not in info:
        raise ValueError("feature_info must hold the feature extractor's 'name'")
    if "length" in info and int(info["length"]) != D:
        raise ValueError(f"feature_info says length {info['length']}, the bank expects {D}")
    info["length"] = D
    info.setdefault("params", {})
    S = bank.state_space.n_states
    if storage not in ("auto", "dual", "dense"):
        raise ValueError(f"storage must be 'auto', 'dual' or 'dense', got {storage!r}")
    basis = getattr(models[0], "basis_", None)
    has_dual = basis is not None and all(getattr(m, "basis_", None) is basis
                                         and getattr(m, "dual_coef_", None) is not None
                                         for m in models)
    if storage == "dual" and not has_dual:
        raise ValueError("storage='dual' needs every learner in dual form over one shared "
                         "basis (a bank fitted by ClassifierBank.fit with C64 and the default "
                         "SVMs)")
    dual = has_dual and storage != "dense"
    if dual and storage == "auto":
        # dual pays off for sparse features (HOG: ~8 % non-zero); else dense is smaller
        n_dense = sum(np.asarray(m.coef_).nbytes for m in models)
        n_dual = basis.nnz * 12 + sum(m.dual_coef_.nnz for m in models) * 16
        dual = n_dual < n_dense
    arrays = {}
    if dual:
        arrays.update(_csr_arrays("basis", basis))
    if bank.has_c64:
        m = bank.c64_
        arrays.update(c64_intercept=m.intercept_, c64_coding=m.coding_matrix_,
                      c64_classes=np.asarray(m.classes_, dtype=np.int64),
                      c64_constant=np.asarray(m.constant_learners_, bool))
        if dual:
            arrays.update(_csr_arrays("c64_dual", m.dual_coef_))
        else:
            arrays["c64_coef"] = m.coef_
    widths = np.array([m.n_learners_ for m in bank.c4_], dtype=np.int64)
    coding = np.zeros((S, 4, widths.max()), dtype=np.int8)
    for s, m in enumerate(bank.c4_):
        coding[s, :, :widths[s]] = m.coding_matrix_
    if dual:
        arrays.update(_csr_arrays("c4_dual", scipy.sparse.vstack([m.dual_coef_
                                                                  for m in bank.c4_]).tocsr()))
    else:
        arrays["c4_coef"] = np.concatenate([m.coef_ for m in bank.c4_])
    arrays.update(
        c4_intercept=np.concatenate([m.intercept_ for m in bank.c4_]),
        c4_widths=widths,
        c4_classes=np.stack([np.asarray(m.classes_, dtype=np.int64) for m in bank.c4_]),
        c4_coding=coding,
        c4_constant=np.concatenate([np.asarray(getattr(m, "constant_learners_",
                                                       np.zeros(m.n_learners_, bool)), bool)
                                    for m in bank.c4_]))
    c4_ref = bank.c4_[0]
    meta = {
        "schema": SCHEMA, "schema_version": SCHEMA_VERSION,
        "state_space": {"n_poses": bank.state_space.n_poses,
                        "n_views": bank.state_space.n_views},
        "features": _jsonable(info), "n_features": D,
        "storage": "dual" if dual else "dense",
        "coef_dtype": str(np.asarray(models[0].coef_).dtype),
        "c64": None if not bank.has_c64 else {
            "coding": str(bank.c64_.coding) if isinstance(bank.c64_.coding, str) else "custom",
            "binary_loss": bank.c64_.binary_loss, "decoding": bank.c64_.decoding,
            "temperature": float(bank.c64_temperature_),
            "calibration": getattr(bank, "c64_calibration_", "temperature"),
            "pair_slope": getattr(bank, "c64_pair_slope_", None)},
        "c4": {"coding": str(c4_ref.coding) if isinstance(c4_ref.coding, str) else "custom",
               "binary_loss": c4_ref.binary_loss, "decoding": c4_ref.decoding,
               "temperatures": [float(t) for t in bank.c4_temperature_]},
        "class_log_prior": [float(v) for v in bank.class_log_prior_],
        "arrays": {k: {"shape": list(np.shape(v)), "dtype": str(np.asarray(v).dtype)}
                   for k, v in arrays.items()},
    }
    d.mkdir(parents=True, exist_ok=True)
    # each file atomically; the JSON (which declares the arrays' shapes) last
    from hmmgait.util.atomic import atomic_path, write_text
    with atomic_path(d / NPZ_NAME) as tmp:
        np.savez(tmp, **arrays)
    write_text(d / JSON_NAME, json.dumps(meta, indent=1))
    return d


def _fail(path, message):
    raise ModelFileError(f"{path}: {message}")


def load_bank(directory, expect_features: dict | None = None) -> ClassifierBank:
    """Read a bank written by :func:`save_bank` (see :func:`_load_bank` for the checks).

    Whatever the damage, a bad model folder ends in a
    :class:`~hmmgait.errors.ModelFileError` naming it, never another exception.
    """
    with reading(Path(directory), "hmmgait model folder (bank.json + bank.npz)",
                 ModelFileError):
        return _load_bank(directory, expect_features)


def _load_bank(directory, expect_features: dict | None = None) -> ClassifierBank:
    """Read a bank written by :func:`save_bank`.

    Parameters
    ----------
    directory : path holding bank.json and bank.npz.
    expect_features : dict or None
        The caller's feature extractor (``name``, optionally ``params`` and
        ``length``): refused when it differs from the stored one.

    Returns
    -------
    ClassifierBank with ``feature_info_`` (the stored extractor) set.

    Raises
    ------
    ModelFileError naming the file and what does not match.
    """
    d = Path(directory)
    jpath, npath = d / JSON_NAME, d / NPZ_NAME
    for p in (jpath, npath):
        if not p.is_file():
            raise ModelFileError(f"{d}: not a hmmgait model directory ({p.name} is missing; "
                                 f"train one with `hmmgait train`)")
    try:
        meta = json.loads(jpath.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        _fail(jpath, f"not valid JSON ({exc})")
    if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
        _fail(jpath, f"schema is {meta.get('schema') if isinstance(meta, dict) else None!r}, "
                     f"expected {SCHEMA!r}")
    if meta.get("schema_version") != SCHEMA_VERSION:
        _fail(jpath, f"schema_version {meta.get('schema_version')!r} is not supported "
                     f"(this hmmgait reads version {SCHEMA_VERSION})")
    try:
        space = StateSpace(**meta["state_space"])
        D = int(meta["n_features"])
        features = meta["features"]
        c4_meta = meta["c4"]
        c64_meta = meta["c64"]
        prior = np.asarray(meta["class_log_prior"], dtype=float)
        declared = meta["arrays"]
    except (KeyError, TypeError, ValueError) as exc:
        _fail(jpath, f"malformed or missing entry ({exc!r})")
    S = space.n_states

    if npath.is_file() and not zipfile.is_zipfile(npath):
        # np.load would fall back to pickle and blame "pickled data": say what it is
        _fail(npath, "not an .npz archive (damaged, or not written by `hmmgait train`)")
    try:
        with np.load(npath, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except ValueError as exc:           # object arrays need pickle: refused
        _fail(npath, f"cannot be read without pickle ({exc})")
    except OSError as exc:
        _fail(npath, f"not a readable .npz file ({exc})")
    storage = meta.get("storage", "dense")
    if storage not in ("dense", "dual"):
        _fail(jpath, f"storage {storage!r} is not 'dense' or 'dual'")
    try:
        dtype = np.dtype(meta.get("coef_dtype", "float64"))
        if not np.issubdtype(dtype, np.floating):
            raise TypeError(dtype)
    except TypeError:
        _fail(jpath, f"coef_dtype {meta.get('coef_dtype')!r} is not a floating type")
    has64 = c64_meta is not None
    need = _C4_ARRAYS + (_C64_ARRAYS if has64 else ())
    if storage == "dual":
        for prefix in ("basis", "c4_dual") + (("c64_dual",) if has64 else ()):
            need += tuple(f"{prefix}_{part}" for part in _CSR_PARTS)
    else:
        need += ("c4_coef",) + (("c64_coef",) if has64 else ())
    for name in need:
        if name not in arrays:
            _fail(npath, f"array {name!r} is missing")
    for name, spec in declared.items():
        if name in arrays and list(arrays[name].shape) != list(spec["shape"]):
            _fail(npath, f"array {name!r} has shape {list(arrays[name].shape)}, "
                         f"{JSON_NAME} declares {spec['shape']}")

    if int(features.get("length", D)) != D:
        _fail(jpath, f"feature length {features.get('length')} differs from n_features {D}")
    if expect_features is not None:
        for key in ("name", "params", "length"):
            if key in expect_features and _jsonable(expect_features[key]) != features.get(key):
                _fail(jpath, f"feature extractor {key} is {features.get(key)!r}, but the caller "
                             f"uses {_jsonable(expect_features[key])!r}")

    # ---- weights: dense, or rebuilt from the dual form exactly as fit built them
    dual4 = dual64 = basis = None
    if storage == "dual":
        basis = _csr_from(arrays, "basis", npath)
        if basis.shape[1] != D:
            _fail(npath, f"basis has feature length {basis.shape[1]}, expected {D} "
                         f"({JSON_NAME} n_features)")
        dual4 = _csr_from(arrays, "c4_dual", npath)
        dual64 = _csr_from(arrays, "c64_dual", npath) if has64 else None
        for name, d in (("c4_dual", dual4), ("c64_dual", dual64)):
            if d is not None and d.shape[1] != basis.shape[0]:
                _fail(npath, f"{name} has {d.shape[1]} columns, the basis {basis.shape[0]} rows")
        arrays["c4_coef"] = dual_to_coef(dual4, basis, dtype)
        if has64:
            arrays["c64_coef"] = dual_to_coef(dual64, basis, dtype)

    # ---- C4s
    W, b = arrays["c4_coef"], arrays["c4_intercept"]
    widths, classes = arrays["c4_widths"].astype(int), arrays["c4_classes"]
    coding, constant = arrays["c4_coding"], arrays["c4_constant"]
    if W.ndim != 2 or W.shape[1] != D:
        _fail(npath, f"c4_coef has feature length {W.shape[-1] if W.ndim else '?'}, "
                     f"expected {D} ({JSON_NAME} n_features)")
    if widths.shape != (S,) or classes.shape != (S, 4) or coding.ndim != 3 \
            or coding.shape[:2] != (S, 4) or coding.shape[2] < widths.max():
        _fail(npath, f"C4 arrays do not describe {S} four-class models "
                     f"(c4_widths {widths.shape}, c4_classes {classes.shape}, "
                     f"c4_coding {coding.shape})")
    if W.shape[0] != widths.sum() or b.shape != (widths.sum(),) or constant.shape != b.shape:
        _fail(npath, f"c4_coef has {W.shape[0]} learners, c4_intercept {b.shape[0]}, "
                     f"c4_widths sum to {int(widths.sum())}")
    for name in ("c4_coef", "c4_intercept") + (("c64_coef", "c64_intercept") if has64 else ()):
        if not np.all(np.isfinite(arrays[name])):       # NaN weights: NaN scores, silently
            _fail(npath, f"array {name!r} holds NaN or infinite values")
    temps = np.asarray(c4_meta["temperatures"], dtype=float)
    if temps.shape != (S,) or prior.shape != (S,):
        _fail(jpath, f"expected {S} C4 temperatures and class log-priors, "
                     f"got {temps.shape[0] if temps.ndim else temps.shape} and "
                     f"{prior.shape[0] if prior.ndim else prior.shape}")
    if not (np.all(np.isfinite(temps)) and np.all(temps > 0)) or np.isnan(prior).any():
        _fail(jpath, "C4 temperatures must be positive numbers and class log-priors not NaN")
    offsets = np.concatenate([[0], np.cumsum(widths)])
    c4 = []
    for s in range(S):
        if sorted(classes[s].tolist()) != sorted(space.successors[s].tolist()):
            _fail(npath, f"C4 {s} ({space.name(s)}) classifies states {sorted(classes[s])}, "
                         f"but its successors are {sorted(space.successors[s].tolist())}")
        sl = slice(offsets[s], offsets[s + 1])
        try:
            m = ECOCClassifier.from_linear(classes[s], coding[s, :, :widths[s]], W[sl], b[sl],
                                           c4_meta["binary_loss"], c4_meta["decoding"],
                                           coding=c4_meta["coding"])
        except ValueError as exc:
            _fail(npath, f"inconsistent arrays for C4 {s} ({exc})")
        m.constant_learners_ = constant[sl].copy()   # per column: the class sort leaves it
        if dual4 is not None:
            m.dual_coef_, m.basis_ = dual4[offsets[s]:offsets[s + 1]], basis
        c4.append(m)

    # ---- C64
    c64 = None
    if c64_meta is not None:
        W64, cls64 = arrays["c64_coef"], arrays["c64_classes"]
        if W64.ndim != 2 or W64.shape[1] != D:
            _fail(npath, f"c64_coef has feature length {W64.shape[-1] if W64.ndim else '?'}, "
                         f"expected {D} ({JSON_NAME} n_features)")
        if sorted(cls64.tolist()) != list(range(S)):
            _fail(npath, f"C64 classifies {len(cls64)} classes, expected all states 0…{S - 1}")
        try:
            c64 = ECOCClassifier.from_linear(cls64, arrays["c64_coding"], W64,
                                             arrays["c64_intercept"], c64_meta["binary_loss"],
                                             c64_meta["decoding"], coding=c64_meta["coding"])
        except ValueError as exc:
            _fail(npath, f"inconsistent C64 arrays ({exc})")
        c64.constant_learners_ = arrays["c64_constant"].astype(bool)
        if dual64 is not None:
            c64.dual_coef_, c64.basis_ = dual64, basis
        c64.temperature_ = float(c64_meta["temperature"])
    try:
        bank = ClassifierBank.from_models(
            c4, c64, space, c4_temperature=temps,
            c64_temperature=1.0 if c64_meta is None else float(c64_meta["temperature"]),
            class_log_prior=prior,
            c64_calibration="temperature" if c64_meta is None
            else c64_meta.get("calibration", "temperature"),
            c64_pair_slope=None if c64_meta is None else c64_meta.get("pair_slope"))
    except ValueError as exc:
        _fail(jpath, f"inconsistent calibration ({exc})")
    for s, m in enumerate(bank.c4_):
        m.temperature_ = float(temps[s])
    bank.feature_info_ = features
    bank.source_ = str(d)
    return bank
