"""What ``evaluate --out`` and ``demo`` write for one scenario (CSV, scores, plots)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hmmgait.evaluation import metrics

__all__ = ["write_scenario_outputs"]


def write_scenario_outputs(out, prepared, decodings, trajectories, with_seed: bool = False):
    """Write one scenario's decodings into folder ``out``: a decode CSV per decoder,
    the scores (the score cache's format), the decoders-vs-truth plot and each
    decoder's confusion matrices; file names ``<scenario>[-h<H>][-seed<N>]-…``
    (``with_seed``: several seeds share the folder)."""
    from hmmgait.evaluation.plots import plot_comparison, plot_confusions
    from hmmgait.report.decode_csv import write_decode_csv

    tag = prepared.scenario.replace(":", "-") + ("" if prepared.height is None
                                                 else f"-h{prepared.height:g}")
    if with_seed:                     # several seeds: one set of files each
        tag += f"-seed{prepared.seed}"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, dec in decodings.items():
        write_decode_csv(out / f"{tag}-{name}.csv", dec, trajectories[name])
    if getattr(prepared, "scored", None) is not None:     # the score cache's format
        from hmmgait.run.scorefile import save_scores

        save_scores(out / f"{tag}-scores.npz", prepared.scored,
                    bank_id=prepared.scored.info["bank"])
    true = prepared.true_states
    true_xy = np.stack([prepared.labels["x"], prepared.labels["y"]], 1)
    plot_comparison(out / f"{tag}-decoders.png", true, true_xy, decodings, trajectories,
                    title=f"{tag}: decoders vs ground truth")
    for name, dec in decodings.items():
        plot_confusions(out / f"{tag}-{name}-confusion.png",
                        metrics.pose_confusion(true, dec.states, missing=dec.missing),
                        metrics.view_confusion(true, dec.states, missing=dec.missing),
                        title=f"{tag} {name}")
