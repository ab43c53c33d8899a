"""Logic of experiments/{online_offline, recovery, perspective, features, dropout}.py.

No rendering except the one slow smoke run: score sources are built by hand
(hmmgait.bench.kernels' random walk on the graph).
"""
from __future__ import annotations

import json
import re
from pathlib import Path
import sys

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments import online_offline, perspective, recovery  # noqa: E402
from hmmgait.decode import registry  # noqa: E402
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS  # noqa: E402


# ------------------------------------------------------------ online_offline
@pytest.fixture(scope="module")
def source():
    return online_offline.random_source(T=100, seed=3)


@pytest.mark.parametrize("lag", [0, 2, 5, 12])
def test_lag_latency_is_lag_frames(source, lag):
    """Perturbing frame u changes hmm-lag's output back to frame u − L, never earlier."""
    measured = online_offline.measured_latency("hmm-lag", {"lag": lag}, source, probes=(40, 80))
    assert measured == lag
    assert online_offline.latency_frames("hmm-lag", {"lag": lag}, 100) == lag


def test_lag_zero_is_the_filter(source):
    filt = registry.decode("hmm-filter", source(None))
    lag0 = registry.decode("hmm-lag", source(None), lag=0)
    np.testing.assert_array_equal(lag0.states, filt.states)
    np.testing.assert_allclose(lag0.marginals, filt.marginals, rtol=0, atol=1e-12)


def test_filters_have_no_lookahead_and_smoother_has(source):
    """The measurement can fail: the online decoders measure 0, the smoother
    reaches back (much) further than any lag, to before the probe's window."""
    for name in ("hmm-filter", "dcs", "pf"):
        assert online_offline.measured_latency(name, {}, source, probes=(50,)) == 0
    smooth = online_offline.measured_latency("hmm-smooth", {}, source, probes=(50,))
    assert smooth > 12
    assert online_offline.latency_frames("hmm-smooth", {}, 100) == 99


def test_configurations_cover_the_question():
    labels = [c[0] for c in online_offline.configurations()]
    assert [c[2]["lag"] for c in online_offline.configurations() if c[1] == "hmm-lag"] \
        == [0, 2, 5, 10, 20, 40]
    for name in ("hmm-filter", "pf", "pf-heading", "hmm-smooth", "hmm-viterbi", "cond-smooth"):
        assert name in labels
    with pytest.raises(ValueError):
        online_offline.latency_frames("no-such-decoder", {}, 10)


def test_aggregate_mean_and_sd_over_seeds():
    rows = [{"config": "a", "decoder": "hmm-filter", "options": {}, "mode": "online",
             "latency_frames": 0, "latency_s": 0.0, "fps": 30.0, "frames": 10, "seed": s,
             "e_pose_te": v, "e_pose_no_te": 0.0, "e_view_te": 2 * v, "e_view_no_te": 0.0,
             "kernel_ms_per_frame": 1.0} for s, v in ((0, 10.0), (1, 20.0), (2, 30.0))]
    (a,) = online_offline.aggregate(rows)
    assert a["e_pose_te"] == {"mean": 20.0, "sd": 10.0, "n": 3}
    assert a["e_view_te"]["mean"] == 40.0 and a["seeds"] == [0, 1, 2]


# ------------------------------------------------------------------ recovery
def test_wrong_starts_on_all_64_states():
    """Independent of StateSpace: s = 8(V−1) + (P−1), so the opposite view is
    s + 32 (mod 64) and half a cycle is the pose index + 4 (mod 8)."""
    for s in range(64):
        assert recovery.wrong_start(s, "own") is None
        assert recovery.wrong_start(s, "true") == s
        ov = recovery.wrong_start(s, "opposite view")
        hc = recovery.wrong_start(s, "half cycle")
        both = recovery.wrong_start(s, "both")
        assert ov == (s + 32) % 64
        assert hc == 8 * (s // 8) + (s % 8 + 4) % 8
        assert both == 8 * (((s // 8) + 4) % 8) + (s % 8 + 4) % 8
        # what the names say, in the library's terms
        assert SS.pose(ov) == SS.pose(s) and SS.view_distance(SS.view(ov), SS.view(s)) == 4
        assert SS.view(hc) == SS.view(s) and SS.pose_distance(SS.pose(hc), SS.pose(s)) == 4
        assert SS.view_distance(SS.view(both), SS.view(s)) == 4
        assert SS.pose_distance(SS.pose(both), SS.pose(s)) == 4
    assert len({recovery.wrong_start(s, "both") for s in range(64)}) == 64
    with pytest.raises(ValueError):
        recovery.wrong_start(0, "sideways")


def test_split_errors_hand_computed():
    true = np.zeros(10, int)                      # P1 V1 throughout
    pred = true.copy()
    pred[[0, 1]] = 2                              # pose P3: wrong in the head
    pred[7] = 8                                   # view V2: wrong in the rest
    missing = np.zeros(10, bool)
    missing[1] = True                             # not counted
    e = recovery.split_errors(true, pred, missing, head=4)
    assert e["first_e_pose_te"] == pytest.approx(100 / 3)   # 1 of 3 observed
    assert e["first_e_view_te"] == 0.0
    assert e["rest_e_pose_te"] == 0.0
    assert e["rest_e_view_te"] == pytest.approx(100 / 6)    # 1 of 6


def test_dcs_from_the_opposite_view_is_lost_on_a_clean_walk():
    """The property the experiment measures, on a hand-made source: DCS
    follows C4 of its previous state only, so from the opposite view it can
    never reach the true states within a short video, while the HMM (C64
    emissions) recovers."""
    from hmmgait.decode.scores import ArrayScores
    from hmmgait.evaluation.metrics import recovery_frames

    T = 60
    true = np.array([SS.index((t // 3) % 8 + 1, 5) for t in range(T)])   # straight, V5
    c64 = np.full((T, 64), -8.0)
    c64[np.arange(T), true] = 0.0
    # every C4 prefers its "advance straight" successor (column 1), whatever the frame
    c4 = np.tile(np.array([1.0, 0.0, 2.0, 2.0]), (T, 64, 1))
    src = lambda: ArrayScores(c4_loss=c4, c64_log_proba=c64)              # noqa: E731
    start = recovery.wrong_start(int(true[0]), "opposite view")
    dcs = registry.decode("dcs", src(), init_state=start)
    hmm = registry.decode("hmm-viterbi", src(), init_state=start)
    assert recovery_frames(true, dcs.states) is None
    assert np.all(SS.view(dcs.states) == 1)
    assert recovery_frames(true, hmm.states) is not None


# --------------------------------------------------------------- perspective
def test_perspective_grid_and_gains():
    g = perspective.grid()
    assert (10.0, 787, "off") in g and (10.0, 787, "on") not in g
    assert sorted(g) == sorted([(10.0, 787, "off"), (20.0, 784, "off"), (20.0, 784, "on"),
                                (30.0, 810, "off"), (30.0, 810, "on"), (40.0, 817, "off"),
                                (40.0, 817, "on")])
    assert all(isinstance(h, float) for h, _, _ in g)
    assert perspective.grid(frames=100)[0] == (10.0, 100, "off")
    ms = lambda m: {"mean": m, "sd": 0.0, "n": 1}                         # noqa: E731
    agg = [{"height": 20.0, "perspective": p, "decoder": "dcs", "e_pose_te": ms(e),
            "e_view_te": ms(v)} for p, e, v in (("off", 40.0, 30.0), ("on", 25.0, 35.0))]
    (gain,) = perspective.gains(agg)
    assert gain["gain_e_pose_te"] == 15.0 and gain["gain_e_view_te"] == -5.0


def test_header_answers_are_written():
    """Each script's header states its question, set-up and answer."""
    import importlib
    for name in ("perspective", "features", "recovery", "online_offline", "dropout"):
        doc = importlib.import_module(f"experiments.{name}").__doc__
        for part in (r"\nQuestion:", r"\nSet-up:", r"\nAnswer\b[^:]*:"):
            assert re.search(part, doc), (name, part)
        # written from the run: it quotes numbers
        answer = re.split(r"\nAnswer\b[^:]*:", doc, maxsplit=1)[1]
        assert re.search(r"\d+\.\d", answer), name


# ------------------------------------------------------------------- dropout
def test_dropout_recovery_after_each_burst_hand_computed():
    from experiments import dropout

    T = 120
    true = np.zeros(T, int)                      # P1 V1 throughout
    hit = np.zeros(T, bool)
    hit[20:30] = True                            # burst 1: ends at frame 30
    hit[60:70] = True                            # burst 2: ends at frame 70
    missing = hit.copy()
    states = true.copy()
    states[20:40] = 36                           # P5 V5: lost until frame 40 (10 after burst 1)
    clean = true.copy()
    clean[70:] = 36                              # the clean run itself is lost after burst 2
    rec = dropout.score(true, states, missing, hit, "burst", clean)
    assert rec["bursts"] == 2
    assert rec["recoveries"] == [10]             # burst 2 not counted: clean run not on track
    assert rec["damaged"] == 20 and rec["missing"] == 20
    assert rec["all_e_pose_te"] == pytest.approx(100 * 20 / T)
    assert rec["missing_e_pose_te"] == pytest.approx(50.0)   # frames 20–29 of the 20 dropped
    assert rec["e_pose_te"] == pytest.approx(100 * 10 / 100)  # frames 30–39 of 100 observed
    agg = dropout.aggregate([{**rec, "condition": "burst", "decoder": "dcs"}])
    assert agg[("burst", "dcs")]["recovered_1s"] == 1.0
    assert agg[("burst", "dcs")]["recovery_median"] == 10.0


# ---------------------------------------------------------------- smoke run
@pytest.mark.slow
def test_online_offline_quick_run(tmp_path):
    assert online_offline.main(["--quick", "--out", str(tmp_path), "--no-progress"]) == 0
    out = json.loads((tmp_path / "online_offline-quick.json").read_text())
    rows = {r["config"]: r for r in out["rows"]}
    assert rows["hmm-lag L=5"]["latency_frames"] == 5
    assert rows["hmm-lag L=5"]["measured_latency_frames_random_source"] == 5
    assert rows["hmm-smooth"]["latency_frames"] == 119            # 120 frames, offline
    # lag 0 is the filter on the real scores too
    assert rows["hmm-lag L=0"]["e_pose_te"] == rows["hmm-filter"]["e_pose_te"]
    assert (tmp_path / "online_offline-quick.png").stat().st_size > 1000
    assert "**Answer.**" in (tmp_path / "online_offline-quick.md").read_text()
