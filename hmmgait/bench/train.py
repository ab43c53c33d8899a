"""Training the bank (C64 + 64 C4s, calibrated) on the synthetic ``train``
preset's silhouettes: seconds to fit, and samples per second.

``--quick`` fits on a subset of the preset (the fit grows with the number
of samples per pair of classes, so the full figure is not extrapolated).
"""
from __future__ import annotations

import time

import numpy as np


def run(quick: bool = False) -> dict:
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.run.pipeline import features_from_masks
    from hmmgait.synth.scenarios import generate

    n = 128 if quick else None
    t0 = time.perf_counter()
    data = generate("train", seed=0, frames=n, rgb=False, progress=False)
    fs = features_from_masks(data.masks, progress=False)
    keep = ~fs.missing
    states = data.labels["state"][keep]
    del data
    X = fs.features[keep].astype(np.float32)
    t_feat = time.perf_counter() - t0
    t1 = time.perf_counter()
    ClassifierBank(seed=0).fit(X, states, progress=False)
    fit = time.perf_counter() - t1
    return {"bank.train_s": fit, "bank.train_samples": int(keep.sum()),
            "bank.train_samples_per_s": float(keep.sum() / fit),
            "bank.render_and_features_s": t_feat, "bank.quick_subset": bool(quick)}
