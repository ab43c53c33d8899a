"""The score cache: one scoring pass of a video, saved, decoded any number of times.

``hmmgait score FRAMES --models … --out scores.npz`` writes it;
``hmmgait decode --scores scores.npz --decoder …`` reads it; ``evaluate``
and ``demo`` write the same file for every scenario they score.  Features
are never stored: the file holds what :class:`~hmmgait.run.streaming.ScoreArrays`
holds (C4 and C64 losses and log-probabilities, the class prior, the
missing flags) plus the frame numbers, the person's boxes and why frames
are missing — about 5 KB a frame.

A ``.npz`` (no pickle) with a ``meta`` JSON string that records

* ``bank``: :func:`bank_fingerprint` of the bank that scored it;
* ``code``: :func:`scoring_code_version`, a hash of the code that turns
  frames into scores (segmentation, features, classifiers);

and :func:`load_scores` refuses a file whose code version differs from the
running code, or whose bank differs from the bank the caller names, with a
message saying what to re-run.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path
import zipfile

import numpy as np

FORMAT = "hmmgait-scores"
FORMAT_VERSION = 1

# the code that decides what a frame's scores are (not the decoders)
_SCORING_SOURCES = ("vision", "classify", "run/pipeline.py", "run/streaming.py",
                    "run/scorefile.py", "graph/states.py")


class ScoreFileError(ValueError):
    """A score file that cannot be used (wrong format, other bank, other code)."""


def scoring_code_version() -> str:
    """``<package version>+<hash>`` of the source files that produce scores."""
    import hmmgait
    from hmmgait.util.fingerprint import source_hash

    digest = source_hash(Path(__file__).resolve().parent.parent, _SCORING_SOURCES)
    return f"{getattr(hmmgait, '__version__', '0')}+{digest[:12]}"


def _hash_array(h, a) -> None:
    if a is None:
        h.update(b"None")
        return
    if hasattr(a, "toarray"):             # a sparse matrix
        a = a.toarray()
    a = np.ascontiguousarray(np.asarray(a))
    h.update(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes() if a.dtype != object else repr(a.tolist()).encode())


def bank_fingerprint(bank) -> str:
    """Hash of everything in ``bank`` that changes a score: every learner's
    weights and bias, codings, classes, losses, temperatures, calibration
    and class prior.  Two banks with the same fingerprint score alike."""
    h = hashlib.blake2b(digest_size=12)
    models = list(bank.c4_) + ([bank.c64_] if bank.has_c64 else [])
    h.update(f"S={bank.state_space.n_states} D={bank.n_features} c64={bank.has_c64}".encode())
    for m in models:
        for name in ("classes_", "coding_matrix_", "coef_", "intercept_"):
            _hash_array(h, getattr(m, name, None))
        h.update(f"{getattr(m, 'binary_loss', None)}|{getattr(m, 'decoding', None)}|"
                 f"{getattr(m, 'temperature_', None)}".encode())
        if getattr(m, "coef_", None) is None:     # not linear: its learners' repr
            h.update(repr(getattr(m, "estimators_", None)).encode())
    _hash_array(h, getattr(bank, "c4_temperature_", None))
    _hash_array(h, getattr(bank, "class_log_prior_", None))
    h.update(f"{getattr(bank, 'c64_temperature_', None)}|{getattr(bank, 'c64_calibration_', None)}"
             f"|{getattr(bank, 'c64_pair_slope_', None)}".encode())
    return h.hexdigest()


def save_scores(path, scored, bank=None, bank_id: str | None = None, info: dict | None = None):
    """Write a :class:`~hmmgait.run.streaming.ScoredVideo` to ``path`` (.npz).

    ``bank`` (or its precomputed ``bank_id`` fingerprint) names the bank
    that scored it.  Written to a temporary file and renamed, so a crash
    never leaves half a score file; the bytes depend only on the content.
    """
    a = scored.arrays
    if bank_id is None:
        if bank is None:
            raise ValueError("save_scores needs the bank (or its fingerprint) that scored it")
        bank_id = bank_fingerprint(bank)
    T = a.n_frames
    boxes = np.full((T, 4), -1, np.int64)
    for t, b in enumerate(scored.bboxes or []):
        if b is not None:
            boxes[t] = [int(round(v)) for v in b]
    meta = {"format": FORMAT, "version": FORMAT_VERSION, "bank": bank_id,
            "code": scoring_code_version(), "fps": scored.fps,
            "c4_learners": int(a.c4_learners),
            "c64_learners": None if a.c64_learners is None else int(a.c64_learners),
            "reasons": list(scored.reasons), "info": {**scored.info, **(info or {})}}
    arrays = {"class_log_prior": a.class_log_prior, "missing": a.missing,
              "frame_numbers": scored.frame_numbers, "bboxes": boxes,
              "meta": np.frombuffer(json.dumps(meta, default=_json_default).encode(), np.uint8)}
    if scored.times_s is not None:            # the container's timestamps (s)
        arrays["times_s"] = np.asarray(scored.times_s, float)
    if a.c4_log_proba is not None:
        arrays["c4_loss"], arrays["c4_log_proba"] = a.c4_loss, a.c4_log_proba
    if a.c64_log_proba is not None:
        arrays["c64_loss"], arrays["c64_log_proba"] = a.c64_loss, a.c64_log_proba
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
            for name, arr in arrays.items():
                info_ = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info_.compress_type = zipfile.ZIP_DEFLATED
                with zf.open(info_, "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.asarray(arr), allow_pickle=False)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _json_default(o):
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)


def read_meta(path) -> dict:
    """The ``meta`` record of a score file (format checked)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"score file not found: {path}")
    if not zipfile.is_zipfile(path):
        raise ScoreFileError(f"{path}: not a score file (expected the .npz that "
                             "`hmmgait score` writes)")
    try:
        with np.load(path, allow_pickle=False) as d:
            meta = json.loads(bytes(d["meta"]).decode())
    except (KeyError, ValueError, OSError, UnicodeDecodeError) as exc:
        raise ScoreFileError(f"{path}: not a score file written by `hmmgait score` "
                             f"(no readable 'meta' record: {exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ScoreFileError(f"{path}: not a score file written by `hmmgait score`")
    if meta.get("version") != FORMAT_VERSION:
        raise ScoreFileError(f"{path}: score file format version {meta.get('version')}, this "
                             f"hmmgait reads version {FORMAT_VERSION}: score the video again "
                             "with `hmmgait score`")
    return meta


def load_scores(path, bank=None, bank_id: str | None = None, check_code: bool = True):
    """Read a score file as a :class:`~hmmgait.run.streaming.ScoredVideo`.

    Parameters
    ----------
    path : the .npz written by :func:`save_scores`
    bank, bank_id : the bank the caller means (or its fingerprint); the file
        is refused when it was scored by another bank.  None: not checked.
    check_code : refuse a file scored by other scoring code (default).

    Raises
    ------
    ScoreFileError (a ValueError) naming the file and what does not match.
    """
    from hmmgait.run.streaming import ScoreArrays, ScoredVideo

    path = Path(path)
    meta = read_meta(path)
    if check_code and meta.get("code") != scoring_code_version():
        raise ScoreFileError(f"{path}: scored by hmmgait code {meta.get('code')}, this is "
                             f"{scoring_code_version()} (segmentation, features or classifiers "
                             "changed): score the video again with `hmmgait score`")
    if bank is not None and bank_id is None:
        bank_id = bank_fingerprint(bank)
    if bank_id is not None and meta.get("bank") != bank_id:
        raise ScoreFileError(f"{path}: scored by another classifier bank (fingerprint "
                             f"{meta.get('bank')}, the models given have {bank_id}): score "
                             "the video with these models, or decode without --models")
    want = ["class_log_prior", "missing", "frame_numbers", "bboxes"]
    try:
        with np.load(path, allow_pickle=False) as d:
            got = {k: d[k] for k in want}
            has_c64, has_c4 = "c64_log_proba" in d.files, "c4_log_proba" in d.files
            if has_c64:
                got["c64_loss"], got["c64_log_proba"] = d["c64_loss"], d["c64_log_proba"]
            if has_c4:
                got["c4_loss"], got["c4_log_proba"] = d["c4_loss"], d["c4_log_proba"]
            if not (has_c4 or has_c64):
                raise KeyError("neither C4 nor C64 scores")
            times = d["times_s"] if "times_s" in d.files else None
    except (KeyError, ValueError, OSError, zipfile.BadZipFile) as exc:
        raise ScoreFileError(f"{path}: damaged score file ({exc})") from None
    T = got["missing"].shape[0]
    S = got["class_log_prior"].shape[0]
    shapes = {"frame_numbers": (T,), "bboxes": (T, 4)}
    if has_c4:
        shapes.update(c4_loss=(T, S, 4), c4_log_proba=(T, S, 4))
    if has_c64:
        shapes.update(c64_loss=(T, S), c64_log_proba=(T, S))
    for k, shape in shapes.items():
        if got[k].shape != shape:
            raise ScoreFileError(f"{path}: array {k} has shape {got[k].shape}, expected {shape} "
                                 f"({T} frames, {S} states)")
    if times is not None and times.shape != (T,):
        raise ScoreFileError(f"{path}: array times_s has shape {times.shape}, expected ({T},)")
    reasons = list(meta.get("reasons") or [None] * T)
    if len(reasons) != T:
        raise ScoreFileError(f"{path}: {len(reasons)} reasons for {T} frames")
    arrays = ScoreArrays(c4_loss=got.get("c4_loss"), c4_log_proba=got.get("c4_log_proba"),
                         c64_loss=got.get("c64_loss"), c64_log_proba=got.get("c64_log_proba"),
                         class_log_prior=got["class_log_prior"],
                         missing=got["missing"].astype(bool),
                         c4_learners=int(meta["c4_learners"]),
                         c64_learners=meta.get("c64_learners"))
    bboxes = [None if b[0] < 0 else tuple(int(v) for v in b) for b in got["bboxes"]]
    return ScoredVideo(arrays=arrays, frame_numbers=got["frame_numbers"].astype(np.int64),
                       reasons=reasons, bboxes=bboxes, fps=meta.get("fps"),
                       times_s=None if times is None else times.astype(float),
                       info=dict(meta.get("info") or {}, bank=meta.get("bank"),
                                 code=meta.get("code")))


#: ``info`` key of a person's score file: the tracked sequence's own fields
PERSON_INFO_KEY = "collection_sequence"


def save_person_scores(path, sequence, bank_id: str, walking_frames=None) -> None:
    """Write one tracked person's :class:`~hmmgait.run.sequence.ScoredSequence`
    (scores plus its track id, activity, inferred rows and foot points, and
    the track's walking frame count) as a score file: .npz + JSON, no pickle,
    no timings, so the bytes depend on the content only."""
    seq = sequence
    extra = {"track_id": seq.track_id,
             "activity": None if seq.activity is None else [str(a) for a in seq.activity],
             "inferred": None if seq.inferred is None else [bool(v) for v in seq.inferred],
             "foot_xy": None if seq.foot_xy is None else np.asarray(seq.foot_xy, float).tolist(),
             "walking_frames": None if walking_frames is None else int(walking_frames)}
    save_scores(path, seq, bank_id=bank_id,
                info={"scoring_seconds": None, PERSON_INFO_KEY: extra})


def load_person_scores(path, bank_id: str | None = None):
    """``(sequence, walking_frames)`` of a file :func:`save_person_scores` wrote
    (raises :class:`ScoreFileError` as :func:`load_scores` does)."""
    from dataclasses import replace

    seq = load_scores(path, bank_id=bank_id)
    info = dict(seq.info)
    extra = info.pop(PERSON_INFO_KEY, None) or {}
    arr = (lambda v, dt=None: None if v is None else np.asarray(v, dt))
    seq = replace(seq, info=info, track_id=extra.get("track_id"),
                  activity=arr(extra.get("activity")),
                  inferred=arr(extra.get("inferred"), bool),
                  foot_xy=arr(extra.get("foot_xy"), float))
    return seq, extra.get("walking_frames")
