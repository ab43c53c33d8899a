"""One result type for every decoder."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace


@dataclass(frozen=True)
class Decoding:
    """What a decoder returns.

    Attributes
    ----------
    decoder : str
        Registry name (``"dcs"``, ``"hmm-viterbi"``, …).
    states : (T,) int64
        Decoded 0-based state per frame (missing frames included: the
        decoder's estimate for them).
    missing : (T,) bool
        Frames that had no observation.
    confidence : (T,) float or None
        Posterior probability of the chosen state (soft decoders); None for
        hard decoders (DCS, C64).
    marginals : (T, S) float or None
        Per-frame state posteriors where the decoder defines them (smoothed
        or filtered).
    log_prob : float or None
        Log-probability of the decoded path (Viterbi / beam) or the
        log-likelihood of the observations (smoothers), as ``info`` says.
    binary_evaluations : (T,) int64
        Binary SVM learners evaluated per frame (the paper's cost measure).
    kernel_seconds : float
        Wall time of the inference itself (not feature extraction).
    heading_deg : (T,) float or None
        Continuous heading per frame (``pf-heading``); None for decoders whose
        heading is the view's bin centre.
    info : dict
        Decoder-specific extras (JSON-serialisable).
    cadence_steps_per_s : (T,) float or None
        Posterior mean cadence per frame in steps per second (two steps per
        gait cycle; ``cadence-*``); None for decoders without a cadence.
    cadence_interval_steps_per_s : (T, 2) float or None
        Its 5 % and 95 % posterior quantiles.
    """

    decoder: str
    states: np.ndarray
    missing: np.ndarray
    confidence: np.ndarray | None = None
    marginals: np.ndarray | None = None
    log_prob: float | None = None
    binary_evaluations: np.ndarray | None = None
    kernel_seconds: float = 0.0
    heading_deg: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    state_space: StateSpace = DEFAULT_STATE_SPACE
    cadence_steps_per_s: np.ndarray | None = None
    cadence_interval_steps_per_s: np.ndarray | None = None

    def __post_init__(self):
        states = np.asarray(self.states, dtype=np.int64)
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "missing", np.asarray(self.missing, dtype=bool))
        if self.missing.shape != states.shape:
            raise ValueError(f"missing must have shape {states.shape}, got {self.missing.shape}")
        if self.binary_evaluations is None:
            object.__setattr__(self, "binary_evaluations", np.zeros(states.shape, np.int64))
        self.state_space.check_state(states, "states")
        for name, tail in (("cadence_steps_per_s", ()), ("cadence_interval_steps_per_s", (2,))):
            v = getattr(self, name)
            if v is not None:
                v = np.asarray(v, dtype=float)
                if v.shape != states.shape + tail:
                    raise ValueError(f"{name} must have shape {states.shape + tail}, got "
                                     f"{v.shape}")
                object.__setattr__(self, name, v)

    @property
    def n_frames(self) -> int:
        return int(self.states.shape[0])

    @property
    def poses(self) -> np.ndarray:
        return self.state_space.pose(self.states)

    @property
    def views(self) -> np.ndarray:
        return self.state_space.view(self.states)

    @property
    def labels(self) -> np.ndarray:
        return self.state_space.label(self.states)

    @property
    def pose_changes(self) -> int:
        return int(np.count_nonzero(np.diff(self.poses)))
