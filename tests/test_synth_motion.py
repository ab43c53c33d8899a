"""Recorded motions: phase from the feet and heading from the hips, checked on the walker
(known truth) and on the authors'-side real motion capture; the --motion command."""
import numpy as np
import pytest

from hmmgait.cli import main
from hmmgait.errors import HmmgaitError
from hmmgait.synth import paths
from hmmgait.synth.io import read_synth
from hmmgait.synth.motion import extremes, gait_events, heading_from_hips, load_motion, phase_from_feet
from hmmgait.synth.walker import draw_subject, walk_path


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_phase_from_feet_recovers_the_walkers_phase(seed):
    rng = np.random.default_rng(seed)
    subj = draw_subject(rng, cadence_range=(95, 125))
    m = walk_path(paths.random_smooth(60.0, 0.15, seed=seed), subj, 400, 30.0,
                  phase0=rng.uniform(0, 1))
    est = phase_from_feet(m.joints, 30.0)
    d = est - m.phase
    d -= np.round(np.median(d))               # the cycle count starts anywhere
    assert np.abs(d).max() < 0.05             # within 5 % of a cycle
    # same pose labels in at least 70 % of frames (a 1/8 cycle quantisation)
    from hmmgait.synth.groundtruth import pose_from_phase
    assert np.mean(pose_from_phase(est) == pose_from_phase(m.phase)) > 0.7


def test_extremes_hand_made_signal():
    # a sawtooth-like stride signal: maxima at known sub-frame instants
    t = np.arange(200, dtype=float)
    peaks = np.array([20.3, 51.0, 80.6, 111.2, 141.9, 171.5])
    x = np.zeros_like(t)
    for p in peaks:
        x += 0.4 * np.exp(-0.5 * ((t - p) / 5.0) ** 2)
    x += 0.001 * np.sin(2.0 * t)                 # wobble: local maxima far below a stride
    np.testing.assert_allclose(extremes(x, 30.0, kind="max"), peaks, atol=0.3)
    assert len(extremes(x, 30.0, kind="min")) == len(peaks) - 1


@pytest.mark.parametrize("legs", ["classic", "person"])
def test_walker_heel_strikes_are_where_the_foot_is_furthest_ahead(legs):
    """DESIGN.md: φ = 0 is the left heel strike, taken where the left foot is
    furthest ahead of the pelvis along the walking direction; φ = 0.5 the right.
    Both leg models (Subject.legs)."""
    from hmmgait.synth.walker import Subject
    subj = Subject(legs=legs)
    m = walk_path(paths.circle(3.0), subj, 600, 120.0)
    fwd = np.stack([np.cos(m.heading), np.sin(m.heading)], -1)
    pel = (m.joints[:, 4, :2] + m.joints[:, 5, :2]) / 2
    for foot, phi0 in ((0, 0.0), (1, 0.5)):
        ahead = np.sum((m.joints[:, foot, :2] - pel) * fwd, -1)
        k = np.flatnonzero((ahead[1:-1] > ahead[:-2]) & (ahead[1:-1] >= ahead[2:])) + 1
        # the strides' maxima, ahead of the pelvis: with the person legs a
        # foot rolled to their max_roll_deg (70°) in late pre-swing stays put
        # on its ball for a moment while the pelvis moves on (a local maximum
        # 0.37 m behind it, φ ≈ 0.63); the classic legs have none behind it
        k = k[ahead[k] > 0]
        d = np.mod(m.phase[k] - phi0 + 0.5, 1.0) - 0.5
        assert len(k) >= 4 and np.abs(d).max() < 0.01


def test_heading_from_hips_on_a_circle():
    subj = draw_subject(np.random.default_rng(9))
    m = walk_path(paths.circle(5.0, clockwise=True), subj, 300, 30.0)
    h = heading_from_hips(m.joints, 30.0, window_s=1 / subj.cycle_rate)
    err = np.abs(np.rad2deg(np.angle(np.exp(1j * (h - m.heading)))))   # modulo a full turn
    assert np.median(err) < 2.0 and err[30:-30].max() < 5.0


def test_real_mocap_has_about_nine_cycles(reference):
    joints, fps = load_motion(reference / "mocap" / "figure8_walk_13joints_30fps.npz")
    phase = phase_from_feet(joints, fps)
    cycles = phase[-1] - phase[0]
    assert 8.0 <= cycles <= 10.0              # README: the feet show about nine gait cycles
    assert np.all(np.diff(phase) > 0)
    ev = gait_events(joints, fps)
    seq = sorted([(t, "R") for t in ev["right_strike"]] + [(t, "L") for t in ev["left_strike"]])
    assert all(a[1] != b[1] for a, b in zip(seq, seq[1:]))   # right and left strikes alternate
    # independent reading (issue 9): the right foot is furthest ahead of the
    # pelvis at frames 42, 189 and 247 (0-based)
    for f in (42, 189, 247):
        assert np.min(np.abs(ev["right_strike"] - f)) <= 1.5
    for foot, key in ((0, "left_strike"), (1, "right_strike")):
        t = ev[key]
        # plausible strides: 0.7–1.4 s per cycle; 1.2–2.8 m (this body is 1.2× life size)
        assert np.all((np.diff(t) / fps > 0.7) & (np.diff(t) / fps < 1.4))
        p = joints[np.round(t).astype(int), foot, :2]
        stride = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert np.all((stride > 1.2) & (stride < 2.8)), stride
        # each strike is followed by the same foot's toe-off before its next strike
        off = ev[key.replace("strike", "toe_off")]
        for a, b in zip(t, t[1:]):
            assert np.any((off > a) & (off < b))


@pytest.mark.slow
def test_synth_motion_command_on_real_mocap(reference, tmp_path):
    src = reference / "mocap" / "figure8_walk_13joints_30fps.npz"
    out = tmp_path / "mocap"
    assert main(["synth", "--motion", str(src), "--height", "10", "--distance", "12",
                 "--no-rgb", "--out", str(out)]) == 0
    res = read_synth(out)
    assert len(res) == 266 and res.frames is None
    assert np.all(res.masks.any(axis=(1, 2)))
    adv = (res.labels["pose"][1:] - res.labels["pose"][:-1]) % 8
    assert np.mean(np.isin(adv, [0, 1])) > 0.97
    cam = res.camera["position"]
    centre = (res.labels["x"].min() + res.labels["x"].max()) / 2
    assert cam[2] == 10.0 and cam[0] == pytest.approx(centre, abs=0.01)


def test_motion_file_errors(tmp_path):
    p = tmp_path / "bad.npz"
    np.savez(p, joints=np.zeros((5, 12, 3)), fps=30.0)
    with pytest.raises(HmmgaitError, match=r"\(T ≥ 2, 13, 3\)"):
        load_motion(p)
    np.savez(p, positions=np.zeros((5, 13, 3)))
    with pytest.raises(HmmgaitError, match="'joints'"):
        load_motion(p)
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(HmmgaitError, match="not a readable"):
        load_motion(tmp_path / "text.npz")
    # standing still: no foot strikes → a clear error from the command
    still = tmp_path / "still.npz"
    np.savez(still, joints=np.tile(walk_path(paths.straight(3.0), draw_subject(np.random.default_rng(0)),
                                             1, 30.0).joints, (40, 1, 1)), fps=30.0)
    assert main(["synth", "--motion", str(still), "--no-rgb", "--out", str(tmp_path / "o")]) == 2


def test_synth_scenario_command(tmp_path, capsys):
    out = tmp_path / "mobo"
    assert main(["synth", "--scenario", "mobo", "--frames", "4", "--no-rgb", "--seed", "3",
                 "--out", str(out)]) == 0
    assert "4 frames" in capsys.readouterr().out
    res = read_synth(out)
    assert len(res) == 4 and res.info["seed"] == 3 and np.all(res.labels["view"] == 5)
    assert main(["synth", "--scenario", "s2", "--height", "0", "--out", str(tmp_path / "x")]) == 2
