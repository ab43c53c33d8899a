"""Multi-stage jobs shared by ``hmmgait demo`` and ``hmmgait evaluate``:
training the default bank on the synthetic ``train`` preset, and finding
(or building) it in a cache folder.
"""
from __future__ import annotations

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
                         progress: bool = True, log=print, shown_as=None):
    """Render the ``train`` preset (masks only), featurise, fit, calibrate and
    save a bank to ``out_dir``.  Returns ``(bank, report dict)``.  ``shown_as``:
    the folder named in the log (``out_dir`` may be a temporary one renamed later)."""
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
    log(f"[train] done in {report['total_seconds']:.1f} s (fit {fit_s:.1f} s) → "
        f"{out_dir if shown_as is None else shown_as}")
    return bank, report


def code_fingerprint() -> str:
    """Short hash of the source files that determine the default bank."""
    from hmmgait.util.fingerprint import source_hash
    return source_hash(Path(__file__).resolve().parent.parent, _BANK_SOURCES)[:10]


def cached_model(d, load, train, log=print, what: str = "model"):
    """The model folder ``d`` loaded, or built by ``train(folder)`` and then loaded.

    One builder at a time per folder (a file lock: parallel jobs such as
    ``pytest -n`` or sweeps wait for the first and then load its result),
    and the folder is built under a temporary name and renamed in one step,
    so an interrupted training never leaves an entry that looks complete.
    A cached folder that no longer loads (``ValueError``: an older schema)
    is rebuilt.
    """
    import fcntl
    import shutil

    from hmmgait.util.atomic import atomic_directory
    d = Path(d)
    d.parent.mkdir(parents=True, exist_ok=True)
    with open(d.parent / f"{d.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if (d / "bank.json").is_file():
                log(f"[train] using the cached {what} {d}")
                try:
                    return load(d)
                except ValueError as exc:
                    log(f"[train] cached {what} at {d} is unusable ({exc}); retraining")
                    shutil.rmtree(d, ignore_errors=True)   # else the new one could not take its name
            with atomic_directory(d) as tmp:
                train(tmp)
            return load(d)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def default_bank_dir(features: str = "hog", seed: int = 0) -> Path:
    """The one folder of the default bank for ``features`` (``hog`` / ``cnn``):
    ``$HMMGAIT_CACHE/bank-<features>-seed<seed>-<code hash>``.  ``demo``,
    ``evaluate``, ``decode`` without ``--models`` and ``repro`` all use it."""
    return default_cache_dir() / f"bank-{features}-seed{int(seed)}-{code_fingerprint()}"


def default_bank(seed: int = 0, progress: bool = True, log=print):
    """The bank trained on the ``train`` preset, from the cache or trained now."""
    from hmmgait.classify.store import load_bank
    d = default_bank_dir("hog", seed)
    return cached_model(d, load_bank,
                        lambda tmp: train_bank_on_preset(tmp, seed=seed, progress=progress,
                                                         log=log, shown_as=d),
                        log, "default bank")
