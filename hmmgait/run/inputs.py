"""What ``decode`` and ``score`` read before any frame is scored: the bank,
the perspective correction and the ROI check (one copy, below the commands)."""
from __future__ import annotations

import json

from pathlib import Path

import numpy as np

from hmmgait.errors import HmmgaitError

__all__ = ["load_bank", "load_models", "homography", "check_roi", "check_folder"]


def check_folder(path, flag: str, what: str) -> Path:
    """An existing input folder, or a one-line error naming ``flag`` (what it should hold)."""
    p = Path(path)
    if not p.exists():
        raise HmmgaitError(f"{flag} {p}: folder not found (expected {what})")
    if not p.is_dir():
        raise HmmgaitError(f"{flag} {p}: is a file, expected a folder ({what})")
    return p


def _looks_like_matlab_folder(path: Path) -> bool:
    return any(path.glob("classifier*.mat"))


def load_bank(models=None, matlab_models=None, *, log=print, progress: bool = True):
    """The classifier bank a decode uses.

    ``matlab_models``: the authors' classifier folder; ``models``: a bank
    saved by ``hmmgait train`` (a CNN bank comes with its CNN); neither: the
    default bank, the one ``evaluate`` and ``demo`` use (trained on the
    synthetic ``train`` preset on first use, then cached).
    """
    if matlab_models:
        from hmmgait.classify.matlab import load_matlab_bank

        check_folder(matlab_models, "--matlab-models",
                     "the authors' classifier01.mat … classifier64.mat")
        return load_matlab_bank(matlab_models)
    if models is None:
        from hmmgait.run.workflow import default_bank

        return default_bank(progress=progress, log=log)
    d = check_folder(models, "--models", "a bank saved by `hmmgait train`")
    if not (d / "bank.json").is_file() and _looks_like_matlab_folder(d):
        raise HmmgaitError(f"--models {d}: this folder holds MATLAB classifiers "
                           "(classifier*.mat), not a bank saved by `hmmgait train`: pass it "
                           f"as --matlab-models {d}")
    from hmmgait.classify.store import load_bank as _load

    return _load(d)


def load_models(models=None, matlab_models=None, *, log=print, progress: bool = True):
    """``(bank, features)``: the bank (:func:`load_bank`) and what it reads —
    ``"hog"``, or the CNN extractor a CNN bank's folder holds (checked against
    the weights the bank was trained on)."""
    bank = load_bank(models, matlab_models, log=log, progress=progress)
    if models is not None and (getattr(bank, "feature_info_", None) or {}).get("name") == "cnn":
        from hmmgait.run.cnn_workflow import load_cnn_extractor
        return bank, load_cnn_extractor(models, bank)
    return bank, "hog"


def homography(elevation, source, frames_label=None):
    """The perspective correction for a camera ``elevation`` (degrees), or None.

    Intrinsics from a synth folder's camera.json, else a 60° horizontal field
    of view on the first readable frame's size."""
    if elevation is None:
        return None
    from hmmgait.vision.frames import SynthFolderSource
    from hmmgait.vision.perspective import default_intrinsics, homography_from_elevation

    K = None
    if isinstance(source, SynthFolderSource):
        try:
            K = np.asarray(source.camera()["K"], float)
        except (FileNotFoundError, KeyError):
            K = None
    if K is None:
        for _, rgb, _ in source:
            if rgb is not None:
                K = default_intrinsics(rgb.shape[1], rgb.shape[0])
                break
    if K is None:
        raise ValueError(f"{frames_label or source}: no readable frame to size the camera "
                         "intrinsics")
    return homography_from_elevation(elevation, K)


def check_roi(roi, source) -> None:
    """The crop must overlap the frames: checked on the first readable frame
    (an unreadable one is reported by the decode itself)."""
    from hmmgait.vision.segment import imcrop

    for number, rgb, _ in source:
        if rgb is None:
            continue
        crop, _, _ = imcrop(np.asarray(rgb), roi)
        if crop.size == 0:
            x, y, w, h = roi
            raise HmmgaitError(f"--roi {x},{y},{w},{h} lies outside the frames (frame {number} "
                               f"is {rgb.shape[1]}×{rgb.shape[0]} pixels; X,Y are 1-based "
                               f"column, row of the top-left corner)")
        return


_BANKS: dict = {}          # per process: a worker loads each bank once


def load_bank_spec(spec: dict):
    """The bank a JSON spec names: ``{"models": DIR}``, ``{"matlab_models": DIR}``
    or ``{"default": SEED}`` (the default bank, trained on first use)."""
    key = json.dumps(spec, sort_keys=True)
    if key in _BANKS:
        return _BANKS[key]
    if "matlab_models" in spec:
        from hmmgait.classify.matlab import load_matlab_bank
        bank = load_matlab_bank(spec["matlab_models"])
    elif "models" in spec:
        from hmmgait.classify.store import load_bank
        bank = load_bank(spec["models"])
    else:
        from hmmgait.run.workflow import default_bank
        bank = default_bank(seed=int(spec.get("default", 0)), progress=False)
    _BANKS.clear()                                  # one bank in memory at a time
    _BANKS[key] = bank
    return bank
