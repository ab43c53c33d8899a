"""One video split over worker processes (hmmgait.run.parallel) scores
exactly as the one-process stream does: parts start on keyframes, only
score rows cross processes."""
import numpy as np
import pytest
from PIL import Image

from _collection_fixtures import random_bank, walk_frames, write_mp4
from hmmgait.run.parallel import plan_parts, score_frames_parallel
from hmmgait.run.streaming import score_frames
from hmmgait.vision.segment import KEYFRAME_INTERVAL


@pytest.mark.parametrize("n,workers,per", [(1, 2, 4), (31, 2, 4), (33, 2, 1), (1000, 3, 4),
                                           (10000, 2, 4), (64, 8, 8)])
def test_parts_cover_the_video_once_and_start_on_keyframes(n, workers, per):
    parts = plan_parts(n, workers, per)
    assert parts[0][0] == 0 and parts[-1][1] == n
    assert all(b[0] == a[1] for a, b in zip(parts, parts[1:]))
    assert all(a % KEYFRAME_INTERVAL == 0 and b > a for a, b in parts)
    assert len(parts) <= workers * per
    assert plan_parts(0, 2) == []


def _same(a, b):
    # the same up to rounding, not bit for bit: BLAS chooses its kernel by the
    # batch's shape, so a frame scored in a part of the video can differ in the
    # last bit from the same frame in the whole (1 ulp on AMD EPYC / OpenBLAS);
    # a wrong or reordered row is off by far more
    for k in ("c4_loss", "c4_log_proba", "c64_loss", "c64_log_proba"):
        x, y = getattr(a.arrays, k), getattr(b.arrays, k)
        assert (x is None and y is None) or (
            x.shape == y.shape and np.allclose(x, y, rtol=1e-10, atol=1e-12)), k
    np.testing.assert_array_equal(a.arrays.missing, b.arrays.missing)
    np.testing.assert_array_equal(a.frame_numbers, b.frame_numbers)
    assert a.reasons == b.reasons and a.bboxes == b.bboxes and a.fps == b.fps
    assert list(a.images) == list(b.images)
    for t in a.images:
        np.testing.assert_array_equal(a.images[t], b.images[t])


@pytest.mark.slow
def test_a_split_video_and_folder_score_as_the_stream(tmp_path):
    bank = random_bank(0)
    # 150 frames: five parts with 2 workers; people missing at 5 and across a part boundary
    frames = walk_frames(150, seed=3, blank=(5, 63, 64, 65, 149))
    video = write_mp4(tmp_path / "walk.mp4", frames)
    serial = score_frames(video, bank, progress=False)
    _same(serial, score_frames_parallel(video, bank, workers=2, parts_per_worker=3,
                                        progress=False))
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, f in enumerate(frames[:70]):
        Image.fromarray(f).save(folder / f"f{i + 1:03d}.png")
    serial = score_frames(folder, bank, progress=False, c4=False)
    _same(serial, score_frames_parallel(folder, bank, workers=2, c4=False, progress=False))
    # an unreadable frame: the parallel path hands over to the stream, which names it
    (folder / "f040.png").write_bytes(b"not a png")
    from hmmgait.errors import FrameError
    with pytest.raises(FrameError, match="frame 40: f040.png"):
        score_frames_parallel(folder, bank, workers=2, c4=False, progress=False)


def test_decode_split_video_reaches_the_parallel_scorer(tmp_path, monkeypatch, capsys):
    """`decode VIDEO --segment threshold --workers 2 --split-video` scores with
    score_frames_parallel (2 workers); the people front end says it does not."""
    from _collection_fixtures import save_random_bank

    from hmmgait.cli import main
    from hmmgait.run import parallel

    calls = []

    def recorded(source, bank, params, **kw):
        calls.append(kw["workers"])
        kw = {k: v for k, v in kw.items() if k in ("homography", "c4", "skip_bad_frames")}
        return score_frames(source, bank, params, progress=False, **kw)

    monkeypatch.setattr(parallel, "score_frames_parallel", recorded)
    bank = save_random_bank(tmp_path / "bank")
    video = write_mp4(tmp_path / "walk.mp4", walk_frames(40, seed=1))
    base = ["decode", str(video), "--models", str(bank), "--decoder", "hmm-smooth",
            "--workers", "2", "--split-video", "--quiet"]
    assert main(base + ["--segment", "threshold", "--out", str(tmp_path / "a.csv")]) == 0
    assert calls == [2]
    assert main(base + ["--out", str(tmp_path / "b.csv")]) == 0
    assert calls == [2]
    assert "people front end scores in one process" in capsys.readouterr().out
