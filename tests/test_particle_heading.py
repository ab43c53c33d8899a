"""``pf-heading`` on scripted scores generated from a known continuous walk."""
import numpy as np
import pytest
from scipy.special import log_softmax

from hmmgait.decode import registry
from hmmgait.decode.particle.heading import c4_vote_log_evidence, heading_filter
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

FPS = 30.0


def walk(T=300, cadence_hz=1.0, heading0=-60.0, rate_deg_per_frame=0.5, phase0=0.1):
    """True phase (T,) and heading (T,) degrees: a steady walk on a slow constant
    turn (0.5°/frame = 15°/s, the paper's Scenario 2: a 5 m circle at 1.3 m/s)."""
    t = np.arange(T)
    phase = (phase0 + cadence_hz * t / FPS) % 1.0
    heading = (heading0 + rate_deg_per_frame * t + 180.0) % 360.0 - 180.0
    return phase, heading


def scripted_log_proba(phase, heading, profile="gauss", noise=0.3, width=0.6, seed=0):
    """(T, 64) calibrated C64 log-probabilities of a classifier that scores each
    state by its distance (in bins) from the true continuous pose and view,
    plus noise.  Independent of the filter: built from DESIGN.md's conventions
    (pose bin = 8φ, view bin centre ψ = 45°·(V − 5))."""
    rng = np.random.default_rng(seed)
    s = np.arange(SS.n_states)
    P, V = s % 8, s // 8                                   # 0-based
    dp = (8 * phase[:, None] - P[None] + 4) % 8 - 4
    dv = (heading[:, None] / 45.0 - (V - 4)[None] + 4) % 8 - 4
    view = -dv ** 2 / (2 * width ** 2) if profile == "gauss" else -np.abs(dv) / width
    lp = -dp ** 2 / (2 * width ** 2) + view + noise * rng.normal(size=dp.shape)
    return log_softmax(lp, axis=1)


def circ_deg(a, b):
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


def true_states(phase, heading):
    pose = np.rint(8 * phase).astype(int) % 8 + 1
    view = (np.rint(heading / 45.0).astype(int) + 4) % 8 + 1
    return SS.index(pose, view)


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


# Tolerance: a decoder whose heading is the view's bin centre has an error
# spread uniformly over ±22.5° on a sweeping turn, an RMS of 45/√12 = 13.0°,
# even when it classifies every view right.  A continuous heading is worth
# having only if it does clearly better; ask for half of that.
QUANTISED_RMS = 45.0 / np.sqrt(12.0)
BURN_IN = 30                 # one gait cycle to lock on from a uniform start


def test_tracks_a_slow_constant_turn_better_than_quantised_views():
    phase, heading = walk()
    d = registry.decode("pf-heading", ArrayScores(c64_log_proba=scripted_log_proba(phase, heading)))
    err = circ_deg(d.heading_deg, heading)[BURN_IN:]
    assert rms(circ_deg(np.rint(heading / 45) * 45, heading)) == pytest.approx(QUANTISED_RMS,
                                                                              rel=0.05)
    assert rms(err) < QUANTISED_RMS / 2, rms(err)
    assert np.max(np.abs(err)) < 22.5               # never a whole half-bin off
    # the discrete path: poses mostly right, and on the graph
    assert np.mean(d.states[BURN_IN:] == true_states(phase, heading)[BURN_IN:]) > 0.8
    assert SS.path_violations(d.states).size == 0
    assert d.heading_deg.shape == (300,) and d.decoder == "pf-heading"


def test_turn_rate_state_removes_the_lag_on_a_fast_steady_turn():
    """A 36°/s turn: a pure heading random walk (the default) trails it; the
    optional turn-rate state (turn_sd > 0) follows it."""
    phase, heading = walk(rate_deg_per_frame=1.2)
    sc = ArrayScores(c64_log_proba=scripted_log_proba(phase, heading))
    lag = circ_deg(registry.decode("pf-heading", sc).heading_deg, heading)[BURN_IN:]
    follow = circ_deg(registry.decode("pf-heading", sc, turn_sd=10.0).heading_deg,
                      heading)[BURN_IN:]
    assert np.mean(lag) < -3.0                  # behind the (increasing) true heading
    assert rms(follow) < 0.5 * rms(lag) and rms(follow) < QUANTISED_RMS / 4


def test_mismatched_noisy_scores_still_beat_the_bins():
    """Laplace-shaped, noisier scores than the cubic interpolation assumes, on a
    straight walk 15° off a bin centre: the bin centre is 15° wrong throughout."""
    phase, heading = walk(rate_deg_per_frame=0.0)
    lp = scripted_log_proba(phase, heading, profile="laplace", noise=1.0)
    d = registry.decode("pf-heading", ArrayScores(c64_log_proba=lp))
    assert rms(circ_deg(d.heading_deg, heading)[BURN_IN:]) < 12.0


def test_phase_only_moves_forward():
    phase, heading = walk()
    lp = scripted_log_proba(phase, heading, noise=1.5)      # noisy: tempts backward moves
    res = heading_filter(lp, n_particles=500, seed=3)
    assert np.all(np.diff(res.cycles) >= 0)
    assert np.all(np.diff(res.cycles) <= 1 / 8 + 1e-12)
    np.testing.assert_allclose(res.phase, res.cycles % 1.0)
    adv = SS.pose_advance(SS.pose(res.states[:-1]), SS.pose(res.states[1:]))
    assert set(np.unique(adv)) <= {0, 1}
    # about one cycle per second over 10 s (cadence estimated, not given)
    assert 8.0 < res.cycles[-1] - res.cycles[0] < 11.0
    assert np.all((res.cadence_hz >= 0.75) & (res.cadence_hz <= 1.25))


def test_missing_run_keeps_the_phase_advancing_and_recovers():
    phase, heading = walk()
    missing = np.zeros(300, bool)
    missing[120:150] = True                               # one whole gait cycle unseen
    lp = scripted_log_proba(phase, heading)
    lp[missing] = np.nan
    d = registry.decode("pf-heading", ArrayScores(c64_log_proba=lp, missing=missing))
    assert d.missing[120:150].all()
    # 30 frames at 1 Hz / 30 fps is one cycle = 8 pose steps: the prediction
    # keeps walking (at least 6 of them), it does not hold the last pose
    assert np.count_nonzero(np.diff(d.poses[119:150])) >= 6
    # and the heading has not been lost: within a bin throughout, tight again after
    err = np.abs(circ_deg(d.heading_deg, heading))
    assert err[120:150].max() < 22.5
    assert rms(err[165:]) < QUANTISED_RMS / 2
    assert SS.path_violations(d.states).size == 0


def test_same_seed_same_output():
    phase, heading = walk(T=120)
    sc = ArrayScores(c64_log_proba=scripted_log_proba(phase, heading))
    a = registry.decode("pf-heading", sc, seed=5, n_particles=300)
    b = registry.decode("pf-heading", sc, seed=5, n_particles=300)
    c = registry.decode("pf-heading", sc, seed=6, n_particles=300)
    np.testing.assert_array_equal(a.heading_deg, b.heading_deg)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.info == b.info
    assert not np.array_equal(a.heading_deg, c.heading_deg)


def test_init_state_is_the_state_before_frame_1():
    lp = np.zeros((1, SS.n_states))                       # frame 1 uninformative
    init = SS.index(3, 7)
    res = heading_filter(lp, init_state=init, n_particles=2000, init_spread=0.0)
    # one frame of dynamics from inside init's bins: the pose stays or advances,
    # the (continuous) heading moves by far less than a bin; most mass stays
    # on init (1/30 cycle is a quarter of a pose bin)
    m = res.marginals[0].reshape(8, 8)                    # [view − 1, pose − 1]
    assert m[:, 2:4].sum() == pytest.approx(1.0) and m[5:8].sum() == pytest.approx(1.0)
    assert res.marginals[0, init] > 0.5 and res.states[0] == init
    assert abs(circ_deg(res.heading_deg[0], 90.0)) < 3.0  # V7 = back view, ψ = 90°


def test_c4_vote_evidence_hand_case():
    rng = np.random.default_rng(0)
    cond = log_softmax(rng.normal(size=(2, SS.n_states, 4)), axis=2)
    ev = c4_vote_log_evidence(cond, SS)
    j = SS.index(5, 5)
    # predecessors of P5V5: P5V5 (stay), P4V5 (advance), P4V6 (turn−: V6 ⊟ 1), P4V4 (turn+)
    preds = [SS.index(5, 5), SS.index(4, 5), SS.index(4, 6), SS.index(4, 4)]
    want = np.log(np.mean([np.exp(cond[1, preds[k], k]) for k in range(4)]))
    assert ev[1, j] == pytest.approx(want)


def test_runs_on_c4_only_scores():
    """No C64 (the authors' release): the C4 vote drives the filter."""
    phase, heading = walk(T=90)
    states = true_states(phase, heading)
    c4 = np.zeros((90, SS.n_states, 4))
    for t in range(1, 90):
        for i in range(SS.n_states):            # every C4 that can, votes for the truth
            hit = np.flatnonzero(SS.successors[i] == states[t])
            if hit.size:
                c4[t, i, hit[0]] = 3.0
    sc = ArrayScores(c4_log_proba=log_softmax(c4, axis=2))
    # idealised, independent votes: no tempering needed
    d = registry.decode("pf-heading", sc, init_state=int(states[0]), n_particles=500,
                        evidence_weight=1.0)
    assert d.info["evidence"] == "c4"
    assert np.mean(d.states[BURN_IN:] == states[BURN_IN:]) > 0.7


@pytest.mark.parametrize("opts,needle", [
    ({"n_particles": -1}, "n_particles"), ({"fps": 0}, "fps"),
    ({"cadence_range": (1.5, 1.0)}, "cadence_range"), ({"heading_sd": -1}, "heading_sd"),
    ({"view_interpolation": "spline"}, "view_interpolation"), ({"evidence": "c64"}, "C64"),
    ({"bogus": 1}, "bogus"), ({"resampler": "x"}, "resampler"), ({"lag": -1}, "lag")])
def test_bad_options_raise_named_errors(opts, needle):
    sc = ArrayScores(c4_loss=np.zeros((4, SS.n_states, 4)))
    with pytest.raises(HmmgaitError, match=needle):
        registry.decode("pf-heading", sc, **opts)


# ------------------------------------------------------- the authors' real frames
@pytest.mark.slow
def test_authors_frames_agree_with_dcs_within_one_pose(uav_h10):
    """On the authors' 100 UAV frames with their C4s (no C64: the C4 vote is the
    evidence), started from label 37 like the authors' start.m: the gait
    cycle pf-heading finds is the one DCS finds — within one pose (the
    paper's transitional-error tolerance) on ≥ 95 % of the frames (DCS
    itself stalls for a few frames, e.g. eight on P7 near frame 80, where
    the filter's phase keeps moving) and within one view on every frame —
    the phase only moves forward and the heading turns steadily left, as on
    the circle."""
    from hmmgait.classify.matlab import load_matlab_bank
    from hmmgait.decode.scores import BankScores
    from hmmgait.run.pipeline import extract_features
    from hmmgait.vision.segment import SegmentParams

    bank = load_matlab_bank(uav_h10 / "c4")
    fs = extract_features(uav_h10 / "frames", SegmentParams(roi=(100, 50, 950, 660)),
                          progress=False)
    def run(name):
        return registry.decode(name, BankScores(bank, fs.features, missing=fs.missing),
                               state_space=bank.state_space, init_state=36)
    dcs, h = run("dcs"), run("pf-heading")
    assert h.info["evidence"] == "c4"
    assert np.mean(SS.pose_distance(h.poses, dcs.poses) <= 1) >= 0.95
    assert np.all(SS.view_distance(h.views, dcs.views) <= 1)
    assert set(np.unique(SS.pose_advance(h.poses[:-1], h.poses[1:]))) <= {0, 1}
    assert 16 <= h.pose_changes <= 32          # 2–4 gait cycles in 3.3 s: 0.6–1.2 Hz
    assert SS.path_violations(h.states).size == 0
    # heading: counter-clockwise overall, and smooth (no frame-to-frame jumps)
    assert 20.0 < circ_deg(h.heading_deg[-1], h.heading_deg[0]) < 90.0
    assert np.max(np.abs(circ_deg(h.heading_deg[1:], h.heading_deg[:-1]))) < 10.0


def test_filter_is_online():
    phase, heading = walk(T=120)
    lp = scripted_log_proba(phase, heading)
    full = heading_filter(lp, n_particles=300, seed=4)
    part = heading_filter(lp[:70], n_particles=300, seed=4)
    np.testing.assert_array_equal(part.states, full.states[:70])
    np.testing.assert_allclose(part.heading_deg, full.heading_deg[:70])
    np.testing.assert_allclose(part.cycles, full.cycles[:70])


def test_continuous_heading_gives_a_smoother_closer_path():
    """Through the shared integrator (Algorithm 2): with the decoder's own poses,
    its continuous heading follows the true circle more closely than its views'
    bin centres, and turns by a few degrees per step instead of 45° jumps.
    With the turn-rate state: a heading random walk trails a steady turn by a
    few degrees, a bias that adds up along the path, whereas the bins'
    quantisation error averages out (measured: 1.06× the polygon's error)."""
    from hmmgait.path.trajectory import integrate
    phase, heading = walk()
    d = registry.decode("pf-heading", ArrayScores(c64_log_proba=scripted_log_proba(phase, heading)),
                        turn_sd=10.0)
    true_xy = integrate(np.rint(8 * phase).astype(int) % 8 + 1, heading).xy
    smooth = integrate(d.poses, d.heading_deg)
    polygon = integrate(d.poses, (d.views - 5) * 45.0)           # bin centres, DESIGN.md
    err = lambda tr: np.linalg.norm(tr.xy - true_xy, axis=1).mean()  # noqa: E731
    assert err(smooth) < 0.75 * err(polygon), (err(smooth), err(polygon))

    def max_turn(tr):
        d_xy = np.diff(tr.step_xy, axis=0)
        ang = np.degrees(np.arctan2(d_xy[:, 1], d_xy[:, 0]))
        return np.max(np.abs(circ_deg(ang[1:], ang[:-1])))
    assert max_turn(polygon) == pytest.approx(45.0, abs=1e-6)
    assert max_turn(smooth) < 15.0


def test_cubic_view_interpolation_is_exact_for_quadratic_scores():
    """Catmull-Rom reproduces a log score quadratic in the view (a Gaussian
    profile), so its maximum lands between bins where the profile peaks."""
    from hmmgait.decode.particle.heading import _catmull_rom
    peak = 3.3                                     # in view-index units, between V4 and V5
    v = np.arange(8)
    e = np.zeros(64)
    pose = 2
    e[8 * v + pose] = -(v - peak) ** 2             # only views 1…6 are read below
    u = np.linspace(1.0, 5.0, 41)[:-1]             # nodes u−1 … u+2 stay inside 0…6
    v0 = np.floor(u).astype(int)
    got = _catmull_rom(e, np.full(u.size, pose), v0, u - v0, 8, 8)
    np.testing.assert_allclose(got, -(u - peak) ** 2, atol=1e-12)


def test_recovers_from_a_wrong_initial_state():
    """Silhouettes hardly tell a walker seen from the front from one seen from
    the back: scores with a mirrored twin (the opposite view, a little less
    likely).  Started on the twin (as ``--init-label`` with a wrong label), the
    share of the cloud drawn anywhere (init_spread) lets the evidence pick the
    truth; without it the filter stays on the twin, whose evidence is just as
    consistent and which it cannot leave (≤ 45° per pose step)."""
    phase, heading = walk()
    twin = (heading + 360.0) % 360.0 - 180.0                   # ψ + 180°
    lp = np.logaddexp(scripted_log_proba(phase, heading), scripted_log_proba(phase, twin) - 1.0)
    sc = ArrayScores(c64_log_proba=lp)
    wrong = int(true_states(phase[:1], twin[:1])[0])           # the twin's first state
    d = registry.decode("pf-heading", sc, init_state=wrong)
    assert rms(circ_deg(d.heading_deg, heading)[BURN_IN:]) < QUANTISED_RMS / 2
    trapped = registry.decode("pf-heading", sc, init_state=wrong, init_spread=0.0)
    assert np.median(np.abs(circ_deg(trapped.heading_deg, twin))) < 22.5


# ------------------------------------------------------- fixed-lag smoothing
def test_fixed_lag_removes_the_filter_lag_on_a_fast_turn():
    """The same 36°/s turn the plain filter trails: reported `lag` frames late,
    from the particles' ancestors, the heading is no longer behind."""
    phase, heading = walk(rate_deg_per_frame=1.2)
    sc = ArrayScores(c64_log_proba=scripted_log_proba(phase, heading))
    filt = circ_deg(registry.decode("pf-heading", sc).heading_deg, heading)[BURN_IN:]
    smooth = circ_deg(registry.decode("pf-heading", sc, lag=20).heading_deg, heading)[BURN_IN:]
    assert np.mean(filt) < -3.0 and abs(np.mean(smooth)) < 1.5
    assert rms(smooth) < 0.5 * rms(filt)


def test_fixed_lag_uses_exactly_lag_frames_of_look_ahead():
    """Frame t of a lag-L run depends on frames ≤ t + L only; the last frame is
    the filter's own (no look-ahead left), particle for particle."""
    phase, heading = walk(T=120)
    lp = scripted_log_proba(phase, heading)
    L = 12
    full = heading_filter(lp, n_particles=300, seed=4, lag=L)
    part = heading_filter(lp[:70], n_particles=300, seed=4, lag=L)
    np.testing.assert_array_equal(part.states[:70 - L], full.states[:70 - L])
    np.testing.assert_allclose(part.heading_deg[:70 - L], full.heading_deg[:70 - L])
    assert not np.allclose(part.heading_deg[70 - L:70], full.heading_deg[70 - L:70])
    filt = heading_filter(lp, n_particles=300, seed=4)
    assert full.heading_deg[-1] == pytest.approx(filt.heading_deg[-1], abs=1e-9)
    np.testing.assert_allclose(full.marginals[-1], filt.marginals[-1])
    np.testing.assert_allclose(full.marginals.sum(1), 1.0)
    assert SS.path_violations(full.states).size == 0
    assert np.all(np.diff(full.cycles) >= 0)


def test_fixed_lag_recovers_the_unseen_start_from_later_frames():
    """Frames 1–20 have no person: the filter can only guess there (uniform
    heading); with 30 frames of look-ahead the surviving particles' ancestors
    say where the walker was heading."""
    phase, heading = walk(rate_deg_per_frame=0.0, heading0=10.0)
    missing = np.zeros(300, bool)
    missing[:20] = True
    lp = scripted_log_proba(phase, heading)
    lp[missing] = np.nan
    sc = ArrayScores(c64_log_proba=lp, missing=missing)
    filt = np.abs(circ_deg(registry.decode("pf-heading", sc).heading_deg, heading))
    smooth = np.abs(circ_deg(registry.decode("pf-heading", sc, lag=30).heading_deg, heading))
    assert np.median(filt[5:20]) > 30.0
    assert np.median(smooth[5:20]) < 15.0


def test_pf_heading_lag_looks_two_thirds_of_a_second_ahead_at_the_source_rate():
    """pf-heading-lag's default look-ahead is ⅔ s at the measured rate: at 30 fps
    the same run as lag=20 frames, at 25 fps as lag=17, at 10 fps as lag=7 (a
    lag counted in frames looked 0.8 s ahead at 25 fps and 2 s at 10 fps)."""
    from hmmgait.decode.particle.heading import resolved_lag

    assert [resolved_lag(None, f) for f in (30.0, 25.0, 10.0, 1.0)] == [20, 17, 7, 1]
    assert resolved_lag(5, 25.0) == 5
    rng = np.random.default_rng(0)
    lp = np.log(rng.dirichlet(np.ones(64), size=60))
    sc = ArrayScores(c64_log_proba=lp)
    for fps, frames in ((30.0, 20), (25.0, 17)):
        a = registry.decode("pf-heading-lag", sc, fps=fps, seed=3)
        b = registry.decode("pf-heading-lag", sc, fps=fps, seed=3, lag=frames)
        c = registry.decode("pf-heading-lag", sc, fps=fps, seed=3, lag=frames + 3)
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.marginals, b.marginals)
        assert a.info["lag"] == frames
        assert not np.array_equal(a.marginals, c.marginals)
