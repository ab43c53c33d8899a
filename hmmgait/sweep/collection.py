"""Decode a collection of videos: one task per video, resumable, one summary.

    inputs (paths, folders of videos, .txt lists) ─► one task per video ─► DIR/<video>/
                                                                        └─► DIR/summary.csv, .json

:func:`expand_inputs` turns the command line's FRAMES into a list of
videos (a video file, an image folder or a synth folder is one video; a
folder holding video files is each of them; a ``.txt`` file lists inputs
one a line, relative to the list's folder, ``#`` starting a comment).
:func:`run_collection` runs :func:`decode_video` for every video through the
sweep runner (:func:`hmmgait.sweep.runner.run_sweep`: in this process, in
``workers`` local processes, or on a Dask scheduler).  That task is
:func:`hmmgait.run.decode_video.decode_video` — the one library call behind
``hmmgait decode VIDEO`` (people front end or threshold segmentation, any
decoder, standing and gap rules, the path) — with ``--people all`` by
default, so a video's outputs are what ``hmmgait decode VIDEO --people all
--out DIR`` writes (its decode CSVs; no figures).  A CNN bank's workers load
its CNN from the model folder (``cnn.npz`` + JSON), never through pickle.

Each task writes its outputs under ``DIR/<video>/`` atomically
(:mod:`hmmgait.util.atomic`): ``track-<id>.csv`` per tracked person
(``decode.csv`` when the video is one untracked person: the threshold
segmentation) and, last, ``result.json`` — the video's summary rows, its
cache key and the SHA-256 of every output.  The key hashes the input's
content, the bank's fingerprint
(:func:`~hmmgait.run.scorefile.bank_fingerprint`), the decoder and its
settings and the code version, so a re-run after a crash or a killed
worker decodes only the videos whose ``result.json`` is missing, stale or
whose outputs do not match it.  Per-video outputs hold no timings: the
same collection decoded serially, in processes or on Dask gives the same
bytes; only ``summary.*`` (``seconds``, ``status``) differ.

``scores_dir`` keeps every video's scores (``<video>/scores.json`` and one
:func:`~hmmgait.run.scorefile.save_scores` file per person, with the
track's activity, gaps and foot points); a later run with another decoder,
other people or another camera — and the same content, bank and
segmentation — reads them instead of the frames
(:func:`hmmgait.run.decode_video.decode_people`).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, replace
import hashlib
import io
import json
import os
from pathlib import Path
import time

import numpy as np

from hmmgait.errors import HmmgaitError
# a worker process loads each bank once (the cache lives in run/inputs)
from hmmgait.run.inputs import load_bank_spec

__all__ = ["CollectionInput", "CollectionResult", "is_collection", "expand_inputs", "read_list", "content_hash",
           "decode_video", "run_collection", "summary_rows", "SUMMARY_COLUMNS"]

VIDEO_EXTENSIONS = frozenset({".mp4", ".avi", ".mov", ".mkv", ".m4v", ".mpg", ".mpeg", ".wmv",
                              ".webm", ".mts", ".ts", ".flv"})
SUMMARY_COLUMNS = ("video", "track", "input", "frames", "missing", "steps",
                   "cadence_steps_per_s", "fps", "dominant_view", "decoder", "seconds", "status")
RESULT_FORMAT = "hmmgait-collection-video"
_STATE_DIR = ".hmmgait"          # hash cache and the runner's task records, inside DIR


@dataclass(frozen=True)
class CollectionInput:
    """One video of a collection: its path and the name of its output folder."""

    path: Path
    name: str


# ------------------------------------------------------------------ inputs
def read_list(path) -> list[tuple[Path, int]]:
    """The inputs a ``.txt`` list names: ``[(path, line number)]``.

    One input a line; blank lines and text after ``#`` are ignored; a
    relative path is relative to the list's own folder.  A named input that
    does not exist raises :class:`HmmgaitError` naming the list, the line
    and the path.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise HmmgaitError(f"{path}: cannot read the input list ({exc})") from None
    out = []
    for n, line in enumerate(text.splitlines(), start=1):
        entry = line.split("#", 1)[0].strip()
        if not entry:
            continue
        p = Path(os.path.expanduser(entry))
        if not p.is_absolute():
            p = path.parent / p
        if not p.exists():
            raise HmmgaitError(f"{path}, line {n}: {entry} not found (a .txt FRAMES is a list "
                               f"of inputs, one a line: a video file, a folder of images or a "
                               f"synth folder; relative paths are relative to the list's "
                               f"folder {path.parent})")
        out.append((p, n))
    if not out:
        raise HmmgaitError(f"{path}: the input list names no input (one video or folder a line)")
    return out


def _videos_in(folder: Path) -> list[Path]:
    from hmmgait.vision.frames import natural_key
    return sorted((f for f in folder.iterdir()
                   if f.is_file() and f.suffix.lower() in VIDEO_EXTENSIONS and
                   not f.name.startswith(".")), key=lambda f: natural_key(f.name))


def _output_name(p: Path) -> str:
    # a synth folder's "frames" sub-folder is named after the synth folder
    if p.name == "frames" and p.parent.name:
        return p.parent.name
    return p.stem if p.is_file() else p.name


def _single_video_folder(p: Path) -> bool:
    """A synth folder (its frames are ``frames.avi`` or ``frames/``) is one video,
    not a folder of videos."""
    from hmmgait.util.folders import is_synth_folder

    return (p / "frames").is_dir() or is_synth_folder(p)


def is_collection(items) -> bool:
    """Whether command-line FRAMES name a collection: several inputs, a ``.txt``
    list, or a folder holding video files (rather than frames)."""
    items = [Path(i) for i in items]
    if len(items) > 1:
        return True
    if len(items) == 1:
        p = items[0]
        if p.is_file() and p.suffix.lower() == ".txt":
            return True
        if p.is_dir() and not _single_video_folder(p) and _videos_in(p):
            return True
    return False


def expand_inputs(items) -> list[CollectionInput]:
    """The videos named by ``items`` (command-line FRAMES), in order.

    * a video file, an image folder or a synth folder: one video;
    * a folder with video files in it (and no frames of its own): each video;
    * a ``.txt`` file: the inputs it lists (:func:`read_list`), each expanded.

    Raises :class:`HmmgaitError` for a path that does not exist and for two
    inputs that would write the same output folder (same stem).
    """
    found: list[tuple[Path, str]] = []         # (path, where it came from)

    def add(p: Path, where: str, depth: int = 0):
        if p.is_file() and p.suffix.lower() == ".txt":
            if depth > 4:
                raise HmmgaitError(f"{where}: input lists nested more than 4 deep")
            for q, n in read_list(p):
                add(q, f"{p}, line {n}", depth + 1)
            return
        if p.is_dir() and not _single_video_folder(p):
            videos = _videos_in(p)
            if videos:
                found.extend((v, where) for v in videos)
                return
        if not p.exists():
            raise HmmgaitError(f"{where}: {p} not found (expected a video file, a folder of "
                               f"images, a synth folder, a folder of videos or a .txt list "
                               f"of them)")
        found.append((p, where))

    for item in items:
        add(Path(item), str(item))
    if not found:
        raise HmmgaitError("no input videos given")
    seen: dict[str, tuple[Path, str]] = {}
    out = []
    for p, where in found:
        name = _output_name(p)
        if name in seen:
            q, qwhere = seen[name]
            if q.resolve() == p.resolve():
                continue                             # the same video twice: once
            raise HmmgaitError(f"two inputs would write the same output folder {name}/: "
                               f"{q} (from {qwhere}) and {p} (from {where}); rename one")
        seen[name] = (p, where)
        out.append(CollectionInput(p, name))
    return out


def content_hash(path, cache: dict | None = None) -> str:
    """SHA-256 of an input's content: a file's bytes, or a folder's files
    (relative names and bytes, sorted).  ``cache`` ({key: hash}) skips
    re-reading a file whose size and modification time did not change."""
    path = Path(path)
    files = [path] if path.is_file() else sorted(f for f in path.rglob("*") if f.is_file())
    h = hashlib.sha256()
    for f in files:
        st = f.stat()
        key = f"{f.resolve()}|{st.st_size}|{st.st_mtime_ns}"
        digest = None if cache is None else cache.get(key)
        if digest is None:
            fh = hashlib.sha256()
            with open(f, "rb") as stream:
                for block in iter(lambda: stream.read(1 << 20), b""):
                    fh.update(block)
            digest = fh.hexdigest()
            if cache is not None:
                cache[key] = digest
        if path.is_dir():
            h.update(f.relative_to(path).as_posix().encode() + b"\0")
        h.update(digest.encode())
    return h.hexdigest()


# ------------------------------------------------------------- one video
_CNN: dict = {}            # per process: {(model folder, bank id): CNN extractor}


def _models(spec: dict, bank_id: str):
    """``(bank, features)`` of a bank spec in this process, as ``hmmgait decode``
    loads them (:func:`hmmgait.run.inputs.load_models`): a CNN bank's folder
    holds its CNN (``cnn.npz`` + the bank's JSON), which each worker loads
    from the shared file system — no model is pickled."""
    bank = load_bank_spec(spec)
    if (getattr(bank, "feature_info_", None) or {}).get("name") != "cnn":
        return bank, "hog"
    if "models" not in spec:
        raise HmmgaitError("a CNN bank decodes with the CNN of its model folder (--models DIR)")
    key = (spec["models"], bank_id)
    if key not in _CNN:
        from hmmgait.run.cnn_workflow import load_cnn_extractor

        _CNN.clear()
        _CNN[key] = load_cnn_extractor(spec["models"], bank)
    return bank, _CNN[key]


def sequence_row(decoding, scored, trajectory) -> dict:
    """One summary row (timing-free) of a decoded sequence.

    ``steps`` counts the heel strikes on the drawn path ``trajectory``
    (:meth:`~hmmgait.path.trajectory.Trajectory.foot_strikes`: none on held
    standing / inferred rows; the same count ``decode`` prints);
    ``cadence_steps_per_s``
    divides them by the sequence's duration at the measured frame rate
    (``times_s`` where the front end gives timestamps); ``dominant_view`` is
    the most frequent decoded view over the frames with an observation.
    """
    ss = decoding.state_space
    poses, views = decoding.poses, decoding.views
    present = ~np.asarray(decoding.missing, bool)
    steps = int(len(trajectory.foot_strikes(ss.n_poses)))
    fps = scored.fps
    duration = None
    times = getattr(scored, "times_s", None)
    if times is not None and len(times) > 1 and fps:
        duration = float(times[-1] - times[0]) + 1.0 / fps
    elif fps:
        duration = decoding.n_frames / float(fps)
    cadence = None if not duration else round(steps / duration, 6)
    dominant = None
    if present.any():
        counts = np.bincount(views[present], minlength=ss.n_views + 1)
        dominant = int(np.argmax(counts))
    return {"frames": int(decoding.n_frames), "missing": int(np.count_nonzero(~present)),
            "steps": steps, "cadence_steps_per_s": cadence,
            "fps": None if fps is None else round(float(fps), 6),
            "dominant_view": dominant, "decoder": decoding.decoder}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


#: DecodeRequest fields a collection passes through (JSON) besides the ones
#: :func:`decode_video` names; ``people`` defaults to "all" in a collection
REQUEST_FIELDS = ("segment", "people", "person", "gap_s", "camera_height",
                  "camera_elevation", "hfov", "motion_cue")
_SCORING_FIELDS = ("segment", "params", "elevation", "skip_bad_frames")
_SCORES_FORMAT = "hmmgait-collection-scores"


def _request(input, decoder, options, init_state, segment, elevation, step,
             skip_bad_frames, request, keep_c4):
    from hmmgait.run.decode_video import DecodeRequest
    from hmmgait.vision.segment import SegmentParams

    kw = dict(segment or {})
    if kw.get("roi") is not None:
        kw["roi"] = tuple(kw["roi"])
    # every person unless told otherwise (--person ID: that one only)
    extra = {"people": None if (request or {}).get("person") is not None else "all",
             **(request or {})}
    unknown = set(extra) - set(REQUEST_FIELDS)
    if unknown:
        raise ValueError(f"unknown request fields {sorted(unknown)} (known: {REQUEST_FIELDS})")
    return DecodeRequest(frames=str(input), decoder=decoder, options=dict(options or {}),
                         init_label=None if init_state is None else int(init_state) + 1,
                         params=SegmentParams(**kw), elevation=elevation, step=float(step),
                         skip_bad_frames=bool(skip_bad_frames), progress=False,
                         keep_c4=keep_c4, **extra)


def _scoring_id(req, input_sha256, bank_id) -> dict:
    """What decides a video's scores (not the decoder, the people asked for or the camera)."""
    return {"input_sha256": input_sha256, "bank": bank_id, "segment": req.segment,
            "params": [list(req.params.roi) if req.params.roi else None, req.params.threshold],
            "elevation": req.elevation, "skip_bad_frames": req.skip_bad_frames}


def _save_scores(folder: Path, vd, ident: dict, bank_id: str) -> None:
    """Every decoded person's scores under ``folder`` (``<track>.npz`` each) and,
    last, ``scores.json``: what made them and what decoding them needs."""
    from hmmgait.run.ground import source_geometry
    from hmmgait.run.scorefile import save_person_scores
    from hmmgait.util.atomic import write_text

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scores.json").unlink(missing_ok=True)
    files = []
    for p in vd.decoded:
        seq = p.sequence
        fname = "decode.npz" if seq.track_id is None else f"track-{int(seq.track_id)}.npz"
        save_person_scores(folder / fname, seq, bank_id,
                           walking_frames=None if p.track is None else p.track.walking_frames)
        files.append(fname)
    geometry = source_geometry(vd.source) if vd.source is not None else {}
    record = {"format": _SCORES_FORMAT, **ident, "resolved_segment": vd.segment,
              "geometry": geometry, "files": files,
              "has_c4": all(p.sequence.arrays.c4_log_proba is not None for p in vd.decoded)}
    write_text(folder / "scores.json", json.dumps(record, indent=1, sort_keys=True) + "\n")


def _load_scored(folder: Path, ident: dict, bank_id: str, decoder):
    """``(sequences, record)`` from a video's score folder when it was made from
    the same content, bank and scoring settings and holds what ``decoder``
    needs; else None."""
    from hmmgait.run.scorefile import ScoreFileError, load_person_scores
    from hmmgait.run.streaming import needs_c4

    try:
        rec = json.loads((folder / "scores.json").read_text())
    except (OSError, ValueError):
        return None
    if rec.get("format") != _SCORES_FORMAT or any(rec.get(k) != v for k, v in ident.items()):
        return None
    if not rec.get("has_c4") and needs_c4(decoder):
        return None
    sequences, walking = [], []
    try:
        for fname in rec["files"]:
            seq, w = load_person_scores(folder / fname, bank_id=bank_id)
            sequences.append(seq)
            walking.append(w)
    except (ScoreFileError, FileNotFoundError, KeyError, TypeError):
        return None
    return sequences, walking, rec


def _decode_scored(sequences, walking, rec, req, space):
    """:class:`~hmmgait.run.decode_video.VideoDecode` of sequences read back
    from score files: :func:`hmmgait.run.decode_video.decode_scored_people`
    (the same selection, camera, motion cue and decode as ``decode``)."""
    from types import SimpleNamespace

    from hmmgait.run.decode_video import decode_scored_people

    # select_people reads a track's walking frames from its summary
    tracks = [SimpleNamespace(track_id=s.track_id, walking_frames=w)
              for s, w in zip(sequences, walking) if w is not None]
    geometry = rec.get("geometry") or {}
    auto = rec.get("resolved_segment") == "auto"
    vd = decode_scored_people(
        sequences, tracks, req, space, segment="auto" if auto else "scores",
        label=Path(req.frames).name, info={**geometry, **sequences[0].info},
        frame_size=(tuple(geometry["frame_size"]) if auto and geometry.get("frame_size")
                    else None))
    return replace(vd, tracks=[], segment="scores")


def decode_video(input: str, name: str, out_dir: str, key: str, bank: dict, bank_id: str,
                 input_sha256: str, decoder: str = "dcs", options: dict | None = None,
                 init_state: int | None = None, segment: dict | None = None,
                 elevation: float | None = None, step: float = 1.0,
                 skip_bad_frames: bool = False, scores_dir: str | None = None,
                 request: dict | None = None) -> dict:
    """Decode one video of a collection and write its outputs (a sweep task).

    The decode is :func:`hmmgait.run.decode_video.decode_video`, the call
    behind ``hmmgait decode VIDEO``, with ``--people all`` unless ``request``
    says otherwise; each person's decode CSV is written as that command
    writes it into ``--out DIR`` (``track-<id>.csv``, or ``decode.csv`` for an
    untracked video).  Figures are not drawn.

    Parameters
    ----------
    input : the video (file, image folder or synth folder).
    name : its output folder's name (``out_dir/name/``).
    key : the cache key :func:`run_collection` computed (written to result.json).
    bank, bank_id : :func:`load_bank_spec` spec and the bank's fingerprint.
    input_sha256 : :func:`content_hash` of ``input`` (recorded; score files
        in ``scores_dir`` made from the same content are reused).
    decoder, options, init_state, step : as ``hmmgait decode``.
    segment : SegmentParams fields (``roi``, ``threshold``).
    elevation : perspective correction (degrees) or None.
    scores_dir : folder of per-video score folders (read when valid, else written).
    request : more :class:`~hmmgait.run.decode_video.DecodeRequest` fields
        (:data:`REQUEST_FIELDS`: ``segment`` auto/threshold, ``people``,
        ``person``, the camera, ``motion_cue``, ``gap_s``).

    Returns
    -------
    dict — ``{"rows": [...], "outputs": {file: sha256}, "scored_from": "frames"|"scores"}``
    (JSON), the content of ``result.json`` less its identity fields.
    """
    from hmmgait.decode.registry import config as decoder_config
    from hmmgait.report.decode_csv import write_decode_csv
    from hmmgait.run.decode_video import decode_video as decode_one
    from hmmgait.util.atomic import write_text

    # the configuration is rebuilt once from its JSON spec (run_collection's
    # registry.spec) and then travels typed: what it needs, and the decode
    cfg = decoder_config(decoder, **dict(options or {}))
    req = _request(input, cfg, {}, init_state, segment, elevation, step,
                   skip_bad_frames, request, keep_c4=scores_dir is not None)
    bank_obj, features = _models(bank, bank_id)
    ident = _scoring_id(req, input_sha256, bank_id)
    score_folder = None if scores_dir is None else Path(scores_dir) / name
    got = None if score_folder is None else _load_scored(score_folder, ident, bank_id, cfg)
    if got is not None:
        vd, scored_from = _decode_scored(*got, req, bank_obj.state_space), "scores"
    else:
        vd, scored_from = decode_one(req, models=(bank_obj, features), log=lambda m: None), "frames"
        if score_folder is not None:
            _save_scores(score_folder, vd, ident, bank_id)
    folder = Path(out_dir) / name
    folder.mkdir(parents=True, exist_ok=True)
    # a re-run replaces the folder's outputs: the done mark first, then the old CSVs
    (folder / "result.json").unlink(missing_ok=True)
    for old in [folder / "decode.csv", *folder.glob("track-*.csv")]:
        old.unlink(missing_ok=True)
    rows, outputs = [], {}
    for p in vd.people:
        fname = "decode.csv" if p.track_id is None else f"track-{int(p.track_id)}.csv"
        # as hmmgait.run.decode_outputs.write_outputs writes it
        write_decode_csv(folder / fname, p.decoding, p.trajectory,
                         frame_numbers=p.sequence.frame_numbers, inferred=p.inferred)
        outputs[fname] = _sha256(folder / fname)
        rows.append({"video": name, "track": None if p.track_id is None else int(p.track_id),
                     "input": str(input), **sequence_row(p.decoding, p.sequence, p.trajectory)})
    result = {"rows": rows, "outputs": outputs, "scored_from": scored_from}
    record = {"format": RESULT_FORMAT, "key": key, "input": str(input),
              "input_sha256": input_sha256, "bank": bank_id, "decoder": decoder,
              "options": options or {}, "rows": rows, "outputs": outputs}
    # last: its presence (with the right key and output hashes) marks the video done
    write_text(folder / "result.json", json.dumps(record, indent=1, sort_keys=True) + "\n")
    return result


# ------------------------------------------------------------- the collection
@dataclass
class CollectionResult:
    """What :func:`run_collection` did.

    rows : summary rows (one per video and track), in input order.
    decoded : names of the videos decoded in this run.
    cached : names of the videos whose outputs were already complete.
    failed : {name: error} of the videos that failed.
    seconds : wall time of the whole run.
    """

    rows: list
    decoded: list
    cached: list
    failed: dict
    seconds: float


def _done(folder: Path, key: str):
    """The result.json record if ``folder`` holds a complete result for ``key``."""
    try:
        rec = json.loads((folder / "result.json").read_text())
    except (OSError, ValueError):
        return None
    if rec.get("format") != RESULT_FORMAT or rec.get("key") != key:
        return None
    for fname, digest in (rec.get("outputs") or {}).items():
        f = folder / fname
        if not f.is_file() or _sha256(f) != digest:
            return None
    return rec


def _task_seconds(state: Path, task, version: str):
    """Wall time the runner recorded for ``task`` (None: no record)."""
    from hmmgait.sweep.runner import task_key
    try:
        return json.loads((state / "tasks" / f"{task_key(task, version)}.json")
                          .read_text())["seconds"]
    except (OSError, ValueError, KeyError):
        return None


def _load_hashes(path: Path) -> dict:
    try:
        got = json.loads(path.read_text())
        return got if isinstance(got, dict) else {}
    except (OSError, ValueError):
        return {}


def _bank_spec(models=None, matlab_models=None, default_seed: int = 0) -> dict:
    if matlab_models:
        return {"matlab_models": str(Path(matlab_models).resolve())}
    if models:
        return {"models": str(Path(models).resolve())}
    return {"default": int(default_seed)}


def run_collection(inputs, out_dir, *, models=None, matlab_models=None, decoder="dcs",
                   options: dict | None = None, init_state: int | None = None,
                   segment: dict | None = None, elevation: float | None = None,
                   step: float = 1.0, skip_bad_frames: bool = False, scores_dir=None,
                   request: dict | None = None,
                   workers: int = 1, dask: str | None = None, progress: bool = True,
                   resume: bool = True, log=None) -> CollectionResult:
    """Decode every video of ``inputs`` into ``out_dir`` (see the module docstring).

    Parameters
    ----------
    inputs : FRAMES items (paths, folders of videos, .txt lists) or
        :class:`CollectionInput` s.
    out_dir : the collection's output folder.
    decoder, options : a decoder configuration (:mod:`hmmgait.decode.base`), or a
        registry name and its options; the tasks receive it as JSON, its name and
        the options that rebuild it (:func:`hmmgait.decode.registry.spec`).
    models, matlab_models : the bank (neither: the default bank).
    request : more ``hmmgait decode`` settings (:data:`REQUEST_FIELDS`, JSON:
        ``segment``, ``people`` — default ``"all"`` —, ``person``, the camera,
        ``motion_cue``, ``gap_s``), as :class:`~hmmgait.run.decode_video.DecodeRequest`.
    workers, dask : local processes, or a Dask scheduler (``"local"``: a
        LocalCluster of ``workers`` processes) — :func:`hmmgait.sweep.runner.run_sweep`.
    resume : skip videos whose outputs are complete for the same key.

    Returns
    -------
    CollectionResult; ``out_dir/summary.csv`` and ``summary.json`` are written
    (failed videos included, with their error as status) before a
    :class:`~hmmgait.sweep.runner.SweepError` listing the failures is raised.
    """
    import sys

    from hmmgait.decode.registry import spec as decoder_spec
    from hmmgait.run.scorefile import bank_fingerprint
    from hmmgait.sweep.runner import SweepError, Task, code_version, run_sweep
    from hmmgait.util.atomic import write_text

    log = log or (lambda msg: print(msg, file=sys.stderr))
    t0 = time.perf_counter()
    videos = [v if isinstance(v, CollectionInput) else None for v in inputs]
    if any(v is None for v in videos):
        videos = expand_inputs(inputs)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    state = out / _STATE_DIR
    state.mkdir(exist_ok=True)
    spec = _bank_spec(models, matlab_models)
    bank = load_bank_spec(spec)            # trains the default bank once, before any worker
    bank_id = bank_fingerprint(bank)
    hashes_file = state / "hashes.json"
    hashes = _load_hashes(hashes_file)
    fn = "hmmgait.sweep.collection:decode_video"
    version = code_version(fn)
    if not isinstance(decoder, str):        # a configuration crosses to the tasks as JSON
        if options:
            raise ValueError("give options or a ready configuration, not both")
        decoder, options = decoder_spec(decoder)
    common = dict(bank=spec, bank_id=bank_id, decoder=decoder, options=dict(options or {}),
                  init_state=None if init_state is None else int(init_state),
                  segment=dict(segment or {}), elevation=elevation, step=float(step),
                  skip_bad_frames=bool(skip_bad_frames),
                  request={k: v for k, v in (request or {}).items() if v is not None})
    tasks, records, keys, earlier = [], {}, {}, {}
    for v in videos:
        digest = content_hash(v.path, hashes)
        ident = {k: val for k, val in common.items() if k != "bank"}  # bank: by fingerprint
        key = hashlib.sha1(json.dumps({"input_sha256": digest, "name": v.name, "code": version,
                                       **ident}, sort_keys=True).encode()).hexdigest()[:20]
        keys[v.name] = key
        # absolute paths: a worker may run in another folder (or on another
        # machine sharing the file system)
        task = Task(fn, dict(common, input=str(v.path.resolve()), name=v.name,
                             out_dir=str(out.resolve()),
                             key=key, input_sha256=digest,
                             scores_dir=None if scores_dir is None
                             else str(Path(scores_dir).resolve())),
                    label=v.name)
        rec = _done(out / v.name, key) if resume else None
        if rec is not None:
            records[v.name] = rec
            earlier[v.name] = _task_seconds(state, task, version)
            continue
        tasks.append(task)
    write_text(hashes_file, json.dumps(hashes, indent=0, sort_keys=True))
    if records:
        log(f"[collection] {len(records)} of {len(videos)} videos already decoded in {out}, "
            f"{len(tasks)} to decode")
    failed: dict = {}
    try:
        run_sweep(tasks, cache_dir=state / "tasks", workers=workers, dask=dask,
                  progress=progress, desc="videos", resume=False, log=log)
    except SweepError as exc:
        # {label: error} (an error's own text may hold "; ")
        failed.update(getattr(exc, "failures", None) or {"?": str(exc)})
    except Exception as exc:       # noqa: BLE001 - e.g. a Dask worker killed too often
        for t in tasks:
            failed[t.label] = f"{type(exc).__name__}: {exc}"
    decoded = []
    seconds = {}
    for t in tasks:
        rec = _done(out / t.label, keys[t.label])
        if rec is None:
            failed.setdefault(t.label, "not decoded")
            continue
        failed.pop(t.label, None)
        records[t.label] = rec
        decoded.append(t.label)
        seconds[t.label] = _task_seconds(state, t, version)
    rows = []
    for v in videos:
        rec = records.get(v.name)
        if rec is None:
            rows.append({"video": v.name, "track": None, "input": str(v.path.resolve()),
                         **{c: None for c in SUMMARY_COLUMNS[3:-1]}, "decoder": decoder,
                         "status": "failed: " + failed.get(v.name, "not decoded")})
            continue
        status = "decoded" if v.name in seconds else "cached"
        took = seconds.get(v.name, earlier.get(v.name))   # cached: the run that made it
        for r in rec["rows"]:
            rows.append({**{c: r.get(c) for c in SUMMARY_COLUMNS[:-2]},
                         "seconds": None if took is None else round(float(took), 3),
                         "status": status})
    _write_summary(out, rows)
    result = CollectionResult(rows=rows, decoded=decoded,
                              cached=[v.name for v in videos
                                      if v.name in records and v.name not in seconds],
                              failed=failed, seconds=time.perf_counter() - t0)
    if failed:
        raise SweepError(f"{len(failed)} of {len(videos)} videos failed (the others are in "
                         f"{out}; run again to retry): "
                         + "; ".join(f"{k}: {v}" for k, v in list(failed.items())[:5]))
    return result


def summary_rows(rows) -> str:
    """``rows`` as summary CSV text (columns :data:`SUMMARY_COLUMNS`)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS)
    for r in rows:
        w.writerow(["" if r.get(c) is None else r.get(c) for c in SUMMARY_COLUMNS])
    return buf.getvalue()


def _write_summary(out: Path, rows) -> None:
    from hmmgait.util.atomic import write_text
    write_text(out / "summary.csv", summary_rows(rows))
    write_text(out / "summary.json", json.dumps({"columns": list(SUMMARY_COLUMNS), "rows": rows},
                                                indent=1) + "\n")
