"""``hmmgait decode`` end to end: on drawn frames with a scripted bank, and
the published result on the authors' real frames with their classifiers."""
import numpy as np
import pytest
from PIL import Image

from hmmgait.classify.bank import ClassifierBank
from hmmgait.classify.ecoc import ECOCClassifier
from hmmgait.cli import main
from hmmgait.report.decode_csv import COLUMNS, read_decode_csv, write_decode_csv
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

OVO4 = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                 [0, 0, -1, 0, -1, -1]])


def _advance_bank():
    """A bank whose every C4 always prefers 'advance' (constant scores): DCS
    must then step one pose per observed frame.  Learners are zero vectors
    with biases, shared between models (no memory cost)."""
    W = np.zeros((6, 32292))
    models = []
    for s in range(SS.n_states):
        succ = SS.successors[s]
        order = np.argsort(succ)                     # classes are stored sorted
        # class positions in sorted order; give 'advance' (succ[1]) all wins
        adv_pos = int(np.flatnonzero(order == 1)[0])
        b = np.zeros(6)
        for l in range(6):
            pos = np.flatnonzero(OVO4[:, l] == 1)[0]
            neg = np.flatnonzero(OVO4[:, l] == -1)[0]
            b[l] = 2.0 if pos == adv_pos else (-2.0 if neg == adv_pos else 0.0)
        models.append(ECOCClassifier.from_linear(np.sort(succ), OVO4, W, b))
    return ClassifierBank.from_models(models)


def _frames(tmp_path, n=10, blank=(4,), corrupt=(7,)):
    d = tmp_path / "frames"
    d.mkdir()
    for i in range(1, n + 1):
        rgb = np.full((240, 320, 3), 200, np.uint8)
        if i not in blank:
            rgb[40:200, 140 + i:180 + i] = 20
        p = d / f"frame{i}.jpg"
        if i in corrupt:
            p.write_bytes(b"\xff\xd8 broken")
        else:
            Image.fromarray(rgb).save(p)
    return d


@pytest.fixture
def scripted_bank(monkeypatch):
    bank = _advance_bank()
    monkeypatch.setattr("hmmgait.run.inputs.load_bank", lambda *a, **k: bank)
    return bank


def test_decode_writes_csv_plot_and_keeps_missing_rows(tmp_path, scripted_bank, capsys):
    d = _frames(tmp_path)
    out, png = tmp_path / "run.csv", tmp_path / "run.png"
    rc = main(["decode", str(d), "--matlab-models", "unused", "--decoder", "dcs", "--init-label", "37",
               "--skip-bad-frames", "--out", str(out), "--plot", str(png)])
    assert rc == 0
    tab = read_decode_csv(out)
    assert list(tab) == list(COLUMNS)
    np.testing.assert_array_equal(tab["frame"], np.arange(1, 11))
    np.testing.assert_array_equal(tab["missing"], [0, 0, 0, 1, 0, 0, 1, 0, 0, 0])
    # from label 37 (P5V5) every observed frame advances one pose; missing frames hold
    want, p = [], 5
    for m in tab["missing"]:
        p = p if m else p % 8 + 1
        want.append(p)
    np.testing.assert_array_equal(tab["pose"], want)
    np.testing.assert_array_equal(tab["view"], 5)
    np.testing.assert_array_equal(tab["label"], tab["state"] + 1)
    # Algorithm 2: one unit step per pose change along V5 (+x of the line of
    # sight) turned by the walker's bearing (DESIGN.md): the box's bottom centre
    # is column 160 + i of 320, the default lens a 60° field of view
    f = 160.0 / np.tan(np.radians(30.0))
    bearing = np.degrees(-np.arctan((160.0 + np.arange(1, 11) - 159.5) / f))
    moved = np.r_[0, np.diff(want)] != 0
    np.testing.assert_allclose(tab["x"], np.cumsum(moved * np.cos(np.radians(bearing))),
                               atol=0.02)
    np.testing.assert_allclose(tab["y"], np.cumsum(moved * np.sin(np.radians(bearing))),
                               atol=0.02)
    assert tab["y"][-1] < -0.05                 # the walker is right of the axis: the path turns
    assert png.stat().st_size > 20_000
    text = capsys.readouterr().out
    assert "frame 7: missing" in text and "frame7.jpg" in text
    assert "6.00 binary SVM evaluations" not in text      # missing frames cost nothing
    assert "4.80 binary SVM evaluations per frame" in text


def test_corrupt_frame_without_skip_names_the_file(tmp_path, scripted_bank, capsys):
    d = _frames(tmp_path)
    rc = main(["decode", str(d), "--matlab-models", "unused", "--decoder", "dcs", "--init-label", "37"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "frame7.jpg" in err and "frame 7" in err


def test_bad_arguments_are_one_line_errors(tmp_path, scripted_bank, capsys):
    d = _frames(tmp_path, corrupt=())
    assert main(["decode", str(d), "--matlab-models", "x", "--init-label", "99"]) == 2
    assert "--init-label" in capsys.readouterr().err
    # DCS with no C64 and no init (the default decoder, pf-heading-lag, needs neither)
    assert main(["decode", str(d), "--matlab-models", "x", "--decoder", "dcs"]) == 2
    assert "--init-label" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["decode", str(d), "--matlab-models", "x", "--roi", "1,2,3"])


def test_csv_round_trip_with_confidence(tmp_path):
    from hmmgait.decode.result import Decoding
    from hmmgait.path.trajectory import integrate_states

    states = np.array([36, 37, 37, 38])
    dec = Decoding("hmm-smooth", states, np.array([0, 0, 1, 0], bool),
                   confidence=np.array([0.9, 0.8, 0.5, 0.7]))
    traj = integrate_states(states)
    tab = read_decode_csv(write_decode_csv(tmp_path / "a.csv", dec, traj))
    assert list(tab)[-1] == "confidence"
    np.testing.assert_allclose(tab["confidence"], dec.confidence)
    np.testing.assert_array_equal(tab["pose"], [5, 6, 6, 7])
    np.testing.assert_allclose(np.c_[tab["x"], tab["y"]], traj.xy, atol=1e-6)
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="header"):
        read_decode_csv(tmp_path / "bad.csv")


def _max_run(seq):
    best = run = 1
    for a, b in zip(seq[:-1], seq[1:]):
        run = run + 1 if a == b else 1
        best = max(best, run)
    return best


@pytest.mark.slow
@pytest.mark.reference
def test_published_result_on_the_authors_frames(uav_h10, tmp_path, capsys):
    """DCS from label 37 on the 100 real frames with the authors' 64 C4s."""
    from hmmgait.classify.matlab import load_matlab_bank
    from hmmgait.decode.registry import decode
    from hmmgait.decode.scores import BankScores

    out = tmp_path / "run.csv"
    rc = main(["decode", str(uav_h10 / "frames"), "--matlab-models", str(uav_h10 / "c4"),
               "--decoder", "dcs", "--init-label", "37", "--roi", "100,50,950,660",
               "--out", str(out), "--plot", str(tmp_path / "run.png"), "--quiet"])
    assert rc == 0
    tab = read_decode_csv(out)
    poses, views = tab["pose"], tab["view"]
    assert len(poses) == 100 and not tab["missing"].any()
    adv = np.diff(np.r_[5, poses]) % 8
    assert set(adv.tolist()) <= {0, 1}                 # poses advance in order, one at a time
    changes = int(np.count_nonzero(adv))
    assert changes >= 20                               # ≥ 2.5 gait cycles (8 changes each)
    assert _max_run(poses) <= 10                       # no stall on one pose
    assert views[0] == 5 and views[-1] == 6 and set(views.tolist()) <= {5, 6}
    first_v6 = int(np.flatnonzero(views == 6)[0])
    assert 30 <= first_v6 <= 70                        # "about halfway through"
    assert np.mean(views[-15:] == 6) == 1.0
    assert "6.00 binary SVM evaluations per frame" in capsys.readouterr().out

    # the same features with a y-down orientation convention (bins mirrored,
    # θ → 180° − θ) make DCS stall: this test can tell right from wrong HOG
    from hmmgait.run.pipeline import extract_features
    from hmmgait.vision.segment import SegmentParams

    fs = extract_features(uav_h10 / "frames", SegmentParams(roi=(100, 50, 950, 660)),
                          progress=False)
    bank = load_matlab_bank(uav_h10 / "c4")
    wrong = fs.features.reshape(100, -1, 9)[:, :, ::-1].reshape(100, -1)
    d_wrong = decode("dcs", BankScores(bank, wrong), init_state=36)
    assert _max_run(d_wrong.poses) > 15
    d_right = decode("dcs", BankScores(bank, fs.features), init_state=36)
    np.testing.assert_array_equal(d_right.poses, poses)


def test_unknown_decoder_option_fails_fast_with_the_allowed_list(tmp_path, scripted_bank, capsys):
    d = _frames(tmp_path, corrupt=())
    assert main(["decode", str(d), "--matlab-models", "x", "--decoder", "dcs", "--init-label", "37",
                 "--decoder-option", "bogus=1"]) == 2
    err = capsys.readouterr().err
    assert "bogus" in err and "reinit_every" in err
    out = tmp_path / "q.csv"
    assert main(["decode", str(d), "--matlab-models", "x", "--decoder", "dcs", "--init-label", "37",
                 "--decoder-option", "q=2", "--out", str(out), "--quiet"]) == 0
    assert read_decode_csv(out)["frame"].size == 10
