"""Property-based tests of every registered decoder on the paper's 64-state graph.

Random score tensors (ArrayScores) — ordinary, tied, all-equal, very peaked,
with −inf entries and missing frames, with or without a C64 — go through
``registry.decode``.  For every decoder and every input:

* it returns one valid state per frame and the input's missing mask, or
  refuses with hmmgait's own error (never a NaN answer or a numpy error);
* the decoders that promise a path on the graph (dcs, beam, hmm-viterbi,
  cond-viterbi, pf) give one; holding a state on a missing frame is a
  "stay" move;
* marginals are finite and sum to one, ``confidence`` is the marginal of
  the chosen state;
* same seed, same output;
* Viterbi is optimal: its log-probability is ≥ the score, under the same
  model, of any on-graph path the other decoders found; beam of width 1 is
  DCS frame for frame and beam of width 64 reaches cond-viterbi's score;
* the JAX backend agrees with numpy;
* NaN scores on a frame not marked missing, and wrong shapes, are refused
  with an error naming the argument.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.special import log_softmax

from hmmgait.decode import registry
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SPACE

S = SPACE.n_states
SUCC = SPACE.successors
SETTINGS = settings(max_examples=12, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])
ON_GRAPH = ("dcs", "beam", "hmm-viterbi", "cond-viterbi", "pf")
# small particle counts: the properties do not depend on accuracy
FAST = {"pf": {"n_particles": 64}, "pf-heading": {"n_particles": 64},
        "pf-heading-lag": {"n_particles": 64}}


@st.composite
def score_arrays(draw, max_frames=10, frames=None, allow_inf=True, c64=None):
    """(kwargs for ArrayScores, init_state or None); ``c64``: True/False forces a
    C64 (or none), None draws it."""
    T = draw(st.integers(1, max_frames)) if frames is None else frames
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    style = draw(st.sampled_from(["normal", "ties", "equal", "peaked"]))
    p_inf = draw(st.sampled_from([0.0, 0.1, 0.4])) if allow_inf else 0.0

    def losses(shape):
        x = rng.normal(size=shape)
        if style == "ties":
            x = np.round(x)
        elif style == "equal":
            x = np.zeros(shape)
        elif style == "peaked":
            x = 50.0 * x
        # +inf loss: a class ruled out (probability 0); one finite class per row
        x[rng.random(shape) < p_inf] = np.inf
        x[..., 0] = np.where(np.isfinite(x).any(-1), x[..., 0], 0.0)
        return x

    def log_probs(loss):
        # calibrated as the bank does: a temperature on the losses, so the
        # arg-max probability is the arg-min loss (what DCS uses)
        return log_softmax(-loss / draw(st.sampled_from([0.1, 1.0, 3.0])), axis=-1)

    kw = {"c4_loss": losses((T, S, 4))}
    if draw(st.booleans()):
        kw["c4_log_proba"] = log_probs(kw["c4_loss"])
    has_c64 = draw(st.booleans()) if c64 is None else bool(c64)
    if has_c64:
        kw["c64_loss"] = losses((T, S))
        if draw(st.booleans()):
            kw["c64_log_proba"] = log_probs(kw["c64_loss"])
    kw["missing"] = rng.random(T) < draw(st.sampled_from([0.0, 0.3, 0.7]))
    init = None if has_c64 and draw(st.booleans()) else int(rng.integers(S))
    return kw, init


def run(name, kw, init, seed=0, **opts):
    opts = {**FAST.get(name, {}), **opts}
    return registry.decode(name, ArrayScores(**kw), init_state=init, seed=seed, **opts)


def is_on_graph(states, init=None):
    seq = ([init] if init is not None else []) + list(states)
    return all(b in SUCC[a] for a, b in zip(seq[:-1], seq[1:]))


@pytest.mark.parametrize("name", registry.available())
@SETTINGS
@given(args=score_arrays())
def test_every_decoder_returns_a_valid_decoding_or_refuses_clearly(name, args):
    kw, init = args
    T = kw["c4_loss"].shape[0]
    try:
        dec = run(name, kw, init)
    except HmmgaitError as exc:
        # only the documented refusals: no C64 for a C64 decoder, or an impossible sequence
        assert "C64" in str(exc) or "probability" in str(exc), str(exc)
        return
    assert dec.states.shape == (T,) and dec.states.dtype == np.int64
    assert dec.states.min() >= 0 and dec.states.max() < S
    np.testing.assert_array_equal(dec.missing, kw["missing"])
    if name in ON_GRAPH:
        assert is_on_graph(dec.states), dec.states
    if dec.marginals is not None:
        m = np.asarray(dec.marginals)
        assert m.shape == (T, S) and np.all(np.isfinite(m)) and m.min() >= 0
        np.testing.assert_allclose(m.sum(1), 1.0, atol=1e-6)
    if dec.confidence is not None:
        c = np.asarray(dec.confidence)
        assert np.all((c >= 0) & (c <= 1 + 1e-9))
        if dec.marginals is not None:
            np.testing.assert_allclose(c, np.asarray(dec.marginals)[np.arange(T), dec.states])
    if dec.log_prob is not None:
        assert not np.isnan(dec.log_prob)
    if dec.heading_deg is not None:
        assert np.all(np.isfinite(dec.heading_deg))
    again = run(name, kw, init)                       # same seed, same output
    np.testing.assert_array_equal(again.states, dec.states)


def _hmm_path_score(kw, init, path):
    """log P(path, scores) under hmm-viterbi's model (its own inputs, scored by hand)."""
    from hmmgait.decode.hmm import HMM, hmm_inputs
    cfg = HMM()
    succ, lt, emit, observed, log_init, _ = hmm_inputs(ArrayScores(**kw), cfg.model(state_space=SPACE),
                                                       init, cfg.em_iters, "t")
    li = np.full(S, -np.log(S)) if log_init is None else log_init
    e = np.where(observed[:, None], emit, 0.0)
    v = li[path[0]] + e[0, path[0]]
    for t in range(1, len(path)):
        k = np.flatnonzero(succ[path[t - 1]] == path[t])
        v += (lt[path[t - 1], k[0]] if k.size else -np.inf) + e[t, path[t]]
    return v


@SETTINGS
@given(score_arrays(allow_inf=False, c64=True))     # the HMM runs on the C64
def test_hmm_viterbi_beats_every_other_on_graph_path(args):
    kw, init = args
    assert "c64_loss" in kw
    vit = run("hmm-viterbi", kw, init)
    assert vit.log_prob == pytest.approx(_hmm_path_score(kw, init, vit.states), abs=1e-6)
    for other in ("dcs", "beam", "pf", "hmm-smooth", "cond-viterbi"):
        dec = run(other, kw, init)
        score = _hmm_path_score(kw, init, dec.states)
        assert score <= vit.log_prob + 1e-6, (other, score, vit.log_prob)


@SETTINGS
@given(score_arrays(), st.integers(0, S - 1))
def test_beam_of_width_one_is_dcs(args, init):
    kw, _ = args
    dcs = run("dcs", kw, init)
    beam = run("beam", kw, init, width=1)
    np.testing.assert_array_equal(beam.states, dcs.states)


@SETTINGS
@given(score_arrays(allow_inf=False), st.integers(0, S - 1))
def test_wide_beam_reaches_cond_viterbi(args, init):
    kw, _ = args
    kw["missing"] = np.zeros_like(kw["missing"])      # beam holds on missing frames, viterbi not
    vit = run("cond-viterbi", kw, init, c64_weight=0)      # the model beam searches
    beam = run("beam", kw, init, width=S)
    assert beam.log_prob == pytest.approx(vit.log_prob, abs=1e-6)
    assert is_on_graph(beam.states, init) and is_on_graph(vit.states, init)


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(score_arrays(frames=8, allow_inf=False, c64=True),
       # together these run every JAX kernel (viterbi, marginals, filter, lag) on both
       # models; one frame count so each compiles once
       st.sampled_from(["hmm-viterbi", "hmm-filter", "hmm-lag", "cond-smooth"]))
def test_jax_backend_agrees_with_numpy(args, name):
    pytest.importorskip("jax")
    kw, init = args
    a = run(name, kw, init)
    b = run(name, kw, init, backend="jax")
    np.testing.assert_allclose(np.asarray(b.marginals), np.asarray(a.marginals), atol=2e-4)
    if a.log_prob is not None:
        assert b.log_prob == pytest.approx(a.log_prob, rel=1e-4, abs=1e-3)


@SETTINGS
@given(score_arrays(), st.data())
def test_nan_scores_on_an_observed_frame_are_refused_naming_the_argument(args, data):
    kw, init = args
    T = kw["c4_loss"].shape[0]
    observed = np.flatnonzero(~kw["missing"])
    if observed.size == 0:
        return
    name = data.draw(st.sampled_from(sorted(k for k in kw if k != "missing")))
    t = int(data.draw(st.sampled_from(observed.tolist())))
    bad = dict(kw)
    bad[name] = kw[name].copy()
    bad[name][t, data.draw(st.integers(0, S - 1))] = np.nan
    with pytest.raises(HmmgaitError, match=name):
        ArrayScores(**bad)
    # NaN on a frame marked missing is fine (documented: those rows are ignored)
    if kw["missing"].any():
        ok = dict(kw)
        ok[name] = kw[name].copy()
        ok[name][np.flatnonzero(kw["missing"])[0]] = np.nan
        dec = run("dcs", ok, init if init is not None else 0)
        assert dec.states.shape == (T,)


@pytest.mark.parametrize("name, shape", [("c4_loss", (5, S, 3)), ("c4_loss", (5, S)),
                                         ("c64_loss", (5, S - 1)), ("c4_log_proba", (5, 4, S))])
def test_wrong_shapes_are_refused_naming_the_argument(name, shape):
    kw = {"c4_loss": np.zeros((5, S, 4)), name: np.zeros(shape)}
    with pytest.raises(HmmgaitError, match=name):
        ArrayScores(**kw)


def test_missing_mask_of_the_wrong_length_is_refused():
    with pytest.raises(HmmgaitError, match="missing"):
        ArrayScores(c4_loss=np.zeros((5, S, 4)), missing=np.zeros(4, bool))


@pytest.mark.parametrize("name", registry.available())
def test_out_of_range_init_state_is_refused(name):
    with pytest.raises(HmmgaitError, match="init_state"):
        run(name, {"c4_loss": np.zeros((3, S, 4)), "c64_loss": np.zeros((3, S))}, S + 3)
