"""Score sources: what decoders see instead of features.

A decoder never touches features: it asks a *score source* for classifier
outputs of frame t.  Two implementations share one interface:

* :class:`BankScores` — a :class:`~hmmgait.classify.bank.ClassifierBank` and
  the per-frame features, evaluated lazily and counted (DCS asks for one C4
  per frame; exact decoders ask for all 64 C4s at once);
* :class:`ArrayScores` — precomputed arrays (scripted tests, cached scores).

All probabilities are natural-log.  Rows of missing frames (no
observation) are NaN in the ``*_all`` arrays: a decoder must consult
``missing`` and treat those frames as carrying no evidence.  Asking for
one missing frame's scores raises ``ValueError``.

A source never counts anything on itself (one source can serve many
decoders, in threads too): it states what one evaluation costs
(``c64_cost``, ``c4_cost(state)``: binary learners, the paper's cost
measure — 6 for a one-versus-one C4, 2016 for a 64-class one-versus-one
C64), and each decoder wraps it in a :class:`CostMeter` of its own, whose
per-frame counts it returns in its ``Decoding``.
"""
from __future__ import annotations

import numpy as np
from scipy.special import log_softmax

from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace


class _Source:
    """Shared bookkeeping: frame checks."""

    def _init_common(self, n_frames: int, missing, state_space: StateSpace):
        self.state_space = state_space
        self.n_frames = int(n_frames)
        if missing is None:
            missing = np.zeros(self.n_frames, dtype=bool)
        missing = np.asarray(missing, dtype=bool)
        if missing.shape != (self.n_frames,):
            raise HmmgaitError(f"missing must have shape ({self.n_frames},), got {missing.shape}")
        self.missing = missing

    @property
    def n_states(self) -> int:
        return self.state_space.n_states

    def _check_frame(self, t: int) -> int:
        if not 0 <= int(t) < self.n_frames:
            raise HmmgaitError(f"frame index must be in 0…{self.n_frames - 1}, got {t}")
        if self.missing[int(t)]:
            raise HmmgaitError(f"frame {int(t) + 1} is missing (no observation): it has no scores")
        return int(t)

    def _nan_missing(self, arr: np.ndarray) -> np.ndarray:
        arr = np.array(arr, dtype=float)
        arr[self.missing] = np.nan
        return arr


class BankScores(_Source):
    """Lazy scores of a classifier bank on per-frame features (arrays over all
    frames are computed once and cached).

    Parameters
    ----------
    bank : ClassifierBank
    features : (T, D) array; rows of missing frames are ignored (may be 0).
    missing : (T,) bool or None
    """

    def __init__(self, bank, features, missing=None):
        X = np.asarray(features, dtype=float)
        if X.ndim != 2:
            raise HmmgaitError(f"features must be (n_frames, n_features), got shape {X.shape}")
        self._init_common(X.shape[0], missing, bank.state_space)
        if X.shape[1] != bank.n_features:
            raise HmmgaitError(f"features have {X.shape[1]} values per frame, the bank expects "
                             f"{bank.n_features}")
        self.bank = bank
        self.features = X
        self._cache: dict[str, np.ndarray] = {}

    @property
    def has_c64(self) -> bool:
        return self.bank.has_c64

    def _present(self):
        return np.flatnonzero(~self.missing)

    @property
    def c64_cost(self) -> int:
        """Binary learners in one C64 evaluation."""
        return self.bank.c64_n_learners

    def c4_cost(self, state: int) -> int:
        """Binary learners in one evaluation of C4(state)."""
        return self.bank.c4_n_learners(state)

    def _all(self, key, fn, shape_tail):
        if key not in self._cache:
            out = np.full((self.n_frames,) + shape_tail, np.nan)
            idx = self._present()
            if idx.size:
                out[idx] = fn(self.features[idx])
            self._cache[key] = out
        return self._cache[key]

    # -- one frame ----------------------------------------------------------
    def c64_loss_one(self, t: int) -> np.ndarray:
        t = self._check_frame(t)
        return self.bank.c64_loss(self.features[t])[0]

    def c4_loss_one(self, t: int, state: int) -> np.ndarray:
        t = self._check_frame(t)
        return self.bank.c4_loss(self.features[t], state)[0]

    def conditional_log_probs_one(self, t: int, state: int) -> np.ndarray:
        t = self._check_frame(t)
        return self.bank.conditional_log_probs_one(self.features[t], state)

    def c64_log_proba_one(self, t: int) -> np.ndarray:
        """(S,) calibrated log P(s | x_t) for one frame."""
        t = self._check_frame(t)
        return self.bank.c64_log_proba(self.features[t:t + 1])[0]

    # -- all frames (computed once) -----------------------------------------
    def emission_log_probs(self) -> np.ndarray:
        # from the cached C64 posteriors: asking for both costs one C64 pass
        return self.c64_log_proba() - self.bank.class_log_prior_

    def c64_log_proba(self) -> np.ndarray:
        return self._all("c64", self.bank.c64_log_proba, (self.n_states,))

    def conditional_log_probs(self) -> np.ndarray:
        return self._all("cond", self.bank.conditional_log_probs, (self.n_states, 4))


class ArrayScores(_Source):
    """Scores from precomputed arrays.

    Parameters
    ----------
    c4_loss : (T, S, 4) C4 losses, successor order (smaller is better).
    c4_log_proba : (T, S, 4) or None — default ``log_softmax(−c4_loss)``.
    c64_loss : (T, S) or None — None: no C64 (as the authors' release).
    c64_log_proba : (T, S) or None — default ``log_softmax(−c64_loss)``.
    class_log_prior : (S,) or None — uniform by default.
    missing : (T,) bool or None
    c4_learners, c64_learners : int — binary learners per evaluation.
    """

    def __init__(self, c4_loss=None, c4_log_proba=None, c64_loss=None, c64_log_proba=None,
                 class_log_prior=None, missing=None, state_space: StateSpace = DEFAULT_STATE_SPACE,
                 c4_learners: int = 6, c64_learners: int | None = None):
        S = state_space.n_states
        if c4_loss is None and c4_log_proba is None and c64_loss is None and c64_log_proba is None:
            raise HmmgaitError("ArrayScores needs at least one of c4_loss, c4_log_proba, "
                             "c64_loss, c64_log_proba")
        def arr(x, name, tail):
            if x is None:
                return None
            x = np.asarray(x, dtype=float)
            if x.ndim != 1 + len(tail) or x.shape[1:] != tail:
                raise HmmgaitError(f"{name} must have shape (n_frames, {', '.join(map(str, tail))}),"
                                 f" got {x.shape}")
            return x
        self._c4_loss = arr(c4_loss, "c4_loss", (S, 4))
        c4_lp = arr(c4_log_proba, "c4_log_proba", (S, 4))
        if c4_lp is None and self._c4_loss is not None:
            c4_lp = log_softmax(-self._c4_loss, axis=2)
        if self._c4_loss is None and c4_lp is not None:
            self._c4_loss = -c4_lp      # a monotone stand-in: same arg-min as the probabilities
        self._c4_lp = c4_lp
        self._c64_loss = arr(c64_loss, "c64_loss", (S,))
        c64_lp = arr(c64_log_proba, "c64_log_proba", (S,))
        if c64_lp is None and self._c64_loss is not None:
            c64_lp = log_softmax(-self._c64_loss, axis=1)
        if self._c64_loss is None and c64_lp is not None:
            self._c64_loss = -c64_lp
        self._c64_lp = c64_lp
        lengths = {a.shape[0] for a in (self._c4_loss, self._c64_loss) if a is not None}
        if len(lengths) != 1:
            raise HmmgaitError(f"score arrays have different frame counts: {sorted(lengths)}")
        self._init_common(lengths.pop(), missing, state_space)
        for name, a in (("c4_loss", c4_loss), ("c4_log_proba", c4_log_proba),
                        ("c64_loss", c64_loss), ("c64_log_proba", c64_log_proba)):
            # NaN on an observed frame would reach the decoders as garbage (argmin of NaN)
            bad = None if a is None else np.isnan(np.asarray(a, float)[~self.missing])
            if bad is not None and bad.any():
                t = int(np.flatnonzero(~self.missing)[np.flatnonzero(bad.reshape(len(bad), -1)
                                                                     .any(1))[0]])
                raise HmmgaitError(f"{name}: the scores of frame {t + 1} are NaN but the "
                                   "frame is not marked missing (mark it missing or give "
                                   "finite scores)")
        self.class_log_prior = (np.full(S, -np.log(S)) if class_log_prior is None
                                else np.asarray(class_log_prior, float))
        self.c4_learners = int(c4_learners)
        n = state_space.n_states
        self.c64_learners = int(n * (n - 1) // 2 if c64_learners is None else c64_learners)

    @property
    def has_c64(self) -> bool:
        return self._c64_lp is not None

    @property
    def c64_cost(self) -> int:
        """Binary learners in one C64 evaluation."""
        return self.c64_learners

    def c4_cost(self, state: int) -> int:
        """Binary learners in one C4 evaluation."""
        return self.c4_learners

    def _need(self, arr, what):
        if arr is None:
            raise HmmgaitError(f"these scores have no {what}")
        return arr

    def c64_loss_one(self, t):
        t = self._check_frame(t)
        return self._need(self._c64_loss, "C64")[t].copy()

    def c4_loss_one(self, t, state):
        t = self._check_frame(t)
        state = self.state_space.check_state(state)
        return self._need(self._c4_loss, "C4 scores")[t, state].copy()

    def conditional_log_probs_one(self, t, state):
        t = self._check_frame(t)
        state = self.state_space.check_state(state)
        return self._need(self._c4_lp, "C4 scores")[t, state].copy()

    def c64_log_proba_one(self, t):
        """(S,) calibrated log P(s | x_t) for one frame (counted as one C64)."""
        t = self._check_frame(t)
        return self._need(self._c64_lp, "C64")[t].copy()

    def c64_log_proba(self):
        return self._nan_missing(self._need(self._c64_lp, "C64"))

    def emission_log_probs(self):
        return self.c64_log_proba() - self.class_log_prior

    def conditional_log_probs(self):
        return self._nan_missing(self._need(self._c4_lp, "C4 scores"))



class CostMeter:
    """A decoder's private view of a score source that counts binary-learner
    evaluations per frame.

    Every per-frame call is charged at the source's ``c64_cost`` /
    ``c4_cost(state)``; an all-frames array is charged once per decode, on
    the observed frames (it is computed once).  The source itself is never
    modified, so one source can serve any number of decoders.

    Attributes
    ----------
    binary_evaluations : (T,) int64 — learners evaluated per frame so far.
    """

    def __init__(self, source):
        self.source = source
        self.binary_evaluations = np.zeros(source.n_frames, dtype=np.int64)
        self._charged: set[str] = set()

    def __getattr__(self, name):
        # n_frames, missing, state_space, has_c64, n_states, … come from the source
        return getattr(self.source, name)

    def _charge_all(self, key: str, per_frame: int) -> None:
        if key not in self._charged:
            self.binary_evaluations[~np.asarray(self.source.missing, bool)] += per_frame
            self._charged.add(key)

    def c64_loss_one(self, t):
        out = self.source.c64_loss_one(t)
        self.binary_evaluations[int(t)] += self.source.c64_cost
        return out

    def c64_log_proba_one(self, t):
        out = self.source.c64_log_proba_one(t)
        self.binary_evaluations[int(t)] += self.source.c64_cost
        return out

    def c4_loss_one(self, t, state):
        out = self.source.c4_loss_one(t, state)
        self.binary_evaluations[int(t)] += self.source.c4_cost(int(state))
        return out

    def conditional_log_probs_one(self, t, state):
        out = self.source.conditional_log_probs_one(t, state)
        self.binary_evaluations[int(t)] += self.source.c4_cost(int(state))
        return out

    def c64_log_proba(self):
        out = self.source.c64_log_proba()
        self._charge_all("c64", self.source.c64_cost)
        return out

    def emission_log_probs(self):
        out = self.source.emission_log_probs()
        self._charge_all("c64", self.source.c64_cost)
        return out

    def conditional_log_probs(self):
        out = self.source.conditional_log_probs()
        S = self.source.state_space.n_states
        self._charge_all("cond", sum(self.source.c4_cost(s) for s in range(S)))
        return out
