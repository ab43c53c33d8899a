"""Fuzzing every reader: damaged inputs end in hmmgait's own error naming the file.

Valid seed files (an image, a frame folder, a video, a synth folder, a bank,
a motion .npz, a MATLAB ECOC .mat) are made here and then damaged —
truncated, bit-flipped, overwritten, emptied, given values of the wrong type
or shape, or declaring sizes far beyond their content — and read back.
Each read must either succeed with well-formed output (a flipped pixel is
still an image) or raise :class:`~hmmgait.errors.HmmgaitError` whose
message names the damaged file, within a time limit (no hang).  Any other
exception (``KeyError``, ``zipfile.BadZipFile``, ``MemoryError``, a numpy
error …) is a failure: on the command line it would be a raw traceback.

The run is seeded and bounded: ``HMMGAIT_FUZZ_N`` mutations per reader
(default 12, a few seconds), ``HMMGAIT_FUZZ_SEED`` (default 0);
``HMMGAIT_FUZZ_REPORT=FILE`` writes the outcome counts as JSON.  The long
run of the issue-14 note is ``HMMGAIT_FUZZ_N=1500``.
"""
import contextlib
import io
import json
import os
import signal
import struct
import zipfile
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from hmmgait.errors import HmmgaitError

N = int(os.environ.get("HMMGAIT_FUZZ_N", "12"))
SEED = int(os.environ.get("HMMGAIT_FUZZ_SEED", "0"))
TIME_LIMIT_S = 20
COUNTS: dict = {}


# ----------------------------------------------------------------- seed files
def _png(path, h=48, w=64, seed=0):
    rng = np.random.default_rng(seed)
    img = np.full((h, w, 3), 200, np.uint8)
    img[10:40, 25:40] = 20                            # a dark "person"
    img = np.clip(img + rng.integers(0, 8, img.shape), 0, 255).astype(np.uint8)
    assert cv2.imwrite(str(path), img)
    return path


def _video(path, n=8):
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (64, 48))
    for i in range(n):
        img = np.full((48, 64, 3), 200, np.uint8)
        img[10:40, 20 + i:35 + i] = 20
        vw.write(img)
    vw.release()
    return path


def _synth(d):
    from hmmgait.synth.io import write_synth
    from hmmgait.synth.result import SynthResult
    T = 6
    masks = np.zeros((T, 24, 32), bool)
    masks[:, 5:20, 10:16] = True
    labels = {"frame": np.arange(1, T + 1), "pose": np.arange(T) % 8 + 1,
              "view": np.full(T, 5), "state": 32 + np.arange(T) % 8,
              "label": 33 + np.arange(T) % 8, "x": np.linspace(0, 1, T), "y": np.zeros(T),
              "heading_deg": np.zeros(T), "phase": np.linspace(0, 0.7, T)}
    camera = {"K": np.eye(3).tolist(), "image_size": [32, 24], "position": [0, -30, 10],
              "rotation": np.eye(3).tolist(), "elevation_deg": 18.4}
    frames = np.zeros((T, 24, 32, 3), np.uint8) + 200
    write_synth(d, SynthResult(masks=masks, frames=frames, labels=labels, camera=camera,
                               fps=30.0, info={"scenario": "fuzz"}), preview=False)
    return d


def _bank(d, D=8):
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.ecoc import ECOCClassifier
    from hmmgait.classify.store import save_bank
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SPACE
    rng = np.random.default_rng(3)
    ovo4 = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                     [0, 0, -1, 0, -1, -1]])
    c4 = [ECOCClassifier.from_linear(np.sort(SPACE.successors[s]), ovo4,
                                     rng.normal(size=(6, D)), rng.normal(size=6),
                                     coding="onevsone") for s in range(SPACE.n_states)]
    save_bank(ClassifierBank.from_models(c4, None, SPACE), d, {"name": "toy"}, storage="dense")
    return d


def _motion(path):
    rng = np.random.default_rng(1)
    np.savez(path, joints=rng.normal(size=(20, 13, 3)), fps=np.array(30.0))
    return path


def _mat(path):
    from scipy.io import savemat
    rng = np.random.default_rng(2)
    D = 5
    coding = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                       [0, 0, -1, 0, -1, -1]], float)
    learners = {}
    for i in range(6):
        impl = {"Beta": rng.normal(size=D), "Bias": float(rng.normal()),
                "KernelParameters": {"Function": "linear", "Scale": 1.0},
                "Mu": np.zeros((0, 0)), "Sigma": np.zeros((0, 0))}
        learners[f"Learner_{i + 1}"] = {
            "FromStructFcn": "classreg.learning.classif.CompactClassificationSVM.fromStruct",
            "Impl": impl}
    s = {"FromStructFcn": "classreg.learning.classif.CompactClassificationECOC.fromStruct",
         "ClassSummary": {"ClassNames": np.array(["37", "38", "30", "46"])},
         "CodingMatrix": coding, "BinaryLearners": learners, "BinaryLoss": "hinge",
         "LearnerWeights": np.ones(6), "DataSummary": {"NumPredictors": D}}
    savemat(str(path), {"compactStruct": s})
    return path


# ------------------------------------------------------------------ mutations
def _bytes_mutation(data: bytes, rng) -> tuple[bytes, str]:
    n = len(data)
    kind = rng.choice(["truncate", "flip", "overwrite", "zero", "insert", "empty", "tail"])
    if kind == "empty" or n == 0:
        return b"", "empty"
    if kind == "truncate":
        cut = int(rng.integers(0, n))
        return data[:cut], f"truncated to {cut} of {n} bytes"
    if kind == "tail":
        cut = int(rng.integers(1, n))
        return data[cut:], f"first {cut} bytes removed"
    b = bytearray(data)
    if kind == "flip":
        k = int(rng.integers(1, 9))
        for pos in rng.integers(0, n, size=k):
            b[pos] ^= 1 << int(rng.integers(0, 8))
        return bytes(b), f"{k} bits flipped"
    pos = int(rng.integers(0, n))
    ln = int(rng.integers(1, min(64, n - pos) + 1))
    if kind == "overwrite":
        b[pos:pos + ln] = rng.integers(0, 256, ln, dtype=np.uint8).tobytes()
        return bytes(b), f"{ln} bytes at {pos} overwritten"
    if kind == "zero":
        b[pos:pos + ln] = bytes(ln)
        return bytes(b), f"{ln} bytes at {pos} zeroed"
    junk = rng.integers(0, 256, ln, dtype=np.uint8).tobytes()
    return bytes(b[:pos]) + junk + bytes(b[pos:]), f"{ln} bytes inserted at {pos}"


WRONG_VALUES = [None, "x", [], {}, [1, "a"], -1, 0, 10 ** 12, 1e308, float("nan"), True,
                [[[]]], {"a": 1}]


def _json_mutation(data: bytes, rng) -> tuple[bytes, str]:
    try:
        obj = json.loads(data)
    except ValueError:
        return _bytes_mutation(data, rng)
    if not isinstance(obj, dict) or not obj or rng.random() < 0.15:
        return json.dumps(WRONG_VALUES[int(rng.integers(len(WRONG_VALUES)))]).encode(), \
            "whole document replaced"
    # walk to a random nested dict entry and change or delete it
    node, path = obj, []
    while True:
        key = list(node)[int(rng.integers(len(node)))]
        path.append(key)
        if isinstance(node[key], dict) and node[key] and rng.random() < 0.6:
            node = node[key]
            continue
        break
    if rng.random() < 0.25:
        del node[key]
        return json.dumps(obj).encode(), f"key {'/'.join(path)} deleted"
    new = WRONG_VALUES[int(rng.integers(len(WRONG_VALUES)))]
    if isinstance(node[key], list) and node[key] and rng.random() < 0.5:
        new = node[key] * int(rng.integers(2, 4)) if rng.random() < 0.5 else node[key][:-1]
    node[key] = new
    return json.dumps(obj, allow_nan=True).encode(), f"{'/'.join(path)} = {str(new)[:40]}"


def _npz_mutation(data: bytes, rng) -> tuple[bytes, str]:
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception:
        return _bytes_mutation(data, rng)
    if not arrays:
        return _bytes_mutation(data, rng)
    name = sorted(arrays)[int(rng.integers(len(arrays)))]
    a = arrays[name]
    kind = rng.choice(["dtype_str", "dtype_obj", "shape", "empty", "huge", "nan", "drop",
                       "scalar", "transpose", "complex", "declared_huge"])
    if kind == "declared_huge":
        return _npz_with_huge_header(arrays, name), f"{name} declares a ~10^12-element array"
    if kind == "dtype_str":
        arrays[name] = np.array(["a"] * max(a.size, 1))
    elif kind == "dtype_obj":
        arrays[name] = np.array([{"a": 1}], dtype=object)
    elif kind == "shape":
        arrays[name] = np.resize(a, (int(rng.integers(1, 5)),) + a.shape)
    elif kind == "empty":
        arrays[name] = a.reshape(-1)[:0]
    elif kind == "huge":
        big = np.iinfo(a.dtype).max if a.dtype.kind in "iu" else 10 ** 9 if a.dtype.kind == "b" \
            else 1e308
        arrays[name] = np.full(a.shape, big, dtype=a.dtype if a.dtype.kind != "b" else np.int64)
    elif kind == "nan":
        arrays[name] = np.full(a.shape, np.nan)
    elif kind == "drop":
        del arrays[name]
    elif kind == "scalar":
        arrays[name] = np.array(7)
    elif kind == "transpose":
        arrays[name] = a.T.copy() if a.ndim > 1 else a.reshape(-1)[::-1].copy()
    else:
        arrays[name] = a.astype(complex)
    buf = io.BytesIO()
    if kind == "dtype_obj":                 # only pickle can write it; readers must refuse
        _savez_pickle(buf, arrays)
    else:
        np.savez(buf, **arrays)
    return buf.getvalue(), f"{name}: {kind}"


def _savez_pickle(buf, arrays):
    with zipfile.ZipFile(buf, "w") as zf:
        for k, v in arrays.items():
            b = io.BytesIO()
            np.lib.format.write_array(b, np.asarray(v), allow_pickle=True)
            zf.writestr(f"{k}.npy", b.getvalue())


def _npz_with_huge_header(arrays, name):
    """An .npz whose member ``name`` declares shape (10^6, 10^6) but holds a few bytes."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for k, v in arrays.items():
            b = io.BytesIO()
            if k == name:
                np.lib.format.write_array_header_1_0(
                    b, {"descr": "<f8", "fortran_order": False, "shape": (10 ** 6, 10 ** 6)})
                b.write(b"\0" * 64)
            else:
                np.lib.format.write_array(b, np.asarray(v))
            zf.writestr(f"{k}.npy", b.getvalue())
    return buf.getvalue()


def _png_bomb() -> bytes:
    """A valid PNG header declaring 60000 × 60000 pixels (a decompression bomb)."""
    def chunk(tag, body):
        return (struct.pack(">I", len(body)) + tag + body
                + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF))
    ihdr = struct.pack(">IIBBBBB", 60000, 60000, 8, 2, 0, 0, 0)
    idat = zlib.compress(b"\0" * 1000)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + \
        chunk(b"IEND", b"")


def _csv_mutation(data: bytes, rng) -> tuple[bytes, str]:
    lines = data.decode(errors="replace").splitlines()
    if len(lines) < 2 or rng.random() < 0.3:
        return _bytes_mutation(data, rng)
    i = int(rng.integers(len(lines)))
    cells = lines[i].split(",")
    j = int(rng.integers(len(cells)))
    cells[j] = str(rng.choice(["", "nan", "x", "1e999", "-5", "99999999999999999999", "1,2"]))
    lines[i] = ",".join(cells) if rng.random() < 0.8 else ",".join(cells[:-1])
    return "\n".join(lines).encode(), f"line {i + 1} cell {j + 1} changed"


def mutate(path: Path, rng) -> str:
    """Damage ``path`` in place; returns a description."""
    data = path.read_bytes()
    suffix = path.suffix.lower()
    r = rng.random()
    if suffix == ".png" and r < 0.1:
        path.write_bytes(_png_bomb())
        return "PNG declaring 60000×60000 pixels"
    if suffix == ".json" and r < 0.7:
        new, what = _json_mutation(data, rng)
    elif suffix == ".npz" and r < 0.6:
        new, what = _npz_mutation(data, rng)
    elif suffix == ".csv" and r < 0.6:
        new, what = _csv_mutation(data, rng)
    else:
        new, what = _bytes_mutation(data, rng)
    path.write_bytes(new)
    return what


# ------------------------------------------------------------------ harness
@contextlib.contextmanager
def time_limit(seconds):
    def handler(signum, frame):
        raise TimeoutError(f"reader took more than {seconds} s")
    old = signal.signal(signal.SIGALRM, handler)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def check(reader_name, fn, names, what, failures, validate=None):
    """Run one read; record its outcome; collect anything that is not allowed."""
    try:
        with time_limit(TIME_LIMIT_S):
            out = fn()
            if validate is not None:
                validate(out)
        outcome = "read"
    except HmmgaitError as exc:
        msg = str(exc)
        if not any(n in msg for n in names):
            failures.append(f"{reader_name} [{what}]: error does not name {names}: {msg}")
        outcome = "refused"
    except Exception as exc:                       # noqa: BLE001 — that is the point
        failures.append(f"{reader_name} [{what}]: {type(exc).__name__}: {str(exc)[:200]}")
        outcome = type(exc).__name__
    COUNTS.setdefault(reader_name, {}).setdefault(outcome, 0)
    COUNTS[reader_name][outcome] += 1


def _fuzz(tmp_path, reader_name, make, targets, read, validate=None, n=N):
    """``make(dir)`` builds a pristine copy; each run damages one of ``targets`` (relative paths)."""
    import shutil
    pristine = tmp_path / "pristine"
    make(pristine)
    failures = []
    for i in range(n):
        rng = np.random.default_rng([SEED, zlib.crc32(reader_name.encode()), i])
        work = tmp_path / f"w{i % 2}"
        if work.exists():
            shutil.rmtree(work)
        shutil.copytree(pristine, work)
        rel = targets[int(rng.integers(len(targets)))]
        what = f"{rel}: " + mutate(work / rel, rng)
        names = [rel.split("/")[-1], work.name]
        check(reader_name, lambda: read(work, rel), names, what, failures, validate)
    _report()
    uniq = list(dict.fromkeys(failures))
    assert not failures, "\n".join(uniq[:30]) + f"\n({len(failures)} failures in {n} runs)"


def _report():
    out = os.environ.get("HMMGAIT_FUZZ_REPORT")
    if out:
        Path(out).write_text(json.dumps({"n_per_reader": N, "seed": SEED, "counts": COUNTS},
                                        indent=1))


def _rgb(out):
    assert out.ndim == 3 and out.shape[2] == 3 and out.dtype == np.uint8


# -------------------------------------------------------------------- tests
def test_fuzz_image_reader(tmp_path):
    from hmmgait.vision.frames import read_image

    def make(d):
        d.mkdir()
        _png(d / "a.png")
        cv2.imwrite(str(d / "b.jpg"), cv2.imread(str(d / "a.png")))
    _fuzz(tmp_path, "image", make, ["a.png", "b.jpg"], lambda w, rel: read_image(w / rel), _rgb)


def test_fuzz_frame_folder(tmp_path):
    from hmmgait.vision.frames import FolderSource

    def make(d):
        d.mkdir()
        for i in range(4):
            _png(d / f"frame{i + 1}.png", seed=i)

    def read(w, rel):
        return [(n, None if f is None else f.shape) for n, f, _ in FolderSource(w)]
    _fuzz(tmp_path, "frame folder", make, [f"frame{i + 1}.png" for i in range(4)], read)


def test_fuzz_video(tmp_path):
    from hmmgait.vision.frames import VideoSource

    def make(d):
        d.mkdir()
        _video(d / "v.avi")

    def read(w, rel):
        return [(n, f.shape) for n, f, _ in VideoSource(w / rel)]
    _fuzz(tmp_path, "video", make, ["v.avi"], read)


def test_fuzz_video_skip_bad_frames_keeps_every_row(tmp_path):
    """With skip_bad_frames a damaged video still yields frames or a clear refusal to open."""
    from hmmgait.vision.frames import VideoSource

    def make(d):
        d.mkdir()
        _video(d / "v.avi")

    def read(w, rel):
        rows = list(VideoSource(w / rel, skip_bad_frames=True))
        assert [n for n, _, _ in rows] == list(range(1, len(rows) + 1))
        return rows
    _fuzz(tmp_path, "video (skip bad frames)", make, ["v.avi"], read)


SYNTH_FILES = ["silhouettes.npz", "labels.csv", "camera.json", "meta.json",
               "frames.avi"]


def test_fuzz_synth_folder(tmp_path):
    from hmmgait.synth.io import read_synth

    def read(w, rel):
        r = read_synth(w)
        assert r.masks.dtype == bool and r.masks.ndim == 3
        if r.frames is not None:
            np.asarray(r.frames)      # frames are read lazily: read them
        return r
    _fuzz(tmp_path, "synth folder", _synth, SYNTH_FILES, read)


def test_fuzz_synth_folder_as_frame_source(tmp_path):
    from hmmgait.vision.frames import SynthFolderSource

    def read(w, rel):
        from hmmgait.synth.io import read_labels, read_masks

        src = SynthFolderSource(w)
        rows = [n for n, _, _ in src]
        return rows, read_labels(Path(w) / "labels.csv"), read_masks(Path(w) / "silhouettes.npz"), src.camera()
    _fuzz(tmp_path, "synth frame source", _synth, SYNTH_FILES, read)


def test_fuzz_bank(tmp_path):
    from hmmgait.classify.store import load_bank

    def read(w, rel):
        bank = load_bank(w)
        out = bank.c4_scores(np.zeros((2, bank.n_features)))
        assert all(np.all(np.isfinite(o)) for o in out)
        return bank
    _fuzz(tmp_path, "bank", _bank, ["bank.json", "bank.npz"], read)


def test_fuzz_motion(tmp_path):
    from hmmgait.synth.motion import load_motion

    def make(d):
        d.mkdir()
        _motion(d / "walk.npz")

    def validate(out):
        joints, fps = out
        assert joints.shape[1:] == (13, 3) and np.isfinite(joints).all() and fps > 0
    _fuzz(tmp_path, "motion", make, ["walk.npz"], lambda w, rel: load_motion(w / rel), validate)


def test_fuzz_matlab_model(tmp_path):
    from hmmgait.classify.matlab import load_matlab_ecoc

    def make(d):
        d.mkdir()
        _mat(d / "classifier37.mat")

    def read(w, rel):
        m = load_matlab_ecoc(w / rel)
        # a damaged file is refused or read to finite weights: NaN/inf weights would
        # turn every loss into NaN (silent garbage)
        assert np.all(np.isfinite(m.coef_)), "non-finite weights accepted"
        return m
    _fuzz(tmp_path, "matlab .mat", make, ["classifier37.mat"], read)


def test_pristine_seed_files_are_read(tmp_path):
    """The fuzz corpus itself is valid: every reader accepts the undamaged files."""
    from hmmgait.classify.matlab import load_matlab_ecoc
    from hmmgait.classify.store import load_bank
    from hmmgait.synth.io import read_synth
    from hmmgait.synth.motion import load_motion
    from hmmgait.vision.frames import FolderSource, VideoSource, read_image
    d = tmp_path
    assert read_image(_png(d / "a.png")).shape == (48, 64, 3)
    (d / "f").mkdir()
    for i in range(3):
        _png(d / "f" / f"x{i}.png", seed=i)
    assert len(list(FolderSource(d / "f"))) == 3
    assert [n for n, f, e in VideoSource(_video(d / "v.avi"))] == list(range(1, 9))
    assert len(read_synth(_synth(d / "s"))) == 6
    assert load_bank(_bank(d / "b")).n_features == 8
    assert load_motion(_motion(d / "m.npz"))[0].shape == (20, 13, 3)
    assert load_matlab_ecoc(_mat(d / "classifier37.mat")).coef_.shape == (6, 5)


def test_cli_prints_one_line_for_a_damaged_input(tmp_path, capsys):
    """The command line, in-process: a damaged bank or video is one error line, exit 2."""
    from hmmgait.cli import main
    _bank(tmp_path / "m")
    v = _video(tmp_path / "v.avi")
    v.write_bytes(v.read_bytes()[:300])
    assert main(["decode", str(v), "--models", str(tmp_path / "m"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hmmgait decode: error:") and "v.avi" in err[0]
    npz = tmp_path / "m" / "bank.npz"
    npz.write_bytes(npz.read_bytes()[:-100])
    _video(tmp_path / "ok.avi")
    assert main(["decode", str(tmp_path / "ok.avi"), "--models", str(tmp_path / "m"),
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bank.npz" in err[0], err
