"""Model mismatch: each is one clear error, found before any slow work.

* a bank trained on other features (another extractor, or HOG of another
  length) given to ``decode``;
* a bank over another state space given to the evaluator or to a decoder
  with the default graph;
* a video whose frame size changes mid-stream.
"""
import cv2
import numpy as np
import pytest

from hmmgait.classify.bank import ClassifierBank
from hmmgait.classify.ecoc import ECOCClassifier
from hmmgait.classify.store import load_bank, save_bank
from hmmgait.decode import registry
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import FrameError, HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.vision.frames import ArraySource, FolderSource, VideoSource
from hmmgait.vision.hog import hog_length

OVO4 = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                 [0, 0, -1, 0, -1, -1]])


def _bank(space=DEFAULT_STATE_SPACE, D=8, seed=0):
    rng = np.random.default_rng(seed)
    c4 = [ECOCClassifier.from_linear(np.sort(space.successors[s]), OVO4,
                                     rng.normal(size=(6, D)), rng.normal(size=6),
                                     coding="onevsone") for s in range(space.n_states)]
    return ClassifierBank.from_models(c4, None, space)


def _frames(folder, sizes):
    folder.mkdir()
    for i, (w, h) in enumerate(sizes):
        img = np.full((h, w, 3), 200, np.uint8)
        img[h // 4:3 * h // 4, w // 3:w // 2] = 10
        cv2.imwrite(str(folder / f"f{i + 1}.png"), img)
    return folder


@pytest.mark.parametrize("name, D, expect, expect_cli", [
    ("cnn", 16, "'cnn' features", "cnn.npz (the CNN the bank was trained on) is missing"),
    ("hog", 16, "expects 16 feature values", "expects 16 feature values")])
def test_decode_refuses_a_bank_trained_on_other_features(tmp_path, capsys, name, D, expect,
                                                         expect_cli):
    from hmmgait.cli import main
    d = save_bank(_bank(D=D), tmp_path / "model", {"name": name})
    frames = _frames(tmp_path / "frames", [(64, 48)] * 3)
    from hmmgait.run.streaming import score_frames
    with pytest.raises(HmmgaitError, match=expect) as exc:
        score_frames(frames, load_bank(d), progress=False)
    assert str(d) in str(exc.value)
    assert main(["decode", str(frames), "--models", str(d), "--decoder", "dcs",
                 "--init-label", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # the CLI loads a CNN bank with its own CNN, so there the missing CNN is the error
    assert len(err) == 1 and expect_cli in err[0] and "model" in err[0]


def test_a_bank_of_the_right_features_passes_the_check():
    from hmmgait.run.pipeline import check_bank_features
    bank = _bank(D=hog_length((160, 96)))
    bank.feature_info_ = {"name": "hog"}
    check_bank_features(bank, "hog", hog_length((160, 96)))      # no error
    bank.feature_info_ = {"name": "cnn"}
    with pytest.raises(HmmgaitError, match="'cnn'"):
        check_bank_features(bank, "hog", hog_length((160, 96)))


def test_evaluate_refuses_a_bank_over_another_state_space():
    from types import SimpleNamespace
    from hmmgait.evaluation.scenarios import decode_and_score
    small = StateSpace(n_poses=6, n_views=8)
    bank = _bank(small)
    prepared = SimpleNamespace(feature_set=SimpleNamespace(features=np.zeros((3, 8)),
                                                           missing=np.zeros(3, bool)),
                               features_name="hog")
    with pytest.raises(HmmgaitError, match="n_poses=6.*ground truth"):
        decode_and_score(prepared, bank, ["dcs"])


def test_a_saved_bank_keeps_its_state_space(tmp_path):
    small = StateSpace(n_poses=6, n_views=8)
    loaded = load_bank(save_bank(_bank(small), tmp_path / "m", {"name": "toy"}))
    assert loaded.state_space == small and loaded.source_ == str(tmp_path / "m")


@pytest.mark.parametrize("name", registry.available())
@pytest.mark.parametrize("scores_space, decoder_space",
                         [(StateSpace(n_poses=6, n_views=8), DEFAULT_STATE_SPACE),
                          (DEFAULT_STATE_SPACE, StateSpace(n_poses=6, n_views=8))])
def test_every_decoder_refuses_scores_of_another_state_space(name, scores_space, decoder_space):
    S = scores_space.n_states
    rng = np.random.default_rng(0)
    sc = ArrayScores(c4_loss=rng.normal(size=(5, S, 4)), c64_loss=rng.normal(size=(5, S)),
                     state_space=scores_space)
    with pytest.raises(HmmgaitError, match="scores use"):
        registry.decode(name, sc, state_space=decoder_space, init_state=3)


def test_frame_size_change_in_a_folder_is_a_frame_error(tmp_path):
    folder = _frames(tmp_path / "f", [(64, 48), (64, 48), (80, 48), (64, 48)])
    with pytest.raises(FrameError, match=r"frame 3 is 80×48 px but frame 1 is 64×48 px") as exc:
        list(FolderSource(folder))
    assert "f3.png" in str(exc.value) and exc.value.frame == 3
    rows = list(FolderSource(folder, skip_bad_frames=True))       # skipped: a missing frame
    assert [r[1] is None for r in rows] == [False, False, True, False]


def test_frame_size_change_in_an_array_is_a_frame_error():
    frames = [np.zeros((48, 64, 3), np.uint8), np.zeros((40, 64, 3), np.uint8)]
    with pytest.raises(FrameError, match="frame 2 is 64×40 px"):
        list(ArraySource(frames))


def test_frame_size_change_in_a_video_is_a_frame_error(tmp_path, monkeypatch):
    # containers that change resolution mid-stream are rare to write: fake the decoder
    video = tmp_path / "v.avi"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (64, 48))
    for _ in range(3):
        vw.write(np.zeros((48, 64, 3), np.uint8))
    vw.release()
    src = VideoSource(video)
    sizes = iter([(48, 64), (48, 64), (96, 128)])

    class Capture:
        def __init__(self, path):
            pass

        def read(self):
            s = next(sizes, None)
            return (False, None) if s is None else (True, np.zeros(s + (3,), np.uint8))

        def release(self):
            pass
    monkeypatch.setattr(cv2, "VideoCapture", Capture)
    with pytest.raises(FrameError, match="frame 3 is 128×96 px but frame 1 is 64×48") as exc:
        list(src)
    assert "v.avi" in str(exc.value)
