"""The one transition model on the paper's graph, shared by every decoder.

Three tied parameters (DESIGN.md, "Transition graph"): ``p_stay`` — keep the
pose for one frame; given that the pose advances, ``p_turn_minus`` /
``p_turn_plus`` — the view moves to V⊟1 / V⊞1 (advancing straight gets the
rest).  An optional ``leak`` spreads that much probability uniformly over
the off-graph states (a soft mask).

``p_stay`` follows from the frame rate and the walker's cadence: a gait
cycle of ``n_poses`` poses at ``cadence_hz`` cycles per second, seen at
``fps`` frames per second, advances ``n_poses · cadence_hz / fps`` poses per
frame (:func:`stay_probability`).  The HMM, the conditional model, both
particle filters and the unsupervised calibration all build their prior
here (:class:`Transitions`); :meth:`Transitions.from_counts` is the M-step
of Baum–Welch and of supervised counting.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hmmgait.errors import HmmgaitError
from hmmgait.graph.kernels import dense_successors
from hmmgait.graph.states import (ADVANCE, DEFAULT_STATE_SPACE, STAY, TURN_MINUS, TURN_PLUS,
                                  StateSpace)

__all__ = ["DEFAULT_FPS", "DEFAULT_CADENCE_HZ", "DEFAULT_P_TURN", "stay_probability",
           "Transitions", "kind_counts", "fit_supervised", "check_log_table"]

#: Frame rate assumed when the source does not report one (frames per second).
DEFAULT_FPS = 30.0
#: Adult walking: about one gait cycle (two steps) per second.
DEFAULT_CADENCE_HZ = 1.0
#: P(each turn) given that the pose advances.
DEFAULT_P_TURN = 0.05


def _fraction(value, name, lo=0.0, hi=1.0):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise HmmgaitError(f"{name} must be a number in [{lo}, {hi}], got {value!r}") from None
    if not lo <= v <= hi or not np.isfinite(v):
        raise HmmgaitError(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


def stay_probability(fps: float = DEFAULT_FPS, cadence_hz: float = DEFAULT_CADENCE_HZ,
                     n_poses: int = 8) -> float:
    """P(same pose next frame) = 1 − n_poses · cadence_hz / fps.

    Parameters
    ----------
    fps : frames per second of the video.
    cadence_hz : gait cycles per second.
    n_poses : poses per gait cycle (8 in the paper).
    """
    try:
        fps, cadence_hz = float(fps), float(cadence_hz)
    except (TypeError, ValueError):
        raise HmmgaitError(f"fps and cadence_hz must be numbers, got {fps!r}, "
                           f"{cadence_hz!r}") from None
    if not (np.isfinite(fps) and fps > 0 and np.isfinite(cadence_hz) and cadence_hz > 0):
        raise HmmgaitError(f"fps and cadence_hz must be positive, got {fps}, {cadence_hz}")
    advance = n_poses * cadence_hz / fps
    if advance >= 1.0:
        raise HmmgaitError(f"{fps:g} fps is too slow for a cadence of {cadence_hz:g} Hz: the "
                           f"pose would advance {advance:.2f} poses per frame (the graph "
                           "allows one)")
    return 1.0 - advance


@dataclass(frozen=True)
class Transitions:
    """Tied transition probabilities on the graph.

    Parameters
    ----------
    p_stay : float
        P(same pose and view next frame); default
        :func:`stay_probability` at :data:`DEFAULT_FPS` and
        :data:`DEFAULT_CADENCE_HZ` (use :meth:`from_gait` for other rates).
    p_turn_minus, p_turn_plus : float
        P(view ⊟1), P(view ⊞1) given that the pose advances; advancing
        straight gets ``1 − p_turn_minus − p_turn_plus``.
    leak : float
        Probability of leaving the graph, spread uniformly over the states
        that are not successors (0: a hard mask).
    """

    p_stay: float = stay_probability()
    p_turn_minus: float = DEFAULT_P_TURN
    p_turn_plus: float = DEFAULT_P_TURN
    leak: float = 0.0

    def __post_init__(self):
        for name in ("p_stay", "p_turn_minus", "p_turn_plus"):
            object.__setattr__(self, name, _fraction(getattr(self, name), name))
        object.__setattr__(self, "leak", _fraction(self.leak, "leak", 0.0, 0.999))
        if self.p_turn_minus + self.p_turn_plus > 1 + 1e-12:
            raise HmmgaitError(f"p_turn_minus + p_turn_plus must be ≤ 1, got "
                               f"{self.p_turn_minus} + {self.p_turn_plus}")

    # ----------------------------------------------------------- builders
    @classmethod
    def from_gait(cls, fps: float = DEFAULT_FPS, cadence_hz: float = DEFAULT_CADENCE_HZ,
                  p_turn: float = DEFAULT_P_TURN, leak: float = 0.0,
                  n_poses: int = 8) -> "Transitions":
        """The prior of a walker at ``cadence_hz`` seen at ``fps``."""
        return cls(p_stay=stay_probability(fps, cadence_hz, n_poses), p_turn_minus=p_turn,
                   p_turn_plus=p_turn, leak=leak)

    @classmethod
    def from_kind_probabilities(cls, stay: float, turn: float) -> "Transitions":
        """From absolute per-frame probabilities: P(stay) = ``stay``, P(each
        turn) = ``turn`` (so P(advance straight) = 1 − stay − 2·turn)."""
        if not (0 < stay < 1 and turn >= 0 and stay + 2 * turn < 1):
            raise ValueError(f"need 0 < stay < 1, turn ≥ 0 and stay + 2·turn < 1, "
                             f"got stay={stay}, turn={turn}")
        p = turn / (1.0 - stay)
        return cls(p_stay=stay, p_turn_minus=p, p_turn_plus=p)

    @classmethod
    def from_counts(cls, counts, pseudo_count: float = 0.0, leak: float = 0.0) -> "Transitions":
        """Maximum-likelihood parameters from (4,) counts of stay / advance /
        turn− / turn+ moves (observed or expected: the M-step)."""
        n = np.asarray(counts, float).reshape(4) + pseudo_count
        adv = n[ADVANCE] + n[TURN_MINUS] + n[TURN_PLUS]
        return cls(p_stay=n[STAY] / (n[STAY] + adv), p_turn_minus=n[TURN_MINUS] / adv,
                   p_turn_plus=n[TURN_PLUS] / adv, leak=leak)

    # ------------------------------------------------------------- tables
    def row(self) -> np.ndarray:
        """(4,) probabilities of the successor kinds (stay, advance, turn−, turn+),
        on-graph part (sums to 1 − leak)."""
        r = np.empty(4)
        adv = 1.0 - self.p_stay
        r[STAY] = self.p_stay
        r[ADVANCE] = adv * max(0.0, 1.0 - self.p_turn_minus - self.p_turn_plus)
        r[TURN_MINUS] = adv * self.p_turn_minus
        r[TURN_PLUS] = adv * self.p_turn_plus
        return r * (1.0 - self.leak)

    def log_probs(self, state_space: StateSpace = DEFAULT_STATE_SPACE) -> np.ndarray:
        """(S, 4) log P(successor k | state), the paper's successor order.

        With ``leak > 0`` the rows sum to ``1 − leak`` (the rest is off the
        graph: use :meth:`table`)."""
        with np.errstate(divide="ignore"):
            return np.tile(np.log(self.row()), (state_space.n_states, 1))

    def table(self, state_space: StateSpace = DEFAULT_STATE_SPACE):
        """``(successors, log_trans)`` for the kernels.

        The sparse (S, 4) graph when ``leak == 0``; otherwise the dense
        fallback: an (S, S) table (column k = state k) with the leak spread
        over the S − 4 off-graph states.
        """
        if self.leak == 0.0:
            return state_space.successors, self.log_probs(state_space)
        return dense_successors(state_space.n_states), np.log(self.matrix(state_space))

    def matrix(self, state_space: StateSpace = DEFAULT_STATE_SPACE) -> np.ndarray:
        """(S, S) dense transition matrix (for tests and plots)."""
        S = state_space.n_states
        succ = state_space.successors
        n_on = np.array([len(set(r)) for r in succ])
        A = (np.repeat((self.leak / (S - n_on))[:, None], S, axis=1) if self.leak
             else np.zeros((S, S)))
        A[np.arange(S)[:, None], succ] = 0.0
        np.add.at(A, (np.repeat(np.arange(S), succ.shape[1]), succ.ravel()),
                  np.tile(self.row(), S))
        return A

    def as_dict(self) -> dict:
        return {"p_stay": self.p_stay, "p_turn_minus": self.p_turn_minus,
                "p_turn_plus": self.p_turn_plus, "leak": self.leak}


def kind_counts(pair_sum) -> np.ndarray:
    """(4,) counts of stay / advance / turn− / turn+ from (…, 4) pairwise sums."""
    return np.asarray(pair_sum, float).reshape(-1, 4).sum(0)


def fit_supervised(state_sequences, state_space: StateSpace = DEFAULT_STATE_SPACE,
                   pseudo_count: float = 1.0, fit_leak: bool = False) -> Transitions:
    """Maximum-likelihood tied parameters from labelled state sequences.

    Parameters
    ----------
    state_sequences : iterable of (T_i,) int arrays of 0-based states.
    pseudo_count : float
        Added to each of the four move counts (keeps estimates inside (0, 1)).
    fit_leak : bool
        Estimate ``leak`` as the fraction of off-graph moves; otherwise
        off-graph moves (label noise) are ignored.
    """
    n = np.zeros(4)
    off = total = 0
    for i, seq in enumerate(state_sequences):
        seq = np.asarray(seq)
        if seq.ndim != 1:
            raise HmmgaitError(f"state sequence {i} must be 1-D, got shape {seq.shape}")
        if seq.size < 2:
            continue
        kinds = state_space.successor_kind(seq[:-1], seq[1:])
        n += np.bincount(kinds[kinds >= 0], minlength=4)
        off += int(np.sum(kinds < 0))
        total += kinds.size
    if total == 0:
        raise HmmgaitError("fit_transitions_supervised needs at least one sequence of ≥ 2 frames")
    leak = off / total if fit_leak else 0.0
    return Transitions.from_counts(n, pseudo_count, min(leak, 0.999))


def check_log_table(table, state_space: StateSpace, name: str = "transition_log_probs"
                    ) -> np.ndarray:
    """Validate an on-graph (S, 4) log table (rows sum to 1); a
    :class:`Transitions` is turned into its table first."""
    if isinstance(table, Transitions):
        table = table.log_probs(state_space)
    arr = np.asarray(table, dtype=float)
    S = state_space.n_states
    if arr.shape != (S, 4):
        raise HmmgaitError(f"{name} must have shape ({S}, 4) (log P of each state's 4 "
                           f"successors, paper order), got {arr.shape}")
    if np.any(np.isnan(arr)) or np.any(arr > 1e-9):
        raise HmmgaitError(f"{name} must be log-probabilities (≤ 0, no NaN)")
    sums = np.exp(arr).sum(axis=1)
    bad = np.flatnonzero(np.abs(sums - 1) > 1e-6)
    if bad.size:
        raise HmmgaitError(f"{name} row {int(bad[0])} sums to {sums[bad[0]]:.6g} in "
                           f"probability, expected 1 (the particle filters stay on the "
                           f"graph: no leak)")
    return arr
