"""Decoding a collection of videos (hmmgait.sweep.collection, `decode V1 V2 …`):
inputs expanded from paths, folders and .txt lists with clear errors; one
output folder per video, identical whatever runs it (serially, in processes,
on Dask); a re-run after a crash or a killed worker decodes only the videos
whose outputs are missing or damaged; score files reused by other decoders."""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from _collection_fixtures import (random_bank, save_random_bank, save_random_cnn_bank,
                                  two_walkers, walk_frames, write_mp4)
from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
from hmmgait.sweep import collection
from hmmgait.sweep.collection import expand_inputs, is_collection, read_list, run_collection

ROOT = Path(__file__).resolve().parent.parent


def _digests(out: Path) -> dict:
    """SHA-256 of every per-video output (summary.* and the state folder excluded)."""
    return {p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.glob("*/*")) if not p.parent.name.startswith(".")}


# the blob videos are one untracked person each: the authors' segmentation
THRESHOLD = {"segment": "threshold"}


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    d = tmp_path_factory.mktemp("videos")
    # lengths differ, so the videos finish at different times on a cluster
    for k, n in enumerate([12, 60, 60]):
        write_mp4(d / f"walk{k}.mp4", walk_frames(n, seed=k, blank=(5,)))
    return d


@pytest.fixture()
def memory_bank(monkeypatch):
    """The bank in this process (serial runs only: workers load banks from disk)."""
    bank = random_bank(0)
    monkeypatch.setattr(collection, "load_bank_spec", lambda spec: bank)
    return bank


# ------------------------------------------------------------------ inputs
def test_txt_list_comments_relative_paths_and_a_missing_file_named_with_its_line(tmp_path,
                                                                                 videos):
    lst = tmp_path / "lists" / "videos.txt"
    lst.parent.mkdir()
    lst.write_text(f"# the survey\n{videos / 'walk0.mp4'}\n\n"
                   f"../../{videos.name}/walk1.mp4   # relative to the list\n")
    os.symlink(videos, tmp_path / videos.name)
    got = read_list(lst)
    assert [(p.name, n) for p, n in got] == [("walk0.mp4", 2), ("walk1.mp4", 4)]
    assert [v.name for v in expand_inputs([lst])] == ["walk0", "walk1"]
    lst.write_text(f"{videos / 'walk0.mp4'}\nnot-there.mp4\n")
    with pytest.raises(HmmgaitError, match=r"videos\.txt, line 2: not-there\.mp4 not found"):
        expand_inputs([lst])
    (tmp_path / "empty.txt").write_text("# nothing\n\n")
    with pytest.raises(HmmgaitError, match="names no input"):
        read_list(tmp_path / "empty.txt")


def test_folders_of_videos_synth_folders_and_clashing_names(tmp_path, videos):
    assert is_collection([videos]) and is_collection(["a", "b"])
    assert not is_collection([videos / "walk0.mp4"])
    synth = tmp_path / "s2-h10"
    (synth / "frames").mkdir(parents=True)
    (synth / "frames" / "x.mp4").write_bytes(b"")           # frames/ decides: not a collection
    assert not is_collection([synth])
    got = expand_inputs([videos, synth, videos / "walk1.mp4"])     # duplicate dropped
    assert [v.name for v in got] == ["walk0", "walk1", "walk2", "s2-h10"]
    other = tmp_path / "elsewhere"
    other.mkdir()
    (other / "walk1.mp4").write_bytes(b"x")
    with pytest.raises(HmmgaitError, match="same output folder walk1/"):
        expand_inputs([videos, other / "walk1.mp4"])
    with pytest.raises(HmmgaitError, match="nope.mp4 not found"):
        expand_inputs([tmp_path / "nope.mp4"])


def test_steps_cadence_and_dominant_view_of_a_hand_made_decoding():
    from hmmgait.decode.result import Decoding
    from hmmgait.path.trajectory import integrate
    from hmmgait.run.sequence import ScoreArrays, ScoredSequence

    # poses 8 1 1 2 3 4 5 5 6 7 8 1 at view 3, then view 4 for two frames:
    # heel strikes entering P1 at t=1 and t=11, entering P5 at t=6 → 3 steps
    poses = np.array([8, 1, 1, 2, 3, 4, 5, 5, 6, 7, 8, 1, 2, 3])
    views = np.array([3] * 12 + [4, 4])
    missing = np.zeros(14, bool)
    missing[[0, 1]] = True                 # two view-3 frames missing: still view 3 by count
    states = SS.index(poses, views)
    dec = Decoding("dcs", states, missing)
    arrays = ScoreArrays(None, None, None, None, np.zeros(64), missing, 6)
    seq = ScoredSequence(arrays, np.arange(1, 15), [None] * 14, [None] * 14, fps=7.0)
    path = integrate(poses, np.zeros(14))
    row = collection.sequence_row(dec, seq, path)
    assert row["steps"] == 3 and row["frames"] == 14 and row["missing"] == 2
    assert row["cadence_steps_per_s"] == pytest.approx(3 / (14 / 7.0))
    assert row["dominant_view"] == 3
    seq = ScoredSequence(arrays, np.arange(1, 15), [None] * 14, [None] * 14, fps=None)
    assert collection.sequence_row(dec, seq, path)["cadence_steps_per_s"] is None
    # a held (standing) stretch over the second P1 entry takes no step there
    held = np.zeros(14, bool)
    held[10:12] = True
    assert collection.sequence_row(dec, seq, integrate(poses, np.zeros(14), hold=held))["steps"] == 2


def test_a_collection_asks_decode_for_every_person_unless_told_otherwise():
    base = dict(input="v.mp4", decoder="dcs", options={}, init_state=36,
                segment={"roi": [1, 2, 3, 4]}, elevation=None, step=1.0,
                skip_bad_frames=False, keep_c4=False)
    req = collection._request(**base, request=None)
    assert req.people == "all" and req.person is None and req.init_label == 37
    assert req.params.roi == (1, 2, 3, 4) and req.progress is False
    req = collection._request(**base, request={"person": 3})
    assert req.people is None and req.person == 3
    assert collection._request(**base, request={"people": 2}).people == 2
    with pytest.raises(ValueError, match="unknown request fields"):
        collection._request(**base, request={"overlay": "x.mp4"})


# ------------------------------------------------------- resume and score files
def test_rerun_decodes_only_missing_or_damaged_videos(tmp_path, videos, memory_bank):
    out = tmp_path / "out"
    first = run_collection([videos], out, decoder="hmm-smooth", request=THRESHOLD,
                   progress=False, log=lambda m: 0)
    assert first.decoded == ["walk0", "walk1", "walk2"] and not first.cached
    ref = _digests(out)
    assert set(ref) == {f"walk{k}/{f}" for k in range(3) for f in ("decode.csv", "result.json")}
    summary = json.loads((out / "summary.json").read_text())["rows"]
    assert [r["frames"] for r in summary] == [12, 60, 60]
    assert [r["missing"] for r in summary] == [1, 1, 1]
    assert all(r["track"] is None and r["status"] == "decoded" for r in summary)
    # a crash mid-video leaves no result.json; a damaged CSV no longer matches its hash
    (out / "walk0" / "result.json").unlink()
    csv = out / "walk2" / "decode.csv"
    csv.write_text(csv.read_text().replace(",", ";", 3))
    again = run_collection([videos], out, decoder="hmm-smooth", request=THRESHOLD,
                   progress=False, log=lambda m: 0)
    assert again.decoded == ["walk0", "walk2"] and again.cached == ["walk1"]
    assert _digests(out) == ref
    # another decoder is another key: everything is decoded again, into the same folders
    third = run_collection([videos], out, decoder="dcs", request=THRESHOLD,
                   progress=False, log=lambda m: 0)
    assert third.decoded == ["walk0", "walk1", "walk2"]
    assert _digests(out) != ref


def test_scores_dir_lets_other_decoders_rerun_without_reading_frames(tmp_path, videos,
                                                                    memory_bank, monkeypatch):
    scores = tmp_path / "scores"
    run_collection([videos], tmp_path / "a", decoder="hmm-smooth", scores_dir=scores,
                   request=THRESHOLD,
                   progress=False, log=lambda m: 0)
    assert sorted(p.name for p in scores.iterdir()) == ["walk0", "walk1", "walk2"]
    assert sorted(p.name for p in (scores / "walk0").iterdir()) == ["decode.npz", "scores.json"]
    direct = tmp_path / "direct"
    run_collection([videos], direct, decoder="cond-viterbi", request=THRESHOLD,
                   progress=False, log=lambda m: 0)

    def no_frames(*a, **k):
        raise AssertionError("frames were read although score files were there")

    monkeypatch.setattr("hmmgait.run.decode_video.decode_video", no_frames)
    from_scores = tmp_path / "b"
    run_collection([videos], from_scores, decoder="cond-viterbi", scores_dir=scores,
                   request=THRESHOLD,
                   progress=False, log=lambda m: 0)
    assert _digests(from_scores) == _digests(direct)


def test_what_is_scored_follows_the_configuration_not_the_name(tmp_path, videos, memory_bank,
                                                                monkeypatch):
    # cadence-smooth needs no C4 … unless its configuration adds the C4s' vote:
    # the task must keep them (it failed with "c4_weight > 0 needs the C4 scores"
    # while the capability was read from the name)
    from hmmgait.decode import registry
    from hmmgait.run import streaming

    asked = []
    real = streaming.score_frames

    def spy(*a, **k):
        asked.append(k["c4"])
        return real(*a, **k)

    # the threshold front end scores through streaming.score_frames (the people
    # front end always keeps the C4s)
    monkeypatch.setattr(streaming, "score_frames", spy)
    quiet = dict(progress=False, log=lambda m: 0, request=THRESHOLD)
    one = [videos / "walk0.mp4"]
    run_collection(one, tmp_path / "plain", decoder="cadence-smooth", **quiet)
    voted = registry.config("cadence-smooth", c4_weight=3.0)
    run_collection(one, tmp_path / "voted", decoder=voted, **quiet)
    run_collection(one, tmp_path / "named", decoder="cadence-smooth",
                   options={"c4_weight": 3.0}, **quiet)
    assert asked == [False, True, True]
    assert _digests(tmp_path / "voted") == _digests(tmp_path / "named")
    assert _digests(tmp_path / "voted") != _digests(tmp_path / "plain")


def test_a_bad_video_fails_alone_and_the_summary_says_so(tmp_path, videos, memory_bank):
    bad = tmp_path / "in"
    bad.mkdir()
    (bad / "broken.mp4").write_bytes(b"not a video at all")
    os.symlink(videos / "walk0.mp4", bad / "walk0.mp4")
    with pytest.raises(HmmgaitError, match=r"1 of 2 videos failed.*broken"):
        run_collection([bad], tmp_path / "out", request=THRESHOLD,
                   progress=False, log=lambda m: 0)
    rows = json.loads((tmp_path / "out" / "summary.json").read_text())["rows"]
    assert [r["video"] for r in rows] == ["broken", "walk0"]
    assert rows[0]["status"].startswith("failed: ") and "OpenCV cannot open" in rows[0]["status"]
    assert rows[1]["status"] == "decoded" and (tmp_path / "out" / "walk0" / "decode.csv").is_file()


def test_failures_are_counted_by_video_even_when_an_error_holds_semicolons(tmp_path, videos,
                                                                         memory_bank):
    d = tmp_path / "in"
    d.mkdir()
    write_mp4(d / "empty.mp4", walk_frames(20, blank=range(20)))   # nobody in it
    os.symlink(videos / "walk1.mp4", d / "walk1.mp4")
    # the people front end's error: "… kept no track; try --segment threshold …"
    with pytest.raises(HmmgaitError, match=r"^1 of 2 videos failed"):
        run_collection([d], tmp_path / "out", progress=False, log=lambda m: 0)
    rows = json.loads((tmp_path / "out" / "summary.json").read_text())["rows"]
    assert rows[0]["video"] == "empty" and "kept no track; try" in rows[0]["status"]
    assert {r["status"] for r in rows[1:]} == {"decoded"}


def test_cli_collection_errors_are_one_line(tmp_path, videos, capsys):
    from hmmgait.cli import main

    lst = tmp_path / "l.txt"
    lst.write_text("missing-video.mp4\n")
    assert main(["decode", str(lst), "--out", str(tmp_path / "o")]) != 0
    assert "l.txt, line 1: missing-video.mp4 not found" in capsys.readouterr().err
    assert main(["decode", str(videos), "--out", str(tmp_path / "o.csv")]) != 0
    assert "writes a folder" in capsys.readouterr().err
    assert main(["decode", str(videos)]) != 0
    assert "needs --out DIR" in capsys.readouterr().err


# ------------------------------------------------------------ several people
@pytest.fixture(scope="module")
def crowd(tmp_path_factory):
    """Two videos of two walkers each (the people front end finds two tracks)."""
    d = tmp_path_factory.mktemp("crowd")
    for k, n in enumerate([36, 28]):
        write_mp4(d / f"pair{k}.mp4", two_walkers(n, seed=k))
    return d


def _heel_strikes(poses, held) -> int:
    """P1 or P5 reached by a forward move of 1-4 poses (every pose passed on the
    way counts, as the path steps through them), none on held (inferred) rows;
    counted here from the CSV."""
    n = 0
    for a, b, h in zip(poses, poses[1:], held[1:]):
        d = (b - a) % 8
        if h or not 1 <= d <= 4:
            continue
        n += sum(1 for k in range(1, d + 1) if (a - 1 + k) % 8 + 1 in (1, 5))
    return n


def test_a_collection_of_several_people_writes_what_decode_people_all_writes(
        tmp_path, crowd, bank_dir, monkeypatch, capsys):
    """Each video's folder holds the per-track CSVs `decode VIDEO --people all
    --out DIR` writes, byte for byte; the summary has one row per video and
    track, its counts those of the CSVs; score files let another decoder
    re-run with the same motion cue and camera without reading frames."""
    import csv as csvmod

    from hmmgait.cli import main

    out = tmp_path / "coll"
    assert main(["decode", str(crowd), "--models", str(bank_dir), "--decoder", "hmm-smooth",
                 "--out", str(out), "--scores-dir", str(tmp_path / "scores"), "--quiet"]) == 0
    rows = json.loads((out / "summary.json").read_text())["rows"]
    for video in ("pair0", "pair1"):
        single = tmp_path / f"single-{video}"
        assert main(["decode", str(crowd / f"{video}.mp4"), "--models", str(bank_dir),
                     "--decoder", "hmm-smooth", "--people", "all", "--out", str(single),
                     "--quiet"]) == 0
        want = sorted(p.name for p in single.glob("track-*.csv"))
        assert len(want) == 2, "the fixture should give two tracks"
        got = sorted(p.name for p in (out / video).glob("*.csv"))
        assert got == want
        for name in want:
            assert (out / video / name).read_bytes() == (single / name).read_bytes()
        mine = [r for r in rows if r["video"] == video]
        assert [f"track-{r['track']}.csv" for r in mine] == want
        for r in mine:
            with open(out / video / f"track-{r['track']}.csv") as f:
                table = list(csvmod.DictReader(f))
            assert r["frames"] == len(table)
            assert r["missing"] == sum(int(t["missing"]) for t in table)
            assert r["steps"] == _heel_strikes([int(t["pose"]) for t in table],
                                               [t["inferred"] == "1" for t in table])
            assert r["decoder"] == "hmm-smooth" and r["status"] == "decoded"
    capsys.readouterr()

    def no_frames(*a, **k):
        raise AssertionError("frames were read although score files were there")

    direct = tmp_path / "direct"
    assert main(["decode", str(crowd), "--models", str(bank_dir), "--decoder", "pf-heading-lag",
                 "--out", str(direct), "--quiet"]) == 0
    monkeypatch.setattr("hmmgait.run.decode_video.decode_video", no_frames)
    again = tmp_path / "from-scores"
    assert main(["decode", str(crowd), "--models", str(bank_dir), "--decoder", "pf-heading-lag",
                 "--out", str(again), "--scores-dir", str(tmp_path / "scores"), "--quiet"]) == 0
    assert _digests(again) == _digests(direct)
    assert len([k for k in _digests(direct) if k.endswith(".csv")]) == 4


# ------------------------------------------------------------ parallel runs
@pytest.fixture(scope="module")
def bank_dir(tmp_path_factory):
    return save_random_bank(tmp_path_factory.mktemp("bank") / "bank")


@pytest.mark.slow
def test_cli_serial_and_two_workers_write_identical_outputs(tmp_path, videos, bank_dir, capsys):
    from hmmgait.cli import main

    for name, extra in (("serial", []), ("two", ["--workers", "2"])):
        assert main(["decode", str(videos), "--models", str(bank_dir), "--decoder", "hmm-smooth",
                     "--out", str(tmp_path / name), "--segment", "threshold", "--quiet",
                     *extra]) == 0
    assert "3 videos (3 decoded, 0 already done)" in capsys.readouterr().out
    assert _digests(tmp_path / "serial") == _digests(tmp_path / "two")
    assert len(_digests(tmp_path / "two")) == 6


@pytest.mark.slow
def test_dask_run_with_a_killed_worker_resumes_to_the_serial_outputs(tmp_path, videos, bank_dir):
    distributed = pytest.importorskip("distributed")
    quiet = lambda m: 0  # noqa: E731
    ref = tmp_path / "serial"
    run_collection([videos], ref, models=bank_dir, decoder="hmm-smooth", request=THRESHOLD,
                   progress=False, log=quiet)
    out = tmp_path / "dask"
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
    try:
        client = distributed.Client(cluster)
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        driver = subprocess.Popen(
            [sys.executable, "-m", "hmmgait", "decode", str(videos), "--models", str(bank_dir),
             "--decoder", "hmm-smooth", "--out", str(out), "--dask", cluster.scheduler_address,
             "--segment", "threshold", "--quiet"], env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 300
        while not list(out.glob("*/result.json")):
            assert driver.poll() is None, "the driver ended before any video was decoded"
            assert time.monotonic() < deadline, "no video decoded in 300 s"
            time.sleep(0.05)
        pids = client.run(os.getpid)                 # {worker address: pid}
        os.kill(next(iter(pids.values())), signal.SIGKILL)   # a worker dies mid-run …
        driver.kill()                                        # … and so does the driver
        driver.wait()
        # a task already running on the surviving worker still finishes (its
        # outputs are complete or absent, never half-written): wait for the
        # cluster to be idle before looking at what is done
        def busy(dask_scheduler):
            return len(dask_scheduler.tasks)

        def running(dask_worker):
            # a task whose client left is "cancelled" but its thread runs on
            # (and may still write its outputs) until it returns: it stays in
            # the worker's task table until then
            return len(dask_worker.state.tasks)

        deadline = time.monotonic() + 120
        live = lambda: client.run(running, on_error="ignore").values()  # noqa: E731 (dead one skipped)
        while time.monotonic() < deadline and (client.run_on_scheduler(busy) or any(live())):
            time.sleep(0.2)
        client.wait_for_workers(2, timeout=120)              # the nanny restarts the dead one
        done = {p.parent.name for p in out.glob("*/result.json")}
        if done == {"walk0", "walk1", "walk2"}:
            pytest.skip("every video finished before the kill took effect (a very fast machine)")
        assert done, "no output survived"
        again = run_collection([videos], out, models=bank_dir, decoder="hmm-smooth",
                               dask=cluster.scheduler_address, request=THRESHOLD,
                                 progress=False, log=quiet)
        client.close()
    finally:
        cluster.close()
    assert sorted(again.cached) == sorted(done)
    assert sorted(again.decoded) == sorted({"walk0", "walk1", "walk2"} - done)
    assert _digests(out) == _digests(ref)
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert {r["video"]: r["status"] for r in rows} == {
        v: ("cached" if v in done else "decoded") for v in ("walk0", "walk1", "walk2")}


@pytest.mark.slow
def test_a_cnn_bank_collection_in_two_workers_equals_decode_of_each_video(tmp_path, videos):
    """A CNN bank's workers load its CNN from the model folder (no pickled
    model crosses to them); each video's CSV is `decode VIDEO`'s; the people
    front end's refusal of CNN banks reaches the summary."""
    from hmmgait.cli import main

    models = save_random_cnn_bank(tmp_path / "cnn-bank")
    out = tmp_path / "coll"
    assert main(["decode", str(videos), "--models", str(models), "--decoder", "hmm-smooth",
                 "--segment", "threshold", "--workers", "2", "--out", str(out),
                 "--quiet"]) == 0
    for k in range(3):
        single = tmp_path / f"walk{k}.csv"
        assert main(["decode", str(videos / f"walk{k}.mp4"), "--models", str(models),
                     "--decoder", "hmm-smooth", "--segment", "threshold", "--out", str(single),
                     "--quiet"]) == 0
        assert (out / f"walk{k}" / "decode.csv").read_bytes() == single.read_bytes()
    with pytest.raises(HmmgaitError, match="HOG banks only"):
        run_collection([videos / "walk0.mp4", videos / "walk1.mp4"], tmp_path / "auto",
                       models=models, decoder="dcs", progress=False, log=lambda m: 0)


def test_a_synth_folder_with_its_frames_video_is_one_input_not_a_collection(tmp_path):
    """A synth folder stores its frames as frames.avi: it is one video, not a
    folder of videos."""
    from hmmgait.sweep.collection import expand_inputs, is_collection

    d = tmp_path / "walk"
    d.mkdir()
    for name in ("labels.csv", "silhouettes.npz", "frames.avi"):
        (d / name).write_bytes(b"x")
    other = tmp_path / "videos"
    other.mkdir()
    (other / "a.avi").write_bytes(b"x")
    (other / "b.avi").write_bytes(b"x")
    assert not is_collection([d])
    assert is_collection([other])
    assert [i.path.name for i in expand_inputs([d])] == ["walk"]
