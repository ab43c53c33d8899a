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


def _read_transitions(monkeypatch):
    """Record the Transitions of every GaitModel whose prior is read (``log_kinds``,
    ``table``: every decoder's and the calibration's way to the prior)."""
    seen = []
    for meth in ("log_kinds", "table"):
        orig = getattr(GaitModel, meth)

        def spy(self, _orig=orig):
            seen.append(self.transitions)
            return _orig(self)
        monkeypatch.setattr(GaitModel, meth, spy)
    return seen


@pytest.mark.parametrize("options", [{}, {"p_stay": 0.6, "p_turn_plus": 0.1}])
def test_calibration_and_every_graph_decoder_read_one_transitions_object(monkeypatch, options):
    """One prior: the hmm-*, cond-*, beam and pf decoders and the unsupervised
    calibration all read their transitions from the model their configuration
    builds (``cfg.model()``), and with no options that is DEFAULT_MODEL's."""
    from hmmgait.decode.scores import ArrayScores

    rng = np.random.default_rng(2)
    T = 12
    scores = ArrayScores(c4_loss=rng.random((T, 64, 4)), c64_loss=rng.random((T, 64)))
    names = [n for n in registry.available()
             if n.startswith(("hmm-", "cond-")) or n in ("beam", "pf")]
    assert len(names) == 8
    seen = _read_transitions(monkeypatch)
    for name in names:
        cfg = registry.config(name, **options)
        want = cfg.model().transitions
        seen.clear()
        cfg.decode(scores, init_state=36)
        assert seen and all(tr == want for tr in seen), name
        if not options:
            assert want == DEFAULT_MODEL.transitions
    bank = _Bank(rng.normal(size=(40, 64)))
    X = np.arange(40.0)[:, None]
    cfg = registry.config("hmm-smooth", **options)
    seen.clear()
    bank_sequence_loglik(bank, X, model=cfg.model() if options else None)(0.7)
    assert seen and all(tr == cfg.model().transitions for tr in seen)
