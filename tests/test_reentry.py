"""C64 re-entry for the C4-chain decoders: dcs ``reentry`` and beam's ``c64_weight``,
on scripted score sources (a walk seen end-on, the chain started on the mirrored view)."""
import numpy as np
import pytest
from scipy.special import log_softmax

from hmmgait.commands.evaluate import parse_decoder_options
from hmmgait.decode import registry
from hmmgait.decode.dcs import REENTRY_POOL, REENTRY_WINDOW
from hmmgait.decode.registry import decode
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

S = SS.n_states


def replay_dcs(c4, c64, missing, init_state=None, q=1, reinit_every=None):
    """Algorithm 1 written out again (the paper's DCS, independent of decode_dcs)."""
    T = c4.shape[0]
    states, cost, c64_frames = np.zeros(T, np.int64), np.zeros(T, np.int64), []
    prev, left, since = init_state, (q if init_state is None else 0), 0
    for t in range(T):
        if missing[t]:
            states[t] = prev if prev is not None else 0
            since += 1
            continue
        if prev is None or left > 0 or (reinit_every and since >= reinit_every):
            prev = int(np.argmin(c64[t]))
            cost[t] += 2016
            c64_frames.append(t + 1)
            left, since = max(0, left - 1), 1
        else:
            prev = int(SS.successors[prev, np.argmin(c4[t, prev])])
            cost[t] += 6
            since += 1
        states[t] = prev
    first = int(np.flatnonzero(~missing)[0])
    states[:first] = states[first]
    return states, cost, c64_frames


@pytest.mark.parametrize("seed,init,q,every", [(0, None, 1, None), (1, 12, 1, None),
                                               (2, None, 3, None), (3, None, 1, 7)])
def test_reentry_off_is_the_paper_dcs(seed, init, q, every):
    rng = np.random.default_rng(seed)
    T = 50
    c4, c64 = rng.uniform(size=(T, S, 4)), rng.uniform(size=(T, S))
    missing = rng.random(T) < 0.15
    missing[0] = False
    sc = ArrayScores(c4_loss=c4, c64_loss=c64, missing=missing)
    want, cost, frames = replay_dcs(c4, c64, missing, init, q, every)
    for opts in ({}, {"reentry": "off"}):
        d = decode("dcs", sc, init_state=init, q=q, reinit_every=every, **opts)
        np.testing.assert_array_equal(d.states, want)
        np.testing.assert_array_equal(d.binary_evaluations, cost)
        assert d.info["c64_frames"] == frames
        assert "reentry" not in d.info


def end_on(T=120, seed=0, true_view=7, wrong_view=3):
    """A straight walk away from the camera (V7), one pose every 4 frames.

    C4s: from a state on the true path the true successor wins clearly; from
    any other state the four losses are close (the C4 was never trained on
    this view: its margin collapses), the stay column a hair lower — so a
    chain on the mirrored view V3 stays there, cycling or not.  C64: the
    true state wins, noisily (losses, and calibrated log-probabilities from them)."""
    rng = np.random.default_rng(seed)
    poses = (np.arange(T) // 4) % 8 + 1
    truth = SS.index(poses, np.full(T, true_view))
    c4 = 0.5 + 0.02 * rng.uniform(size=(T, S, 4))
    c4[:, :, 1] -= 0.03                   # off the path: "advance" narrowly wins
    prev = SS.index(8, true_view)
    for t in range(T):
        k = int(np.flatnonzero(SS.successors[prev] == truth[t])[0])
        c4[t, prev] = 1.0
        c4[t, prev, k] = 0.0
        prev = truth[t]
    c64 = rng.uniform(0.3, 1.0, size=(T, S))
    c64[np.arange(T), truth] = 0.0
    init = SS.index(8, wrong_view)        # the state before frame 1, on the mirrored view
    # the calibrated C64 (what re-entry pools): the losses at a temperature of 0.1
    c64_lp = log_softmax(-c64 / 0.1, axis=1)
    return ArrayScores(c4_loss=c4, c64_loss=c64, c64_log_proba=c64_lp), truth, init


def view_error(states, truth):
    return float(np.mean(SS.view(states) != SS.view(truth)))


def test_reentry_auto_escapes_a_mirrored_view_start():
    sc, truth, init = end_on()
    off = decode("dcs", sc, init_state=init)
    assert view_error(off.states, truth) == 1.0             # the paper's DCS stays on V3
    auto = decode("dcs", sc, init_state=init, reentry="auto")
    first = auto.info["reentered"][0]
    assert first <= REENTRY_WINDOW + REENTRY_POOL
    assert view_error(auto.states[first:], truth[first:]) == 0.0
    np.testing.assert_array_equal(auto.states[first - 1:], truth[first - 1:])
    assert SS.path_violations(auto.states[first - 1:]).size == 0
    # honest cost: one C4 per frame plus 2016 per C64 asked
    checks = auto.info["reentry_checks"]
    want = np.full(len(truth), 6)
    want[np.asarray(checks) - 1] += 2016
    np.testing.assert_array_equal(auto.binary_evaluations, want)
    # C64 asked on the pool's frames; once on track the margin is wide: no more calls
    assert checks == list(range(first - REENTRY_POOL + 1, first + 1))


def test_reentry_auto_keeps_the_c4_when_c64_agrees_on_the_view():
    sc, truth, init = end_on(wrong_view=7)
    init = SS.index(8, 7)
    d = decode("dcs", sc, init_state=init, reentry="auto")
    np.testing.assert_array_equal(d.states, truth)
    assert d.info["reentered"] == []


def test_reentry_every_n_frames():
    sc, truth, init = end_on(T=40)
    d = decode("dcs", sc, init_state=init, reentry=10)
    assert d.info["reentry_checks"] == [10, 20, 30, 40]
    for f in d.info["reentry_checks"]:
        assert d.states[f - 1] == truth[f - 1]                 # C64's state taken
    assert int(d.binary_evaluations.sum()) == 6 * 40 + 2016 * 4


@pytest.mark.parametrize("bad", ["sometimes", 0, -3, 2.5, True])
def test_bad_reentry_values_name_the_option(bad):
    with pytest.raises(HmmgaitError, match="reentry"):
        registry.config("dcs", reentry=bad)


def test_reentry_from_the_command_line_option_syntax():
    opts = parse_decoder_options(["dcs.reentry=auto", "beam.c64_weight=0.5"])
    assert registry.config("dcs", **opts["dcs"]).reentry == "auto"
    assert registry.config("dcs", **parse_decoder_options(["dcs.reentry=15"])["dcs"]).reentry == 15
    assert registry.config("beam", **opts["beam"]).c64_weight == 0.5
    with pytest.raises(HmmgaitError, match="C64"):
        decode("dcs", ArrayScores(c4_loss=np.zeros((5, S, 4))), init_state=0, reentry="auto")


def test_beam_c64_weight_zero_is_todays_beam_and_positive_escapes():
    sc, truth, init = end_on()
    b1 = decode("beam", sc, init_state=init, width=1)
    dcs = decode("dcs", sc, init_state=init)
    np.testing.assert_array_equal(b1.states, dcs.states)
    assert view_error(b1.states, truth) == 1.0
    b4 = decode("beam", sc, init_state=init, width=4)
    esc = decode("beam", sc, init_state=init, width=4, c64_weight=0.5)
    # the beam walks the graph from V3 to V7 (views change only as poses
    # advance: 4 view steps at least), then stays on the true view
    assert view_error(esc.states, truth) < view_error(b4.states, truth)
    assert view_error(esc.states[60:], truth[60:]) == 0.0
    one = decode("beam", sc, init_state=init, width=1, c64_weight=0.5)
    assert view_error(one.states[60:], truth[60:]) == 0.0
    assert SS.path_violations(np.r_[init, esc.states]).size == 0
    # the C64 term costs the C64 on every frame, besides the hypotheses' C4s
    assert np.all(esc.binary_evaluations >= 2016 + 6)


def test_beam_per_view_keeps_the_best_of_every_view_besides_the_b_best():
    from hmmgait.decode.conditional import _keep
    # candidates best first; their states' views: 3, 3, 7, 3, 5, 7, 5
    views = [3, 3, 7, 3, 5, 7, 5]
    child = np.array([SS.index(1, v) for v in views])
    ranked = np.arange(7)
    np.testing.assert_array_equal(_keep(ranked, child, 2, 0, SS), [0, 1])
    np.testing.assert_array_equal(_keep(ranked, child, 2, 1, SS), [0, 1, 2, 4])
    np.testing.assert_array_equal(_keep(ranked, child, 1, 2, SS), [0, 1, 2, 4, 5, 6])
    np.testing.assert_array_equal(_keep(ranked[::-1], child, 1, 1, SS), [6, 5, 3])
    # through the decoder: per_view=0 is the plain beam; the beam never
    # holds more than B + 8·k hypotheses, and stays on the graph
    sc, truth, init = end_on()
    plain = decode("beam", sc, init_state=init, width=2, c64_weight=0.5)
    zero = decode("beam", sc, init_state=init, width=2, c64_weight=0.5, per_view=0)
    np.testing.assert_array_equal(plain.states, zero.states)
    pv = decode("beam", sc, init_state=init, width=2, c64_weight=0.5, per_view=1)
    assert pv.info["max_hypotheses"] <= 2 + 8
    assert pv.info["max_hypotheses"] > 2
    assert SS.path_violations(np.r_[init, pv.states]).size == 0
    assert view_error(pv.states[60:], truth[60:]) == 0.0
    # with every state kept anyway, per_view changes nothing
    wide = decode("beam", sc, init_state=init, width=64, c64_weight=0.5)
    wide_pv = decode("beam", sc, init_state=init, width=64, c64_weight=0.5, per_view=3)
    np.testing.assert_array_equal(wide.states, wide_pv.states)
    with pytest.raises(HmmgaitError, match="per_view"):
        registry.config("beam", per_view=-1)
