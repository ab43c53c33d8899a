"""The one run path: scores → decoder → trajectory (scored against ground truth
by :func:`hmmgait.evaluation.metrics.score_run`, the layer above).

``hmmgait decode`` (through :func:`hmmgait.run.streaming.decode_scored`),
``evaluate`` and ``demo`` (through :func:`hmmgait.evaluation.scenarios.decode_and_score`)
and the sweeps all call :func:`run_decoder`, so the frame rate, the start
state, the seed and the decoder options reach every decoder the same way.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hmmgait.decode import registry
from hmmgait.decode.base import DecoderConfig
from hmmgait.path.trajectory import Trajectory, integrate_on_ground

__all__ = ["Run", "decoder_config", "run_decoder"]


@dataclass(frozen=True)
class Run:
    """One decoder's run: its Decoding and the integrated trajectory."""

    decoding: object          # hmmgait.decode.result.Decoding
    trajectory: Trajectory


def decoder_config(decoder, options: dict | None = None, *, fps=None,
                   seed: int | None = None) -> DecoderConfig:
    """A decoder configuration from a registry name and options (or a ready
    configuration), with the source's frame rate and the run's seed where
    the decoder takes them and was not told otherwise
    (:func:`hmmgait.decode.registry.run_config`, the one place that does this)."""
    return registry.run_config(decoder, options, seed=seed, fps=fps)


def run_decoder(scores, decoder, *, options: dict | None = None, init_state=None,
                seed: int | None = None, fps=None, step: float = 1.0, ground=None) -> Run:
    """Decode a score source and integrate the path.

    Parameters
    ----------
    scores : score source (:mod:`hmmgait.decode.scores`); never modified.
    decoder : registry name or a :class:`~hmmgait.decode.base.DecoderConfig`.
    options : decoder options (with a name).
    init_state : 0-based state before frame 1, or None.
    seed : seed for the decoders that draw random numbers.
    fps : the source's frame rate (None: unknown).
    step : trajectory step length.
    ground : :class:`hmmgait.path.camera.GroundTrack` or None — the walker's
        bearings (and ground positions): the path is drawn in the camera's
        ground frame (in metres where the camera is metric); None: the
        line-of-sight frame (bearing 0).
    """
    from hmmgait.run.ground import cycle_frames

    cfg = decoder_config(decoder, options, fps=fps, seed=seed)
    dec = cfg.decode(scores, init_state=init_state)
    traj = integrate_on_ground(dec.states, ground, state_space=dec.state_space,
                               heading_deg=dec.heading_deg, step=step,
                               window=cycle_frames(fps))
    return Run(dec, traj)
