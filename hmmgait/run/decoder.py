"""The one run path: scores → decoder → trajectory (→ metrics).

``hmmgait decode`` (through :func:`hmmgait.run.streaming.decode_scored`),
``evaluate`` and ``demo`` (through :func:`hmmgait.evaluation.scenarios.decode_and_score`)
and the sweeps all call :func:`run_decoder`, so the frame rate, the start
state, the seed and the decoder options reach every decoder the same way.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hmmgait.evaluation import metrics
from hmmgait.decode import registry
from hmmgait.decode.base import DecoderConfig
from hmmgait.graph.heading import wrap_deg
from hmmgait.path.trajectory import Trajectory, integrate_states

__all__ = ["GroundTruth", "Run", "decoder_config", "run_decoder", "score_run"]


@dataclass(frozen=True)
class GroundTruth:
    """What a run is scored against (T frames).

    states : (T,) int — true 0-based states.
    xy : (T, 2) float — true positions (the trajectory's units).
    heading_deg : (T,) float — true heading relative to the line of sight.
    """

    states: np.ndarray
    xy: np.ndarray
    heading_deg: np.ndarray


@dataclass(frozen=True)
class Run:
    """One decoder's run: its Decoding, the integrated trajectory and, when a
    ground truth was given, the DESIGN.md report figures (``metrics``)."""

    decoding: object          # hmmgait.decode.result.Decoding
    trajectory: Trajectory
    metrics: dict | None = None


def decoder_config(decoder, options: dict | None = None, *, fps=None,
                   seed: int | None = None) -> DecoderConfig:
    """A decoder configuration from a registry name and options (or a ready
    configuration), with the source's frame rate and the run's seed where
    the decoder takes them and was not told otherwise."""
    if isinstance(decoder, DecoderConfig):
        if options:
            raise ValueError("give options or a ready configuration, not both")
        cfg = decoder
    else:
        opts = dict(options or {})
        if seed is not None and "seed" in registry.options_of(decoder):
            opts.setdefault("seed", seed)
        cfg = registry.config(decoder, **opts)
    return registry.with_source_rate(cfg, fps)


def score_run(decoding, trajectory, truth: GroundTruth) -> dict:
    """Report figures of one run against ground truth (DESIGN.md report fields)."""
    ss = decoding.state_space
    true = np.asarray(truth.states, np.int64)
    rec = dict(metrics.error_rates(true, decoding.states, decoding.missing, ss))
    rec["by_view"] = metrics.errors_by_true_view(true, decoding.states, decoding.missing, ss)
    terr = metrics.trajectory_error(trajectory.xy, np.asarray(truth.xy, float))
    # both headings are relative to the line of sight: compare directly
    heading_err = float(np.abs(wrap_deg(trajectory.heading_deg
                                        - np.asarray(truth.heading_deg, float))).mean())
    rec.update({"trajectory_error": terr["trajectory_error"],
                "heading_error_deg": heading_err,
                "pose_changes": decoding.pose_changes,
                "true_pose_changes": int(np.count_nonzero(np.diff(ss.pose(true)))),
                "binary_evaluations_per_frame": float(np.mean(decoding.binary_evaluations)),
                "kernel_seconds": float(decoding.kernel_seconds),
                "recovery_frames": metrics.recovery_frames(true, decoding.states,
                                                           state_space=ss)})
    return rec


def run_decoder(scores, decoder, *, options: dict | None = None, init_state=None,
                seed: int | None = None, fps=None, step: float = 1.0,
                truth: GroundTruth | None = None) -> Run:
    """Decode a score source and integrate the path (and score it).

    Parameters
    ----------
    scores : score source (:mod:`hmmgait.decode.scores`); never modified.
    decoder : registry name or a :class:`~hmmgait.decode.base.DecoderConfig`.
    options : decoder options (with a name).
    init_state : 0-based state before frame 1, or None.
    seed : seed for the decoders that draw random numbers.
    fps : the source's frame rate (None: unknown).
    step : trajectory step length.
    truth : score the run against this ground truth.
    """
    cfg = decoder_config(decoder, options, fps=fps, seed=seed)
    dec = cfg.decode(scores, init_state=init_state)
    traj = integrate_states(dec.states, step=step, state_space=dec.state_space,
                            heading_deg=dec.heading_deg)
    return Run(dec, traj, None if truth is None else score_run(dec, traj, truth))
