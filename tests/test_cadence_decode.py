"""The cadence-* decoders through the registry: options, outputs, cadence estimate, CSV."""
import numpy as np
import pytest
from scipy.special import log_softmax

from hmmgait.decode import registry
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.report.decode_csv import read_decode_csv, write_decode_csv


def walk_scores(frames_per_pose=4, T=240, seed=0, strength=1.5, missing_frac=0.1):
    """C64 log-probabilities along a straight walk, one pose every
    ``frames_per_pose`` frames (30 fps: cadence = 30 / (8 · frames_per_pose) Hz)."""
    rng = np.random.default_rng(seed)
    poses = (np.arange(T) // frames_per_pose) % 8 + 1
    truth = SS.index(poses, np.full(T, 5))
    logit = rng.normal(size=(T, 64))
    logit[np.arange(T), truth] += strength
    missing = rng.random(T) < missing_frac
    return ArrayScores(c64_log_proba=log_softmax(logit, axis=1), missing=missing), truth


def test_registered_with_their_options():
    names = registry.available()
    for n in ("cadence-viterbi", "cadence-smooth", "cadence-lag"):
        assert n in names
    assert "lag" in registry.options_of("cadence-lag")
    assert "lag" not in registry.options_of("cadence-smooth")
    with pytest.raises(HmmgaitError, match="n_bins"):
        registry.config("cadence-smooth", n_bins=0)
    with pytest.raises(HmmgaitError, match="unknown option"):
        registry.config("cadence-smooth", lag=3)
    with pytest.raises(HmmgaitError, match="2 fps is too slow.*more than 2.5 fps"):
        registry.config("cadence-smooth", fps=2)


@pytest.mark.parametrize("fpp,hz", [(3, 1.25), (5, 0.75)])
def test_cadence_estimate_brackets_the_true_cadence(fpp, hz):
    sc, truth = walk_scores(frames_per_pose=fpp)
    d = registry.decode("cadence-smooth", sc, fps=30.0)
    video = d.info["cadence_steps_per_s"]
    # within the interval, give or take half a bin (0.1 Hz = 0.2 steps/s wide)
    assert video["q05"] - 0.1 <= 2 * hz <= video["q95"] + 0.1
    assert abs(video["median"] - 2 * hz) < 0.25
    assert d.cadence_steps_per_s.shape == (len(truth),)
    lo, hi = d.cadence_interval_steps_per_s.T
    assert np.all(lo <= d.cadence_steps_per_s + 1e-9) and np.all(d.cadence_steps_per_s <= hi + 1e-9)
    assert np.mean(d.states == truth) > 0.8


def test_viterbi_stays_on_the_mask_lag_is_online_and_all_are_deterministic():
    sc, truth = walk_scores()
    v = registry.decode("cadence-viterbi", sc)
    assert SS.path_violations(v.states).size == 0
    assert v.log_prob <= v.info["log_likelihood"]        # one path ≤ all paths
    again = registry.decode("cadence-viterbi", sc)
    np.testing.assert_array_equal(v.states, again.states)
    s1, s2 = registry.decode("cadence-smooth", sc), registry.decode("cadence-smooth", sc)
    np.testing.assert_array_equal(s1.marginals, s2.marginals)
    # fixed lag L: frame t's row depends on frames ≤ t + L only
    full = registry.decode("cadence-lag", sc, lag=6)
    n = 100
    cut = ArrayScores(c64_log_proba=sc.c64_log_proba()[:n + 6], missing=sc.missing[:n + 6])
    pre = registry.decode("cadence-lag", cut, lag=6)
    np.testing.assert_allclose(pre.marginals[:n], full.marginals[:n], atol=1e-12)
    np.testing.assert_allclose(pre.cadence_steps_per_s[:n], full.cadence_steps_per_s[:n],
                               atol=1e-12)


def test_numpy_backend_and_em_through_the_decoder():
    sc, _ = walk_scores(T=120)
    a = registry.decode("cadence-smooth", sc)
    b = registry.decode("cadence-smooth", sc, backend="numpy")
    np.testing.assert_allclose(a.marginals, b.marginals, atol=1e-9)
    e = registry.decode("cadence-smooth", sc, em_iters=3)
    hist = e.info["em_log_likelihoods"]
    assert np.all(np.diff(hist) >= -1e-7)
    assert e.info["model"]["p_change"] != a.info["model"]["p_change"]


def test_needs_a_c64_and_decodes_from_an_init_state():
    with pytest.raises(HmmgaitError, match="C64"):
        registry.decode("cadence-smooth", ArrayScores(c4_loss=np.zeros((5, 64, 4))))
    sc, truth = walk_scores(T=60, missing_frac=0.0)
    d = registry.decode("cadence-viterbi", sc, init_state=int(SS.index(8, 5)))
    assert SS.path_violations(np.r_[SS.index(8, 5), d.states]).size == 0


def test_decode_csv_gets_the_cadence_columns(tmp_path):
    from hmmgait.path.trajectory import integrate_states
    sc, _ = walk_scores(T=50)
    d = registry.decode("cadence-smooth", sc)
    traj = integrate_states(d.states)
    p = write_decode_csv(tmp_path / "c.csv", d, traj)
    cols = read_decode_csv(p)
    np.testing.assert_allclose(cols["cadence_steps_per_s"], d.cadence_steps_per_s, atol=1e-4)
    assert np.all(cols["cadence_lo_steps_per_s"] <= cols["cadence_hi_steps_per_s"])
    h = registry.decode("hmm-smooth", sc)
    header = open(write_decode_csv(tmp_path / "h.csv", h, integrate_states(h.states))).readline()
    assert "cadence" not in header


def test_durations_experiment_tables_its_records():
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from experiments import durations as X
    rec = [{"scenario": "s2", "decoder": d, "seed": s, "e_pose_te": e + s, "e_view_te": 2.0,
            "e_pose_no_te": 0.0, "pose_changes": 10, "true_pose_changes": 12,
            "kernel_seconds": 0.1}
           for d, e in (("hmm-smooth", 14.0), ("cadence-smooth", 6.0)) for s in (0, 2)]
    rows = X.rows_from(rec, ["s2"], X.DECODERS)
    assert [r["decoder"] for r in rows] == ["hmm-smooth", "cadence-smooth"]
    assert rows[0]["durations"] == "geometric" and rows[1]["durations"] == "cadence"
    assert rows[1]["e_pose_te"]["mean"] == 7.0 and rows[1]["e_pose_te"]["n"] == 2
    assert "cadence-smooth 7.0/2.0" in X.answer_text(rows)


def test_heading_cells_read_the_catmull_rom_cubic_between_views():
    from hmmgait.decode.cadence import cell_emissions, cell_state_to_state, to_views
    rng = np.random.default_rng(0)
    e = rng.normal(size=(20, 64))
    out = cell_emissions(e, SS, 3).reshape(20, 24, 8)
    ef = e.reshape(20, 8, 8)                       # within 30 nats: no flooring here
    np.testing.assert_allclose(out[:, 1::3, :], ef, atol=1e-12)     # centre cells = the views
    # cell 0 (view V1, a third of a bin below its centre) against the cubic written out
    u = -0.5 + 0.5 / 3
    v0 = int(np.floor(u))
    f = u - v0
    p0, p1, p2, p3 = (ef[:, (v0 + d) % 8, :] for d in (-1, 0, 1, 2))
    want = p1 + 0.5 * f * ((p2 - p0) + f * ((2 * p0 - 5 * p1 + 4 * p2 - p3)
                                            + f * (3 * (p1 - p2) + p3 - p0)))
    np.testing.assert_allclose(out[:, 0, :], want, atol=1e-12)
    # a quadratic log profile over views is reproduced exactly between bins
    views = np.arange(8.0)
    q = -(views - 3.3) ** 2
    e2 = np.repeat(q, 8)[None, :]                  # same for every pose
    cells = cell_emissions(e2, SS, 3).reshape(24, 8)[6:12, 0]       # views V3, V4 (0-based 2, 3)
    u = np.array([2 - 1 / 3, 2, 2 + 1 / 3, 3 - 1 / 3, 3, 3 + 1 / 3])
    np.testing.assert_allclose(cells, -(u - 3.3) ** 2, atol=1e-12)
    # cells map back onto their view
    fine = np.arange(192)
    np.testing.assert_array_equal(SS.view(cell_state_to_state(fine, SS, 3)),
                                  (fine // 8) // 3 + 1)
    np.testing.assert_allclose(to_views(np.ones((2, 192)), SS, 3), 3.0)


def test_turn_shift_reads_the_cubic_that_many_bins_ahead():
    from hmmgait.decode.cadence import cell_emissions
    rng = np.random.default_rng(1)
    e = rng.normal(size=(6, 64))
    plain = cell_emissions(e, SS, 2).reshape(6, 8, 2, 8)
    np.testing.assert_array_equal(cell_emissions(e, SS, 2, np.zeros(6)), cell_emissions(e, SS, 2))
    # R = 2: cells at −¼ and +¼ of a bin; half a bin ahead, cell (j, 0) is at
    # +¼ (unshifted (j, 1)) and cell (j, 1) at j + ¾ = (j + 1) − ¼ (unshifted (j + 1, 0))
    half = cell_emissions(e, SS, 2, np.full(6, 0.5)).reshape(6, 8, 2, 8)
    np.testing.assert_allclose(half[:, :, 0], plain[:, :, 1], atol=1e-12)
    np.testing.assert_allclose(half[:, :, 1], np.roll(plain[:, :, 0], -1, axis=1), atol=1e-12)
    # a shift of −½ on frame 3 only moves frame 3, the other way
    mixed = cell_emissions(e, SS, 2, np.array([0, 0, 0, -0.5, 0, 0])).reshape(6, 8, 2, 8)
    np.testing.assert_allclose(mixed[3, :, 1], plain[3, :, 0], atol=1e-12)
    np.testing.assert_allclose(np.delete(mixed, 3, 0), np.delete(plain, 3, 0), atol=1e-12)


@pytest.mark.parametrize("direction", [1, -1])
def test_heading_rate_follows_a_steady_turn(direction):
    from hmmgait.decode.cadence import cell_emissions, heading_rate
    T, rate = 300, 1 / 40.0                        # one view bin every 40 frames
    views = np.arange(8.0)
    u = 2.0 + direction * rate * np.arange(T)      # true heading, view coordinate
    d = (views[None, :] - u[:, None] + 4) % 8 - 4
    e = np.repeat(-2.0 * d ** 2, 8, axis=1)         # log profile peaked at u, every pose
    cells = cell_emissions(e, SS, 3)
    r = heading_rate(cells, SS, 3, sigma=10.0)
    mid = slice(50, T - 50)
    np.testing.assert_allclose(r[mid], direction * rate, atol=0.2 * rate)
    still = cell_emissions(np.repeat(-2.0 * ((views - 2.0 + 4) % 8 - 4) ** 2, 8)[None, :]
                           .repeat(T, 0), SS, 3)
    assert np.all(np.abs(heading_rate(still, SS, 3)) < 1e-6)


def test_turn_lead_is_an_option_of_the_offline_decoders_only():
    assert "turn_lead" in registry.options_of("cadence-smooth")
    assert "turn_lead" in registry.options_of("cadence-viterbi")
    assert "turn_lead" not in registry.options_of("cadence-lag")
    with pytest.raises(HmmgaitError, match="turn_sigma"):
        registry.config("cadence-smooth", turn_sigma=0)
    sc, truth = walk_scores()                       # a straight walk: no turn, (almost) no shift
    on = registry.decode("cadence-smooth", sc, turn_lead=5)
    off = registry.decode("cadence-smooth", sc)                 # default: off
    assert "turn_shift_bins" not in off.info
    assert on.info["turn_shift_bins"]["max_abs"] < 0.05
    assert np.mean(on.states == off.states) > 0.97


def test_c4_weight_adds_the_c4_vote_and_needs_c4_scores():
    from hmmgait.decode.cadence import c4_vote
    from hmmgait.decode.particle.heading import c4_vote_log_evidence
    from hmmgait.decode.scores import CostMeter
    rng = np.random.default_rng(3)
    T, S = 120, SS.n_states
    poses = (np.arange(T) // 4) % 8 + 1
    truth = SS.index(poses, np.full(T, 7))                  # walking away (V7)
    mirror = SS.index(poses, np.full(T, 3))
    logit = rng.normal(scale=0.3, size=(T, S))
    logit[np.arange(T), mirror] += 1.0                      # the C64 prefers the mirrored view
    logit[np.arange(T), truth] += 0.5
    c4 = np.full((T, S, 4), np.log(0.25))
    for t in range(T):                                       # every C4 that can reach the truth votes for it
        for i, k in zip(*np.nonzero(SS.successors == truth[t])):
            c4[t, i] = np.log(np.full(4, 0.02 / 3))
            c4[t, i, k] = np.log(0.98)
    sc = ArrayScores(c64_log_proba=log_softmax(logit, axis=1), c4_log_proba=c4)
    v = c4_vote(CostMeter(sc), SS)
    want = c4_vote_log_evidence(c4, SS)
    np.testing.assert_allclose(v, want - want.max(1, keepdims=True), atol=1e-12)
    plain = registry.decode("cadence-smooth", sc)
    voted = registry.decode("cadence-smooth", sc, c4_weight=3.0)
    assert np.mean(SS.view(plain.states) == 3) > 0.9       # the C64 alone: the mirrored view
    assert np.mean(SS.view(voted.states) == 7) > 0.9       # with the C4s' vote: the true one
    assert voted.binary_evaluations.min() > plain.binary_evaluations.min()   # C4s charged
    with pytest.raises(HmmgaitError, match="c4_weight"):
        registry.decode("cadence-smooth", ArrayScores(c64_log_proba=log_softmax(logit, axis=1)),
                        c4_weight=1.0)


@pytest.mark.parametrize("name,frames_at", [("hmm-lag", {30.0: 8, 25.0: 7, 10.0: 3}),
                                            ("cadence-lag", {30.0: 4, 25.0: 3, 12.0: 2})])
def test_default_lag_is_a_time_resolved_at_the_measured_rate(name, frames_at):
    """hmm-lag's default look-ahead is 4/15 s and cadence-lag's 2/15 s at the
    source's frame rate: the 8 and 4 frames they always had at 30 fps (the
    same run as the explicit lag), fewer frames in a slower video (a lag in
    frames would look 2.5× further ahead at 12 fps)."""
    sc, _ = walk_scores(T=90)
    for fps, frames in frames_at.items():
        cfg = registry.run_config(name, fps=fps)
        assert cfg.lag is None and cfg.lag_frames() == frames
        a = registry.decode(name, sc, fps=fps)
        b = registry.decode(name, sc, fps=fps, lag=frames)
        c = registry.decode(name, sc, fps=fps, lag=frames + 2)
        assert a.info["lag"] == frames
        np.testing.assert_array_equal(a.marginals, b.marginals)
        assert not np.allclose(a.marginals, c.marginals)
    # an explicit lag is frames, whatever the rate
    assert registry.run_config(name, {"lag": 5}, fps=10.0).lag_frames() == 5


@pytest.mark.parametrize("fpp", [3, 4, 5])
def test_a_10_fps_walk_decodes_close_to_its_30_fps_self(fpp):
    """Every third frame of a 30 fps walk, decoded at 10 fps (as the 10 fps real
    clips): a pose lasts 0.9–1.7 frames, so a frame is two chain ticks and may
    advance two poses along the mask; the smoothed and fixed-lag paths are
    about as right as at 30 fps on the same frames, the cadence estimate finds
    the walker's, and the Viterbi path never moves more than two poses a frame."""
    sc, truth = walk_scores(frames_per_pose=fpp, T=480, seed=1)
    sub = ArrayScores(c64_log_proba=sc.c64_log_proba()[::3], missing=sc.missing[::3])
    t = truth[::3]
    for name, slack in (("cadence-smooth", 0.07), ("cadence-lag", 0.1)):
        full = np.mean(registry.decode(name, sc, fps=30.0).states[::3] == t)
        low = registry.decode(name, sub, fps=10.0)
        assert low.info["model"]["ticks_per_frame"] == 2
        assert np.mean(low.states == t) >= full - slack
    steps = registry.decode("cadence-smooth", sub, fps=10.0).info["cadence_steps_per_s"]
    assert abs(steps["median"] - 2 * 30.0 / (8 * fpp)) < 0.25
    v = registry.decode("cadence-viterbi", sub, fps=10.0).states
    advance = (SS.pose(v[1:]) - SS.pose(v[:-1])) % 8
    assert advance.max() <= 2 and np.all(np.abs((SS.view(v[1:]) - SS.view(v[:-1]) + 4) % 8 - 4) <= 1)


def test_view_first_decision_picks_the_view_of_largest_marginal():
    """One pose of view 2 holds 0.3 of the mass, view 5's eight poses 0.7 between
    them: the joint arg-max says view 2, the view-first rule (fewest expected view
    errors) view 5 and its best pose; the smoother uses it, the fixed lag and
    decision="joint" the joint arg-max."""
    from hmmgait.decode.cadence import view_first_states

    m = np.zeros((1, 64))
    m[0, SS.index(3, 2)] = 0.3
    m[0, [SS.index(p, 5) for p in range(1, 9)]] = 0.7 / 8
    m[0, SS.index(6, 5)] += 0.01
    m /= m.sum()
    assert SS.view(int(np.argmax(m[0]))) == 2
    assert view_first_states(m, SS).tolist() == [SS.index(6, 5)]
    sc, _ = walk_scores(T=120)
    d = registry.decode("cadence-smooth", sc)
    np.testing.assert_array_equal(d.states, view_first_states(d.marginals, SS))
    j = registry.decode("cadence-smooth", sc, decision="joint")
    np.testing.assert_array_equal(j.states, np.argmax(j.marginals, axis=1))
    lag = registry.decode("cadence-lag", sc)
    np.testing.assert_array_equal(lag.states, np.argmax(lag.marginals, axis=1))
    assert "decision" not in registry.options_of("cadence-viterbi")
    with pytest.raises(HmmgaitError, match="decision"):
        registry.config("cadence-smooth", decision="mean")


def test_low_fps_experiment_keeps_every_kth_frame_of_scores_and_truth():
    """experiments/low_fps.every_kth: frames 0, k, 2k … of the scores, boxes and
    labels, at 1/k of the frame rate (what a 10 fps camera would have seen)."""
    from experiments import low_fps as X
    from hmmgait.evaluation.scenarios import PreparedScenario
    from hmmgait.run.sequence import ScoreArrays, ScoredSequence

    T = 10
    c64 = np.arange(T * 64, dtype=float).reshape(T, 64)
    arrays = ScoreArrays(c4_loss=None, c4_log_proba=None, c64_loss=-c64, c64_log_proba=c64,
                         class_log_prior=np.zeros(64), missing=np.arange(T) % 4 == 1,
                         c4_learners=1, c64_learners=2016)
    sc = ScoredSequence(arrays=arrays, frame_numbers=np.arange(1, T + 1), reasons=[None] * T,
                        bboxes=[(t, 0, 1, 1) for t in range(T)], fps=30.0)
    prep = PreparedScenario("s2", 10.0, 0, "off", "hog", {"state": np.arange(T), "name": "x"},
                            None, scored=sc)
    sub = X.every_kth(prep, 3)
    assert sub.scored.fps == 10.0
    np.testing.assert_array_equal(sub.scored.frame_numbers, [1, 4, 7, 10])
    np.testing.assert_array_equal(sub.scored.arrays.c64_log_proba, c64[[0, 3, 6, 9]])
    np.testing.assert_array_equal(sub.scored.missing, [False, False, False, True])
    assert [b[0] for b in sub.scored.bboxes] == [0, 3, 6, 9]
    np.testing.assert_array_equal(sub.true_states, [0, 3, 6, 9])
    assert X.every_kth(prep, 1) is prep
