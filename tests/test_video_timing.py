"""Real timing from the container (issue 19): timestamps, counted frames and
the measured rate, when the header lies — and genuine decoding failures
still reported."""
import numpy as np
import pytest

from avi_writer import write_mjpeg_avi
from hmmgait.errors import FrameError
from hmmgait.vision.frames import VideoSource, measured_rate

cv2 = pytest.importorskip("cv2")


def _frames(n, h=48, w=64):
    # each frame's grey level encodes its index (checked after decoding)
    return [np.full((h, w, 3), 8 * i, np.uint8) for i in range(n)]


def _lying_clip(path, n=20):
    """The issue's clip in small: 50 fps announced, every second tick an empty
    chunk, so 2n frames announced and n frames 40 ms apart (25 fps)."""
    slots = []
    for i in range(n):
        slots += [i, None]
    return write_mjpeg_avi(path, _frames(n), rate=50, slots=slots)


def test_measured_rate_is_the_median_interval():
    assert measured_rate([0.0, 0.04, 0.08, 0.12]) == pytest.approx(25.0)
    # one long gap (a dropped stretch) does not move the typical rate
    assert measured_rate([0.0, 0.04, 0.08, 0.5, 0.54, 0.58]) == pytest.approx(25.0)
    assert measured_rate([0.0]) is None and measured_rate([1.0, 1.0]) is None


def test_lying_header_gives_the_real_rate_count_and_timestamps(tmp_path):
    path = _lying_clip(tmp_path / "lie.avi", n=20)
    cap = cv2.VideoCapture(str(path))
    # the premise: OpenCV reports the header's lie
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(50.0)
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 40
    cap.release()
    src = VideoSource(path)
    assert src.nominal_fps == pytest.approx(50.0) and src.nominal_count == 40
    assert src.fps == pytest.approx(25.0)          # measured when opened (probe)
    assert len(src) == 20                          # the announced duration at that rate
    rows = list(src.iter_timed())
    # 20 frames, none missing ("fewer than announced" is not a decoding failure)
    assert [n for n, *_ in rows] == list(range(1, 21))
    assert all(rgb is not None and err is None for _, rgb, err, _ in rows)
    np.testing.assert_allclose([t for *_, t in rows], 0.04 * np.arange(20), atol=1e-6)
    # the frames are the ones written, in order
    assert [int(round(rgb[10, 10].mean() / 8)) for _, rgb, _, _ in rows] == list(range(20))
    assert src.frame_count == 20 and len(src) == 20 and src.fps == pytest.approx(25.0)
    np.testing.assert_allclose(src.times_s, 0.04 * np.arange(20), atol=1e-6)
    # without skip_bad_frames nothing raises either
    assert len(list(VideoSource(path))) == 20


def test_variable_rate_video_keeps_every_timestamp(tmp_path):
    # ticks of 20 ms; frames at irregular ticks: 40 ms mostly, one 200 ms pause
    ticks = [0, 2, 4, 6, 16, 18, 20, 22, 23, 25]
    slots = [None] * (ticks[-1] + 1)
    for i, k in enumerate(ticks):
        slots[k] = i
    path = write_mjpeg_avi(tmp_path / "vfr.avi", _frames(len(ticks)), rate=50, slots=slots)
    src = VideoSource(path)
    rows = list(src.iter_timed())
    assert len(rows) == len(ticks) and all(r[1] is not None for r in rows)
    np.testing.assert_allclose([r[3] for r in rows], 0.02 * np.asarray(ticks), atol=1e-6)
    assert src.fps == pytest.approx(25.0)      # the median interval, 40 ms


def test_a_truncated_lying_clip_still_reports_its_lost_frames(tmp_path):
    path = _lying_clip(tmp_path / "lie.avi", n=20)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])        # cut the second half off
    rows = list(VideoSource(path, skip_bad_frames=True).iter_timed())
    decoded = [n for n, rgb, _, _ in rows if rgb is not None]
    assert 0 < len(decoded) < 20
    # rows to the end of the announced duration at the *measured* rate (20),
    # not the header's 40
    assert [n for n, *_ in rows] == list(range(1, 21))
    assert all(err for _, rgb, err, _ in rows if rgb is None)
    np.testing.assert_allclose([t for *_, t in rows], 0.04 * np.arange(20), atol=1e-6)
    with pytest.raises(FrameError, match=f"frame {len(decoded) + 1}"):
        list(VideoSource(path))


def test_the_measured_rate_sets_the_transition_prior(tmp_path):
    """Frames → scores: the ScoredSequence carries the measured rate and the
    timestamps, and the decoders' prior follows the measured rate."""
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.run.decoder import decoder_config
    from hmmgait.run.streaming import score_frames

    path = _lying_clip(tmp_path / "lie.avi", n=12)
    rng = np.random.default_rng(0)
    D = 8
    bank = ClassifierBank(seed=0).fit(rng.normal(size=(64 * 6, D)), np.repeat(np.arange(64), 6))
    feats = lambda imgs: np.zeros((len(imgs), D))                  # noqa: E731
    scored = score_frames(path, bank, features=feats, progress=False)
    assert scored.n_frames == 12 and scored.fps == pytest.approx(25.0)
    np.testing.assert_allclose(scored.times_s, 0.04 * np.arange(12), atol=1e-6)
    cfg = decoder_config("hmm-viterbi", fps=scored.fps)
    # 8 poses a second at 25 fps, not at the header's 50
    assert cfg.prior().p_stay == pytest.approx(1 - 8 / 25)


def test_a_score_file_keeps_the_timestamps(tmp_path):
    from hmmgait.run.scorefile import load_scores, save_scores
    from hmmgait.run.sequence import ScoreArrays, ScoredSequence

    T = 4
    arrays = ScoreArrays(c4_loss=None, c4_log_proba=None, c64_loss=np.zeros((T, 64)),
                         c64_log_proba=np.full((T, 64), -np.log(64)),
                         class_log_prior=np.full(64, -np.log(64)), missing=np.zeros(T, bool),
                         c4_learners=6, c64_learners=2016)
    times = np.array([0.0, 0.04, 0.08, 0.2])
    seq = ScoredSequence(arrays=arrays, frame_numbers=np.arange(1, T + 1), reasons=[None] * T,
                         bboxes=[None] * T, fps=25.0, times_s=times)
    back = load_scores(save_scores(tmp_path / "s.npz", seq, bank_id="x"))
    np.testing.assert_array_equal(back.times_s, times)
    assert back.fps == 25.0
