"""Decodings for the figures: re-decoded in this process from the cached scored scenarios.

The sweep returns report records (numbers), not decodings.  The figures
need the per-frame states and the integrated paths, so the few cells they
show are decoded again here from :func:`hmmgait.sweep.scored.scored_scenario`
— the sweep has already rendered and scored them, so this costs seconds
per decoder — with the same decoder seed (0) as
:func:`hmmgait.sweep.tasks.evaluate_task`, so the figures show the runs
the tables count.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paper_repro.cells import Cell

__all__ = ["Decoded", "decode_cell", "view_confusions", "per_class_errors"]


@dataclass
class Decoded:
    """One cell × seed decoded by some decoders.

    true_states : (T,) int, true_xy : (T, 2) metres, decodings / trajectories
    keyed by decoder name (:class:`~hmmgait.decode.result.Decoding`,
    :class:`~hmmgait.path.trajectory.Trajectory`).
    """

    cell: Cell
    seed: int
    true_states: np.ndarray
    true_xy: np.ndarray
    true_heading_deg: np.ndarray
    decodings: dict
    trajectories: dict
    records: list


def decode_cell(cell: Cell, seed: int, names) -> Decoded:
    """Decode ``cell`` (scored and cached by the sweep; built now if absent)."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    prepared = scored_scenario(cell.scenario, height=float(cell.height), seed=int(seed),
                               frames=int(cell.frames), perspective=cell.perspective,
                               features=cell.features)
    bank, _ = default_models(cell.features)
    recs, decs, trajs = decode_and_score(prepared, bank, list(names), {}, seed=0)
    lab = prepared.labels
    return Decoded(cell, int(seed), np.asarray(prepared.true_states),
                   np.stack([np.asarray(lab["x"], float), np.asarray(lab["y"], float)], 1),
                   np.asarray(lab["heading_deg"], float), decs, trajs, recs)


def view_confusions(decoded, name: str) -> np.ndarray:
    """(8, 8) view confusion counts of decoder ``name`` summed over ``decoded``
    (rows = true view V1..V8, columns = estimate; missing frames left out)."""
    from hmmgait.evaluation.metrics import view_confusion

    total = None
    for d in decoded:
        dec = d.decodings[name]
        c = np.asarray(view_confusion(d.true_states, dec.states, missing=dec.missing), float)
        total = c if total is None else total + c
    return total


def per_class_errors(decoded, name: str, kind: str) -> np.ndarray:
    """(n_seeds, 8) error % per true pose (``kind="pose"``) or view (``"view"``)
    of decoder ``name``, one row per decoded seed (NaN where a class never occurs)."""
    from hmmgait.evaluation.metrics import per_pose_error, per_view_error

    fn = {"pose": per_pose_error, "view": per_view_error}[kind]
    return np.stack([fn(d.true_states, d.decodings[name].states,
                        missing=d.decodings[name].missing) for d in decoded])
