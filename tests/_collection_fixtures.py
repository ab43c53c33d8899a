"""Fixtures for the collection tests: tiny walking-blob videos (MP4) and a
random linear bank saved to disk (workers load it by path)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

D = 32292
OVO4 = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                 [0, 0, -1, 0, -1, -1]])


def random_bank(seed=0, D=D):
    """Random linear C4s and a one-versus-all C64 on ``D`` features: scores vary
    frame to frame."""
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.ecoc import ECOCClassifier
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

    rng = np.random.default_rng(seed)
    c4 = [ECOCClassifier.from_linear(np.sort(SS.successors[s]), OVO4,
                                     rng.normal(0, 0.05, (6, D)), rng.normal(0, 0.1, 6))
          for s in range(SS.n_states)]
    ova = 2 * np.eye(64, dtype=int) - 1
    c64 = ECOCClassifier.from_linear(np.arange(64), ova, rng.normal(0, 0.05, (64, D)),
                                     rng.normal(0, 0.1, 64))
    return ClassifierBank.from_models(c4, c64)


def save_random_bank(directory, seed=0) -> Path:
    from hmmgait.classify.store import save_bank
    return save_bank(random_bank(seed), directory, {"name": "hog"})


def walk_frames(n=30, seed=0, blank=(5,), size=(240, 320)):
    """(n, H, W, 3) uint8: a dark walking blob on a bright ground, legs opening
    and closing; frames in ``blank`` have nobody (missing observations)."""
    rng = np.random.default_rng(seed)
    H, W = size
    x0 = int(rng.integers(30, 60))
    speed = float(rng.uniform(2.0, 4.0))
    out = np.full((n, H, W, 3), 205, np.uint8)
    for i in range(n):
        if i in blank:
            continue
        x = int(x0 + speed * i)
        f = out[i]
        f[60:170, x:x + 26] = 25
        f[170:215, x - 4 - (i + seed) % 5:x + 6] = 25
        f[170:215, x + 16:x + 30 + (i + seed) % 7] = 25
        f[40:60, x + 6:x + 20] = 30
    return out


def write_mp4(path, frames, fps=25.0) -> Path:
    import cv2

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    H, W = frames.shape[1:3]
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (W, H))
    if not vw.isOpened():
        raise RuntimeError(f"OpenCV cannot write {path}")
    for f in frames:
        vw.write(np.ascontiguousarray(f[..., ::-1]))
    vw.release()
    return path


def two_walkers(n=40, seed=0, size=(240, 320)):
    """(n, H, W, 3) uint8: two dark walkers crossing a bright ground in
    opposite directions at different heights (two tracks for the people
    front end), legs opening and closing."""
    rng = np.random.default_rng(seed)
    H, W = size
    out = np.full((n, H, W, 3), 205, np.uint8)
    starts = [(int(rng.integers(20, 50)), 1, 40), (int(rng.integers(230, 280)), -1, 110)]
    for i in range(n):
        for k, (x0, d, y0) in enumerate(starts):
            x = int(x0 + d * 3.0 * i)
            f = out[i]
            f[y0:y0 + 70, x:x + 16] = 25
            f[y0 + 70:y0 + 100, x - 3 - (i + k) % 4:x + 4] = 25
            f[y0 + 70:y0 + 100, x + 10:x + 19 + (i + k) % 5] = 25
            f[y0 - 14:y0, x + 3:x + 13] = 30
    return out


def random_small_cnn(seed=0) -> dict:
    """The small CNN's arrays with He-initialised random weights (seeded)."""
    from hmmgait.vision.cnn_small import ARCH, small_shapes

    rng = np.random.default_rng(seed)
    arrays = {}
    for k, shape in small_shapes().items():
        fan_in = int(np.prod(shape[1:])) if len(shape) > 1 else 1
        arrays[k] = (rng.standard_normal(shape) * np.sqrt(2.0 / fan_in)
                     if k.endswith("weight") else np.zeros(shape)).astype(np.float32)
    arrays.update(arch=np.array(ARCH), mean=np.full(3, 0.4), std=np.full(3, 0.25))
    return arrays


def save_random_cnn_bank(directory, seed=0) -> Path:
    """A CNN model folder as `hmmgait train --features cnn` leaves it: a random
    small CNN (``cnn.npz``) and a random linear bank on its features."""
    from hmmgait.classify.store import save_bank
    from hmmgait.run.cnn_workflow import CNN_FILE
    from hmmgait.vision import cnn
    ext = cnn.small_extractor(random_small_cnn(seed))
    directory = Path(directory)
    save_bank(random_bank(seed, D=ext.n_features), directory, ext.describe())
    cnn.save_extractor(ext, directory / CNN_FILE)
    return directory
