"""CNN-feature jobs: person crops of synth data, the built-in small CNN, and
banks on CNN features (``train --features cnn``, ``evaluate --features cnn``).

The paper's CNN variant: the RGB crop around the person (from the same
segmentation box as the silhouette) → a fixed CNN → its penultimate layer
→ one-versus-all ECOC SVMs.  Here the CNN is either AlexNet from a local
weight file (``--cnn-weights``) or hmmgait's own small CNN, trained once on
the ``train`` preset's RGB crops and cached like the default bank.

A model folder trained on CNN features holds the bank (``bank.json``,
``bank.npz``) and the extractor (``cnn.npz`` + ``cnn.json``); the bank's
``features.params.weights_sha1`` pins the extractor, so a bank is never
used with features from another network.

Memory: full frames are never held for a whole training set — each frame
is read (or rendered to a temporary PNG and read back), cropped and
dropped; only the small crops are kept.
"""
from __future__ import annotations

from pathlib import Path
import shutil
import tempfile
import time

import numpy as np

from hmmgait.errors import HmmgaitError, ModelFileError
from hmmgait.util.progress import progress as progress_bar

CNN_FILE = "cnn.npz"


def crops_from_synth(result, crop, params=None, progress: bool = True, desc: str = "crops"):
    """Person crops of a :class:`~hmmgait.synth.result.SynthResult` with RGB frames.

    Each frame's box is the segmentation box of its ground-truth mask
    (:func:`~hmmgait.vision.segment.segment_mask`, as the HOG training
    path uses), and the crop is cut from the frame by ``crop(rgb, bbox)``.

    Returns
    -------
    crops : (n, rows, cols, 3) uint8 — the frames with a person only
    keep : (T,) bool — which frames gave a crop
    """
    from hmmgait.vision.segment import SegmentParams, segment_mask

    if result.frames is None:
        raise HmmgaitError("CNN features need the RGB frames: this synth data has masks only "
                           "(render it with RGB, e.g. `hmmgait synth --scenario train --rgb`)")
    params = params or SegmentParams()
    T = len(result)
    keep = np.zeros(T, bool)
    crops = []
    for t in progress_bar(range(T), T, desc, progress):
        seg = segment_mask(result.masks[t], params)
        if seg.silhouette is None or seg.bbox is None:
            continue
        crops.append(crop(np.asarray(result.frames[t]), seg.bbox))
        keep[t] = True
    if not crops:
        raise HmmgaitError("no frame of the synth data holds a person-sized silhouette")
    return np.stack(crops), keep


def preset_crops(crop, seed: int = 0, frames: int | None = None, progress: bool = True,
                 log=print):
    """Crops and states of the built-in ``train`` preset (RGB), rendered through
    a temporary folder so that no more than a few full frames are in memory."""
    from hmmgait.synth.scenarios import generate

    tmp = Path(tempfile.mkdtemp(prefix="hmmgait-train-rgb-"))
    try:
        log(f"[cnn] rendering the synthetic 'train' preset with RGB (seed {seed})…")
        data = generate("train", seed=seed, frames=frames, rgb=True, out=tmp, progress=progress)
        crops, keep = crops_from_synth(data, crop, progress=progress)
        states = np.asarray(data.labels["state"], np.int64)[keep]
        subjects = np.asarray(data.info.get("selection", {}).get("subject", []), np.int64)
        return crops, states, keep, (subjects[keep] if subjects.size == len(keep) else None)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def builtin_cnn_dir(seed: int = 0) -> Path:
    from hmmgait.run.workflow import code_fingerprint, default_cache_dir
    return default_cache_dir() / f"cnn-small-seed{seed}-{code_fingerprint()}"


def builtin_cnn(seed: int = 0, progress: bool = True, log=print, epochs: int | None = None):
    """hmmgait's small CNN trained on the ``train`` preset (cached).

    Returns ``(extractor, crops or None, states or None)``: the preset's crops
    come back when the network was trained now, so a caller fitting a bank on
    the same crops does not render them twice.
    """
    from hmmgait.vision.cnn import load_extractor, person_crop, save_extractor
    from hmmgait.vision.cnn_small import INPUT, train_small_cnn

    d = builtin_cnn_dir(seed)
    if (d / CNN_FILE).is_file():
        log(f"[cnn] using the cached small CNN {d / CNN_FILE}")
        try:
            return load_extractor(d / CNN_FILE), None, None
        except ModelFileError as exc:
            log(f"[cnn] cached CNN unusable ({exc}); retraining")
    t0 = time.perf_counter()
    crops, states, _, _ = preset_crops(lambda rgb, box: person_crop(rgb, box, INPUT), seed=seed,
                                       progress=progress, log=log)
    t_crops = time.perf_counter() - t0
    log(f"[cnn] training the small CNN on {len(states)} crops…")
    kw = {} if epochs is None else {"epochs": int(epochs)}
    ext = train_small_cnn(crops, states, seed=seed, log=log, **kw)
    ext.info["seconds_render_and_crop"] = t_crops
    ext.info["data"] = f"train preset, seed {seed}"
    save_extractor(ext, d / CNN_FILE)
    return ext, crops, states


def resolve_extractor(weights=None, seed: int = 0, progress: bool = True, log=print):
    """The extractor ``--cnn-weights FILE`` names, or the built-in small CNN."""
    from hmmgait.vision.cnn import load_extractor
    if weights is not None:
        return load_extractor(weights)
    return builtin_cnn(seed, progress=progress, log=log)[0]


def feature_info(extractor, params) -> dict:
    """``bank.json`` ``features`` of a CNN bank (extractor description + segmentation)."""
    info = extractor.describe()
    info["segment"] = {k: (list(v) if isinstance(v, tuple) else v)
                       for k, v in vars(params).items()}
    return info


def synth_training_data(dirs, extractor, progress: bool = True, log=print):
    """(X, states, per-folder counts, params) from synth folders with RGB frames."""
    from hmmgait.synth.io import kept_states, labelled_synth_folders
    from hmmgait.vision.segment import SegmentParams

    params = SegmentParams()
    Xs, ys, per = [], [], []
    for d, data in labelled_synth_folders(dirs):
        if data.frames is None:
            raise HmmgaitError(f"{d}: --features cnn needs the RGB frames (frames/), this "
                               f"folder has masks only; render it with RGB")
        log(f"[train] {d}: {len(data.masks)} frames → CNN ({extractor.arch}) features…")
        crops, keep = crops_from_synth(data, extractor.crop_rgb, params, progress)
        Xs.append(extractor(crops))
        states, counts = kept_states(d, data, keep)
        ys.append(states)
        per.append(counts)
    return np.concatenate(Xs), np.concatenate(ys), per, params


def train_cnn_bank_on_preset(out_dir, seed: int = 0, extractor=None, progress: bool = True,
                             log=print):
    """The bank on CNN features of the ``train`` preset, saved with its extractor.

    ``extractor`` None: the built-in small CNN (trained now if not cached).
    One-versus-all coding for C64 and the C4s, as the paper's CNN variant.
    Returns ``(bank, extractor, report)``.
    """
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.store import save_bank
    from hmmgait.vision.cnn import save_extractor
    from hmmgait.vision.segment import SegmentParams

    t0 = time.perf_counter()
    crops = states = None
    if extractor is None:
        extractor, crops, states = builtin_cnn(seed, progress=progress, log=log)
    if crops is None:
        crops, states, _, _ = preset_crops(extractor.crop_rgb, seed=seed, progress=progress,
                                           log=log)
    t1 = time.perf_counter()
    X = extractor(crops)
    t_feat = time.perf_counter() - t1
    log(f"[cnn] {len(X)} crops → {X.shape[1]} features in {t_feat:.1f} s "
        f"({len(X) / max(t_feat, 1e-9):.0f} /s); fitting C64 + 64 C4 (one-versus-all)…")
    bank = ClassifierBank(seed=seed, c64_coding="onevsall",
                          c4_coding="onevsall").fit(X, states, progress=progress)
    out = Path(out_dir)
    save_bank(bank, out, feature_info(extractor, SegmentParams()))
    save_extractor(extractor, out / CNN_FILE)
    report = {"samples": int(len(states)), "n_features": int(X.shape[1]),
              "seconds_features": t_feat, "features_per_second": len(X) / max(t_feat, 1e-9),
              "total_seconds": time.perf_counter() - t0, "cnn": extractor.info}
    log(f"[cnn] bank on CNN features done in {report['total_seconds']:.1f} s → {out}")
    return bank, extractor, report


def load_cnn_models(model_dir):
    """``(bank, extractor)`` of a model folder trained on CNN features."""
    from hmmgait.classify.store import load_bank

    d = Path(model_dir)
    bank = load_bank(d)
    return bank, load_cnn_extractor(d, bank)


def load_cnn_extractor(model_dir, bank):
    """The CNN a model folder's ``bank`` was trained on (its weights checked
    against the fingerprint the bank recorded)."""
    from hmmgait.vision.cnn import load_extractor

    d = Path(model_dir)
    info = getattr(bank, "feature_info_", {}) or {}
    if info.get("name") != "cnn":
        raise ModelFileError(f"{d}: the bank was trained on {info.get('name')!r} features, "
                             f"not cnn")
    if not (d / CNN_FILE).is_file():
        raise ModelFileError(f"{d}: {CNN_FILE} (the CNN the bank was trained on) is missing")
    ext = load_extractor(d / CNN_FILE)
    want = info.get("params", {}).get("weights_sha1")
    if want is not None and ext.fingerprint() != want:
        raise ModelFileError(f"{d / CNN_FILE}: weights {ext.fingerprint()} differ from the "
                             f"ones the bank was trained on ({want})")
    return ext


def default_cnn_models(seed: int = 0, progress: bool = True, log=print):
    """``(bank, extractor)``: the CNN-feature bank on the ``train`` preset, cached."""
    from hmmgait.run.workflow import cached_model, code_fingerprint, default_cache_dir

    d = default_cache_dir() / f"bank-cnn-seed{seed}-{code_fingerprint()}"
    return cached_model(d, load_cnn_models,
                        lambda tmp: train_cnn_bank_on_preset(tmp, seed=seed, progress=progress,
                                                             log=log),
                        log, "CNN-feature bank")
