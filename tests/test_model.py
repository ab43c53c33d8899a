"""The gait model is one object: every decoder and the calibration read the same
prior (graph/model.py), and the model's pieces are the hand-computable ones."""
import numpy as np
import pytest

from hmmgait.classify.calibration import bank_sequence_loglik
from hmmgait.decode import registry
from hmmgait.decode.base import TransitionFields
from hmmgait.graph.model import DEFAULT_MODEL, GaitModel, after_state
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.graph.transitions import Transitions


def test_default_model_is_the_decoders_prior_733_and_005():
    tr = DEFAULT_MODEL.transitions
    assert tr.p_stay == pytest.approx(1 - 8 / 30) and tr.p_turn_minus == tr.p_turn_plus == 0.05
    for name in registry.available():
        cfg = registry.config(name)
        if isinstance(cfg, TransitionFields):
            assert cfg.model() == DEFAULT_MODEL, name      # one prior for every decoder


def test_after_state_puts_the_prior_row_on_the_successors():
    m = GaitModel(transitions=Transitions(p_stay=0.6, p_turn_minus=0.1, p_turn_plus=0.2))
    got = np.exp(m.after_state(9))
    want = np.zeros(64)
    want[SS.successors[9]] = [0.6, 0.4 * 0.7, 0.4 * 0.1, 0.4 * 0.2]     # by hand
    np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(after_state(9, np.log(want[SS.successors[9]]), SS.successors),
                               np.log(want, where=want > 0, out=np.full(64, -np.inf)))


def test_log_likelihood_is_brute_force_on_a_tiny_video():
    rng = np.random.default_rng(0)
    m = DEFAULT_MODEL
    E = rng.normal(size=(3, 64))
    A = m.transitions.matrix(SS)
    total = 0.0                                   # Σ over all 64³ paths, uniform start
    for a in range(64):
        for b in SS.successors[a]:
            for c in SS.successors[b]:
                total += A[a, b] * A[b, c] * np.exp(E[0, a] + E[1, b] + E[2, c]) / 64
    assert m.log_likelihood(E) == pytest.approx(np.log(total), rel=1e-10)


class _Bank:
    """The two things bank_sequence_loglik reads from a bank."""

    def __init__(self, L):
        self.state_space, self._L = SS, L
        self.class_log_prior_ = np.full(64, -np.log(64))

    def c64_loss(self, X):
        return self._L[np.asarray(X[:, 0], int)]


def test_calibration_uses_the_decoders_prior():
    rng = np.random.default_rng(1)
    bank = _Bank(rng.normal(size=(40, 64)))
    X = np.arange(40.0)[:, None]
    default = bank_sequence_loglik(bank, X)(0.7)
    same = bank_sequence_loglik(bank, X, model=registry.config("hmm-smooth").model())(0.7)
    other = bank_sequence_loglik(bank, X, model=GaitModel(transitions=Transitions(p_stay=0.5)))(0.7)
    assert default == same and default != pytest.approx(other)
