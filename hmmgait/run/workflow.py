"""Multi-stage jobs shared by ``hmmgait demo`` and ``hmmgait evaluate``:
training the default bank on the synthetic ``train`` preset, and finding
(or building) it in a cache folder.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path
import time

# the code that decides what the default bank is: its hash names the cache
# entry, so a cached bank is never reused after the renderer, segmentation,
# HOG or training code changed
_BANK_SOURCES = ("synth", "vision", "classify", "run/pipeline.py", "graph/states.py",
                 "run/cnn_workflow.py")


def default_cache_dir() -> Path:
    """``$HMMGAIT_CACHE`` or ``~/.cache/hmmgait``."""
    env = os.environ.get("HMMGAIT_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "hmmgait"


def train_bank_on_preset(out_dir, seed: int = 0, frames: int | None = None, features: str = "hog",
                         progress: bool = True, log=print):
    """Render the ``train`` preset (masks only), featurise, fit, calibrate and
    save a bank to ``out_dir``.  Returns ``(bank, report dict)``."""
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.store import describe_features, save_bank
    from hmmgait.run.pipeline import features_from_masks
    from hmmgait.synth.scenarios import generate
    from hmmgait.vision.segment import SegmentParams

    if features != "hog":
        raise ValueError(f"features {features!r} is not available yet; use 'hog'")
    t0 = time.perf_counter()
    log(f"[train] rendering the synthetic 'train' preset (seed {seed})…")
    data = generate("train", seed=seed, frames=frames, rgb=False, progress=progress)
    params = SegmentParams()
    log(f"[train] {len(data.masks)} silhouettes → HOG features…")
    fs = features_from_masks(data.masks, params, progress=progress)
    keep = ~fs.missing
    states = data.labels["state"][keep]
    del data                    # the full-frame masks (≈ 0.9 GB) are not needed to fit
    # float32 features: the fitted weights are float32 too, which halves the
    # bank's memory (the C64 alone has 2016 × 32292 weights)
    import numpy as np
    X = fs.features[keep].astype(np.float32)
    fs = None
    log(f"[train] fitting C64 + 64 C4 on {int(keep.sum())} samples…")
    t1 = time.perf_counter()
    bank = ClassifierBank(seed=seed).fit(X, states, progress=progress)
    del X
    fit_s = time.perf_counter() - t1
    save_bank(bank, out_dir, describe_features(features, params))
    report = {"samples": int(keep.sum()), "dropped": int((~keep).sum()),
              "fit_seconds": fit_s, "total_seconds": time.perf_counter() - t0,
              "classes_covered": int(len(set(states.tolist())))}
    log(f"[train] done in {report['total_seconds']:.1f} s (fit {fit_s:.1f} s) → {out_dir}")
    return bank, report


def code_fingerprint() -> str:
    """Short hash of the source files that determine the default bank."""
    root = Path(__file__).resolve().parent.parent          # hmmgait/
    h = hashlib.sha1()
    for name in _BANK_SOURCES:
        p = root / name
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:10]


def default_bank(seed: int = 0, progress: bool = True, log=print):
    """The bank trained on the ``train`` preset, from the cache or trained now."""
    import fcntl

    from hmmgait.classify.store import load_bank
    d = default_cache_dir() / f"bank-hog-seed{seed}-{code_fingerprint()}"
    d.parent.mkdir(parents=True, exist_ok=True)
    # one trainer at a time per cache entry: parallel jobs (pytest -n, sweeps)
    # wait for the first to finish and then load its bank
    with open(d.parent / f"{d.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if (d / "bank.json").exists():
                log(f"[train] using the cached default bank {d}")
                try:
                    return load_bank(d)
                except ValueError as exc:   # stale schema: retrain rather than fail
                    log(f"[train] cached model at {d} is unusable ({exc}); retraining")
                    import shutil
                    shutil.rmtree(d, ignore_errors=True)   # else the new entry could not take its name
            from hmmgait.util.atomic import atomic_directory
            # built under a temporary name and renamed in one step: an interrupted
            # training never leaves a half-written cache entry that looks complete
            with atomic_directory(d) as tmp:
                bank, _ = train_bank_on_preset(tmp, seed=seed, progress=progress, log=log)
            return bank
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
