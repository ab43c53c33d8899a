"""Compare decoders on synthetic scenarios against ground truth.

One scenario is rendered (RGB), segmented and featurised once; the bank
scores every frame once (:func:`hmmgait.run.streaming.score_features`);
then each decoder runs on those scores (counting its own cost), so all
decoders see the same frames and the same calibrated scores.  Every record
follows DESIGN.md's report format.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import time

import numpy as np

from hmmgait.decode.registry import run_config
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.evaluation.metrics import recovery_frames  # noqa: F401 (re-export)
from hmmgait.evaluation.metrics import GroundTruth, score_run
from hmmgait.run.decoder import run_decoder
from hmmgait.run.streaming import score_features


@dataclass(frozen=True)
class PreparedScenario:
    """A rendered, segmented and featurised scenario with its ground truth."""

    scenario: str
    height: float | None
    seed: int
    perspective: str
    features_name: str
    labels: dict
    feature_set: object            # hmmgait.run.pipeline.FeatureSet, or None when scored
    camera: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    scored: object = None          # hmmgait.run.streaming.ScoredVideo (features not kept)

    @property
    def true_states(self) -> np.ndarray:
        return np.asarray(self.labels["state"], dtype=np.int64)

    @property
    def missing(self) -> np.ndarray:
        src = self.scored if self.scored is not None else self.feature_set
        return np.asarray(src.missing, dtype=bool)


#: Elevation of the built-in training preset's camera (h = 10 m, d = 30 m).
TRAIN_ELEVATION_DEG = float(np.degrees(np.arctan2(10.0, 30.0)))


def scenario_homography(camera: dict, target_elevation_deg: float = TRAIN_ELEVATION_DEG):
    """Homography that re-renders a synth camera's frames as if seen from
    ``target_elevation_deg`` (a virtual rotation about the camera's x-axis).

    The default bank is trained on h = 10 m silhouettes, so test frames are
    rotated to that elevation rather than to a level camera: the classifiers
    then see the geometry they were trained on.
    """
    from hmmgait.vision.perspective import homography_from_elevation
    if "elevation_deg" not in camera or "K" not in camera:
        raise ValueError("the scenario's camera has no elevation_deg/K: cannot correct perspective")
    return homography_from_elevation(float(np.mean(camera["elevation_deg"])) - target_elevation_deg,
                                     np.asarray(camera["K"], float))


def prepare_scenario(name: str, height=None, seed: int = 0, frames: int | None = None,
                     perspective: str = "off", features: str = "hog", segment_params=None,
                     progress: bool = True, bank=None, workers: int = 1) -> PreparedScenario:
    """Render scenario ``name`` and extract its per-frame features
    (``features``: "hog" or a CNN extractor, :func:`hmmgait.run.pipeline.extract_features`).

    With ``bank``, the frames are rendered to a temporary folder (not held in
    memory) and scored in chunks by :func:`hmmgait.run.streaming.score_frames`:
    the result holds ``scored`` (scores, no features) instead of
    ``feature_set``, and memory stays flat in the number of frames.
    """
    if bank is not None:
        return _prepare_scored(name, height, seed, frames, perspective, features,
                               segment_params, progress, bank, workers)
    from hmmgait.run.pipeline import extract_features
    from hmmgait.synth.scenarios import generate
    from hmmgait.vision.frames import ArraySource
    from hmmgait.vision.segment import SegmentParams

    if perspective not in ("on", "off"):
        raise ValueError(f"perspective must be 'on' or 'off', got {perspective!r}")
    result = generate(name, height=height, seed=seed, frames=frames, rgb=True, progress=progress)
    H = scenario_homography(result.camera) if perspective == "on" else None
    fs = extract_features(ArraySource(result.frames), segment_params or SegmentParams(),
                          homography=H, features=features, progress=progress)
    return PreparedScenario(scenario=name, height=height, seed=seed, perspective=perspective,
                            features_name=getattr(features, "name", features),
                            labels=result.labels, feature_set=fs,
                            camera=result.camera, info=dict(getattr(result, "info", {}) or {}))


def _prepare_scored(name, height, seed, frames, perspective, features, segment_params,
                    progress, bank, workers) -> PreparedScenario:
    import tempfile

    from hmmgait.run.streaming import score_frames
    from hmmgait.synth.scenarios import generate
    from hmmgait.vision.segment import SegmentParams

    if perspective not in ("on", "off"):
        raise ValueError(f"perspective must be 'on' or 'off', got {perspective!r}")
    with tempfile.TemporaryDirectory(prefix="hmmgait-scenario-") as tmp:
        result = generate(name, height=height, seed=seed, frames=frames, rgb=True,
                          progress=progress, out=tmp)
        H = scenario_homography(result.camera) if perspective == "on" else None
        scored = score_frames(tmp, bank, segment_params or SegmentParams(),
                              homography=H, features=features, progress=progress,
                              workers=workers)
        from hmmgait.run.scorefile import bank_fingerprint

        scored.info.update(bank=bank_fingerprint(bank), source=f"scenario {name}",
                           height=height, seed=int(seed))
        labels, camera = result.labels, result.camera
        info = dict(getattr(result, "info", {}) or {})
        del result
    return PreparedScenario(scenario=name, height=height, seed=seed, perspective=perspective,
                            features_name=features, labels=labels, feature_set=None,
                            camera=camera, info=info, scored=scored)


def prepare_motion(path, height: float = 10.0, distance: float = 30.0, seed: int = 0,
                   control: bool = False, perspective: str = "off", features: str = "hog",
                   segment_params=None, progress: bool = True) -> PreparedScenario:
    """Render a recorded motion (``.npz``, DESIGN.md ``--motion``) and extract its features.

    ``control`` renders the same-path control instead: the parametric
    walker on the recording's own path and timing
    (:func:`hmmgait.synth.scenarios.motion_control`).  The record's
    scenario is ``motion:<file stem>`` or ``motion-control:<file stem>``.
    """
    from pathlib import Path as _P

    from hmmgait.run.pipeline import extract_features
    from hmmgait.synth.motion import load_motion
    from hmmgait.synth.scenarios import generate_motion
    from hmmgait.vision.frames import ArraySource
    from hmmgait.vision.segment import SegmentParams

    if perspective not in ("on", "off"):
        raise ValueError(f"perspective must be 'on' or 'off', got {perspective!r}")
    joints, fps = load_motion(path)
    result = generate_motion(joints, fps, height=height, distance=distance, seed=seed,
                             progress=progress, rgb=True, source=str(path), control=control)
    H = scenario_homography(result.camera) if perspective == "on" else None
    fs = extract_features(ArraySource(result.frames), segment_params or SegmentParams(),
                          homography=H, features=features, progress=progress)
    fs = replace(fs, fps=float(fps))
    name = ("motion-control:" if control else "motion:") + _P(path).stem
    return PreparedScenario(scenario=name, height=height, seed=seed, perspective=perspective,
                            features_name=getattr(features, "name", features),
                            labels=result.labels, feature_set=fs, camera=result.camera,
                            info=dict(result.info))


def scenario_ground(prepared: PreparedScenario):
    """The walker's :class:`~hmmgait.path.camera.GroundTrack` in a scenario:
    its boxes' bottom centres (mapped back through the perspective
    correction) seen by the scenario's camera (world frame, metres); None
    when the scenario has no camera pose."""
    from hmmgait.path.camera import GroundCamera, foot_points, ground_track

    cam = prepared.camera or {}
    if "K" not in cam or not ("position" in cam or "positions" in cam):
        return None
    src = prepared.scored if prepared.scored is not None else prepared.feature_set
    missing = np.asarray(src.missing, bool)
    boxes = [None if missing[t] else b for t, b in enumerate(src.bboxes or [None] * missing.size)]
    H = scenario_homography(cam) if prepared.perspective == "on" else None
    return ground_track(GroundCamera.from_camera_json(cam), foot_points(boxes, H),
                        np.arange(missing.size))


def decode_and_score(prepared: PreparedScenario, bank, decoders, decoder_options=None,
                     init_state=None, seed: int = 0, step: float = 1.0,
                     state_space: StateSpace = DEFAULT_STATE_SPACE, motion_cue: float = 0.0,
                     bearing: bool = True):
    """Run every decoder on the prepared scenario (through
    :func:`hmmgait.run.decoder.run_decoder`, on one scoring pass).

    ``decoders``: configurations (:mod:`hmmgait.decode.base`; each carries its
    own options and seed) or registry names, built with ``decoder_options``
    (``{name: {option: value}}``) and ``seed``
    (:func:`hmmgait.decode.registry.run_config`).

    ``motion_cue`` > 0 adds the image-motion view evidence of
    :mod:`hmmgait.vision.motion_cue` (its ``kappa_max``) to what the
    probabilistic decoders read (DCS and C64 are unchanged); the camera's
    elevation comes from the scenario's camera.

    ``bearing``: draw the paths in the world's ground frame, in metres
    (:func:`scenario_ground`: the scenario's camera and the boxes' foot
    points); False: the line-of-sight frame of old, in steps.

    Returns ``(records, decodings, trajectories)``; records are DESIGN.md
    report records, decodings/trajectories are keyed by decoder name.
    """
    decoder_options = decoder_options or {}
    fs = prepared.feature_set
    from hmmgait.errors import HmmgaitError
    from hmmgait.run.pipeline import check_bank_features
    if bank.state_space != state_space:
        raise HmmgaitError(f"{getattr(bank, 'source_', None) or 'the bank'} classifies "
                           f"{bank.state_space} states, the ground truth uses {state_space}")
    # what was scored: the streamed scores or the in-memory features
    src = prepared.scored if prepared.scored is not None else fs
    if prepared.scored is None:
        check_bank_features(bank, prepared.features_name, fs.features.shape[1])
    t0 = time.perf_counter()
    if prepared.scored is not None:        # scored while streaming (same arrays)
        scores = prepared.scored.scores(state_space)
        scoring_seconds = float(prepared.scored.info.get("scoring_seconds", 0.0))
    else:
        scores = score_features(bank, fs.features, fs.missing).to_scores(bank.state_space)
        scoring_seconds = time.perf_counter() - t0
    if motion_cue > 0:
        from hmmgait.decode.evidence import WithViewEvidence
        from hmmgait.vision.motion_cue import view_log_evidence
        elev = float(np.mean(prepared.camera.get("elevation_deg", TRAIN_ELEVATION_DEG)))
        scores = WithViewEvidence(scores, view_log_evidence(
            src.bboxes, src.missing, src.fps or 30.0, n_views=state_space.n_views,
            elevation_deg=elev, kappa_max=float(motion_cue)))
    if scores.state_space != state_space:
        raise ValueError(f"the bank uses {scores.state_space}, evaluation was given "
                         f"{state_space}")
    truth = GroundTruth(states=prepared.true_states,
                        xy=np.stack([np.asarray(prepared.labels["x"], float),
                                     np.asarray(prepared.labels["y"], float)], 1),
                        heading_deg=np.asarray(prepared.labels["heading_deg"], float))
    ground = scenario_ground(prepared) if bearing else None
    records, decodings, trajectories = [], {}, {}
    configs = [run_config(d, None if not isinstance(d, str) else decoder_options.get(d, {}),
                          seed=seed) for d in decoders]
    for cfg in configs:
        name = cfg.name
        run = run_decoder(scores, cfg, init_state=init_state, fps=src.fps, step=step,
                          ground=ground)
        rec = {"scenario": prepared.scenario, "height": prepared.height, "seed": prepared.seed,
               "features": prepared.features_name, "perspective": prepared.perspective,
               "decoder": name}
        if motion_cue > 0:
            rec["motion_cue"] = float(motion_cue)
        figures = score_run(run.decoding, run.trajectory, truth)
        recovery = figures.pop("recovery_frames")
        rec.update(figures)
        rec.update({"scoring_seconds": scoring_seconds, "recovery_frames": recovery,
                    "init_state": None if init_state is None else int(init_state)})
        records.append(rec)
        decodings[name] = run.decoding
        trajectories[name] = run.trajectory
    return records, decodings, trajectories


def format_table(records, columns=("scenario", "height", "decoder", "e_pose_te", "e_pose_no_te",
                                   "e_view_te", "e_view_no_te", "trajectory_error",
                                   "recovery_frames", "binary_evaluations_per_frame")) -> str:
    """A plain-text table of report records (for the terminal)."""
    def fmt(v):
        if v is None:
            return "-"
        if isinstance(v, float):
            return f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"
        return str(v)
    short = {"binary_evaluations_per_frame": "svm/frame", "trajectory_error": "traj_err",
             "recovery_frames": "recover"}
    head = [short.get(c, c) for c in columns]
    rows = [[fmt(r.get(c)) for c in columns] for r in records]
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(head)]
    line = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))
    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(r) for r in rows])
