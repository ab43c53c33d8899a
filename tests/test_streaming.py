"""Streaming scoring and the score cache: the chunked path gives what the
in-memory path gives, a score file round-trips and is refused when it does
not belong to the bank or the code, and `hmmgait score` + `decode --scores`
decode exactly as `decode FRAMES` does."""
import numpy as np
import pytest
from PIL import Image

from hmmgait.classify.bank import ClassifierBank
from hmmgait.classify.ecoc import ECOCClassifier
from hmmgait.cli import main
from hmmgait.decode.registry import decode
from hmmgait.run.pipeline import extract_features
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.run.streaming import decode_scored, score_features, score_frames

D = 32292
OVO4 = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                 [0, 0, -1, 0, -1, -1]])


def _random_bank(seed=0):
    """Random linear C4s and a one-versus-all C64 (64 learners: small) —
    scores that vary from frame to frame, which constant banks would not."""
    rng = np.random.default_rng(seed)
    c4 = [ECOCClassifier.from_linear(np.sort(SS.successors[s]), OVO4,
                                     rng.normal(0, 0.05, (6, D)), rng.normal(0, 0.1, 6))
          for s in range(SS.n_states)]
    ova = 2 * np.eye(64, dtype=int) - 1
    c64 = ECOCClassifier.from_linear(np.arange(64), ova, rng.normal(0, 0.05, (64, D)),
                                     rng.normal(0, 0.1, 64))
    return ClassifierBank.from_models(c4, c64)


def _walk_folder(path, n=40, blank=(9,)):
    path.mkdir()
    for i in range(n):
        rgb = np.full((240, 320, 3), 205, np.uint8)
        if i not in blank:
            x = 60 + 4 * i
            rgb[60:170, x:x + 26] = 25                       # body
            rgb[170:215, x - 4 - i % 5:x + 6] = 25          # legs: a changing gap
            rgb[170:215, x + 16:x + 30 + i % 7] = 25
            rgb[40:60, x + 6:x + 20] = 30                    # head
        Image.fromarray(rgb).save(path / f"f{i + 1:03d}.png")
    return path


@pytest.fixture(scope="module")
def bank():
    return _random_bank()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return _walk_folder(tmp_path_factory.mktemp("walk") / "frames")


def _arrays(scores):
    a = scores.arrays
    return [a.c4_loss, a.c4_log_proba, a.c64_loss, a.c64_log_proba]


def test_streaming_scores_equal_in_memory_scores_and_decodings(bank, folder):
    fs = extract_features(folder, progress=False)
    base = score_features(bank, fs.features, fs.missing).to_scores(bank.state_space)
    sv = score_frames(folder, bank, chunk=7, progress=False)     # chunks cut the video
    np.testing.assert_array_equal(sv.missing, fs.missing)
    assert sv.missing[9] and sv.missing.sum() == 1
    assert sv.reasons[9] and sv.bboxes[9] is None and sv.bboxes[0] == fs.bboxes[0]
    np.testing.assert_array_equal(sv.frame_numbers, np.arange(1, 41))
    ok = ~fs.missing
    np.testing.assert_allclose(sv.arrays.c64_log_proba[ok], base.c64_log_proba()[ok],
                               rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(sv.arrays.c4_log_proba[ok], base.conditional_log_probs()[ok],
                               rtol=1e-10, atol=1e-12)
    for name in ("hmm-smooth", "hmm-viterbi", "dcs", "cond-viterbi"):
        a = decode(name, base, state_space=SS)
        b = decode_scored(sv, name, state_space=SS).decoding
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.binary_evaluations, b.binary_evaluations)
    # the last present frame's HOG input is kept for the figure, nothing else
    assert list(sv.images) == [39]
    assert sv.image(39).shape == (160, 96) and sv.image(38) is None


@pytest.mark.slow
def test_worker_processes_give_the_same_scores_in_order(bank, folder):
    one = score_frames(folder, bank, progress=False)
    two = score_frames(folder, bank, workers=2, chunk=5, progress=False)
    # up to rounding (BLAS picks its kernel by the batch's shape: chunks of 5
    # against one batch can differ in the last bit), and the same decodings
    for a, b in zip(_arrays(one), _arrays(two)):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(one.missing, two.missing)
    for name in ("hmm-smooth", "dcs", "cond-viterbi"):
        np.testing.assert_array_equal(decode_scored(one, name, state_space=SS).decoding.states,
                                      decode_scored(two, name, state_space=SS).decoding.states)
    assert one.bboxes == two.bboxes and one.reasons == two.reasons


def test_score_file_round_trips_and_is_refused_for_another_bank_or_code(bank, folder,
                                                                       tmp_path, monkeypatch):
    from hmmgait.run import scorefile
    from hmmgait.run.scorefile import ScoreFileError, bank_fingerprint, load_scores, save_scores

    sv = score_frames(folder, bank, progress=False)
    p = save_scores(tmp_path / "s.npz", sv, bank)
    got = load_scores(p, bank=bank)
    for a, b in zip(_arrays(sv), _arrays(got)):
        np.testing.assert_array_equal(a, b)
    assert got.bboxes == sv.bboxes and got.reasons == sv.reasons
    np.testing.assert_array_equal(got.frame_numbers, sv.frame_numbers)
    # same content, same bytes (no timestamps)
    q = save_scores(tmp_path / "t.npz", sv, bank)
    assert p.read_bytes() == q.read_bytes()

    other = _random_bank(seed=1)
    assert bank_fingerprint(other) != bank_fingerprint(bank)
    assert bank_fingerprint(_random_bank(seed=0)) == bank_fingerprint(bank)
    with pytest.raises(ScoreFileError, match="another classifier bank"):
        load_scores(p, bank=other)
    monkeypatch.setattr(scorefile, "scoring_code_version", lambda: "0.0+changed")
    with pytest.raises(ScoreFileError, match="score the video again"):
        load_scores(p)
    monkeypatch.undo()
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ScoreFileError, match="not a score file"):
        load_scores(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ScoreFileError, match="not a score file"):
        load_scores(tmp_path / "other.npz")


def test_score_then_decode_scores_equals_decode_frames(bank, folder, tmp_path, capsys):
    from hmmgait.classify.store import describe_features, save_bank
    from hmmgait.report.decode_csv import read_decode_csv
    from hmmgait.vision.segment import SegmentParams

    models = save_bank(bank, tmp_path / "m", describe_features("hog", SegmentParams()),
                       storage="dense")
    s = tmp_path / "scores.npz"
    assert main(["score", str(folder), "--models", str(models), "--out", str(s),
                 "--quiet"]) == 0
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["decode", str(folder), "--models", str(models), "--decoder", "hmm-smooth",
                 "--out", str(a), "--quiet"]) == 0
    assert main(["decode", "--scores", str(s), "--decoder", "hmm-smooth", "--out", str(b),
                 "--quiet"]) == 0
    ta, tb = read_decode_csv(a), read_decode_csv(b)
    for k in ta:
        np.testing.assert_array_equal(ta[k], tb[k])
    assert tb["missing"][9] == 1
    # with the models named, they must be the ones that scored the file
    assert main(["decode", "--scores", str(s), "--models", str(models), "--decoder", "dcs",
                 "--quiet"]) == 0
    other = save_bank(_random_bank(seed=2), tmp_path / "m2",
                      describe_features("hog", SegmentParams()), storage="dense")
    capsys.readouterr()
    assert main(["decode", "--scores", str(s), "--models", str(other), "--decoder",
                 "dcs"]) == 2
    err = capsys.readouterr().err
    assert "another classifier bank" in err and "scores.npz" in err
    assert main(["decode", "--decoder", "dcs"]) == 2
    assert "--scores" in capsys.readouterr().err


@pytest.mark.slow
def test_scenario_scored_while_streaming_gives_the_in_memory_records(bank, tmp_path):
    from hmmgait.evaluation.outputs import write_scenario_outputs
    from hmmgait.evaluation.scenarios import decode_and_score, prepare_scenario
    from hmmgait.run.scorefile import load_scores

    from dataclasses import replace

    from hmmgait.run.pipeline import extract_features
    from hmmgait.synth.scenarios import generate
    from hmmgait.vision.frames import open_frames

    mem = prepare_scenario("s2", height=10, seed=5, frames=12, progress=False)
    streamed = prepare_scenario("s2", height=10, seed=5, frames=12, progress=False, bank=bank)
    # the streamed path reads the frames as a synth folder stores them (Motion-JPEG,
    # docs/formats.md): the in-memory path is given the same stored frames
    generate("s2", height=10, seed=5, frames=12, rgb=True, progress=False, out=tmp_path / "stored")
    mem = replace(mem, feature_set=extract_features(open_frames(tmp_path / "stored"),
                                                    progress=False))
    assert streamed.feature_set is None and streamed.scored.n_frames == 12
    np.testing.assert_array_equal(mem.missing, streamed.missing)
    decoders = ["dcs", "hmm-smooth"]
    r_mem, d_mem, _ = decode_and_score(mem, bank, decoders)
    r_str, d_str, t_str = decode_and_score(streamed, bank, decoders)
    for a, b in zip(r_mem, r_str):
        a, b = dict(a), dict(b)
        a.pop("scoring_seconds"), b.pop("scoring_seconds")
        a.pop("kernel_seconds"), b.pop("kernel_seconds")
        assert a == b
    for name in decoders:
        np.testing.assert_array_equal(d_mem[name].states, d_str[name].states)
    # the evaluation output holds the scenario's scores in the score-cache format
    write_scenario_outputs(tmp_path, streamed, d_str, t_str)
    back = load_scores(tmp_path / "s2-h10-scores.npz", bank=bank)
    np.testing.assert_array_equal(back.arrays.c4_loss, streamed.scored.arrays.c4_loss)


def test_c64_only_scoring_keeps_no_c4_and_decodes_hmms_alike(bank, folder, tmp_path):
    from hmmgait.run.scorefile import load_scores, save_scores
    from hmmgait.run.streaming import needs_c4

    full = score_frames(folder, bank, progress=False)
    lean = score_frames(folder, bank, progress=False, c4=False)
    assert lean.arrays.c4_loss is None and lean.arrays.c4_log_proba is None
    np.testing.assert_array_equal(lean.arrays.c64_log_proba, full.arrays.c64_log_proba)
    assert not needs_c4("hmm-smooth") and needs_c4("dcs") and needs_c4("cond-viterbi")
    a = decode_scored(full, "hmm-smooth").decoding
    b = decode_scored(load_scores(save_scores(tmp_path / "c64.npz", lean, bank)),
                      "hmm-smooth").decoding
    np.testing.assert_array_equal(a.states, b.states)
    with pytest.raises(ValueError, match="no C4"):
        decode_scored(lean, "cond-viterbi")
