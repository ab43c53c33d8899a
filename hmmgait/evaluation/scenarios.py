"""Compare decoders on synthetic scenarios against ground truth.

One scenario is rendered (RGB), segmented and featurised once; the bank
scores every frame once (:func:`hmmgait.decode.scores.precompute_scores`);
then each decoder runs on those scores (counting its own cost), so all
decoders see the same frames and the same calibrated scores.  Every record
follows DESIGN.md's report format.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np

from hmmgait.decode.scores import precompute_scores
from hmmgait.graph.states import DEFAULT_STATE_SPACE, StateSpace
from hmmgait.evaluation.metrics import recovery_frames  # noqa: F401 (re-export)
from hmmgait.run.decoder import GroundTruth, run_decoder


@dataclass(frozen=True)
class PreparedScenario:
    """A rendered, segmented and featurised scenario with its ground truth."""

    scenario: str
    height: float | None
    seed: int
    perspective: str
    features_name: str
    labels: dict
    feature_set: object            # hmmgait.run.pipeline.FeatureSet
    camera: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def true_states(self) -> np.ndarray:
        return np.asarray(self.labels["state"], dtype=np.int64)

    @property
    def missing(self) -> np.ndarray:
        return np.asarray(self.feature_set.missing, dtype=bool)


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
                     progress: bool = True) -> PreparedScenario:
    """Render scenario ``name`` and extract its per-frame features."""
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
                            features_name=features, labels=result.labels, feature_set=fs,
                            camera=result.camera, info=dict(getattr(result, "info", {}) or {}))


def decode_and_score(prepared: PreparedScenario, bank, decoders, decoder_options=None,
                     init_state=None, seed: int = 0, step: float = 1.0,
                     state_space: StateSpace = DEFAULT_STATE_SPACE):
    """Run every decoder on the prepared scenario (through
    :func:`hmmgait.run.decoder.run_decoder`, on one scoring pass).

    Returns ``(records, decodings, trajectories)``; records are DESIGN.md
    report records, decodings/trajectories are keyed by decoder name.
    """
    decoder_options = decoder_options or {}
    fs = prepared.feature_set
    t0 = time.perf_counter()
    scores = precompute_scores(bank, fs.features, fs.missing)
    scoring_seconds = time.perf_counter() - t0
    if scores.state_space != state_space:
        raise ValueError(f"the bank uses {scores.state_space}, evaluation was given "
                         f"{state_space}")
    truth = GroundTruth(states=prepared.true_states,
                        xy=np.stack([np.asarray(prepared.labels["x"], float),
                                     np.asarray(prepared.labels["y"], float)], 1),
                        heading_deg=np.asarray(prepared.labels["heading_deg"], float))
    records, decodings, trajectories = [], {}, {}
    for name in decoders:
        run = run_decoder(scores, name, options=decoder_options.get(name, {}),
                          init_state=init_state, seed=seed, fps=fs.fps, step=step, truth=truth)
        rec = {"scenario": prepared.scenario, "height": prepared.height, "seed": prepared.seed,
               "features": prepared.features_name, "perspective": prepared.perspective,
               "decoder": name}
        figures = dict(run.metrics)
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
