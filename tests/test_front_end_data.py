"""The front-end training source (run/front_end_data.py): what the people front
end cuts from rendered scenes, with the labels of the person each cut is."""
from __future__ import annotations

import numpy as np
import pytest

from hmmgait.run.front_end_data import (FrontEndDataParams, front_end_samples,
                                        match_observation, scene_samples, select_per_class)
from hmmgait.synth.crowd import make_scene, make_training_scene
from hmmgait.vision.people import FrameObservations, PersonObservation


def test_match_observation_takes_the_overlapping_person_and_refuses_the_rest():
    truth = np.array([[100, 100, 40, 100], [300, 100, 40, 100], [np.nan] * 4], float)
    assert match_observation((102, 98, 40, 104), truth) == (0, None)
    assert match_observation((298, 100, 44, 100), truth) == (1, None)
    # nobody there (clutter, a shadow): no label
    assert match_observation((600, 300, 40, 100), truth) == (None, "unmatched")
    # a box over half of someone: IoU < 0.5
    assert match_observation((100, 100, 40, 45), truth) == (None, "unmatched")
    # two people side by side in one box: the first overlaps it well, the second too
    pair = np.array([[100, 100, 40, 100], [130, 100, 40, 100]], float)
    assert match_observation((100, 100, 60, 100), pair) == (None, "ambiguous")
    # nobody in view
    assert match_observation((1, 1, 5, 5), np.full((2, 4), np.nan)) == (None, "unmatched")


def _crop(mask, box):
    x, y, w, h = box
    return mask[y:y + h, x:x + w]


def _truth_observations(scene, frames):
    """Observations as a perfect front end would give them: every walking person's own
    box and clean mask (for the labels), plus, at frame ``frames[0]``, a box on empty
    ground and a predicted box (no mask)."""
    tr = scene.truth()
    out = []
    for t in frames:
        people = []
        for k in range(len(scene.people)):
            if not np.isfinite(tr.boxes[t, k, 0]) or tr.visible[t, k] < 0.99:
                continue
            box = tuple(int(v) for v in tr.boxes[t, k])
            people.append(PersonObservation(k + 1, box, _crop(scene.person_mask(k, t), box),
                                            (0.0, 0.0)))
        if t == frames[0]:
            W, H = scene.image_size
            fake = np.zeros((60, 25), bool)
            fake[5:55, 5:20] = True
            people.append(PersonObservation(90, (2, H - 62, 25, 60), fake, (0.0, 0.0)))
            box = people[0].box
            people.append(PersonObservation(91, box, None, (0.0, 0.0), predicted=True))
        out.append(FrameObservations(t, t + 1, t / 30.0, tuple(people)))
    return out


def test_labels_are_the_matched_persons_and_no_match_is_dropped():
    scene = make_scene("crowd", 20, seed=3, image_size=(960, 540), n_people=3, n_standing=0)
    frames = list(range(0, 20, 4))
    obs = _truth_observations(scene, frames)
    imgs, states, person, frame, boxes, counts = scene_samples(scene, observations=obs)
    n_real = sum(1 for fo in obs for p in fo.people if p.track_id < 90)
    assert counts["observed"] == n_real + 2
    assert counts["unmatched"] == 1 and counts["predicted"] == 1
    assert len(states) + counts["no_silhouette"] == n_real and len(states) > 5
    assert imgs.shape == (len(states), 160, 96) and imgs.dtype == np.uint8
    for s, k, t, b in zip(states, person, frame, boxes):
        # the person's own labels (not the truth table the code reads)
        assert s == scene.people[k - 1].labels["state"][t]
        assert tuple(b) != (2, scene.image_size[1] - 62, 25, 60)
    # no standing person in this scene, so nothing was dropped for it
    assert counts["standing"] == 0


def test_standing_person_is_dropped_not_labelled():
    scene = make_scene("crowd", 90, seed=5, image_size=(960, 540), n_people=2, n_standing=1)
    tr = scene.truth()
    stand = np.flatnonzero(tr.activity[:, 0] == "standing")
    assert stand.size
    t = int(stand[len(stand) // 2])
    obs = _truth_observations(scene, [t])
    _, states, person, frame, _, counts = scene_samples(scene, observations=obs)
    seen0 = any(p.track_id == 1 for p in obs[0].people)
    assert counts["standing"] == int(seen0)
    assert 1 not in person.tolist()


def test_real_front_end_cuts_carry_their_persons_labels():
    """The real front end on a small training scene: each kept cut is, by the
    rendered label image, mostly the person it is labelled as."""
    scene = make_training_scene(0, 1, 60)
    imgs, states, person, frame, boxes, counts = scene_samples(scene)
    assert len(states) > 20
    for s, k, t, (x, y, w, h) in list(zip(states, person, frame, boxes))[::5]:
        lab = scene.label_image(int(t))[y:y + h, x:x + w]
        ids, n = np.unique(lab[lab > 0], return_counts=True)
        assert ids[np.argmax(n)] == k
        assert s == scene.people[k - 1].labels["state"][t]


def test_select_per_class_caps_and_spreads_over_people():
    states = np.array([0] * 10 + [1] * 3 + [2] * 6)
    groups = np.array([7] * 8 + [8] * 2 + [7] * 3 + [1, 2, 3, 1, 2, 3])
    pick = select_per_class(states, groups, 4, seed=0, n_states=4)
    assert np.bincount(states[pick], minlength=4).tolist() == [4, 3, 4, 0]
    # class 0: person 8's two samples are taken before person 7's third and fourth
    assert sorted(groups[pick][states[pick] == 0].tolist()) == [7, 7, 8, 8]
    assert set(groups[pick][states[pick] == 2].tolist()) == {1, 2, 3}
    np.testing.assert_array_equal(pick, select_per_class(states, groups, 4, seed=0, n_states=4))
    assert len(select_per_class(states, groups, None)) == len(states)


def test_training_scenes_are_deterministic_and_vary():
    a, b = make_training_scene(3, 2, 5), make_training_scene(3, 2, 5)
    np.testing.assert_array_equal(a.frame(4), b.frame(4))
    assert a.info == b.info
    infos = [make_training_scene(0, i, 2).info for i in range(12)]
    assert len({i["ground"] for i in infos}) > 1 and len({i["scenario"] for i in infos}) == 2
    assert any(i["jpeg_quality"] for i in infos) and any(i["blur_sigma"] > 0 for i in infos)
    # training scenes are never test scenes
    assert all(i["seed"] >= 1_000_000 for i in infos)


def test_blur_and_jpeg_change_the_frame_but_not_the_default_scene():
    plain = make_scene("crowd", 3, seed=0, image_size=(320, 180))
    again = make_scene("crowd", 3, seed=0, image_size=(320, 180), blur_sigma=0.0)
    np.testing.assert_array_equal(plain.frame(1), again.frame(1))
    soft = make_scene("crowd", 3, seed=0, image_size=(320, 180), blur_sigma=1.0, jpeg_quality=40)
    f0, f1 = plain.frame(1).astype(float), soft.frame(1).astype(float)
    assert 0.5 < np.abs(f0 - f1).mean() < 20
    # blur lowers the high-frequency energy (the grout lines, the noise)
    assert np.abs(np.diff(f1, axis=1)).mean() < np.abs(np.diff(f0, axis=1)).mean()
    with pytest.raises(ValueError, match="jpeg_quality"):
        make_scene("crowd", 3, seed=0, jpeg_quality=0)


@pytest.mark.slow
def test_same_seed_same_data():
    p = FrontEndDataParams(n_scenes=2, frames=45, per_class=3)
    a = front_end_samples(7, p, progress=False, log=lambda *x: None)
    b = front_end_samples(7, p, progress=False, log=lambda *x: None)
    assert len(a) > 0
    np.testing.assert_array_equal(a.images, b.images)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.dropped == b.dropped
    assert np.bincount(a.states).max() <= 3


def test_saved_samples_round_trip_and_refuse_other_settings(tmp_path):
    from hmmgait.run.front_end_data import load_samples, save_samples

    p = FrontEndDataParams(n_scenes=1, frames=30, per_class=None)
    a = front_end_samples(2, p, progress=False, log=lambda *x: None)
    f = tmp_path / "s.npz"
    save_samples(f, a, 2, p)
    b = load_samples(f, 2, p)
    np.testing.assert_array_equal(a.images, b.images)
    np.testing.assert_array_equal(a.frame, b.frame)
    assert b.dropped == a.dropped
    with pytest.raises(ValueError, match="s.npz.*seed"):
        load_samples(f, 3, p)
    with pytest.raises(ValueError, match="params"):
        load_samples(f, 2, FrontEndDataParams(n_scenes=2, frames=30, per_class=None))
    # a smaller selection is taken from the file, class by class
    c = load_samples(f, 2, FrontEndDataParams(n_scenes=1, frames=30, per_class=1))
    assert np.bincount(c.states).max() == 1
    assert set(c.states.tolist()) == set(a.states.tolist())
    f2 = tmp_path / "s2.npz"
    save_samples(f2, c, 2, FrontEndDataParams(n_scenes=1, frames=30, per_class=1))
    with pytest.raises(ValueError, match="at most 1 samples a class"):
        load_samples(f2, 2, FrontEndDataParams(n_scenes=1, frames=30, per_class=2))


def _tripwire(*a, **k):
    raise AssertionError("the bad argument should have been refused before this point")


@pytest.mark.parametrize("extra, needles", [
    (["--masks", "front-end", "--data", "."], ["--masks front-end", "drop --data"]),
    (["--masks", "clean"], ["--masks clean needs --data"]),
    (["--masks", "both"], ["--masks both needs --data"]),
    (["--masks", "front-end", "--front-end-scenes", "0"], ["--front-end-scenes", "≥ 1"]),
])
def test_train_masks_arguments_are_checked_first(extra, needles, tmp_path, monkeypatch, capsys):
    from hmmgait.cli import main
    monkeypatch.setattr("hmmgait.commands.train.load_training_data", _tripwire)
    monkeypatch.setattr("hmmgait.run.front_end_data.load_front_end_data", _tripwire)
    rc = main(["train", "--out", str(tmp_path / "m"), *extra])
    err = capsys.readouterr().err
    assert rc == 2, err
    line = err.strip().splitlines()
    assert len(line) == 1 and line[0].startswith("hmmgait train: error: "), err
    for n in needles:
        assert n in line[0], (n, line[0])


@pytest.mark.slow
def test_train_front_end_masks_end_to_end(tmp_path, monkeypatch):
    """``train --masks front-end`` fits a bank on the front-end source and says so."""
    import json

    import hmmgait.run.front_end_data as fed
    from hmmgait.cli import main

    real = fed.load_front_end_data

    def small(seed, params, features, progress, log, samples_file=None):
        # every state needs samples for the bank: tile a small real source over them
        X, y, per, seg = real(seed, FrontEndDataParams(n_scenes=1, frames=40, per_class=None),
                              features, progress, log)
        reps = int(np.ceil(64 * 3 / len(y)))
        X = np.tile(X, (reps, 1))[:64 * 3]
        y = np.repeat(np.arange(64), 3)
        return X, y, per, seg

    monkeypatch.setattr(fed, "load_front_end_data", small)
    out = tmp_path / "m"
    assert main(["train", "--masks", "front-end", "--out", str(out), "--quiet",
                 "--calibration-fraction", "0"]) == 0
    rep = json.loads((out / "training_report.json").read_text())
    assert rep["data"][-1]["source"] == "front-end"
    assert rep["data"][-1]["dropped"]["observed"] > 0


def test_scene_track_errors_of_a_perfect_front_end_equal_the_clean_masks():
    """Observations that are each person's own clean mask in its own box: every
    track is its person and its errors are the clean run's, decoder by decoder."""
    from hmmgait.bench._timing import random_bank
    from hmmgait.evaluation.tracking import scene_track_errors

    scene = make_scene("crowd", 40, seed=3, image_size=(960, 540), n_people=3, n_standing=0)
    tr = scene.truth()
    obs = []
    for t in range(len(scene)):
        people = []
        for k in range(len(scene.people)):
            if np.isfinite(tr.boxes[t, k, 0]):
                box = tuple(int(v) for v in tr.boxes[t, k])
                people.append(PersonObservation(k + 1, box, _crop(scene.person_mask(k, t), box),
                                                tuple(tr.foot_xy[t, k])))
        obs.append(FrameObservations(t, t + 1, t / 30.0, tuple(people)))
    got = scene_track_errors(scene, random_bank(), ("c64", "dcs"), observations=obs)
    for d in ("c64", "dcs"):
        rows = got[d]["tracks"]
        assert rows, d
        for r in rows:
            assert r["track"] == r["person"]
            for f in ("e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te"):
                assert r[f] == pytest.approx(r[f"clean_{f}"]), (d, r)
        assert got[d]["weighted_mean"]["scored_rows"] == sum(r["scored_rows"] for r in rows)
