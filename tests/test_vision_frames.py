"""Frame sources: natural order, corrupt files reported by name, skipping
bad frames as missing observations, arrays, synth folders, videos."""
import json

import numpy as np
import pytest
from PIL import Image

from hmmgait.errors import FrameError
from hmmgait.run.pipeline import extract_features
from hmmgait.vision.frames import (ArraySource, FolderSource, SynthFolderSource, VideoSource,
                                   natural_key, open_frames)


def _person_frame(shift=0, h=120, w=160):
    rgb = np.full((h, w, 3), 210, np.uint8)
    rgb[20:100, 60 + shift:85 + shift] = 25
    return rgb


def _folder(tmp_path, n=4, ext="png"):
    d = tmp_path / "frames"
    d.mkdir()
    for i in range(1, n + 1):
        Image.fromarray(_person_frame(i)).save(d / f"frame{i}.{ext}")
    return d


def test_natural_sort_order(tmp_path):
    d = tmp_path / "f"
    d.mkdir()
    for i in (10, 2, 1, 33):
        rgb = np.full((8, 8, 3), i, np.uint8)
        Image.fromarray(rgb).save(d / f"frame{i}.png")
    src = FolderSource(d)
    assert [p.name for p in src.files] == ["frame1.png", "frame2.png", "frame10.png",
                                           "frame33.png"]
    values = [int(rgb[0, 0, 0]) for _, rgb, _ in src]
    assert values == [1, 2, 10, 33]
    assert sorted(["a10", "a9"], key=natural_key) == ["a9", "a10"]


def test_corrupt_jpeg_is_reported_by_name_and_frame(tmp_path):
    d = _folder(tmp_path, 4, "jpg")
    (d / "frame3.jpg").write_bytes(b"\xff\xd8\xff\xe0 this is not really a jpeg")
    with pytest.raises(FrameError, match=r"frame 3: frame3\.jpg") as info:
        list(FolderSource(d))
    assert info.value.frame == 3 and info.value.path.endswith("frame3.jpg")


def test_truncated_jpeg_is_reported(tmp_path):
    d = _folder(tmp_path, 2, "jpg")
    data = (d / "frame2.jpg").read_bytes()
    (d / "frame2.jpg").write_bytes(data[: len(data) // 2])
    with pytest.raises(FrameError, match=r"frame2\.jpg"):
        list(FolderSource(d))


def test_skip_bad_frames_gives_a_missing_observation(tmp_path):
    d = _folder(tmp_path, 4, "png")
    (d / "frame2.png").write_bytes(b"garbage")
    items = list(FolderSource(d, skip_bad_frames=True))
    assert [n for n, _, _ in items] == [1, 2, 3, 4]
    assert items[1][1] is None and "frame2.png" in items[1][2]
    fs = extract_features(d, progress=False, skip_bad_frames=True)
    np.testing.assert_array_equal(fs.missing, [False, True, False, False])
    assert "frame2.png" in fs.reasons[1]
    assert fs.features.shape == (4, 32292) and not fs.features[1].any()
    np.testing.assert_array_equal(fs.frame_numbers, [1, 2, 3, 4])


def test_array_source_and_open_frames_dispatch(tmp_path):
    arr = np.stack([_person_frame(i) for i in range(3)])
    items = list(open_frames(arr))
    assert [n for n, _, _ in items] == [1, 2, 3]
    np.testing.assert_array_equal(items[2][1], arr[2])
    assert isinstance(open_frames(_folder(tmp_path)), FolderSource)
    with pytest.raises(ValueError, match="shape"):
        ArraySource(np.zeros((3, 4, 4)))
    with pytest.raises(FileNotFoundError, match="nowhere"):
        open_frames(tmp_path / "nowhere")


def test_synth_folder_source(tmp_path):
    root = tmp_path / "synth"
    (root / "frames").mkdir(parents=True)
    for i in range(1, 4):
        Image.fromarray(_person_frame(i)).save(root / "frames" / f"frame{i:04d}.png")
    (root / "labels.csv").write_text("frame,pose,view,state,label,x,y,heading_deg,phase\n"
                                     "1,1,5,32,33,0.0,0.0,0.0,0.0\n2,2,5,33,34,0.1,0.0,0.0,0.12\n"
                                     "3,3,5,34,35,0.2,0.0,0.0,0.25\n")
    (root / "camera.json").write_text(json.dumps({"K": np.eye(3).tolist()}))
    masks = np.zeros((3, 120, 160), bool)
    masks[:, 20:100, 60:85] = True
    from hmmgait.synth.io import write_masks

    write_masks(root / "silhouettes.npz", masks)
    src = open_frames(root)
    assert isinstance(src, SynthFolderSource) and len(src) == 3
    from hmmgait.synth.io import read_labels, read_masks

    lab = read_labels(root / "labels.csv")
    np.testing.assert_array_equal(lab["state"], [32, 33, 34])
    assert lab["state"].dtype == np.int64 and lab["phase"].dtype == float
    assert src.camera()["K"][0][0] == 1.0
    np.testing.assert_array_equal(read_masks(root / "silhouettes.npz"), masks)


def test_video_source_round_trip(tmp_path):
    cv2 = pytest.importorskip("cv2")
    path = tmp_path / "walk.avi"
    wr = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120))
    if not wr.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for i in range(5):
        wr.write(cv2.cvtColor(_person_frame(2 * i), cv2.COLOR_RGB2BGR))
    wr.release()
    src = VideoSource(path)
    items = list(src)
    assert [n for n, _, _ in items] == [1, 2, 3, 4, 5]
    assert items[0][1].shape == (120, 160, 3)
    # the dark person is where it was drawn (up to JPEG error)
    assert items[0][1][60, 70].mean() < 80 and items[0][1][60, 20].mean() > 160
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video")
    with pytest.raises(FrameError, match=r"bad\.mp4"):
        VideoSource(bad)


def test_masks_only_synth_folder_is_refused_clearly(tmp_path):
    from hmmgait.synth.scenarios import generate
    from hmmgait.vision.frames import open_frames
    generate("mobo", frames=3, rgb=False, out=tmp_path / "s", progress=False)
    with pytest.raises(ValueError, match="without RGB frames"):
        open_frames(tmp_path / "s")


def test_truncated_video_keeps_a_row_for_every_announced_frame(tmp_path):
    import cv2
    from hmmgait.errors import FrameError
    from hmmgait.vision.frames import VideoSource
    path = tmp_path / "walk.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (64, 48))
    rng = np.random.default_rng(0)
    for _ in range(10):
        writer.write(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
    writer.release()
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 6 // 10])        # cut the last frames off
    rows = list(VideoSource(path, skip_bad_frames=True))
    assert [n for n, _, _ in rows] == list(range(1, 11))
    decoded = [n for n, frame, _ in rows if frame is not None]
    assert 0 < len(decoded) < 10 and decoded == list(range(1, len(decoded) + 1))
    assert all(err for _, frame, err in rows if frame is None)
    with pytest.raises(FrameError, match=f"frame {len(decoded) + 1}"):
        list(VideoSource(path))


def test_frame_rate_reaches_decoders_that_take_it(tmp_path):
    """A 60 fps video must not be decoded with pf-heading's 30 fps cadence prior."""
    import cv2
    from hmmgait.run.pipeline import extract_features
    from hmmgait.run.decoder import decoder_config
    path = tmp_path / "walk60.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 60, (64, 48))
    for _ in range(3):
        writer.write(np.full((48, 64, 3), 200, np.uint8))
    writer.release()
    fs = extract_features(path, progress=False)
    assert fs.fps == pytest.approx(60.0)
    assert decoder_config("pf-heading", fps=fs.fps).fps == pytest.approx(60.0)
    assert decoder_config("pf-heading", {"fps": 25}, fps=fs.fps).fps == 25   # an option wins
    # the HMM's stay probability follows the frame rate: 8 poses at 1 Hz, 60 fps
    assert decoder_config("hmm-viterbi", fps=fs.fps).prior().p_stay == pytest.approx(1 - 8 / 60)
    assert not hasattr(decoder_config("dcs", fps=fs.fps), "fps")
