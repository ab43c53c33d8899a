"""The cadence-aware decoders on the paper's problem size (a 1652-frame video,
Scenario 3's length), against ``hmm-smooth`` timed in the same run.

* ``cadence.smooth_frames_per_s``: ``cadence-smooth`` (forward–backward over
  the expanded chain, compiled loops; graph built per call), target ≥ 2000;
* ``cadence.ratio_to_hmm_smooth``: its time over ``hmm-smooth``'s on the
  same scores (> 1: slower by that factor);
* ``cadence.viterbi_frames_per_s``, ``cadence.lag_frames_per_s``.

Every time is the best of N runs, compile excluded (one warm-up call).
"""
from __future__ import annotations

import numpy as np

from hmmgait.bench._timing import best_of


def run(quick: bool = False) -> dict:
    from scipy.special import log_softmax

    from hmmgait.bench.kernels import make_problem
    from hmmgait.decode import registry
    from hmmgait.decode.scores import ArrayScores

    T = 1652
    repeat = 2 if quick else 5
    _, _, emit = make_problem(T)
    sc = ArrayScores(c64_log_proba=log_softmax(emit, axis=1))
    out = {"cadence.frames": T}
    timed = {}
    for name in ("hmm-smooth", "cadence-smooth", "cadence-viterbi", "cadence-lag"):
        registry.decode(name, sc)                       # warm-up: JIT / numba cache load
        timed[name], d = best_of(lambda: registry.decode(name, sc), repeat)
        if name == "cadence-smooth":
            out["cadence.expanded_states"] = int(d.info["expanded_states"])
            out["cadence.edges"] = int(d.info["edges"])
    out["cadence.smooth_frames_per_s"] = T / timed["cadence-smooth"]
    out["cadence.viterbi_frames_per_s"] = T / timed["cadence-viterbi"]
    out["cadence.lag_frames_per_s"] = T / timed["cadence-lag"]
    out["cadence.hmm_smooth_frames_per_s"] = T / timed["hmm-smooth"]
    out["cadence.ratio_to_hmm_smooth"] = timed["cadence-smooth"] / timed["hmm-smooth"]
    return out
