"""End to end ``decode`` throughput on 1280×720 JPEGs (read → segment → HOG
→ every classifier of a full-size bank → hmm-smooth → path), with 1 and 2
worker processes, and the binary SVM evaluations per frame of DCS against
C64 (the paper's cost measure) on the same scores.

The bank has the trained bank's size (one-versus-one C64: 2016 learners,
64 C4s) with random weights: throughput does not depend on the weights.
"""
from __future__ import annotations

import tempfile
import time

import numpy as np

from hmmgait.bench._timing import random_bank, reference_frames, same_scores, synthetic_jpegs


def _decode_once(folder, bank, params, workers):
    from hmmgait.run.streaming import decode_scored, score_frames

    t0 = time.perf_counter()
    scored = score_frames(folder, bank, params, workers=workers, progress=False)
    run = decode_scored(scored, "hmm-smooth", state_space=bank.state_space)
    return time.perf_counter() - t0, scored, run


def run(quick: bool = False) -> dict:
    from hmmgait.decode.registry import decode
    from hmmgait.vision.segment import SegmentParams

    n = 48 if quick else 400
    files, roi = reference_frames()
    bank = random_bank()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        if files is not None:               # the authors' frames, looped to n
            import os
            from pathlib import Path
            folder = Path(tmp) / "frames"
            folder.mkdir()
            for i in range(n):
                os.symlink(Path(files[i % len(files)]).resolve(), folder / f"f{i + 1:05d}.jpg")
            out["decode.source"] = "authors' 1280x720 JPEGs (looped), ROI 100,50,950,660"
        else:
            synthetic_jpegs(f"{tmp}/frames", n)
            folder, roi = f"{tmp}/frames", None
            out["decode.source"] = "synthetic 1280x720 JPEGs"
        params = SegmentParams(roi=roi)
        t1, scored, _ = _decode_once(folder, bank, params, 1)
        t2, scored2, _ = _decode_once(folder, bank, params, 2)
    out["decode.frames"] = n
    out["decode.frames_per_s_1_worker"] = n / t1
    out["decode.frames_per_s"] = n / t2                      # 2 workers: the target's setting
    out["decode.workers"] = 2
    out["decode.same_scores_1_and_2_workers"] = same_scores(scored.arrays.c64_log_proba,
                                                            scored2.arrays.c64_log_proba)
    scores = scored.scores(bank.state_space)
    dcs = decode("dcs", scores, state_space=bank.state_space, init_state=36)
    c64 = decode("c64", scored.scores(bank.state_space), state_space=bank.state_space)
    ok = ~scored.missing
    out["dcs_vs_c64.binary_evals_per_frame.dcs"] = float(dcs.binary_evaluations[ok].mean())
    out["dcs_vs_c64.binary_evals_per_frame.c64"] = float(c64.binary_evaluations[ok].mean())
    out["dcs_vs_c64.ratio"] = (out["dcs_vs_c64.binary_evals_per_frame.c64"]
                               / out["dcs_vs_c64.binary_evals_per_frame.dcs"])
    return out
