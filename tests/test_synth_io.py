"""Synth folders: write → read gives identical arrays; seeds; the train preset; bad input."""
import json
from pathlib import Path

import numpy as np
import pytest

from hmmgait.errors import HmmgaitError
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SP
from hmmgait.synth.io import is_synth_folder, read_labels, read_synth, write_synth
from hmmgait.synth.result import LABEL_COLUMNS
from hmmgait.synth.scenarios import SCENARIOS, generate


def _files(d: Path):
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def s2_small(tmp_path_factory):
    out = tmp_path_factory.mktemp("s2") / "run"
    res = generate("s2", seed=1, out=out, progress=False, frames=6)
    return out, res


def test_folder_layout_and_header(s2_small):
    out, res = s2_small
    assert is_synth_folder(out)
    for name in ("silhouettes.npz", "labels.csv", "camera.json", "meta.json", "preview.png"):
        assert (out / name).is_file(), name
    assert (out / "frames.avi").is_file() and not (out / "frames").exists()
    assert (out / "labels.csv").read_text().splitlines()[0] == ",".join(LABEL_COLUMNS)
    assert (out / "preview.png").stat().st_size < 300_000
    cam = json.loads((out / "camera.json").read_text())
    assert np.asarray(cam["K"]).shape == (3, 3) and cam["image_size"] == [1280, 720]
    assert np.asarray(cam["positions"]).shape == (6, 3)       # drifting UAV: per frame
    with np.load(out / "silhouettes.npz", allow_pickle=False) as d:
        assert set(d.files) == {"boxes", "bits", "shape"}      # person boxes + crops


def test_write_read_roundtrip_is_identical(s2_small, tmp_path):
    out, res = s2_small
    back = read_synth(out)
    assert back.masks.dtype == bool and back.masks.shape == (6, 720, 1280)
    np.testing.assert_array_equal(back.masks, res.masks)
    for c in LABEL_COLUMNS:
        np.testing.assert_array_equal(back.labels[c], res.labels[c])
        assert back.labels[c].dtype == np.asarray(res.labels[c]).dtype or c not in ("frame",)
    # frames are Motion-JPEG: close to the rendered ones, not equal (see synth/io.py)
    a, b = np.asarray(back.frames).astype(int), np.asarray(res.frames).astype(int)
    assert a.shape == b.shape == (6, 720, 1280, 3)
    assert np.sqrt(np.mean((a - b) ** 2)) < 4.0
    np.testing.assert_array_equal(back.frames[4], a[4])          # a seek gives the same frame
    np.testing.assert_array_equal(back.frames[1], a[1])
    np.testing.assert_array_equal(back.camera["K"], np.asarray(res.camera["K"]))
    np.testing.assert_array_equal(back.camera["rotations"], np.asarray(res.camera["rotations"]))
    assert back.fps == res.fps == 30.0
    assert back.info["scenario"] == "s2" and back.info["seed"] == 1
    # and a second write of what was read gives the same bytes
    write_synth(tmp_path / "again", back)
    a, b = _files(out), _files(tmp_path / "again")
    assert a.keys() == b.keys()
    for k in a:
        if k != "preview.png":
            assert a[k] == b[k], k


def test_silhouettes_in_every_frame_and_labels_consistent(s2_small):
    _, res = s2_small
    L = res.labels
    assert np.all(res.masks.any(axis=(1, 2)))
    np.testing.assert_array_equal(L["state"], SP.index(L["pose"], L["view"]))
    np.testing.assert_array_equal(L["label"], L["state"] + 1)
    np.testing.assert_array_equal(L["frame"], np.arange(1, 7))
    assert np.all((L["phase"] >= 0) & (L["phase"] < 1))


def test_same_seed_is_byte_identical_and_another_seed_differs(s2_small, tmp_path):
    out, _ = s2_small
    generate("s2", seed=1, out=tmp_path / "same", progress=False, frames=6)
    generate("s2", seed=2, out=tmp_path / "other", progress=False, frames=6)
    a, b, c = _files(out), _files(tmp_path / "same"), _files(tmp_path / "other")
    assert a == b
    for k in ("silhouettes.npz", "labels.csv", "frames.avi"):
        assert a[k] != c[k], k


def test_rgb_frames_fit_on_disk(s2_small):
    """Scenario 2 (787 frames) must stay under 150 MB: ≤ 190 KB a frame."""
    out, _ = s2_small
    per_frame = (out / "frames.avi").stat().st_size / 6
    assert per_frame < 190_000, per_frame


def test_earlier_png_folders_still_read(s2_small, tmp_path):
    import shutil
    import cv2
    out, res = s2_small
    old = tmp_path / "old"
    shutil.copytree(out, old)
    (old / "frames.avi").unlink()
    (old / "frames").mkdir()
    exact = np.asarray(res.frames)
    for i, f in enumerate(exact):
        cv2.imwrite(str(old / "frames" / f"frame{i + 1:06d}.png"), cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    np.testing.assert_array_equal(np.asarray(read_synth(old).frames), exact)
    from hmmgait.vision.frames import open_frames
    assert [n for n, _, _ in open_frames(old)] == list(range(1, 7))


def test_truncated_run_is_a_prefix_of_the_full_one():
    full = generate("mobo", seed=0, progress=False, rgb=False)
    part = generate("mobo", seed=0, progress=False, rgb=False, frames=10)
    assert len(full) == SCENARIOS["mobo"].n_frames == 35 and len(part) == 10
    np.testing.assert_array_equal(part.masks, full.masks[:10])
    np.testing.assert_array_equal(part.labels["state"], full.labels["state"][:10])


def test_train_prefix_covers_all_classes_masks_only():
    res = generate("train", progress=False, rgb=False, frames=128)
    assert res.frames is None and res.masks.shape == (128, 720, 1280)
    counts = np.bincount(res.labels["state"], minlength=64)
    assert np.all(counts == 2)
    assert np.all(res.masks.any(axis=(1, 2)))


@pytest.mark.slow
def test_train_selection_covers_classes_headings_directions_subjects():
    from hmmgait.synth.scenarios import TRAIN_PER_CLASS
    res = generate("train", progress=False, rgb=False)
    L = res.labels
    assert 0.95 * 64 * TRAIN_PER_CLASS <= len(res) <= 64 * TRAIN_PER_CLASS
    counts = np.bincount(L["state"], minlength=64)
    assert counts.min() >= 0.75 * TRAIN_PER_CLASS
    sel = res.info["selection"]
    assert len(set(sel["subject"])) >= 4 and set(sel["clockwise"]) == {True, False}
    for v in range(1, 9):
        off = (L["heading_deg"][L["view"] == v] - (v - 5) * 45.0 + 180) % 360 - 180
        assert off.min() < -15 and off.max() > 15 and np.all(np.abs(off) <= 22.5)
        hist = np.histogram(off, bins=4, range=(-22.5, 22.5))[0]
        assert hist.min() >= 0.15 * hist.sum()


def test_bad_input_gives_clear_errors(tmp_path, s2_small):
    with pytest.raises(HmmgaitError, match="unknown scenario"):
        generate("nope", progress=False)
    with pytest.raises(HmmgaitError, match="height"):
        generate("s2", height=-1.0, progress=False)
    with pytest.raises(HmmgaitError, match="not found"):
        read_synth(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(HmmgaitError, match="silhouettes.npz is missing"):
        read_synth(tmp_path / "empty")
    bad = tmp_path / "labels.csv"
    bad.write_text("frame,pose\n1,2\n")
    with pytest.raises(HmmgaitError, match="header"):
        read_labels(bad)
    out, _ = s2_small
    text = (out / "labels.csv").read_text().splitlines()
    text[3] = text[3].replace(text[3].split(",")[1], "x", 1)
    bad.write_text("\n".join(text) + "\n")
    with pytest.raises(HmmgaitError, match="line 4"):
        read_labels(bad)


def test_train_sequences_are_the_selections_sources(tmp_path):
    from hmmgait.synth.scenarios import train_sequences
    sel = generate("train", progress=False, rgb=False, frames=256)
    seqs = train_sequences(out=tmp_path, rgb=False, progress=False, frames=120)
    first = next(seqs)
    assert len(first) == 120 and first.info["sequence"] == 0
    back = read_synth(tmp_path / "seq00_subject0_ccw")
    np.testing.assert_array_equal(back.masks, first.masks)
    adv = (first.labels["pose"][1:] - first.labels["pose"][:-1]) % 8
    assert set(adv.tolist()) <= {0, 1}
    # a selected frame from sequence 0 is that sequence's frame, mask and all
    s = sel.info["selection"]
    hits = [k for k in range(256) if s["group"][k] == 0 and s["source_frame"][k] < 120]
    assert hits
    for k in hits:
        i = s["source_frame"][k]
        np.testing.assert_array_equal(sel.masks[k], first.masks[i])
        assert sel.labels["state"][k] == first.labels["state"][i]
    from hmmgait.synth.scenarios import TRAIN_SUBJECTS, TRAIN_VARIED, _train_groups
    seqs.close()                 # rendering all 72 sources takes over a minute: count them
    assert len(_train_groups(0, 10.0)) == 2 * TRAIN_SUBJECTS + TRAIN_VARIED


def test_in_memory_camera_equals_the_read_back_one(s2_small):
    out, res = s2_small
    back = read_synth(out)
    assert set(back.camera) == set(res.camera)
    for k, v in res.camera.items():
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(back.camera[k], v)
        else:
            assert back.camera[k] == v, k
    assert res.camera["image_size"] == (1280, 720)


def _blobs(T=5, shape=(120, 200)):
    rng = np.random.default_rng(7)
    m = np.zeros((T,) + shape, bool)
    for t in range(T):
        r, c = rng.integers(0, shape[0] - 40), rng.integers(0, shape[1] - 20)
        m[t, r:r + 40, c:c + 12] = True
        m[t, r + 30:r + 40, c + 14:c + 18] = True          # a second, separate blob
    m[1] = False                                             # an empty frame
    m[2, -30:, -10:] = True                                  # touching the frame's corner
    return m


def test_cropped_masks_store_boxes_and_give_back_full_frames(tmp_path):
    from hmmgait.synth.io import read_masks, write_masks
    from hmmgait.synth.result import CroppedMasks

    m = _blobs()
    cm = CroppedMasks.from_array(m)
    assert cm.shape == m.shape and len(cm) == 5 and cm.nbytes < m.nbytes / 5
    np.testing.assert_array_equal(np.asarray(cm), m)
    np.testing.assert_array_equal(cm[3], m[3])
    np.testing.assert_array_equal(np.asarray(cm[1:4]), m[1:4])
    np.testing.assert_array_equal(cm.any(axis=(1, 2)), m.any(axis=(1, 2)))
    np.testing.assert_array_equal(cm.sum(axis=(1, 2)), m.sum(axis=(1, 2)))
    assert tuple(cm.boxes[1]) == (0, 0, 0, 0)
    write_masks(tmp_path / "s.npz", cm)
    back = read_masks(tmp_path / "s.npz")
    np.testing.assert_array_equal(np.asarray(back), m)
    with np.load(tmp_path / "s.npz") as d:
        assert "boxes" in d.files and "packed" not in d.files


def test_masks_in_the_earlier_full_frame_format_are_still_read(tmp_path):
    import zipfile

    from hmmgait.synth.io import read_masks

    m = _blobs()
    np.savez(tmp_path / "old.npz", packed=np.packbits(m, axis=-1), shape=np.array(m.shape))
    assert zipfile.is_zipfile(tmp_path / "old.npz")
    np.testing.assert_array_equal(np.asarray(read_masks(tmp_path / "old.npz")), m)


def test_training_features_from_cropped_masks_equal_full_frame_ones():
    from hmmgait.run.pipeline import features_from_masks
    from hmmgait.synth.result import CroppedMasks

    m = _blobs()
    full = features_from_masks(m, progress=False)
    crop = features_from_masks(CroppedMasks.from_array(m), progress=False)
    np.testing.assert_array_equal(full.missing, crop.missing)
    assert full.missing[1] and not full.missing[2]
    np.testing.assert_array_equal(full.features, crop.features)
    assert full.bboxes == crop.bboxes


def test_labelled_folders_refuse_one_without_states_and_kept_states_counts(monkeypatch):
    from types import SimpleNamespace

    import pytest

    from hmmgait.errors import HmmgaitError
    from hmmgait.synth import io

    folders = {"a": SimpleNamespace(labels={"state": np.array([3, 4, 5, 6])}),
               "b": SimpleNamespace(labels={"pose": np.array([1, 2])})}
    monkeypatch.setattr(io, "read_synth", lambda d: folders[d])
    it = io.labelled_synth_folders(["a", "b"])
    d, data = next(it)
    states, counts = io.kept_states(d, data, [True, False, True, True])
    assert states.tolist() == [3, 5, 6] and states.dtype == np.int64
    assert counts == {"folder": "a", "frames": 4, "used": 3, "missing": 1}
    with pytest.raises(HmmgaitError, match="b: labels.csv has no 'state' column"):
        next(it)
