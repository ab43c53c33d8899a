"""Training the bank (C64 + 64 C4s, calibrated) on the synthetic ``train``
preset's silhouettes: seconds to fit, samples per second, and the ratio to
scikit-learn's liblinear (``LinearSVC(loss="hinge", dual=True)``) timed in the
same run on random pairs of the same data and extrapolated to the C64's pair
learners; the saved bank's size and load time.

``--quick`` fits on a subset of the preset (the fit grows with the number
of samples per pair of classes, so the full figure is not extrapolated).
"""
from __future__ import annotations

import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def liblinear_seconds_per_pair(X, y, n_pairs: int, seed: int = 0) -> float:
    """Seconds per pair learner of LinearSVC (liblinear dual hinge) on random pairs."""
    from sklearn.svm import LinearSVC

    rng = np.random.default_rng(seed)
    S = int(y.max()) + 1
    pairs = set()
    while len(pairs) < n_pairs:
        a, b = sorted(rng.choice(S, 2, replace=False).tolist())
        if (y == a).any() and (y == b).any():
            pairs.add((a, b))
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for a, b in pairs:
            m = (y == a) | (y == b)
            LinearSVC(C=1.0, loss="hinge", dual=True, max_iter=10000).fit(
                X[m], np.where(y[m] == a, 1, -1))
    return (time.perf_counter() - t) / n_pairs


def run(quick: bool = False) -> dict:
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.store import load_bank, save_bank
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
    bank = ClassifierBank(seed=0).fit(X, states, progress=False)
    fit = time.perf_counter() - t1
    out = {"bank.train_s": fit, "bank.train_samples": int(keep.sum()),
           "bank.train_samples_per_s": float(keep.sum() / fit),
           "bank.render_and_features_s": t_feat, "bank.quick_subset": bool(quick)}
    per = liblinear_seconds_per_pair(X, states, 10 if quick else 40)
    out["bank.liblinear_extrapolated_c64_s"] = per * bank.c64_n_learners
    out["bank.speedup_vs_liblinear"] = per * bank.c64_n_learners / bank.fit_report_["seconds_fit"]
    with tempfile.TemporaryDirectory() as tmp:
        d = save_bank(bank, Path(tmp) / "m", {"name": "hog"})
        out["bank.model_bytes"] = int(sum(p.stat().st_size for p in d.iterdir()))
        t = time.perf_counter()
        load_bank(d)
        out["bank.load_s"] = time.perf_counter() - t
    return out
