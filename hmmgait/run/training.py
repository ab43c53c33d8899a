"""Training the classifier bank (what ``hmmgait train`` does, as library calls):
:func:`load_training_data` turns synth folders into features through
:func:`hmmgait.run.pipeline.features_from_masks` (the same segmentation → HOG
chain a video goes through); :func:`fit_bank` fits and calibrates the bank
(:meth:`~hmmgait.classify.bank.ClassifierBank.fit`), saves it
(:func:`hmmgait.classify.store.save_bank`) and writes
``MODEL_DIR/training_report.json``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hmmgait.errors import HmmgaitError

__all__ = ["REPORT_NAME", "load_training_data", "fit_bank"]

REPORT_NAME = "training_report.json"


def load_training_data(dirs, features: str = "hog", progress: bool = True, log=print):
    """(X (n, D), states (n,), per-folder counts) from synth folders; missing frames dropped."""
    from hmmgait.run.pipeline import features_from_masks
    from hmmgait.synth.io import kept_states, labelled_synth_folders
    from hmmgait.vision.segment import SegmentParams

    params = SegmentParams()
    Xs, ys, per = [], [], []
    for d, data in labelled_synth_folders(dirs):
        log(f"[train] {d}: {len(data.masks)} silhouettes → {features} features…")
        fs = features_from_masks(data.masks, params, features=features, progress=progress)
        keep = ~fs.missing
        Xs.append(fs.features[keep].astype(np.float32))
        states, counts = kept_states(d, data, keep)
        ys.append(states)
        per.append(counts)
    widths = {x.shape[1] for x in Xs if len(x)}
    if len(widths) > 1:
        raise HmmgaitError(f"the folders give features of different lengths: {sorted(widths)}")
    X, y = np.concatenate(Xs), np.concatenate(ys)
    if len(y) == 0:
        raise HmmgaitError("no usable silhouettes in " + ", ".join(map(str, dirs)))
    return X, y, per, params


def _dir_size(d: Path) -> int:
    return int(sum(p.stat().st_size for p in d.iterdir() if p.is_file()))


def fit_bank(X, y, per, params, out, *, features: str = "hog", extractor=None,
             seed: int = 0, calibration_fraction: float = 0.2, coding: str = "onevsone",
             fit_c64: bool = True, refit: bool = True, n_jobs=None, progress: bool = False,
             seconds_features: float = 0.0):
    """Fit, calibrate and save the bank (and the CNN ``extractor`` beside it, if
    any) into ``out``; returns ``(bank, report)``, the report as written to
    ``out/training_report.json``."""
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.store import describe_features, save_bank
    from hmmgait.util.atomic import write_text

    out = Path(out)
    bank = ClassifierBank(calibration_fraction=calibration_fraction, seed=seed, n_jobs=n_jobs,
                          c64_coding=coding, c4_coding=coding, fit_c64=fit_c64,
                          refit=refit).fit(X, y, progress=progress)
    rep = bank.fit_report_
    if extractor is None:
        save_bank(bank, out, describe_features(features, params))
    else:
        from hmmgait.run.cnn_workflow import CNN_FILE, feature_info
        from hmmgait.vision.cnn import save_extractor
        save_bank(bank, out, feature_info(extractor, params))
        save_extractor(extractor, out / CNN_FILE)
    report = {"data": per, "features": features, "coding": coding, "seed": seed,
              "seconds_features": seconds_features, "model_bytes": _dir_size(out), **rep}
    write_text(out / REPORT_NAME, json.dumps(report, indent=1))
    return bank, report
