"""The DCS classifier bank: C64 over all states plus one C4 per state.

C4(s) classifies among the four successors of s (``StateSpace.successors[s]``);
its ECOC model stores its classes as 0-based *state indices* sorted
ascending (label order), so the bank maps them onto the paper's successor
order by value, never by position (DESIGN.md, "Known pitfalls").

Scoring API used by every decoder (all log-probabilities natural log):

* :meth:`ClassifierBank.c64_loss` (T, S) and :meth:`c4_loss` (T, 4) — raw ECOC
  losses (smaller is better), successor order for C4;
* :meth:`c64_log_proba` (T, S) — calibrated log P(s | x);
* :meth:`emission_log_probs` (T, S) — log P(s | x) − log P(s), the scaled
  likelihood an HMM uses as its emission;
* :meth:`conditional_log_probs` (T, S, 4) — log P(successor k of s | s, x),
  all 64 C4s at once as one stacked matrix product;
* :meth:`conditional_log_probs_one` (4,) for one frame and one C4.

Calibration maps losses to probabilities with a per-classifier temperature
τ: log P = log_softmax(−L / τ).  A temperature keeps the arg-max, so hard
decisions (DCS) are unchanged by calibration.

Training (:meth:`ClassifierBank.fit`) holds out a stratified part of the
samples, fits C64 and the C4s on the rest and the temperatures on the
held-out part (:mod:`hmmgait.classify.calibration`), then (by default)
refits the classifiers on every sample and keeps those temperatures.  With
one-versus-one codings each C4's six pair learners are exactly C64's
learners for the same pairs (a pair learner only sees its two classes), so
they are shared, not trained twice.  States with too few
training samples are reported (``fit_report_``, a ``UserWarning``) and
follow the fallback rule of :meth:`ECOCClassifier.fit`: every binary
learner that would need the absent state's samples gets a constant score
favouring the state that has data, so an absent state is never predicted
while a trained one competes; a C4 none of whose four successors has data
gives equal losses (uniform probabilities: no evidence, the decoders fall
back on the transition prior; DCS picks the lowest state index).
"""
from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.special import log_softmax
from sklearn.base import BaseEstimator

from hmmgait.classify.ecoc import (DEFAULT_TEMPERATURE, ECOCClassifier, coding_onevsone,
                                   decoding_weights, ecoc_losses, is_one_vs_one, make_coding)
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.util.progress import progress_bar

# DEFAULT_TEMPERATURE (from ecoc: the loss scale of hinge loss-weighted
# decoding) is used when nothing was fitted.  It is far too flat for real
# banks: fit it — ClassifierBank.fit does on held-out data, and
# ClassifierBank.fit_temperature_unsupervised on an unlabelled video for
# imported models — or use IMPORTED_C4_TEMPERATURE.

#: Documented default C4 temperature for imported one-versus-one hinge banks
#: with no training data.  Measured: the unsupervised fit on the authors'
#: 100 UAV frames with their C4s gives 0.070–0.082 (transition priors stay
#: 0.4–0.6, turn 0.02–0.05); hmmgait's own HOG bank's held-out fit on the
#: synthetic benchmark gives 0.116.  (Not applied automatically:
#: ``from_models`` keeps :data:`DEFAULT_TEMPERATURE` unless told.)
IMPORTED_C4_TEMPERATURE = 0.1


class ClassifierBank(BaseEstimator):
    """C64 (optional) and the 64 C4s, with calibration.

    Build with :meth:`from_models` (imported or pre-trained ECOC models).

    Attributes
    ----------
    state_space : StateSpace
    c64_ : ECOCClassifier or None
        Classes: all state indices.  None for the authors' release.
    c4_ : list of n_states ECOCClassifier
        ``c4_[s]`` classes: the successor states of s (any order).
    c64_temperature_ : float
    c64_calibration_ : {"temperature", "coupling"} ; c64_pair_slope_ : float or None
    c4_temperature_ : (n_states,) float
    class_log_prior_ : (n_states,) float, log P(s) used by
        :meth:`emission_log_probs` (uniform unless fitted).
    """

    def __init__(self, state_space: StateSpace = DEFAULT_STATE_SPACE, *,
                 calibration_fraction: float = 0.2, seed: int = 0, n_jobs=None,
                 estimator=None, c64_coding: str = "onevsone", c4_coding: str = "onevsone",
                 binary_loss: str = "hinge", decoding: str = "lossweighted",
                 fit_c64: bool = True, min_samples: int = 1, c4_calibration: str = "pooled",
                 min_calibration_samples: int = 20, refit: bool = True,
                 c64_coupling: bool = True):
        # scikit-learn convention: keep the hyper-parameters as given; check in fit
        self.state_space = state_space
        self.calibration_fraction = calibration_fraction
        self.seed = seed
        self.n_jobs = n_jobs
        self.estimator = estimator
        self.c64_coding = c64_coding
        self.c4_coding = c4_coding
        self.binary_loss = binary_loss
        self.decoding = decoding
        self.fit_c64 = fit_c64
        self.min_samples = min_samples
        self.c4_calibration = c4_calibration
        self.min_calibration_samples = min_calibration_samples
        self.refit = refit
        self.c64_coupling = c64_coupling

    # ------------------------------------------------------------ building
    @classmethod
    def from_models(cls, c4, c64=None, state_space: StateSpace = DEFAULT_STATE_SPACE,
                    c4_temperature=DEFAULT_TEMPERATURE, c64_temperature=DEFAULT_TEMPERATURE,
                    class_log_prior=None, c64_calibration="temperature", c64_pair_slope=None):
        """Bank from fitted ECOC models (``c4[s]`` for state s; classes = state indices).

        ``c64_calibration``: ``"temperature"`` (default) or ``"coupling"``
        (pairwise coupling of C64's one-versus-one learners with sigmoid
        slope ``c64_pair_slope``; see :meth:`c64_log_proba`).
        """
        bank = cls(state_space)
        bank._set_models(c4, c64, c4_temperature, c64_temperature, class_log_prior,
                         c64_calibration, c64_pair_slope)
        return bank

    def _set_models(self, c4, c64, c4_temperature=DEFAULT_TEMPERATURE,
                    c64_temperature=DEFAULT_TEMPERATURE, class_log_prior=None,
                    c64_calibration="temperature", c64_pair_slope=None) -> None:
        """Check and install the learned models and calibration (trailing ``_``)."""
        state_space = self.state_space
        S = state_space.n_states
        c4 = list(c4)
        if len(c4) != S:
            raise ValueError(f"c4 must hold {S} classifiers (one per state), got {len(c4)}")
        for s, model in enumerate(c4):
            got = sorted(int(c) for c in model.classes_)
            want = sorted(int(c) for c in state_space.successors[s])
            if got != want:
                raise ValueError(f"c4[{s}] ({state_space.name(s)}) must classify the successor "
                                 f"states {want}, but its classes are {got}")
        if c64 is not None and sorted(int(c) for c in c64.classes_) != list(range(S)):
            raise ValueError(f"c64 must classify all states 0…{S - 1}, "
                             f"got classes {list(c64.classes_)[:8]}…")
        self.c4_ = c4
        self.c64_ = c64
        self.c4_temperature_ = np.broadcast_to(np.asarray(c4_temperature, float), (S,)).copy()
        self.c64_temperature_ = float(c64_temperature)
        if c64_calibration not in ("temperature", "coupling"):
            raise ValueError(f"c64_calibration must be 'temperature' or 'coupling', "
                             f"got {c64_calibration!r}")
        if c64_calibration == "coupling" and (c64 is None or c64_pair_slope is None):
            raise ValueError("c64_calibration='coupling' needs a C64 and c64_pair_slope")
        self.c64_calibration_ = c64_calibration
        self.c64_pair_slope_ = None if c64_pair_slope is None else float(c64_pair_slope)
        self.class_log_prior_ = (np.full(S, -np.log(S)) if class_log_prior is None
                                 else np.asarray(class_log_prior, float))
        self._stack = None

    def fit(self, X, states, progress: bool = True):
        """Train C64 and the 64 C4s on (features, state) pairs, then calibrate.

        Parameters
        ----------
        X : (n, D) float features (float32 is kept: it halves the C64's memory).
        states : (n,) int 0-based state indices.
        progress : bool — a tqdm bar over the binary learners.

        Hyper-parameters (constructor arguments)
        ----------------------------------------
        calibration_fraction : float in [0, 1)
            Fraction of each state's samples held out for the temperatures
            (at least one when the state has two or more).  0: no
            calibration, temperatures stay :data:`DEFAULT_TEMPERATURE`.
        seed : int — the held-out split (the learners are deterministic).
        n_jobs : int or None — threads fitting learners.
        estimator, c64_coding, c4_coding, binary_loss, decoding :
            as :class:`ECOCClassifier` (defaults: the paper's linear SVMs,
            one-versus-one, hinge, loss-weighted).
        fit_c64 : bool — False trains the C4s only (as the authors' release).
        min_samples : int
            A state with fewer training samples is *absent*: its samples are
            not used and the fallback rule (module docstring) applies.
        c4_calibration : {"pooled", "per-classifier"}
            One temperature for all C4s fitted on every C4's held-out
            samples (default: each C4 sees only ~4·n·fraction/64 of them),
            or one per C4 where it has ≥ ``min_calibration_samples``
            (the pooled value elsewhere).
        c64_coupling : bool
            Also fit pairwise coupling (Wu, Lin & Weng 2004) of C64's
            one-versus-one learners and use it for :meth:`c64_log_proba` when
            its held-out log loss is lower than the temperature's (the C4s
            always keep their arg-max-preserving temperature).
        refit : bool
            After calibrating, refit every classifier on all samples
            (training + held-out) and keep the temperatures (default; on the
            synthetic benchmark 16 instead of 13 samples a state lift C64's
            held-out-subject accuracy by ~3 points).  The reported held-out
            figures are those of the first fit, on data it never saw.

        Returns
        -------
        self, with ``fit_report_`` (sample counts, absent states, held-out
        accuracy and calibration figures before/after, timings).
        """
        t0 = time.perf_counter()
        calibration_fraction, seed = self.calibration_fraction, self.seed
        fit_c64, c64_coding, c4_coding = self.fit_c64, self.c64_coding, self.c4_coding
        min_samples, c4_calibration = self.min_samples, self.c4_calibration
        S = self.state_space.n_states
        X, y = _check_training_data(X, states, self.state_space)
        if not 0.0 <= float(calibration_fraction) < 1.0:
            raise ValueError(f"calibration_fraction must be in [0, 1), got {calibration_fraction}")
        if c4_calibration not in ("pooled", "per-classifier"):
            raise ValueError(f"c4_calibration must be 'pooled' or 'per-classifier', "
                             f"got {c4_calibration!r}")
        train, cal = stratified_split(y, calibration_fraction, seed, S)
        counts = np.bincount(y[train], minlength=S)
        absent = np.flatnonzero(counts < int(min_samples))
        keep = train[counts[y[train]] >= int(min_samples)]
        if absent.size:
            names = ", ".join(self.state_space.name(int(s)) for s in absent[:12])
            warnings.warn(f"{absent.size} state(s) have fewer than {min_samples} training "
                          f"sample(s) and fall back to the absent-class rule: {names}"
                          f"{' …' if absent.size > 12 else ''}", UserWarning, stacklevel=2)
        Xtr, ytr = X[keep], y[keep]
        params = dict(estimator=self.estimator, binary_loss=self.binary_loss,
                      decoding=self.decoding, random_state=seed, n_jobs=self.n_jobs)
        succ = self.state_space.successors
        refit = bool(self.refit) and len(cal) > 0
        per_fit = _count_learners(S, fit_c64, c64_coding, c4_coding, seed)
        bar = progress_bar(per_fit * (2 if refit else 1), enabled=progress, unit="learner")
        try:
            c4, c64, t_c64 = self._fit_models(Xtr, ytr, params, fit_c64, c64_coding, c4_coding,
                                              seed, bar)
            t_fit = time.perf_counter() - t0
            prior = (counts + 1.0) / (counts.sum() + S)        # add-one: no state is impossible
            self._set_models(c4, c64, class_log_prior=np.log(prior))
            self._calibrate(X[cal], y[cal], c4_calibration, self.min_calibration_samples,
                            self.c64_coupling)
            if refit:
                # temperatures stay: measured on data the first models never saw
                counts_all = np.bincount(y, minlength=S)
                absent = np.flatnonzero(counts_all < int(min_samples))
                keep_all = np.flatnonzero(counts_all[y] >= int(min_samples))
                Xtr, ytr = X[keep_all], y[keep_all]
                c4, c64, _ = self._fit_models(Xtr, ytr, params, fit_c64, c64_coding,
                                              c4_coding, seed, bar)
                taus4, tau64 = self.c4_temperature_, self.c64_temperature_
                prior = (counts_all + 1.0) / (counts_all.sum() + S)
                self._set_models(c4, c64, taus4, tau64, class_log_prior=np.log(prior),
                                 c64_calibration=self.c64_calibration_,
                                 c64_pair_slope=self.c64_pair_slope_)
        finally:
            bar.close()
        t_all = time.perf_counter() - t0
        report = {"n_samples": int(len(y)), "n_train": int(len(keep)),
                  "n_calibration": int(len(cal)), "n_features": int(X.shape[1]),
                  "train_counts": counts.tolist(),
                  "calibration_counts": np.bincount(y[cal], minlength=S).tolist(),
                  "absent_states": absent.tolist(),
                  "few_states": np.flatnonzero((counts >= min_samples) & (counts < 5)).tolist(),
                  "c4_without_data": [s for s in range(S)
                                      if not np.isin(ytr, succ[s]).any()],
                  "seconds_c64": t_c64, "seconds_fit": t_fit,
                  "refit_on_all": refit, "n_final": int(len(ytr)),
                  "seconds_fit_calibrate_refit": t_all,
                  "c64_learners": self.c64_n_learners,
                  "c4_learners": int(sum(self.c4_n_learners(s) for s in range(S))),
                  **self._calibration_report}
        report["seconds_total"] = time.perf_counter() - t0
        self.fit_report_ = report
        del self._calibration_report
        return self

    def _fit_models(self, Xtr, ytr, params, fit_c64, c64_coding, c4_coding, seed, bar):
        """(c4 list, c64 or None, seconds for C64) fitted on (Xtr, ytr)."""
        S = self.state_space.n_states
        succ = self.state_space.successors
        t0 = time.perf_counter()
        reuse = fit_c64 and c64_coding == "onevsone" and c4_coding == "onevsone"
        c64 = None
        if fit_c64:
            bar.set_description("C64")
            c64 = ECOCClassifier(coding=c64_coding, **params).fit(
                Xtr, ytr, classes=np.arange(S), progress=bar)
        t_c64 = time.perf_counter() - t0
        bar.set_description("C4s")
        c4 = []
        for s in range(S):
            cls = np.sort(succ[s])
            if reuse:
                # one-versus-one learner (a, b) sees exactly the samples of a and b in
                # C64 and in every C4 holding both: the C4's learners are C64's
                c4.append(_onevsone_subset(c64, cls))
                continue
            m = np.isin(ytr, cls)
            model = ECOCClassifier(coding=c4_coding, **params)
            if m.any():
                model.fit(Xtr[m], ytr[m], classes=cls, progress=bar)
            else:
                model = _constant_model(model, cls, Xtr.shape[1], Xtr.dtype, seed)
                bar.update(model.n_learners_)
            c4.append(model)
        return c4, c64, t_c64

    def _calibrate(self, Xc, yc, c4_calibration, min_calibration_samples, c64_coupling=True):
        """Fit the temperatures on held-out (Xc, yc); figures in ``_calibration_report``."""
        from hmmgait.classify.calibration import calibration_report, fit_temperature, reliability
        S = self.state_space.n_states
        report = {}
        self._calibration_report = report
        if not len(yc):
            return
        if self.has_c64:
            L64 = self.c64_loss(Xc)
            tau = fit_temperature(L64, yc)
            self.c64_temperature_ = tau
            report["c64"] = calibration_report(L64, yc, DEFAULT_TEMPERATURE, tau)
            report["c64_calibration"] = "temperature"
            if c64_coupling and is_one_vs_one(self.c64_.coding_matrix_):
                from hmmgait.classify.calibration import (fit_coupling_slope,
                                                          pairwise_coupling_log_proba)
                scores = self.c64_.binary_scores(Xc)
                pos = np.searchsorted(self.c64_.classes_, yc)
                slope = fit_coupling_slope(scores, self.c64_.coding_matrix_, pos)
                lp = pairwise_coupling_log_proba(scores, self.c64_.coding_matrix_, slope)
                coupled = reliability(lp, pos)
                report["c64"]["coupling"] = {"pair_slope": slope, "after": coupled}
                # "where it fits better": the held-out log loss decides
                if coupled["log_loss"] < report["c64"]["after"]["log_loss"]:
                    self.c64_calibration_, self.c64_pair_slope_ = "coupling", slope
                    report["c64_calibration"] = "coupling"
        L4, k4, owner = self._c4_heldout(Xc, yc)
        if not len(k4):
            return
        pooled = fit_temperature(L4, k4)
        taus = np.full(S, pooled)
        if c4_calibration == "per-classifier":
            for s in range(S):
                m = owner == s
                if m.sum() >= min_calibration_samples:
                    taus[s] = fit_temperature(L4[m], k4[m])
        self.c4_temperature_ = taus
        lp_after = log_softmax(-L4 / taus[owner][:, None], axis=1)
        report["c4"] = {
            "temperature_before": DEFAULT_TEMPERATURE,
            "temperature_after": (float(pooled) if c4_calibration == "pooled"
                                  else taus.tolist()),
            "before": reliability(log_softmax(-L4 / DEFAULT_TEMPERATURE, axis=1), k4),
            "after": reliability(lp_after, k4)}
        acc = [(L4[owner == s].argmin(1) == k4[owner == s]).mean()
               for s in range(S) if (owner == s).any()]
        report["c4_heldout_accuracy_mean"] = float(np.mean(acc))
        report["c4_heldout_accuracy_worst"] = float(np.min(acc))

    def fit_temperature_unsupervised(self, X, missing=None, which="auto", model=None):
        """Fit temperatures on an unlabelled video (imported models: no training data).

        Maximises the video's likelihood under the decoders' HMM on the
        successor graph (:func:`hmmgait.classify.calibration.bank_sequence_loglik`)
        under ``model`` (a :class:`~hmmgait.graph.model.GaitModel`; default the
        decoders' own prior, so the temperature is fitted under the model that
        decodes with it).  ``which``: ``"c64"``
        fits ``c64_temperature_`` (from C64 emissions), ``"c4"`` one shared
        ``c4_temperature_`` (from C4 moves), ``"auto"``: both where present.
        Returns self; the fitted values are in ``unsupervised_temperatures_``
        (fitting C64 switches :meth:`c64_log_proba` to the temperature).
        """
        from hmmgait.classify.calibration import (bank_sequence_loglik,
                                                  fit_temperature_unsupervised)
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.n_features:
            raise ValueError(f"X must be (n_frames, {self.n_features}), got shape {X.shape}")
        if which not in ("auto", "c64", "c4"):
            raise ValueError(f"which must be 'auto', 'c64' or 'c4', got {which!r}")
        kinds = (["c64"] if self.has_c64 else []) + ["c4"] if which == "auto" else [which]
        fitted = {}
        for kind in kinds:
            f = bank_sequence_loglik(self, X, which=kind, missing=missing, model=model)
            tau = fit_temperature_unsupervised(f)
            fitted[kind] = tau
            if kind == "c64":
                self.c64_temperature_ = tau
                self.c64_calibration_ = "temperature"     # what this fit calibrated
            else:
                self.c4_temperature_ = np.full(self.state_space.n_states, tau)
        self.unsupervised_temperatures_ = fitted
        return self

    def _c4_heldout(self, X, y):
        """Stack every C4's held-out samples: losses (m, 4), successor k (m,), C4 state (m,)."""
        succ = self.state_space.successors
        L_all = self.c4_loss_all(X)                                  # (n, S, 4)
        hit = succ[None, :, :] == y[:, None, None]                   # (n, S, 4)
        n_idx, s_idx, k_idx = np.nonzero(hit)
        return L_all[n_idx, s_idx], k_idx, s_idx

    # ----------------------------------------------------- structure/costs
    @property
    def has_c64(self) -> bool:
        return getattr(self, "c64_", None) is not None

    @property
    def n_features(self) -> int:
        return int(self.c4_[0].n_features_in_)

    def c4_n_learners(self, state: int) -> int:
        """Binary learners C4(state) runs per frame (6 for one-versus-one)."""
        return self.c4_[state].n_learners_

    @property
    def c64_n_learners(self) -> int:
        return self.c64_.n_learners_ if self.has_c64 else 0

    def successor_order(self, state: int) -> np.ndarray:
        """(4,) positions in ``c4_[state].classes_`` of successors 0…3."""
        classes = np.asarray(self.c4_[state].classes_).astype(int)
        succ = self.state_space.successors[state]
        return np.array([int(np.flatnonzero(classes == t)[0]) for t in succ])

    # ------------------------------------------------------------ raw losses
    def c64_loss(self, X) -> np.ndarray:
        """(T, S) C64 losses, column s = state s."""
        if not self.has_c64:
            raise ValueError("this bank has no C64 (e.g. the authors' release); "
                             "give an initial state instead")
        return self._c64_loss_from_scores(self.c64_.binary_scores(np.atleast_2d(X)))

    def _by_state(self, per_class: np.ndarray) -> np.ndarray:
        """C64 columns (class order) → column s = state s."""
        out = np.empty_like(per_class)
        out[:, np.asarray(self.c64_.classes_).astype(int)] = per_class
        return out

    def _c64_loss_from_scores(self, scores) -> np.ndarray:
        m = self.c64_
        return self._by_state(ecoc_losses(scores, m.coding_matrix_, m.binary_loss, m.decoding))

    def c4_loss(self, X, state: int) -> np.ndarray:
        """(T, 4) losses of C4(state), successor order."""
        state = self.state_space.check_state(state)
        return self.c4_[state].loss(np.atleast_2d(X))[:, self.successor_order(state)]

    def _stacked(self):
        """All C4 learners stacked: W (ΣL, D), b (ΣL,), padded codings."""
        if self._stack is None:
            S = self.state_space.n_states
            widths = [m.n_learners_ for m in self.c4_]
            Lmax = max(widths)
            coding = np.zeros((S, 4, Lmax))
            valid = np.zeros((S, Lmax), dtype=bool)
            for s, m in enumerate(self.c4_):
                coding[s, :, :widths[s]] = m.coding_matrix_[self.successor_order(s)]
                valid[s, :widths[s]] = True
            losses = {m.binary_loss for m in self.c4_}
            decodings = {m.decoding for m in self.c4_}
            if len(losses) != 1 or len(decodings) != 1:
                raise ValueError(f"all C4s must share one binary loss and decoding, got "
                                 f"{sorted(losses)} / {sorted(decodings)}")
            loss, decoding = losses.pop(), decodings.pop()
            W = np.concatenate([m.coef_ for m in self.c4_], axis=0)
            b = np.concatenate([m.intercept_ for m in self.c4_])
            offsets = np.concatenate([[0], np.cumsum(widths)])
            self._stack = dict(W=W, b=b, coding=coding, valid=valid, widths=widths,
                               offsets=offsets, loss=loss, decoding=decoding,
                               weights=decoding_weights(coding, decoding, valid))
        return self._stack

    def c4_loss_all(self, X) -> np.ndarray:
        """(T, S, 4) losses of every C4, successor order (one matrix product)."""
        if any(getattr(m, "coef_", None) is None for m in self.c4_):
            return np.stack([self.c4_loss(X, s) for s in range(self.state_space.n_states)], 1)
        st = self._stacked()
        X = self.c4_[0]._check_X(X)
        W = st["W"]
        # in the weights' precision, as ECOCClassifier.binary_scores: c4_loss_all agrees
        # with c4_loss bit for bit, and a float32 bank is not copied to float64 per call
        scores = (X.astype(W.dtype, copy=False) @ W.T).astype(float) + st["b"]   # (T, ΣL)
        S, Lmax = st["valid"].shape
        padded = np.zeros((X.shape[0], S, Lmax))
        for s in range(S):
            o, w = st["offsets"][s], st["widths"][s]
            padded[:, s, :w] = scores[:, o:o + w]
        return ecoc_losses(padded, st["coding"], st["loss"], st["decoding"], st["weights"])

    # ------------------------------------------------------ probabilities
    def c64_log_proba(self, X) -> np.ndarray:
        """(T, S) calibrated log P(s | x).

        ``c64_calibration_ == "temperature"``: log_softmax(−L/τ) (keeps C64's
        arg-max); ``"coupling"``: pairwise coupling of the one-versus-one
        learners' sigmoid pair probabilities (chosen by :meth:`fit` when it
        has the lower held-out log loss; it may change the arg-max).
        """
        return self.c64_scores(X)[1]

    def c64_scores(self, X) -> tuple[np.ndarray, np.ndarray]:
        """``(c64_loss(X), c64_log_proba(X))`` from one pass of C64's learners
        (they are the expensive part: 2016 of them for one-versus-one)."""
        if not self.has_c64:
            return self.c64_loss(X), None          # raises the no-C64 error
        scores = self.c64_.binary_scores(np.atleast_2d(X))
        loss = self._c64_loss_from_scores(scores)
        if getattr(self, "c64_calibration_", "temperature") == "coupling":
            from hmmgait.classify.calibration import pairwise_coupling_log_proba
            lp = self._by_state(pairwise_coupling_log_proba(scores, self.c64_.coding_matrix_,
                                                            self.c64_pair_slope_))
        else:
            lp = log_softmax(-loss / self.c64_temperature_, axis=1)
        return loss, lp

    def emission_log_probs(self, X) -> np.ndarray:
        """(T, S) log P(s | x) − log P(s): emission up to a per-frame constant."""
        return self.c64_log_proba(X) - self.class_log_prior_

    def conditional_log_probs(self, X) -> np.ndarray:
        """(T, S, 4) log P(successor k | previous state s, x) from C4(s)."""
        return self.c4_scores(X)[1]

    def c4_scores(self, X) -> tuple[np.ndarray, np.ndarray]:
        """``(c4_loss_all(X), conditional_log_probs(X))`` from one stacked product."""
        loss = self.c4_loss_all(X)
        return loss, log_softmax(-loss / self.c4_temperature_[None, :, None], axis=2)

    def conditional_log_probs_one(self, x, state: int) -> np.ndarray:
        """(4,) log P(successor k | state, x) for one frame ``x`` (D,)."""
        state = self.state_space.check_state(state)
        return log_softmax(-self.c4_loss(x, state)[0] / self.c4_temperature_[state])


# ------------------------------------------------------------ fit helpers
def _check_training_data(X, states, state_space):
    X = np.asarray(X)
    if X.ndim != 2:
        raise ValueError(f"X must be (n_samples, n_features), got shape {X.shape}")
    if not np.issubdtype(X.dtype, np.floating):
        X = X.astype(float)
    y = np.asarray(states)
    if y.shape != (X.shape[0],):
        raise ValueError(f"states must be ({X.shape[0]},) to match X, got shape {y.shape}")
    bad = ~np.all(np.isfinite(X), axis=1)
    if bad.any():
        raise ValueError(f"X row {int(np.flatnonzero(bad)[0])} holds NaN or infinite values "
                         f"(drop missing frames before training)")
    y = np.asarray(state_space.check_state(y, "states"))
    if np.unique(y).shape[0] < 2:
        raise ValueError(f"training needs samples of at least 2 states, got {np.unique(y)}")
    return X, y


def stratified_split(y, fraction, seed, n_states):
    """(train, held-out) index arrays: ``fraction`` of each state held out.

    A state with n ≥ 2 samples gives round(fraction·n) of them, at least 1
    and at most n − 1 (0 when ``fraction`` is 0); a single sample trains.
    """
    rng = np.random.default_rng(seed)
    train, cal = [], []
    for s in range(n_states):
        idx = np.flatnonzero(y == s)
        if idx.size == 0:
            continue
        idx = rng.permutation(idx)
        k = 0
        if fraction > 0 and idx.size >= 2:
            k = int(np.clip(round(fraction * idx.size), 1, idx.size - 1))
        cal.append(idx[:k])
        train.append(idx[k:])
    return np.sort(np.concatenate(train)), np.sort(np.concatenate(cal)).astype(np.int64)


def _onevsone_subset(c64: ECOCClassifier, classes) -> ECOCClassifier:
    """The one-versus-one ECOC over ``classes`` made of C64's pair learners."""
    K = len(c64.classes_)
    pos = np.searchsorted(c64.classes_, classes)
    cols = []
    for a in range(len(pos)):
        for b in range(a + 1, len(pos)):
            i, j = pos[a], pos[b]
            cols.append(i * K - i * (i + 1) // 2 + (j - i - 1))
    cols = np.array(cols)
    m = ECOCClassifier(estimator=c64.estimator, coding="onevsone", binary_loss=c64.binary_loss,
                       decoding=c64.decoding, random_state=c64.random_state, n_jobs=c64.n_jobs)
    m.classes_ = np.asarray(classes)
    m.coding_matrix_ = coding_onevsone(len(classes))
    m.n_features_in_ = c64.n_features_in_
    if c64.coef_ is not None:
        m.coef_, m.intercept_, m.estimators_ = c64.coef_[cols].copy(), c64.intercept_[cols].copy(), None
    else:
        m.coef_, m.intercept_ = None, None
        m.estimators_ = [c64.estimators_[c] for c in cols]
    if getattr(c64, "dual_coef_", None) is not None:
        m.dual_coef_, m.basis_ = c64.dual_coef_[cols], c64.basis_     # basis shared
    m.constant_learners_ = c64.constant_learners_[cols].copy()
    m.temperature_ = c64.temperature_
    return m


def _constant_model(model: ECOCClassifier, classes, n_features, dtype, seed) -> ECOCClassifier:
    """An ECOC over ``classes`` with no training data: all scores 0, equal losses."""
    M = make_coding(model.coding, len(classes), seed)
    model.classes_ = np.asarray(classes)
    model.coding_matrix_ = M
    model.coef_ = np.zeros((M.shape[1], n_features), dtype=dtype)
    model.intercept_ = np.zeros(M.shape[1])
    model.estimators_ = None
    model.n_features_in_ = int(n_features)
    model.constant_learners_ = np.ones(M.shape[1], dtype=bool)
    model.temperature_ = DEFAULT_TEMPERATURE
    return model


def _count_learners(S, fit_c64, c64_coding, c4_coding, seed) -> int:
    """Binary learners one bank fit trains (for the progress bar)."""
    n = 0
    if fit_c64:
        n = S * (S - 1) // 2 if c64_coding == "onevsone" else make_coding(c64_coding, S,
                                                                          seed).shape[1]
    if not (fit_c64 and c64_coding == "onevsone" and c4_coding == "onevsone"):
        n += S * make_coding(c4_coding, 4, seed).shape[1]
    return n
