"""Shared timing helpers: best-of-N wall time (the least disturbed run on a
shared machine; every contender in a ratio is timed the same way)."""
from __future__ import annotations

import time


def best_of(fn, repeat: int):
    """(best seconds, last result) of ``repeat`` calls of ``fn``."""
    best, out = float("inf"), None
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def same_scores(a, b) -> bool:
    """Whether two score arrays are the same up to floating-point rounding.

    Not bit for bit: BLAS picks its matrix-product kernel by the batch's
    shape (and the machine), so a frame scored in a batch of 5 can differ in
    the last bit from the same frame scored in a batch of 256 (measured: 1 ulp
    on AMD EPYC with OpenBLAS).  A wrong, missing or reordered row differs by
    far more than this tolerance (relative 1e-5: a float32 bank's rounding).
    """
    import numpy as np

    if a is None or b is None:
        return a is None and b is None
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=1e-5, atol=1e-8))


def reference_frames():
    """The authors' 1280×720 JPEGs and their ROI, or (None, None) when absent."""
    from hmmgait.util.reference import reference_dir

    ref = reference_dir()
    if ref is not None and (ref / "uav-circle-h10" / "frames").is_dir():
        return sorted((ref / "uav-circle-h10" / "frames").glob("*.jpg")), (100, 50, 950, 660)
    return None, None


def synthetic_jpegs(folder, n: int, seed: int = 0):
    """``n`` 1280×720 JPEGs of a dark walking figure on textured grass."""
    from pathlib import Path

    import cv2
    import numpy as np

    rng = np.random.default_rng(seed)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    grass = np.clip(rng.normal([70, 140, 90], 18, size=(720, 1280, 3)), 0, 255).astype(np.uint8)
    paths = []
    for i in range(n):
        img = grass.copy()
        x0 = 500 + 3 * i
        img[520:630, x0:x0 + 30] = 25                            # body
        img[500:520, x0 + 8:x0 + 22] = 30                        # head
        img[630:660, x0 - 6 - i % 6:x0 + 8] = 25                  # legs: a changing gap
        img[630:660, x0 + 22:x0 + 36 + i % 5] = 25
        p = folder / f"frame{i + 1:05d}.jpg"
        cv2.imwrite(str(p), img, [cv2.IMWRITE_JPEG_QUALITY, 90])
        paths.append(p)
    return paths


def random_bank(seed: int = 0, dtype="float32"):
    """A bank of the trained bank's size (one-versus-one C64: 2016 learners;
    64 one-versus-one C4s) with random weights: its cost, not its answers."""
    import numpy as np

    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.ecoc import ECOCClassifier, coding_onevsone
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
    from hmmgait.vision.hog import hog_length

    D = hog_length()
    rng = np.random.default_rng(seed)
    M4 = coding_onevsone(4)
    c4 = [ECOCClassifier.from_linear(np.sort(SS.successors[s]), M4,
                                     rng.standard_normal((M4.shape[1], D), dtype=np.float32)
                                     .astype(dtype) * 0.01, np.zeros(M4.shape[1]))
          for s in range(SS.n_states)]
    M64 = coding_onevsone(64)
    W = rng.standard_normal((M64.shape[1], D), dtype=np.float32).astype(dtype) * 0.01
    c64 = ECOCClassifier.from_linear(np.arange(64), M64, W, np.zeros(M64.shape[1]))
    return ClassifierBank.from_models(c4, c64)
