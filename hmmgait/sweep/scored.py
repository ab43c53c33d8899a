"""Scored scenarios, cached: render + segment + features + bank scores once, decode many times.

Sweeps decode the same rendered scenario under many decoder settings
(beam widths, stay probabilities, noise levels …).  :func:`scored_scenario`
renders and scores a scenario with the default bank once and keeps the
result in ``<cache>/scored/<key>.npz`` (the score-file format of
:mod:`hmmgait.run.scorefile`) plus ``<key>-truth.npz`` (ground-truth
labels) and ``<key>.json`` (camera and scenario info); later calls, in any
process, load it.  The key hashes the arguments and the code version of
the whole package, so a cached entry never outlives the code that made it.
Building is under a file lock: parallel workers asking for the same
scenario wait for the first builder.
"""
from __future__ import annotations

from functools import lru_cache
import hashlib
import json
from pathlib import Path

import numpy as np


# the code that decides a scored scenario (renderer, segmentation, features,
# classifiers, the default bank's training): not the decoders, so sweeps over
# decoder code reuse the scores
_SCORED_SOURCES = ("synth", "vision", "classify", "run/pipeline.py", "run/streaming.py",
                   "run/scorefile.py", "run/workflow.py", "run/cnn_workflow.py",
                   "graph/states.py", "evaluation/scenarios.py", "sweep/scored.py")

__all__ = ["scored_scenario", "default_models", "resolved_height"]


def resolved_height(scenario: str, height):
    """``height`` with the scenario's default filled in (a float, or None for
    names that are not presets).  Cache keys use it, so ``--scenario s1`` and
    ``--scenario s1 --height 2`` — the same run — are one entry."""
    from hmmgait.synth.scenarios import SCENARIOS

    if height is None:
        spec = SCENARIOS.get(scenario)
        height = None if spec is None else spec.default_height
    return None if height is None else float(height)


_MODELS: dict = {}


def default_models(features: str = "hog", models: str | None = None, progress: bool = False,
                   log=None):
    """``(bank, features)``: the bank and what to featurise with, loaded once per process.

    ``models`` None: the default bank (HOG) or CNN bank and its extractor,
    trained into the model cache if absent (``progress``/``log`` show that
    training; quiet by default, as in workers); else the folder written by
    ``hmmgait train`` (HOG) or by the CNN workflow (``features="cnn"``).
    """
    if features not in ("hog", "cnn"):
        raise ValueError(f"features must be 'hog' or 'cnn', got {features!r}")
    key = (features, None if models is None else str(models))
    if key in _MODELS:
        return _MODELS[key]
    log = log or (lambda *_: None)
    if models is not None and features == "cnn":
        from hmmgait.run.cnn_workflow import load_cnn_models
        got = load_cnn_models(models)
    elif models is not None:
        from hmmgait.classify.store import load_bank
        got = load_bank(models), "hog"
    elif features == "hog":
        from hmmgait.run.workflow import default_bank
        got = default_bank(progress=progress, log=log), "hog"
    else:
        from hmmgait.run.cnn_workflow import default_cnn_models
        got = default_cnn_models(progress=progress, log=log)
    _MODELS[key] = got
    return got


@lru_cache(maxsize=1)
def scored_code_version() -> str:
    """Hash of the source files in ``_SCORED_SOURCES``."""
    from hmmgait.util.fingerprint import source_hash
    return source_hash(Path(__file__).resolve().parent.parent, _SCORED_SOURCES)[:16]


def _key(**kw) -> str:
    text = json.dumps({**kw, "code": scored_code_version()}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, tuple):
        return list(v)
    return v


def scored_scenario(scenario: str, height=None, seed: int = 0, frames: int | None = None,
                    perspective: str = "off", features: str = "hog", cache_dir=None,
                    models: str | None = None, progress: bool = False):
    """The scenario rendered and scored by the default bank (``features``), cached.

    ``models`` names another bank folder (:func:`default_models`); the key
    then holds that bank's fingerprint.  ``progress`` shows frame bars
    while building (not part of the key).

    Returns a :class:`~hmmgait.evaluation.scenarios.PreparedScenario` with
    ``scored`` set (no features), ready for
    :func:`~hmmgait.evaluation.scenarios.decode_and_score`.
    """
    import fcntl

    from hmmgait.evaluation.scenarios import PreparedScenario
    from hmmgait.run.scorefile import load_scores

    root = Path(cache_dir) if cache_dir is not None else _default_root()
    root.mkdir(parents=True, exist_ok=True)
    height = resolved_height(scenario, height)
    key = _key(scenario=scenario, height=height, seed=int(seed), frames=frames,
               perspective=perspective, features=features,
               bank=None if models is None else _bank_id(features, str(models)))
    stem = root / key
    with open(root / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not (stem.with_suffix(".json")).is_file():
                _build(stem, scenario, height, seed, frames, perspective, features, models,
                       progress)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    meta = json.loads(stem.with_suffix(".json").read_text())
    scored = load_scores(stem.with_suffix(".npz"))
    with np.load(f"{stem}-truth.npz", allow_pickle=False) as d:
        labels = {k: d[k] for k in d.files}
    camera = {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in meta["camera"].items()}
    return PreparedScenario(scenario=scenario, height=height, seed=int(seed),
                            perspective=perspective, features_name=features, labels=labels,
                            feature_set=None, camera=camera, info=meta["info"], scored=scored)


def _default_root() -> Path:
    from hmmgait.run.workflow import default_cache_dir
    return default_cache_dir() / "scored"


@lru_cache(maxsize=4)
def _bank_id(features: str, models: str) -> str:
    from hmmgait.run.scorefile import bank_fingerprint
    return bank_fingerprint(default_models(features, models)[0])


def _build(stem: Path, scenario, height, seed, frames, perspective, features, models,
           progress) -> None:
    from hmmgait.evaluation.scenarios import prepare_scenario
    from hmmgait.run.scorefile import bank_fingerprint, save_scores
    from hmmgait.util.atomic import atomic_path, write_text

    bank, extractor = default_models(features, None if models is None else str(models))
    if features == "hog":                 # streamed: flat memory in the number of frames
        prep = prepare_scenario(scenario, height=height, seed=seed, frames=frames,
                                perspective=perspective, features="hog", bank=bank,
                                progress=progress)
        scored = prep.scored
    else:                                 # CNN crops in memory, then one scoring pass
        prep = prepare_scenario(scenario, height=height, seed=seed, frames=frames,
                                perspective=perspective, features=extractor, progress=progress)
        from hmmgait.run.streaming import scored_from_feature_set
        scored = scored_from_feature_set(prep.feature_set, bank)
        scored.info["features"] = "cnn"
    save_scores(stem.with_suffix(".npz"), scored, bank_id=bank_fingerprint(bank))
    with atomic_path(f"{stem}-truth.npz") as tmp:
        np.savez(tmp, **{k: np.asarray(v) for k, v in prep.labels.items()})
    # the JSON last: its presence marks a complete entry
    write_text(stem.with_suffix(".json"), json.dumps(
        {"camera": {k: _jsonable(v) for k, v in prep.camera.items()},
         "info": json.loads(json.dumps(prep.info, default=_jsonable))}))
