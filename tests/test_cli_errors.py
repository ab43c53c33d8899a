"""Bad command-line input: one line ``hmmgait <cmd>: error: …`` naming the
argument/file and what was expected, exit code 2, no traceback, and no slow
work done first (the slow parts are replaced by tripwires)."""
import types

import numpy as np
import pytest
from PIL import Image

from hmmgait.cli import main
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS


def run_cli(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:            # argparse usage errors exit through SystemExit
        rc = exc.code
    cap = capsys.readouterr()
    return rc, cap.err


def assert_one_line_error(rc, err, cmd, *needles):
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"hmmgait {cmd}: error: "), err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])


def _tripwire(*a, **k):
    raise AssertionError("the bad argument should have been refused before this point")


@pytest.fixture
def frames(tmp_path):
    d = tmp_path / "frames"
    d.mkdir()
    for i in range(1, 4):
        rgb = np.full((60, 80, 3), 200, np.uint8)
        rgb[10:50, 30:40] = 20
        Image.fromarray(rgb).save(d / f"frame{i}.png")
    return d


@pytest.fixture
def afile(tmp_path):
    p = tmp_path / "afile.txt"
    p.write_text("not a folder")
    return p


@pytest.fixture
def no_decode_work(monkeypatch):
    """decode must fail before loading a bank or touching the frames."""
    monkeypatch.setattr("hmmgait.run.inputs.load_bank", _tripwire)
    monkeypatch.setattr("hmmgait.run.streaming.score_frames", _tripwire)


@pytest.fixture
def stub_bank(monkeypatch):
    """A stand-in bank (only its state space is looked at before decoding)."""
    monkeypatch.setattr("hmmgait.run.inputs.load_bank",
                        lambda *a, **k: types.SimpleNamespace(state_space=SS, n_features=32292))
    monkeypatch.setattr("hmmgait.run.streaming.score_frames", _tripwire)


# ------------------------------------------------------------------ decode
@pytest.mark.parametrize("roi, needle", [
    ("1,2,3", "expected four numbers X,Y,W,H"),
    ("a,b,c,d", "expected four numbers X,Y,W,H"),
    ("1,2,-5,10", "W and height H must be > 0"),
    ("1,2,0,10", "W and height H must be > 0"),    # was accepted: every frame silently missing
])
def test_decode_malformed_roi(frames, roi, needle, no_decode_work, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m", f"--roi={roi}"], capsys)
    assert_one_line_error(rc, err, "decode", "--roi", needle, repr(roi))


@pytest.mark.parametrize("roi", ["500,500,10,10", "-100,-100,50,50"])
def test_decode_roi_outside_the_frames_names_the_frame_size(frames, roi, stub_bank, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m", f"--roi={roi}"], capsys)
    assert_one_line_error(rc, err, "decode", f"--roi {roi}", "lies outside", "frame 1 is 80×60")


def test_decode_roi_partly_inside_is_accepted(frames, stub_bank, capsys):
    # reaches decode_frames (the tripwire) only if the ROI check passed
    with pytest.raises(AssertionError, match="refused before"):
        main(["decode", str(frames), "--models", "m", "--roi=70,50,100,100"])


@pytest.mark.parametrize("label", ["0", "65", "abc", "-1"])
def test_decode_bad_init_label(frames, label, no_decode_work, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m", f"--init-label={label}"], capsys)
    assert_one_line_error(rc, err, "decode", "--init-label", "1…64", label)


def test_decode_malformed_decoder_option(frames, no_decode_work, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m", "--decoder-option", "q"], capsys)
    assert_one_line_error(rc, err, "decode", "--decoder-option", "KEY=VALUE", "'q'")


def test_decode_out_is_a_folder(frames, no_decode_work, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m", "--out", str(frames)], capsys)
    assert_one_line_error(rc, err, "decode", f"--out {frames}", "is a folder")


@pytest.mark.parametrize("flag, name", [("--out", "x.csv"), ("--plot", "x.png")])
def test_decode_output_under_a_file(frames, afile, flag, name, no_decode_work, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m", flag, str(afile / name)], capsys)
    assert_one_line_error(rc, err, "decode", flag, "is a file, not a folder")


def test_decode_plot_with_unknown_image_format(frames, tmp_path, no_decode_work, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m",
                       "--plot", str(tmp_path / "fig.txt")], capsys)
    assert_one_line_error(rc, err, "decode", "--plot", "unsupported image format '.txt'", ".png")


def test_decode_output_parent_not_writable(frames, tmp_path, monkeypatch, no_decode_work, capsys):
    # root ignores file modes, so the permission answer itself is stubbed
    monkeypatch.setattr("hmmgait.commands._checks.os.access", lambda p, mode: False)
    rc, err = run_cli(["decode", str(frames), "--models", "m",
                       "--out", str(tmp_path / "new" / "x.csv")], capsys)
    assert_one_line_error(rc, err, "decode", "--out", "permission denied", str(tmp_path))


def test_decode_models_missing_or_a_file(frames, tmp_path, afile, monkeypatch, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", str(tmp_path / "nope")], capsys)
    assert_one_line_error(rc, err, "decode", "--models", "folder not found", "hmmgait train")
    rc, err = run_cli(["decode", str(frames), "--matlab-models", str(afile)], capsys)
    assert_one_line_error(rc, err, "decode", "--matlab-models", "is a file", "classifier01.mat")


def test_decode_matlab_models_without_classifiers(frames, tmp_path, monkeypatch, capsys):
    d = tmp_path / "notmodels"
    d.mkdir()
    (d / "readme.txt").write_text("x")
    rc, err = run_cli(["decode", str(frames), "--matlab-models", str(d)], capsys)
    assert_one_line_error(rc, err, "decode", str(d), "classifier01.mat")


def test_usage_errors_are_one_line(capsys):
    rc, err = run_cli(["decode"], capsys)
    assert_one_line_error(rc, err, "decode", "FRAMES", "hmmgait decode --help")
    rc, err = run_cli(["nosuchcommand"], capsys)
    assert rc == 2 and err.strip().startswith("hmmgait: error: ") and len(err.strip().splitlines()) == 1


def test_oserror_deep_down_is_one_line(monkeypatch, capsys):
    def boom(args):
        raise PermissionError(13, "Permission denied", "/some/where/x.png")
    monkeypatch.setattr("hmmgait.commands.synth.run", boom)
    rc, err = run_cli(["synth", "--scenario", "s2", "--out", "x"], capsys)
    assert_one_line_error(rc, err, "synth", "/some/where/x.png: Permission denied")


# ---------------------------------------------------------------- evaluate
@pytest.fixture
def no_eval_work(monkeypatch):
    monkeypatch.setattr("hmmgait.sweep.scored.default_models", _tripwire)
    monkeypatch.setattr("hmmgait.evaluation.scenarios.prepare_scenario", _tripwire)


@pytest.mark.parametrize("extra, needles", [
    (["--scenario", "nosuch"], ["--scenario", "'nosuch'", "s2"]),
    (["--scenario", "s2", "--height", "-10"], ["--height", "positive", "-10"]),
    (["--scenario", "s2", "--frames", "0"], ["--frames", "≥ 1"]),
    (["--scenario", "s2", "--decoder-option", "dcs.foo=1"], ["--decoder-option", "'foo'", "q"]),
    (["--scenario", "s2", "--decoder-option", "beam.width=2"], ["beam.width", "not among"]),
    (["--scenario", "s2", "--init-label", "65"], ["--init-label", "1…64"]),
])
def test_evaluate_refuses_before_training_or_rendering(extra, needles, no_eval_work, capsys):
    rc, err = run_cli(["evaluate", "--decoders", "dcs", "--no-progress", *extra], capsys)
    assert_one_line_error(rc, err, "evaluate", *needles)


def test_evaluate_outputs_and_models_checked_first(afile, tmp_path, no_eval_work, capsys):
    base = ["evaluate", "--scenario", "s2", "--decoders", "dcs", "--no-progress"]
    rc, err = run_cli(base + ["--json", str(afile / "r.json")], capsys)
    assert_one_line_error(rc, err, "evaluate", "--json", "is a file, not a folder")
    rc, err = run_cli(base + ["--out", str(afile)], capsys)
    assert_one_line_error(rc, err, "evaluate", "--out", "not a folder")
    rc, err = run_cli(base + ["--models", str(tmp_path / "nope")], capsys)
    assert_one_line_error(rc, err, "evaluate", "--models", "folder not found")


# ------------------------------------------------------------- train/synth
@pytest.fixture
def no_train_work(monkeypatch):
    monkeypatch.setattr("hmmgait.commands.train.load_training_data", _tripwire)


def test_train_data_is_a_file(afile, tmp_path, no_train_work, capsys):
    rc, err = run_cli(["train", "--data", str(afile), "--out", str(tmp_path / "m")], capsys)
    assert_one_line_error(rc, err, "train", "--data", "is a file", "synth folder")


def test_train_out_under_a_file(afile, tmp_path, no_train_work, capsys):
    rc, err = run_cli(["train", "--data", str(tmp_path), "--out", str(afile / "m")], capsys)
    assert_one_line_error(rc, err, "train", "--out", "is a file, not a folder")


def test_train_cnn_features_unavailable(tmp_path, no_train_work, capsys):
    try:
        import hmmgait.vision.cnn  # noqa: F401
        pytest.skip("the CNN extractor exists now")
    except ImportError:
        pass
    rc, err = run_cli(["train", "--data", str(tmp_path), "--features", "cnn",
                       "--out", str(tmp_path / "m")], capsys)
    assert_one_line_error(rc, err, "train", "--features cnn", "--features hog")


def test_synth_out_under_a_file(afile, monkeypatch, capsys):
    monkeypatch.setattr("hmmgait.synth.scenarios.generate", _tripwire)
    rc, err = run_cli(["synth", "--scenario", "s2", "--frames", "2", "--out", str(afile / "s")],
                      capsys)
    assert_one_line_error(rc, err, "synth", "--out", "is a file, not a folder")
    rc, err = run_cli(["synth", "--scenario", "nosuch", "--out", "x"], capsys)
    assert_one_line_error(rc, err, "synth", "--scenario", "'nosuch'")


# ------------------------------------------------------ the authors' frames
def test_decode_corrupt_jpeg_names_the_frame_then_skips_it(uav_h10, tmp_path, capsys):
    d = tmp_path / "frames"
    d.mkdir()
    for i in range(1, 5):
        name = f"frame{i:04d}.jpg"
        src = (uav_h10 / "frames" / name).read_bytes()
        (d / name).write_bytes(np.random.default_rng(0).bytes(3000) if i == 3 else src)
    argv = ["decode", str(d), "--matlab-models", str(uav_h10 / "c4"), "--init-label", "37",
            "--roi", "100,50,950,660", "--quiet"]
    rc, err = run_cli(argv, capsys)
    assert_one_line_error(rc, err, "decode", "frame 3", "frame0003.jpg")
    out = tmp_path / "run.csv"
    rc, err = run_cli(argv + ["--skip-bad-frames", "--out", str(out)], capsys)
    assert rc == 0, err
    rows = [ln.split(",") for ln in out.read_text().splitlines()]
    assert rows[0][:8] == ["frame", "pose", "view", "state", "label", "x", "y", "missing"]
    assert [r[0] for r in rows[1:]] == ["1", "2", "3", "4"]
    assert [r[7] for r in rows[1:]] == ["0", "0", "1", "0"]


# ------------------------------------------- more decode checks before the bank
@pytest.mark.parametrize("extra, needles", [
    (["--threshold", "2"], ["--threshold", "[0, 1]", "got 2"]),
    (["--step", "0"], ["--step", "positive"]),
    (["--elevation", "95"], ["--elevation", "89", "got 95"]),
    (["--decoder", "nosuch"], ["--decoder", "'nosuch'", "hmm-smooth"]),
    (["--decoder", "dcs", "--decoder-option", "foo=1"], ["--decoder-option", "'foo'", "q"]),
])
def test_decode_bad_values_refused_before_the_bank(frames, extra, needles, no_decode_work, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m", *extra], capsys)
    assert_one_line_error(rc, err, "decode", *needles)


def test_decode_frames_given_a_synth_file_or_a_non_video(tmp_path, afile, no_decode_work, capsys):
    sil = tmp_path / "silhouettes.npz"
    sil.write_bytes(b"x")
    rc, err = run_cli(["decode", str(sil), "--models", "m"], capsys)
    assert_one_line_error(rc, err, "decode", str(sil), "FRAMES must be", "pass the folder itself")
    rc, err = run_cli(["decode", str(afile), "--models", "m"], capsys)
    assert_one_line_error(rc, err, "decode", str(afile), "video file, a folder of images")
    assert "pass the folder" not in err


def test_decode_corrupt_frame_without_reference(tmp_path, stub_bank, monkeypatch, capsys):
    """The frame error names frame and file once, and points at --skip-bad-frames."""
    d = tmp_path / "f"
    d.mkdir()
    Image.fromarray(np.full((60, 80, 3), 200, np.uint8)).save(d / "a1.png")
    (d / "a2.png").write_bytes(b"\x89PNG broken")

    def decode_frames(source, *a, **k):
        for _ in source:
            pass
    monkeypatch.setattr("hmmgait.run.streaming.score_frames", decode_frames)
    rc, err = run_cli(["decode", str(d), "--models", "m"], capsys)
    assert_one_line_error(rc, err, "decode", "frame 2", "a2.png", "--skip-bad-frames")


def _random_npz(path):
    path.write_bytes(np.random.default_rng(1).bytes(500))
    return path


def test_random_bytes_bank_npz_is_not_called_pickled_data(frames, tmp_path, capsys):
    from hmmgait.classify.store import save_bank
    from test_decode_cli import _advance_bank

    d = tmp_path / "model"
    save_bank(_advance_bank(), d)
    npz = _random_npz(d / "bank.npz")
    rc, err = run_cli(["decode", str(frames), "--models", str(d)], capsys)
    assert_one_line_error(rc, err, "decode", str(npz), "not an .npz archive", "hmmgait train")
    assert "pickle" not in err


def test_random_bytes_motion_npz(tmp_path, capsys):
    npz = _random_npz(tmp_path / "walk.npz")
    rc, err = run_cli(["synth", "--motion", str(npz), "--out", str(tmp_path / "s")], capsys)
    assert_one_line_error(rc, err, "synth", str(npz), "not an .npz archive", "'joints'")
    assert "pickle" not in err


def test_random_bytes_silhouettes_npz(tmp_path):
    from hmmgait.errors import HmmgaitError
    from hmmgait.synth.io import read_masks

    npz = _random_npz(tmp_path / "silhouettes.npz")
    with pytest.raises(HmmgaitError, match="not an .npz archive") as info:
        read_masks(npz)
    assert "pickle" not in str(info.value) and str(npz) in str(info.value)


def test_bench_json_checked_before_running(afile, monkeypatch, capsys):
    monkeypatch.setattr("hmmgait.commands.bench._run_module", _tripwire)
    rc, err = run_cli(["bench", "--json", str(afile / "b.json"), "--only", "kernels"], capsys)
    assert_one_line_error(rc, err, "bench", "--json", "is a file, not a folder")


def test_demo_out_checked_before_training(afile, monkeypatch, capsys):
    monkeypatch.setattr("hmmgait.run.workflow.train_bank_on_preset", _tripwire)
    rc, err = run_cli(["demo", "--out", str(afile), "--quick"], capsys)
    assert_one_line_error(rc, err, "demo", f"--out {afile}", "not a folder")
    rc, err = run_cli(["demo", "--out", str(afile / "sub"), "--quick"], capsys)
    assert_one_line_error(rc, err, "demo", "--out", "is a file, not a folder")


def test_train_warnings_are_one_line_each(tmp_path, monkeypatch, capsys):
    """A few states without samples: the warning is one line, not Python's file:line + source."""
    import warnings

    import hmmgait.classify.bank as bank_mod

    X = np.random.default_rng(0).normal(size=(8, 5)).astype(np.float32)
    y = np.array([0, 0, 1, 1, 8, 8, 9, 9])
    monkeypatch.setattr("hmmgait.commands.train.load_training_data",
                        lambda *a, **k: (X, y, [], None))

    def fake_fit(self, *a, **k):
        warnings.warn("2 state(s) have fewer than 1 training sample(s)", UserWarning)
        raise ValueError("stop here")        # the fit itself is not what is tested
    monkeypatch.setattr(bank_mod.ClassifierBank, "fit", fake_fit)
    rc, err = run_cli(["train", "--data", str(tmp_path), "--out", str(tmp_path / "m"),
                       "--quiet"], capsys)
    assert rc == 2
    assert err.splitlines() == ["hmmgait train: warning: 2 state(s) have fewer than 1 training "
                                "sample(s)", "hmmgait train: error: stop here"]


def test_synth_warns_when_the_walker_is_too_small_to_segment(tmp_path, capsys):
    from hmmgait.vision.segment import SegmentParams

    rc, err = run_cli(["synth", "--scenario", "s2", "--height", "1e6", "--frames", "2",
                       "--no-rgb", "--out", str(tmp_path / "far")], capsys)
    assert rc == 0
    assert err.startswith("hmmgait synth: warning: the walker covers only")
    assert f"≥ {SegmentParams().min_person_pixels}" in err
    rc, err = run_cli(["synth", "--scenario", "s2", "--height", "10", "--frames", "2",
                       "--no-rgb", "--out", str(tmp_path / "near")], capsys)
    assert rc == 0 and "warning" not in err


def test_unreadable_video_gives_only_our_line_not_ffmpeg_noise(tmp_path):
    """ffmpeg writes straight to fd 2 (and reads its log level once per process), so
    this runs the command in a fresh interpreter."""
    import os
    import subprocess
    import sys

    video = tmp_path / "clip.mp4"
    video.write_bytes(np.random.default_rng(2).bytes(3000))
    env = {k: v for k, v in os.environ.items() if k != "OPENCV_FFMPEG_LOGLEVEL"}
    proc = subprocess.run([sys.executable, "-m", "hmmgait", "decode", str(video), "--models",
                           str(tmp_path)], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.splitlines() == [f"hmmgait decode: error: {video}: OpenCV cannot open "
                                        "this as a video (FRAMES must be a video file, a folder "
                                        "of images or a hmmgait synth folder)"]


@pytest.mark.parametrize("decoder, option, needle", [
    ("hmm-lag", "lag=-3", "lag must be ≥ 0"),
    ("hmm-lag", "lagg=5", "lagg"),                 # decoders taking **options reject it too
    ("pf", "n_particles=abc", "n_particles"),
])
def test_decode_bad_option_values_refused_before_the_bank(frames, decoder, option, needle,
                                                          no_decode_work, capsys):
    rc, err = run_cli(["decode", str(frames), "--models", "m", "--decoder", decoder,
                       "--decoder-option", option], capsys)
    assert_one_line_error(rc, err, "decode", f"--decoder-option for {decoder}", needle)


def test_good_option_values_pass_the_dry_run(frames, stub_bank, capsys):
    with pytest.raises(AssertionError, match="refused before"):     # reached decode_frames
        main(["decode", str(frames), "--models", "m", "--decoder", "hmm-lag",
              "--decoder-option", "lag=50"])


def test_evaluate_bad_option_value_refused_before_training(no_eval_work, capsys):
    rc, err = run_cli(["evaluate", "--scenario", "s2", "--decoders", "beam",
                       "--decoder-option", "beam.width=0", "--no-progress"], capsys)
    assert_one_line_error(rc, err, "evaluate", "--decoder-option for beam", "width")
