"""``hmmgait decode`` as one library call: frames → people → scored sequences
→ any decoder → standing / gap rules → path → CSVs, figure, overlay.

    source ─┬─ segment "auto" (video) ──► run.people.score_people ─► ScoredSequence per track
            └─ segment "threshold" ─────► run.streaming.score_frames ─► one ScoredSequence
    ScoredSequence ─► decode_people: run.decoder.run_decoder (the measured rate sets the prior;
                   a tracked person's motion adds view evidence: vision.motion_cue)
                   ─► run.holds.apply_holds (standing rows and long gaps: no steps)
                   ─► report/ (decode CSV per person, tracks table, figure, overlay)

The people front end (``hmmgait.run.people``) is imported when it is used:
without it, ``auto`` falls back to the authors' threshold segmentation and
says so.
"""
from __future__ import annotations

import importlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hmmgait.errors import FrameError, HmmgaitError
from hmmgait.run.holds import DEFAULT_GAP_S, apply_holds
from hmmgait.vision.segment import SegmentParams

__all__ = ["DEFAULT_DECODER", "SEGMENTS", "DecodeRequest", "PersonRun", "VideoDecode",
           "resolve_segment", "select_people", "decode_video", "decode_people"]

#: The best soft decoder on every row of the paper's tables on hmmgait's
#: scenarios (paper_repro/README.md, "Best soft decoder vs DCS": s2 e_pose
#: 6.2 % vs DCS 21.1 %, e_view 3.6 % vs 9.0 %); ``--decoder dcs`` is the paper's.
DEFAULT_DECODER = "pf-heading-lag"
#: κ of the motion cue on tracked people (0 turns it off): see DecodeRequest.
#: A von Mises of concentration κ has a circular spread of about 1/√κ rad
#: (16 → 14°; pf-heading tempers its evidence by 0.5, so the filter sees
#: about 20°): the error expected of a direction of motion read from the
#: image under an assumed camera (elevation off by 15° turns a diagonal by
#: ~10°) plus the sway of a walker's path within a stride.  Measured against
#: ground truth on the rendered crowd (seeds 0, 1, 150 frames, the scene's
#: own camera; experiments/motion_cue_kappa.py), pf-heading-lag heading MAE
#: κ 0 / 8 / 16 / 32: 13.9° / 10.5° / 10.1° / 12.7° (view within one bin
#: 0.957 / 0.973 / 0.973 / 0.962); on the five real clips of issue 19 the MAE
#: against each walker's motion falls from κ 8 to 16 on every clip
#: (docs/results/real_clips; that yardstick shares the cue's direction, so
#: it cannot choose κ alone: beyond 16 the truth gets worse).
DEFAULT_MOTION_CUE = 16.0
#: camera elevation (degrees below the horizon) assumed for the motion cue
#: when --elevation is not given: a camera "above at an angle"
DEFAULT_CAMERA_ELEVATION = 45.0
SEGMENTS = ("auto", "threshold")


@dataclass(frozen=True)
class DecodeRequest:
    """Everything ``hmmgait decode`` was asked (checked by the command).

    frames : video / image folder / synth folder (None with ``scores``).
    models, matlab_models : the bank (neither: the default bank).
    decoder, options : a decoder configuration (``decode`` passes one), or a
        registry name and its options.
    init_label : MATLAB label of the state before frame 1, or None.
    segment : "auto", "threshold" or None (auto for a video without --roi/--threshold).
    params : SegmentParams (roi, threshold) for the threshold segmentation.
    elevation : camera elevation (degrees) for the perspective correction, or None.
    people : "all", an int N (the N longest walking tracks) or None (the longest one).
    person : a track id, or None.
    tracks : bool — every person is decoded (the tracks table has them all).
    scores : a score file (``hmmgait score``) to decode instead of frames.
    split_video : bool — with ``workers`` > 1 and a HOG bank, each worker scores
        its own parts of the video (run/parallel.py; the same scores).
    camera_height, camera_elevation, hfov : the camera model of the path
        (:func:`hmmgait.run.ground.run_camera`; None: a synth folder's
        camera.json, else a 60° field of view; the elevation defaults to
        ``elevation``).
    motion_cue : κ of the view evidence from each tracked person's direction of
        motion (:func:`hmmgait.path.los.los_view_log_evidence`), for
        the people front end; None: :data:`DEFAULT_MOTION_CUE`, 0: off.  The
        camera is ``elevation`` (else :data:`DEFAULT_CAMERA_ELEVATION`) and
        ``hfov`` (else 60°) — an assumption, stated by the summary.
    keep_c4 : score the 64 C4s even when the decoder needs only the C64 (a
        collection's score files then serve every decoder).
    """

    frames: str | None = None
    models: str | None = None
    matlab_models: str | None = None
    decoder: object = DEFAULT_DECODER          # a DecoderConfig, or a registry name
    options: dict = field(default_factory=dict)
    init_label: int | None = None
    segment: str | None = None
    params: SegmentParams = SegmentParams()
    elevation: float | None = None
    step: float = 1.0
    workers: int = 1
    skip_bad_frames: bool = False
    progress: bool = True
    people: object = None
    person: int | None = None
    tracks: bool = False
    scores: str | None = None
    gap_s: float = DEFAULT_GAP_S
    split_video: bool = False
    camera_height: float | None = None
    camera_elevation: float | None = None
    motion_cue: float | None = None
    hfov: float | None = None
    keep_c4: bool = False


@dataclass(frozen=True)
class PersonRun:
    """One person's decode: the sequence, the decoding and its path with the
    standing / gap rules applied (:class:`hmmgait.run.holds.Held`)."""

    track_id: int | None
    sequence: object          # ScoredSequence
    decoding: object          # Decoding (confidence NaN on inferred rows)
    trajectory: object        # Trajectory (held on standing / inferred rows)
    standing: np.ndarray
    inferred: np.ndarray
    track: object = None      # TrackSummary or None

    @property
    def label(self) -> str:
        return "person" if self.track_id is None else f"track {self.track_id}"

    @property
    def heel_strikes(self) -> int:
        """Heel strikes on the drawn path (none on held standing / inferred rows)."""
        return int(len(self.trajectory.foot_strikes(self.decoding.state_space.n_poses)))


@dataclass(frozen=True)
class VideoDecode:
    """What :func:`decode_video` produced.

    people : the selected persons (decode CSVs, figure), in output order.
    decoded : every decoded person (the tracks table), by track id.
    tracks : every track the front end found (empty on the threshold path).
    segment : the segmentation used ("auto" / "threshold" / "scores").
    notes : lines for the user (fallbacks, selection).
    """

    people: list
    decoded: list
    tracks: list
    segment: str
    source: object = None
    notes: list = field(default_factory=list)
    request: DecodeRequest | None = None


def resolve_segment(segment, source, params: SegmentParams) -> str:
    """``auto`` for a video given without --roi/--threshold, else ``threshold``
    (image and synth folders keep the authors' segmentation unless asked)."""
    from hmmgait.vision.frames import VideoSource

    if segment is not None:
        if segment not in SEGMENTS:
            raise HmmgaitError(f"--segment must be one of {', '.join(SEGMENTS)}, got {segment!r}")
        return segment
    default = SegmentParams()
    tuned = params.roi is not None or params.threshold != default.threshold
    return "auto" if isinstance(source, VideoSource) and not tuned else "threshold"


def _people_module():
    """``hmmgait.run.people`` (the people front end), or None when absent."""
    try:
        return importlib.import_module("hmmgait.run.people")
    except ImportError:
        return None


def select_people(sequences, tracks, people=None, person=None) -> list[int]:
    """Indices into ``sequences`` of the persons to report.

    ``person``: that track id; ``people="all"``: every track (by id); an int
    N: the N tracks with the most walking frames; None: the one with the most
    (ties: the longer, then the lower id).
    """
    summaries = {t.track_id: t for t in tracks or ()}
    ids = [s.track_id for s in sequences]
    if person is not None:
        if person not in ids:
            known = ", ".join(str(i) for i in sorted(i for i in ids if i is not None)) or "none"
            raise HmmgaitError(f"--person {person}: no such track (tracks: {known})")
        return [ids.index(person)]
    if people == "all":
        return sorted(range(len(sequences)), key=lambda i: (ids[i] is None, ids[i] or 0))

    def walking(i):
        s = sequences[i]
        t = summaries.get(s.track_id)
        if t is not None:
            w = t.walking_frames
        elif s.activity is not None:
            w = int(np.sum(np.asarray(s.activity) == "walking"))
        else:
            w = int(np.sum(~s.missing))
        return (-w, -s.n_frames, ids[i] or 0)

    n = 1 if people is None else int(people)
    if n < 1:
        raise HmmgaitError(f"--people must be 'all' or a number ≥ 1, got {people}")
    return sorted(range(len(sequences)), key=walking)[:n]


def _no_person(label, seq, params: SegmentParams) -> HmmgaitError:
    reasons = Counter(r for r, m in zip(seq.reasons, seq.missing) if m and r)
    why = (f"most often: {reasons.most_common(1)[0][0]}" if reasons else "no reason given")
    hint = ""
    if params.roi is not None or params.threshold != SegmentParams().threshold:
        hint = "; check --roi / --threshold"
    return HmmgaitError(f"{label}: no person found in any of its {seq.n_frames} frames "
                        f"({why}){hint}")


def _score_threshold(req, source, bank, features, H):
    from hmmgait.run import streaming

    if isinstance(features, str):
        from hmmgait.vision.hog import hog_length

        # refused before any frame is read (also for stand-in banks in tests)
        streaming.check_bank_features(bank, "hog", hog_length(req.params.out_shape))
    # streaming, HOG and CNN alike: features are dropped once scored (memory
    # flat in the frames); an HMM decoder needs only the C64: the C4s are
    # neither run nor kept
    c4 = (req.keep_c4 or streaming.needs_c4(req.decoder, req.options)
          or not getattr(bank, "has_c64", False))
    if req.split_video and req.workers > 1 and isinstance(features, str):
        from hmmgait.run.parallel import score_frames_parallel

        return score_frames_parallel(source, bank, req.params, homography=H,
                                     workers=req.workers, progress=req.progress,
                                     skip_bad_frames=req.skip_bad_frames, c4=c4)
    return streaming.score_frames(source, bank, req.params, homography=H, features=features,
                                  workers=req.workers, progress=req.progress,
                                  skip_bad_frames=req.skip_bad_frames, c4=c4)


def decode_video(req: DecodeRequest, *, log=print, models=None) -> VideoDecode:
    """Run ``hmmgait decode``'s whole job (no outputs written:
    :func:`hmmgait.run.decode_outputs.write_outputs`).

    ``models``: ``(bank, features)`` already loaded (a collection's worker
    keeps them across videos); None: :func:`hmmgait.run.inputs.load_models`
    of ``req.models`` / ``req.matlab_models``."""
    from hmmgait.graph.states import DEFAULT_STATE_SPACE
    from hmmgait.run import inputs
    from hmmgait.vision.frames import open_frames

    notes = []
    init_state = None if req.init_label is None else int(req.init_label) - 1
    tracks = []
    if req.scores is not None:
        from hmmgait.run.scorefile import load_scores

        bank = (inputs.load_bank(req.models, req.matlab_models)
                if (req.models or req.matlab_models) else None)
        sequences = [load_scores(req.scores, bank=bank)]
        space = bank.state_space if bank is not None else DEFAULT_STATE_SPACE
        segment, source = "scores", None
        if req.frames is not None:          # only to show a frame in the figure
            source = open_frames(req.frames, skip_bad_frames=True)
    else:
        source = open_frames(req.frames, skip_bad_frames=req.skip_bad_frames)
        if req.params.roi is not None:
            inputs.check_roi(req.params.roi, source)
        segment = resolve_segment(req.segment, source, req.params)
        people_mod = _people_module() if segment == "auto" else None
        if segment == "auto" and people_mod is None:
            notes.append("the people front end (hmmgait.run.people) is not installed: "
                         "using the threshold segmentation")
            segment = "threshold"
        bank, features = models if models is not None else inputs.load_models(
            req.models, req.matlab_models, progress=req.progress, log=log)
        space = bank.state_space
        if init_state is not None and not 0 <= init_state < space.n_states:
            raise HmmgaitError(f"--init-label must be a MATLAB label 1…{space.n_states}, got "
                               f"{req.init_label}")
        H = inputs.homography(req.elevation, source, req.frames)
        try:
            if segment == "auto":
                from hmmgait.vision.people import PeopleParams

                if not isinstance(features, str):
                    # the tracker cuts silhouettes, not the RGB crops a CNN reads
                    raise HmmgaitError("the people front end (--segment auto) scores HOG banks "
                                       "only; for a CNN bank use --segment threshold (with --roi)")

                if req.workers > 1:
                    notes.append(f"--workers {req.workers}"
                                 + (" --split-video" if req.split_video else "")
                                 + ": the people front end scores in one process (parallel "
                                 "scoring is the threshold segmentation's: --segment threshold)")
                sequences, tracks = people_mod.score_people(
                    source, bank, people_params=PeopleParams(), segment_params=req.params,
                    features=features, progress=req.progress)
                sequences, tracks = list(sequences), list(tracks)
            else:
                sequences = [_score_threshold(req, source, bank, features, H)]
        except FrameError as exc:
            if req.skip_bad_frames:
                raise
            raise FrameError(f"{exc} (--skip-bad-frames turns it into a missing frame)",
                             frame=exc.frame, path=exc.path) from None
    label = Path(req.frames or req.scores).name
    if not sequences:
        n = getattr(source, "frame_count", None) or (len(source) if source is not None else 0)
        raise HmmgaitError(f"{label}: no person found in any of its {n} frames (the people "
                           "front end kept no track; try --segment threshold with --roi)")
    from hmmgait.run.ground import first_frame_size

    # one read of the first frame: the frame size of the path's camera and of the
    # motion cue's
    frame_size = first_frame_size(source) if source is not None else None
    return decode_scored_people(sequences, tracks, req, space, segment=segment, label=label,
                                source=source, frame_size=frame_size, notes=notes)


def decode_scored_people(sequences, tracks, req: DecodeRequest, space, *, segment: str,
                         label: str, source=None, frame_size=None, info=None,
                         notes=None) -> VideoDecode:
    """The decoding stage of :func:`decode_video`, after scoring: choose the
    people (``req.people`` / ``req.person``), build the path's camera, add the
    motion cue and :func:`decode_people` each chosen track.

    ``sequences``: the scored sequences (one per track); ``tracks``: the
    front end's track summaries (or stand-ins with ``track_id`` and
    ``walking_frames``); ``frame_size``: (width, height) pixels of the video,
    which the motion cue needs (people front end only, ``segment == "auto"``);
    ``info``: the camera information (default: the first sequence's). Also
    the whole decode of a collection's score files
    (:mod:`hmmgait.sweep.collection`), which never reads frames."""
    from hmmgait.run.ground import run_camera

    notes = [] if notes is None else notes
    chosen = select_people(sequences, tracks, req.people, req.person)
    if segment == "auto" and len(sequences) > 1 and req.people is None and req.person is None:
        s = sequences[chosen[0]]
        notes.append(f"{len(sequences)} tracks; decoding the longest walking one (track "
                     f"{s.track_id}); --people all or --person ID for others")
    decode_idx = list(range(len(sequences))) if (req.tracks or req.people == "all") else chosen
    # the path's camera: bearings from each person's foot points (paths on the ground)
    camera = run_camera(source, info=sequences[0].info if info is None else info,
                        frame_size=frame_size, hfov_deg=req.hfov,
                        height_m=req.camera_height,
                        elevation_deg=(req.camera_elevation if req.camera_elevation is not None
                                       else req.elevation))
    size = tuple(frame_size) if segment == "auto" and frame_size is not None else None
    if size is not None and _motion_kappa(req) > 0:
        notes.append(f"motion cue κ={_motion_kappa(req):g} from each track's direction of "
                     f"motion, camera assumed {_camera(req)[0]:g}° below the horizon, "
                     f"{_camera(req)[1]:g}° wide (--elevation, --motion-cue 0 turns it off)")
    runs = decode_people(sequences, tracks, decode_idx, req, space, chosen=chosen, label=label,
                         image_size=size, camera=camera)
    people = [runs[i] for i in chosen]
    decoded = [runs[i] for i in sorted(runs, key=lambda i: sequences[i].track_id or 0)]
    return VideoDecode(people=people, decoded=decoded, tracks=tracks, segment=segment,
                       source=source, notes=notes, request=req)


def _motion_kappa(req) -> float:
    return DEFAULT_MOTION_CUE if req.motion_cue is None else float(req.motion_cue)


def _camera(req):
    from hmmgait.path.camera import DEFAULT_HFOV_DEG

    elev = req.camera_elevation if req.camera_elevation is not None else req.elevation
    return (DEFAULT_CAMERA_ELEVATION if elev is None else float(elev),
            DEFAULT_HFOV_DEG if req.hfov is None else float(req.hfov))


def motion_evidence(seq, req: DecodeRequest, image_size, n_views: int = 8, camera=None):
    """(T, n_views) motion-cue log-evidence of one tracked person, or None (no
    foot points, no image size, or the cue off).  ``camera``: the run's path
    camera, used when it is metric (a synth camera.json, --camera-height);
    else the camera assumed from --elevation/--hfov."""
    kappa = _motion_kappa(req)
    if kappa <= 0 or image_size is None or seq.foot_xy is None or seq.times_s is None:
        return None
    from hmmgait.path.los import los_view_log_evidence

    elev, hfov = _camera(req)
    heights = np.array([np.nan if b is None else float(b[3]) for b in
                        (seq.bboxes or [None] * seq.n_frames)])
    metric = camera is not None and camera.metric
    frames = (np.asarray(seq.frame_numbers, np.int64) - 1
              if metric and camera.rotations.shape[0] > 1 else None)
    return los_view_log_evidence(seq.times_s, seq.foot_xy, heights, ~seq.missing, image_size,
                                 n_views=n_views, elevation_deg=elev, hfov_deg=hfov,
                                 kappa_max=kappa, camera=camera if metric else None,
                                 frames=frames)


def decode_people(sequences, tracks, indices, req: DecodeRequest, space, *, chosen=(),
                  label: str = "video", image_size=None, camera=None) -> dict:
    """{index: PersonRun} of ``sequences[i]`` for i in ``indices``: the decoder
    (the measured rate sets its prior; with ``image_size``, a tracked person's
    direction of motion adds view evidence, :func:`motion_evidence`), then the
    standing / gap rules (``camera``: the path's ground camera,
    :func:`hmmgait.run.ground.run_camera`; None: the line-of-sight frame).

    A sequence with nothing observed is left out, or refused with a one-line
    error when it is one of ``chosen`` (the persons asked for)."""
    from hmmgait.run.decoder import run_decoder

    init_state = None if req.init_label is None else int(req.init_label) - 1
    summaries = {t.track_id: t for t in tracks or ()}
    runs = {}
    for i in indices:
        seq = sequences[i]
        if seq.missing.all():
            if i in chosen:
                raise _no_person(label if seq.track_id is None else
                                 f"{label} track {seq.track_id}", seq, req.params)
            continue                          # another person with nothing seen: left out
        scores = seq.scores(space)
        ev = motion_evidence(seq, req, image_size, space.n_views, camera=camera)
        if ev is not None and np.any(ev):
            from hmmgait.decode.evidence import WithViewEvidence

            scores = WithViewEvidence(scores, ev)
        r = run_decoder(scores, req.decoder, options=dict(req.options),
                        init_state=init_state, fps=seq.fps, step=req.step)
        held = apply_holds(r.decoding, seq, step=req.step, gap_s=req.gap_s, camera=camera)
        runs[i] = PersonRun(track_id=seq.track_id, sequence=seq, decoding=held.decoding,
                            trajectory=held.trajectory, standing=held.standing,
                            inferred=held.inferred, track=summaries.get(seq.track_id))
    return runs
