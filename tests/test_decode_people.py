"""``hmmgait decode VIDEO`` with the people front end (issue 19), on a scripted
``score_people``: the tracks table, one decode CSV per person, standing rows
and long gaps that do not step, clear failures, the help text.

The front end itself (hmmgait.run.people) is another module's job; here it is
replaced by a fake with the agreed signature, so these tests check the wiring
behind the seam (run/sequence.ScoredSequence) against hand-computed answers.
"""
import csv
import sys
import types

import numpy as np
import pytest

from hmmgait.cli import main
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.report.decode_csv import read_decode_csv
from hmmgait.run.sequence import ScoreArrays, ScoredSequence
from hmmgait.vision.people import TrackSummary

cv2 = pytest.importorskip("cv2")

FPS = 25.0
TRACK_HEADER = ("track,frame,time_s,x,y,w,h,foot_x,foot_y,activity,pose,view,label,"
                "heading_deg,confidence,inferred")


def _video(path, n=40, size=(320, 240)):
    w, h = size
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (w, h))
    for i in range(n):
        vw.write(np.full((h, w, 3), 200, np.uint8))
    vw.release()
    return path


def _sequence(track_id, frames, path_states, missing=(), activity=None, x0=10):
    """A scored track whose evidence prefers ``path_states`` (every frame):
    C4 'advance' wins at every step (loss 0 vs 2), the C64 peaks on the path."""
    T = len(frames)
    missing = np.isin(np.arange(T), list(missing))
    c4_loss = np.full((T, SS.n_states, 4), 2.0)
    c4_loss[:, :, 1] = 0.0                                   # advance
    c64_lp = np.full((T, SS.n_states), np.log(0.2 / 63))
    c64_lp[np.arange(T), path_states] = np.log(0.8)
    c4_loss[missing] = 0.0
    c64_lp[missing] = 0.0
    arrays = ScoreArrays(c4_loss=c4_loss, c4_log_proba=None, c64_loss=-c64_lp,
                         c64_log_proba=c64_lp, class_log_prior=np.full(64, -np.log(64)),
                         missing=missing, c4_learners=6, c64_learners=2016)
    frames = np.asarray(frames)
    boxes = [None if m else (x0 + t, 5, 12, 40) for t, m in enumerate(missing)]
    act = None if activity is None else np.asarray(activity)
    return ScoredSequence(arrays=arrays, frame_numbers=frames,
                          reasons=["occluded" if m else None for m in missing], bboxes=boxes,
                          fps=FPS, times_s=(frames - 1) / FPS, track_id=track_id,
                          activity=act,
                          foot_xy=np.array([[x0 + t + 6.0, 45.0] for t in range(T)]))


def _summary(seq):
    act = (seq.activity if seq.activity is not None else np.full(seq.n_frames, "walking"))
    return TrackSummary(track_id=seq.track_id, indices=seq.frame_numbers - 1,
                        boxes=np.array([b if b else (np.nan,) * 4 for b in seq.bboxes], float),
                        foot_xy=seq.foot_xy, predicted=seq.missing.copy(), activity=act)


def _advancing(start, T):
    """States from ``start`` advancing one pose a frame, same view (DCS's path
    when 'advance' always wins)."""
    out, s = [], start
    for _ in range(T):
        s = int(SS.successors[s][1])
        out.append(s)
    return np.array(out)


@pytest.fixture
def two_people(monkeypatch):
    """Track 1: 20 frames walking (frames 3–22); track 2: 30 frames (5–34),
    standing on its rows 10–24 (and so fewer walking frames than track 1: 15)."""
    t1 = _sequence(1, np.arange(3, 23), _advancing(36, 20))
    act2 = np.array(["walking"] * 10 + ["standing"] * 15 + ["walking"] * 5)
    t2 = _sequence(2, np.arange(5, 35), _advancing(36, 30), activity=act2, x0=50)
    calls = []

    def score_people(source, bank, *, people_params=None, segment_params=None,
                     features="hog", progress=False):
        calls.append(features)
        return [t1, t2], [_summary(t1), _summary(t2)]

    mod = types.ModuleType("hmmgait.run.people")
    mod.score_people = score_people
    monkeypatch.setitem(sys.modules, "hmmgait.run.people", mod)
    bank = types.SimpleNamespace(state_space=SS, has_c64=True)
    monkeypatch.setattr("hmmgait.run.inputs.load_bank", lambda *a, **k: bank)
    return t1, t2, calls


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_tracks_table_for_every_person(tmp_path, two_people, capsys):
    t1, t2, calls = two_people
    video = _video(tmp_path / "clip.avi")
    tracks = tmp_path / "tracks.csv"
    assert main(["decode", str(video), "--decoder", "dcs", "--init-label", "37",
                 "--tracks", str(tracks), "--quiet"]) == 0
    assert calls == ["hog"]                        # auto is the default for a video
    rows = _rows(tracks)
    assert ",".join(rows[0]) == TRACK_HEADER
    body = rows[1:]
    assert [r[0] for r in body] == ["1"] * 20 + ["2"] * 30        # every person, by track
    assert [int(r[1]) for r in body] == list(range(3, 23)) + list(range(5, 35))
    np.testing.assert_allclose([float(r[2]) for r in body],
                               np.r_[np.arange(2, 22), np.arange(4, 34)] / FPS, atol=1e-4)
    # the box and foot point of track 1's third row: (x0 + 2, 5, 12, 40), foot (18, 45)
    r = body[2]
    assert r[3:9] == ["12", "5", "12", "40", "18.0", "45.0"]
    # DCS from label 37 (P5 V5), advance every frame: P6, P7, P8, P1, …; view V5 → 0°
    want = [(4 + k) % 8 + 1 for k in range(1, 21)]
    assert [int(r[10]) for r in body[:20]] == want
    assert {r[11] for r in body} == {"5"} and {r[13] for r in body} == {"0.00"}
    assert [int(r[12]) for r in body[:20]] == [int(s) + 1 for s in _advancing(36, 20)]
    assert {r[14] for r in body} == {""}           # DCS: no confidence
    assert [r[9] for r in body[20:]] == list(t2.activity)
    assert {r[9] for r in body[:20]} == {"unknown"}     # track 1 carries no activity
    assert {r[15] for r in body} == {"0"}
    out = capsys.readouterr().out
    assert "2 tracks; decoding the longest walking one (track 1)" in out


def test_people_all_writes_one_csv_per_track_and_standing_does_not_step(tmp_path, two_people):
    video = _video(tmp_path / "clip.avi")
    out = tmp_path / "out"
    assert main(["decode", str(video), "--decoder", "dcs", "--init-label", "37",
                 "--people", "all", "--out", str(out), "--quiet"]) == 0
    a, b = read_decode_csv(out / "track-1.csv"), read_decode_csv(out / "track-2.csv")
    assert (out / "track-1.png").stat().st_size > 10_000 and (out / "track-2.png").is_file()
    assert a["frame"].tolist() == list(range(3, 23)) and b["frame"].tolist() == list(range(5, 35))
    # track 1 walks: one unit step per pose change along V5 (+x of the line of
    # sight) turned by the walker's bearing (DESIGN.md): foot point column
    # x0 + t + 6 of 320, the default lens a 60° field of view (the path
    # starts at the first frame's pose, Algorithm 2)
    def bearing(x0, T):
        f = 160.0 / np.tan(np.radians(30.0))
        return -np.arctan((x0 + np.arange(T) + 6.0 - 159.5) / f)

    moved = np.r_[0, np.ones(19)]
    np.testing.assert_allclose(a["x"], np.cumsum(moved * np.cos(bearing(10, 20))), atol=1e-5)
    np.testing.assert_allclose(a["y"], np.cumsum(moved * np.sin(bearing(10, 20))), atol=1e-5)
    # track 2 stands on rows 10–24: the pose is held at the pose of row 9
    # (no step decoded while standing) and the path holds; it steps again
    # after row 25, where the decoder's pose takes over
    adv = np.diff(b["pose"]) % 8
    assert np.all(adv[:9] == 1) and np.all(adv[9:24] == 0) and np.all(adv[25:] == 1)
    assert np.all(b["pose"][10:25] == b["pose"][9])
    # (the decoder's pose at row 25 is row 9's + 16 ≡ row 9's: no change, no step there)
    moved = np.array([0 if t == 0 or 10 <= t <= 25 else 1 for t in range(30)])
    np.testing.assert_allclose(b["x"], np.cumsum(moved * np.cos(bearing(50, 30))), atol=1e-5)
    np.testing.assert_allclose(b["y"], np.cumsum(moved * np.sin(bearing(50, 30))), atol=1e-5)


def test_default_is_the_longest_walking_track_and_person_picks_one(tmp_path, two_people):
    video = _video(tmp_path / "clip.avi")
    one = tmp_path / "one.csv"
    assert main(["decode", str(video), "--decoder", "dcs", "--init-label", "37",
                 "--out", str(one), "--quiet"]) == 0
    assert read_decode_csv(one)["frame"].tolist() == list(range(3, 23))        # track 1
    assert main(["decode", str(video), "--decoder", "dcs", "--init-label", "37",
                 "--person", "2", "--out", str(one), "--quiet"]) == 0
    assert read_decode_csv(one)["frame"].tolist() == list(range(5, 35))
    assert main(["decode", str(video), "--decoder", "dcs", "--init-label", "37",
                 "--people", "1", "--out", str(one), "--quiet"]) == 0
    assert read_decode_csv(one)["frame"].tolist() == list(range(3, 23))


def test_unknown_person_is_a_one_line_error(tmp_path, two_people, capsys):
    video = _video(tmp_path / "clip.avi")
    assert main(["decode", str(video), "--person", "7", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--person 7" in err[0] and "tracks: 1, 2" in err[0]


def test_a_long_gap_is_inferred_and_holds_a_soft_decoders_path(tmp_path, monkeypatch):
    """40 frames at 25 fps: rows 5–34 missing (1.24 s between observations) are
    inferred, rows 36–38 (0.16 s) are not; hmm-smooth's confidence is NaN
    exactly on the inferred rows and its path does not step there."""
    T = 50
    seq = _sequence(1, np.arange(1, T + 1), _advancing(36, T),
                    missing=list(range(5, 35)) + [36, 37, 38])
    mod = types.ModuleType("hmmgait.run.people")
    mod.score_people = lambda source, bank, **k: ([seq], [_summary(seq)])
    monkeypatch.setitem(sys.modules, "hmmgait.run.people", mod)
    monkeypatch.setattr("hmmgait.run.inputs.load_bank",
                        lambda *a, **k: types.SimpleNamespace(state_space=SS, has_c64=True))
    video = _video(tmp_path / "clip.avi")
    out = tmp_path / "smooth.csv"
    assert main(["decode", str(video), "--decoder", "hmm-smooth", "--out", str(out),
                 "--quiet"]) == 0
    tab = read_decode_csv(out)
    want = np.zeros(T, bool)
    want[5:35] = True
    np.testing.assert_array_equal(tab["inferred"].astype(bool), want)
    np.testing.assert_array_equal(tab["missing"].astype(bool), seq.missing)
    assert np.all(np.isnan(tab["confidence"][want]))
    assert np.all(np.isfinite(tab["confidence"][~want]))
    # the header: DESIGN.md's columns, inferred, then confidence
    assert open(out).readline().strip() == \
        "frame,pose,view,state,label,x,y,missing,inferred,confidence"
    xy = np.c_[tab["x"], tab["y"]]
    assert np.allclose(xy[4:35], xy[4])            # no step while nothing was seen


def test_gap_rows_by_time_and_by_rate():
    from hmmgait.run.holds import gap_rows

    missing = np.zeros(20, bool)
    missing[3:8] = True                     # 5 rows
    # by rate: 6 intervals at 5 fps = 1.2 s > 1 s; at 10 fps 0.6 s
    assert gap_rows(missing, fps=5.0)[3:8].all() and gap_rows(missing, fps=5.0).sum() == 5
    assert not gap_rows(missing, fps=10.0).any()
    # by time: the same rows but a dropped stretch in the timestamps makes it long
    t = np.arange(20) / 10.0
    t[8:] += 1.0
    assert gap_rows(missing, times_s=t, fps=10.0).sum() == 5
    assert not gap_rows(missing).any()      # no time, no rate: nothing can be measured


def test_every_frame_missing_exits_non_zero_with_one_line(tmp_path, monkeypatch, capsys):
    from test_decode_cli import _advance_bank, _frames

    bank = _advance_bank()
    monkeypatch.setattr("hmmgait.run.inputs.load_bank", lambda *a, **k: bank)
    d = _frames(tmp_path, n=4, blank=(), corrupt=())
    rc = main(["decode", str(d), "--matlab-models", "unused", "--roi", "1,1,2,2", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "no person found in any of its 4 frames" in err[0] and "--roi" in err[0]


def test_matlab_folder_given_to_models_suggests_matlab_models(tmp_path, capsys):
    d = tmp_path / "c4"
    d.mkdir()
    (d / "classifier01.mat").write_bytes(b"MATLAB 5.0 MAT-file")
    frames = tmp_path / "f"
    frames.mkdir()
    cv2.imwrite(str(frames / "a1.png"), np.full((40, 30, 3), 200, np.uint8))
    assert main(["decode", str(frames), "--models", str(d), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--matlab-models {d}" in err[0]


def test_without_models_the_default_bank_is_used(tmp_path, monkeypatch):
    from test_decode_cli import _advance_bank, _frames

    used = []

    def default_bank(**k):
        used.append(k)
        return _advance_bank()
    monkeypatch.setattr("hmmgait.run.workflow.default_bank", default_bank)
    d = _frames(tmp_path, n=4, blank=(), corrupt=())
    out = tmp_path / "a.csv"
    assert main(["decode", str(d), "--decoder", "dcs", "--init-label", "37", "--out", str(out),
                 "--quiet"]) == 0
    assert len(used) == 1 and read_decode_csv(out)["pose"].tolist() == [6, 7, 8, 1]


def test_decode_help_lists_every_decoder_with_one_line(capsys):
    from hmmgait.decode.registry import available

    with pytest.raises(SystemExit):
        main(["decode", "--help"])
    text = capsys.readouterr().out
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("decoders (--decoder NAME"))
    listed = [ln.split()[0] for ln in lines[start + 1:] if ln.startswith("  ")]
    assert listed == available()
    assert "default pf-heading-lag" in lines[start]


def test_overlay_draws_every_frame(tmp_path, two_people):
    video = _video(tmp_path / "clip.avi")
    ov = tmp_path / "ov.mp4"
    assert main(["decode", str(video), "--decoder", "dcs", "--init-label", "37",
                 "--overlay", str(ov), "--quiet"]) == 0
    cap = cv2.VideoCapture(str(ov))
    n, drawn = 0, 0
    while True:
        ok, f = cap.read()
        if not ok:
            break
        n += 1
        if n == 10:                               # frame 10: track 1's box (row 7)
            # its left edge at x = 10 + 7 = 17 (red, BGR (40, 40, 230)); grey 200 elsewhere
            drawn = int(np.abs(f[15:40, 16:19].astype(int) - 200).max())
            blank = int(np.abs(f[100:200, 100:200].astype(int) - 200).max())
    cap.release()
    assert n == 40 and drawn > 100 and blank < 30


def test_without_the_people_front_end_auto_falls_back_to_threshold(tmp_path, monkeypatch,
                                                                   capsys):
    from test_decode_cli import _advance_bank

    monkeypatch.setitem(sys.modules, "hmmgait.run.people", None)       # import fails
    bank = _advance_bank()
    monkeypatch.setattr("hmmgait.run.inputs.load_bank", lambda *a, **k: bank)
    path = tmp_path / "walk.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (320, 240))
    for i in range(6):
        f = np.full((240, 320, 3), 200, np.uint8)
        f[40:200, 140 + i:180 + i] = 20                  # one dark person
        vw.write(f)
    vw.release()
    out = tmp_path / "a.csv"
    assert main(["decode", str(path), "--decoder", "dcs", "--init-label", "37",
                 "--out", str(out), "--quiet"]) == 0
    assert "using the threshold segmentation" in capsys.readouterr().out
    tab = read_decode_csv(out)
    assert tab["pose"].tolist() == [6, 7, 8, 1, 2, 3] and not tab["missing"].any()


@pytest.mark.parametrize("extra, needle", [
    (["--people", "0"], "expected 'all' or a number of people"),
    (["--people", "all", "--person", "1"], "not both"),
    (["--people", "all", "--out", "x.csv"], "give a folder"),
    (["--overlay", "x.avi"], "expected an .mp4 file"),
])
def test_people_arguments_refused_before_any_work(tmp_path, extra, needle, monkeypatch, capsys):
    def tripwire(*a, **k):
        raise AssertionError("refused too late")
    monkeypatch.setattr("hmmgait.run.inputs.load_bank", tripwire)
    video = _video(tmp_path / "clip.avi", n=2)
    try:
        rc = main(["decode", str(video), *extra])
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0], err


def test_overlay_trail_breaks_where_the_track_jumps():
    from hmmgait.report.overlay import _add_to_trail

    seg = []
    for p in [(0, 0), (3, 0), (6, 1), (60, 0), (63, 0)]:
        _add_to_trail(seg, p, 80.0)              # half a body: 40 px
    assert [len(s) for s in seg] == [3, 2]
    assert seg[1][0] == (60, 0)
    seg2 = []
    for p in [(0, 0), (9, 0), (18, 0), (30, 0)]:
        _add_to_trail(seg2, p, 0.0)              # no box: a 20 px body at the least → 10 px
    assert [len(s) for s in seg2] == [3, 1]
