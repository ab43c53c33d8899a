"""What every decoder configuration shares: field checks and the run wrapper.

A decoder is a frozen dataclass of its options (``DCS(q=1)``,
``HMM(mode="viterbi", em_iters=5)``, …) whose ``decode(scores, init_state=
None)`` returns a :class:`~hmmgait.decode.result.Decoding`.  Options are
checked once, when the configuration is built (``__post_init__``), so a bad
value fails before any slow work and names the field; the decoders never
parse options again.  Costs (binary-learner evaluations) are counted on a
:class:`~hmmgait.decode.scores.CostMeter` private to one ``decode`` call and
returned in the ``Decoding``: the score source is never modified.
"""
from __future__ import annotations

import dataclasses
import numbers

import numpy as np

from hmmgait.errors import HmmgaitError
from hmmgait.graph.model import GaitModel
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.graph.transitions import DEFAULT_FPS, Transitions, stay_probability

__all__ = ["DecoderConfig", "lag_frames", "positive_int", "non_negative_int", "fraction", "non_negative",
           "choice", "flag", "optional", "check_scores", "check_init_state",
           "TransitionFields"]


# ------------------------------------------------------------- field checks
def positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        if isinstance(value, float) and value.is_integer() and value >= 1:
            return int(value)
        raise HmmgaitError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def non_negative_int(value, name: str) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise HmmgaitError(f"{name} must be an integer ≥ 0, got {value!r}")
    return int(value)


def lag_frames(lag, fps, default_seconds: float) -> int:
    """Frames of look-ahead of a fixed-lag decoder: ``lag`` (frames) when given,
    else ``default_seconds`` at ``fps`` frames per second (None: 30), rounded,
    at least 1 — so a default look-ahead is a time, not a frame count that
    would look further ahead in a slower video."""
    if lag is not None:
        return int(lag)
    rate = DEFAULT_FPS if fps is None else float(fps)
    return max(1, int(round(float(default_seconds) * rate)))


def non_negative(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise HmmgaitError(f"{name} must be a number ≥ 0, got {value!r}") from None
    if not (np.isfinite(v) and v >= 0):
        raise HmmgaitError(f"{name} must be a number ≥ 0, got {value!r}")
    return v


def fraction(value, name: str, lo: float = 0.0, hi: float = 1.0) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise HmmgaitError(f"{name} must be a number in [{lo}, {hi}], got {value!r}") from None
    if not lo <= v <= hi:
        raise HmmgaitError(f"{name} must be in [{lo}, {hi}], got {value!r}")
    return v


def choice(value, name: str, allowed) -> str:
    if value not in allowed:
        raise HmmgaitError(f"{name} must be one of {', '.join(map(repr, allowed))}, "
                           f"got {value!r}")
    return value


def flag(value, name: str) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if value in (0, 1):
        return bool(value)
    raise HmmgaitError(f"{name} must be true or false, got {value!r}")


def optional(check, value, name: str, *args):
    return None if value is None else check(value, name, *args)


def check_scores(scores, state_space: StateSpace | None = None) -> StateSpace:
    """The scores' state space (and that it matches ``state_space`` if given)."""
    ss = scores.state_space
    if state_space is not None and ss != state_space:
        raise HmmgaitError(f"scores use {ss}, the decoder was given {state_space}")
    if scores.n_frames < 1:
        raise HmmgaitError("scores have no frames")
    return ss


def check_init_state(init_state, state_space: StateSpace):
    if init_state is None:
        return None
    try:
        return state_space.check_state(init_state, "init_state")
    except ValueError as exc:
        raise HmmgaitError(str(exc)) from None


#: the scores a particle filter's ``evidence`` choice reads ("auto": the C64
#: when present, else the C4s' vote)
EVIDENCE_NEEDS = {"auto": frozenset({"c64", "c4"}), "c64": frozenset({"c64"}),
                  "c4": frozenset({"c4"})}


def evidence_needs(cfg) -> frozenset:
    """``needs`` of a configuration with an ``evidence`` field
    (``needs = property(evidence_needs)``)."""
    return EVIDENCE_NEEDS[cfg.evidence]


# ------------------------------------------------------------------- base
@dataclasses.dataclass(frozen=True)
class DecoderConfig:
    """Base of every decoder configuration (frozen: build a new one with
    :func:`dataclasses.replace`)."""

    #: the scores a decoder may ask for: ``"c64"`` and/or ``"c4"`` (each class
    #: declares its own, as a property where its fields decide, e.g. Cadence's
    #: ``c4_weight``; a scoring pass keeps the C4s only for a configuration that
    #: needs them)
    needs = frozenset({"c64", "c4"})

    @property
    def name(self) -> str:            # pragma: no cover - every subclass sets it
        raise NotImplementedError

    def decode(self, scores, *, init_state=None):   # pragma: no cover
        raise NotImplementedError

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    def _set(self, name, value):
        object.__setattr__(self, name, value)


@dataclasses.dataclass(frozen=True)
class TransitionFields(DecoderConfig):
    """The graph prior's fields, shared by the HMM, conditional, beam and ``pf``.

    ``transitions`` (a :class:`~hmmgait.graph.transitions.Transitions`) or the
    separate ``p_stay`` / ``p_turn_minus`` / ``p_turn_plus`` / ``leak``; a
    ``p_stay`` left unset follows from ``fps`` (None: the source's frame rate,
    else :data:`~hmmgait.graph.transitions.DEFAULT_FPS`) and ``cadence_hz``.
    """

    transitions: Transitions | None = None
    p_stay: float | None = None
    p_turn_minus: float | None = None
    p_turn_plus: float | None = None
    leak: float | None = None
    fps: float | None = None
    cadence_hz: float = 1.0

    def __post_init__(self):
        if self.transitions is not None and not isinstance(self.transitions, Transitions):
            raise HmmgaitError(f"transitions must be a Transitions, got "
                               f"{type(self.transitions).__name__}")
        if self.fps is not None:
            self._set("fps", non_negative(self.fps, "fps") or None)
        self._set("cadence_hz", non_negative(self.cadence_hz, "cadence_hz"))
        self.prior()                      # every value checked now, not at decode time

    def prior(self, fps: float | None = None) -> Transitions:
        """The graph prior; ``fps`` is the source's frame rate (used when the
        configuration sets neither ``p_stay`` nor ``fps``)."""
        fields = {k: getattr(self, k) for k in ("p_stay", "p_turn_minus", "p_turn_plus", "leak")
                  if getattr(self, k) is not None}
        if self.transitions is not None:
            return dataclasses.replace(self.transitions, **fields) if fields else self.transitions
        if "p_stay" not in fields:
            rate = self.fps or fps or DEFAULT_FPS
            if rate != DEFAULT_FPS or self.cadence_hz != 1.0:
                fields["p_stay"] = stay_probability(rate, self.cadence_hz)
        return Transitions(**fields)

    def model(self, fps: float | None = None,
              state_space: StateSpace = DEFAULT_STATE_SPACE) -> GaitModel:
        """The :class:`~hmmgait.graph.model.GaitModel` this configuration decodes
        with: the state space and :meth:`prior`."""
        return GaitModel(state_space, self.prior(fps))
